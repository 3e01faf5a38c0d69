"""A pure-numpy implementation of the same camera environment, as a baseline.

Same camera geometry (taken from the config the server sends), same unicycle, a circular track,
and a simple row-wise renderer: every image row sees one ground line (the camera has no roll), so
the ground coordinates of all pixels come from per-row constants; a pixel is line-coloured when its
ground point lies within half the line width of the circle. No anti-aliasing (the Rust renderer
does area coverage), so this baseline does less work per frame than the server.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces


class NumpyLineFollowEnv(gym.Env):
    metadata = {"render_modes": [], "render_fps": 25}

    def __init__(self, config: dict[str, Any], radius: float = 0.8, max_omega: float = 2.0) -> None:
        cam = config["camera"]
        self.w, self.h = int(cam["width"]), int(cam["height"])
        self.dt, self.v0 = float(config["dt"]), float(config["v0"])
        self.radius, self.max_omega = radius, max_omega
        self.half_width = float(config["line"]["width_m"]) / 2
        self.line_level, self.ground_level = (
            int(config["line"]["line_level"]),
            int(config["line"]["ground_level"]),
        )
        self.max_lateral = float(config["termination"]["max_lateral_m"])
        self.max_steps = int(config["max_steps"])
        # Per-row scanlines (protocol::CameraModel::scanline): x ahead of P and metres per pixel.
        f = (self.w / 2) / math.tan(math.radians(cam["hfov_deg"]) / 2)
        s, c = math.sin(math.radians(cam["tilt_deg"])), math.cos(math.radians(cam["tilt_deg"]))
        hgt, fwd = cam["mount_height_m"], cam["mount_forward_m"]
        t = (np.arange(self.h) + 0.5) - self.h / 2
        denom = t * c + f * s
        self.row_x = fwd + hgt * (f * c - t * s) / denom
        mpp = hgt / denom
        u = np.arange(self.w) + 0.5
        self.lat = (self.w / 2 - u)[None, :] * mpp[:, None]  # (H, W) lateral offset, left positive
        self.observation_space = spaces.Box(0, 255, (self.h, self.w, 1), np.uint8)
        self.action_space = spaces.Box(-1.0, 1.0, (1,), np.float32)

    def _render(self) -> np.ndarray:
        x, y, th = self.pose
        ct, st = math.cos(th), math.sin(th)
        gx = x + self.row_x[:, None] * ct - self.lat * st
        gy = y + self.row_x[:, None] * st + self.lat * ct
        on_line = np.abs(np.hypot(gx, gy) - self.radius) < self.half_width
        frame = np.where(on_line, self.line_level, self.ground_level).astype(np.uint8)
        return frame[:, :, None]

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.pose = np.array([self.radius, 0.0, math.pi / 2])
        self.steps = 0
        return self._render(), {}

    def step(self, action):
        omega = float(np.clip(action[0], -1, 1)) * self.max_omega
        x, y, th = self.pose
        v, dt = self.v0, self.dt
        if abs(omega) < 1e-12:
            x, y = x + v * dt * math.cos(th), y + v * dt * math.sin(th)
        else:
            r = v / omega
            x += r * (math.sin(th + omega * dt) - math.sin(th))
            y -= r * (math.cos(th + omega * dt) - math.cos(th))
        a0 = math.atan2(self.pose[1], self.pose[0])
        th += omega * dt
        self.pose = np.array([x, y, th])
        self.steps += 1
        e = math.hypot(x, y) - self.radius
        ds = (math.atan2(y, x) - a0 + math.pi) % (2 * math.pi) - math.pi
        reward = ds * self.radius / (v * dt) - (e / self.max_lateral) ** 2
        terminated = abs(e) > self.max_lateral
        truncated = self.max_steps > 0 and self.steps >= self.max_steps
        return self._render(), reward, terminated, truncated, {}
