"""``render_mode="rgb_array"``: the camera view next to a top view (drawn with numpy)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np


def top_view(
    centre_line: np.ndarray,
    trail: Sequence[tuple[float, float, float]],
    size: int,
    span_m: float = 1.5,
) -> np.ndarray:
    """A ``size``×``size`` RGB top view centred on the robot, ``span_m`` metres across.

    ``centre_line`` is the track's centre line as (n, 2) points, sent by the server in the
    handshake (the track geometry lives in the server only)."""
    img = np.full((size, size, 3), 235, np.uint8)
    if not trail:
        return img
    x0, y0, th = trail[-1]
    scale = size / span_m

    def to_px(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        c = ((p[:, 0] - x0) * scale + size / 2).astype(int)
        r = (size / 2 - (p[:, 1] - y0) * scale).astype(int)
        ok = (c >= 0) & (c < size) & (r >= 0) & (r < size)
        return r[ok], c[ok]

    pts = np.asarray(centre_line, dtype=float).reshape(-1, 2)
    if len(pts) > 1:
        seg = np.linspace(0, 1, 6)[None, :, None]
        pts = (pts[:-1, None, :] * (1 - seg) + pts[1:, None, :] * seg).reshape(-1, 2)
        rr, cc = to_px(pts)
        img[rr, cc] = (40, 40, 40)
    path = np.asarray([(x, y) for x, y, _ in trail])
    if len(path) > 1:
        # densify so the path is continuous
        seg = np.linspace(0, 1, 8)[None, :, None]
        dense = (path[:-1, None, :] * (1 - seg) + path[1:, None, :] * seg).reshape(-1, 2)
        rr, cc = to_px(dense)
        img[rr, cc] = (30, 110, 230)
    # the robot: a short heading line and a dot
    head = np.array([[x0 + d * np.cos(th), y0 + d * np.sin(th)] for d in np.linspace(0, 0.08, 20)])
    rr, cc = to_px(head)
    img[rr, cc] = (220, 30, 30)
    r, c = size // 2, size // 2
    img[max(r - 2, 0) : r + 3, max(c - 2, 0) : c + 3] = (220, 30, 30)
    return img


def compose(
    frame: np.ndarray, centre_line: np.ndarray, trail: list[tuple[float, float, float]]
) -> np.ndarray:
    """Camera frame (grey, H×W) as RGB, then the H×H top view to its right."""
    grey = frame.reshape(frame.shape[0], frame.shape[1])
    cam = np.repeat(grey[:, :, None], 3, axis=2)
    return np.concatenate([cam, top_view(centre_line, trail, grey.shape[0])], axis=1)


def centre_line_of(hello: Mapping[str, Any]) -> np.ndarray:
    """The track's centre line as ``(M, 2)`` world points (m), from the server's handshake."""
    return np.asarray(hello.get("track_centre_line", []), dtype=np.float64).reshape(-1, 2)


def render_rgb(
    render_mode: str | None,
    frame: np.ndarray | None,
    centre_line: np.ndarray,
    trail: list[tuple[float, float, float]],
) -> np.ndarray | None:
    """What the single env's ``render()`` returns: the composed view, or None (with a warning)
    without a render mode."""
    if render_mode is None:
        gym.logger.warn("render() called without render_mode='rgb_array'")
        return None
    if frame is None:
        raise gym.error.ResetNeeded("call reset() before render()")
    return compose(np.asarray(frame), centre_line, trail)
