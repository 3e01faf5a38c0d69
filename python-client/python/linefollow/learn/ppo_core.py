"""The torch-free half of the PPO recipe: the agent's observation, its action-rate limit and the
tracks it is trained and validated on (tested without torch; :mod:`linefollow.learn.ppo` trains).

The agent is a CNN policy plus a rate limiter. The network proposes a target ω in [-1, 1]
(× ``max_omega``); the limiter moves the applied command towards it by at most ``max_rate`` per
step (rad/s per step). The limiter is part of the controller, in training and in evaluation alike,
so the effort |Δω| is bounded by ``max_rate`` by design (the laws' effort is ≈ 0.003 rad/s; the
issue's bound is 0.03). The environment and its reward are not changed.

The network sees ``stack`` consecutive 80×60 frames (motion: the heading rate) and one more
channel, a constant plane holding the applied ω (the limiter's state, so the policy is Markov):
``(60, 80, stack + 1) uint8``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

#: Training tracks (random tracks; the suite uses random:seed=0..9, the validation set below).
TRAIN_TRACKS: Tuple[str, ...] = tuple(f"random:seed={1000 + i}" for i in range(4))
#: Validation tracks, for keeping the best model: disjoint from the training tracks and the suite.
VALIDATION_TRACKS: Tuple[str, ...] = ("circle:radius=0.5", *(f"random:seed={2000 + i}" for i in range(3)))


def check_disjoint(train: Sequence[str], validation: Sequence[str], suite: Sequence[str]) -> None:
    """Raises ValueError naming any track shared by two of the three sets."""
    for a_name, a, b_name, b in (("training", train, "validation", validation), ("training", train, "suite", suite),
                                 ("validation", validation, "suite", suite)):
        shared = sorted(set(a) & set(b))
        if shared:
            raise ValueError(f"{a_name} and {suite_name(b_name)} tracks overlap: {shared}")


def suite_name(name: str) -> str:
    return "benchmark suite" if name == "suite" else name


@dataclass
class RateLimiter:
    """Applied ω moves towards the policy's target by at most ``max_rate`` rad/s per step.

    ``omega`` is the applied command per env (rad/s); :meth:`reset` sets it (to 0 at an episode start).
    """

    num_envs: int
    max_omega: float = 2.0
    max_rate: float = 0.03

    def __post_init__(self) -> None:
        if not (self.max_rate > 0 and np.isfinite(self.max_rate)):
            raise ValueError(f"max_rate must be a finite number > 0 (rad/s per step), got {self.max_rate!r}")
        if not (self.max_omega > 0 and np.isfinite(self.max_omega)):
            raise ValueError(f"max_omega must be a finite number > 0 (rad/s), got {self.max_omega!r}")
        self.omega = np.zeros(self.num_envs, dtype=np.float64)

    def reset(self, mask: Optional[np.ndarray] = None) -> None:
        if mask is None:
            self.omega[:] = 0.0
        else:
            self.omega[np.asarray(mask, dtype=bool)] = 0.0

    def __call__(self, target: np.ndarray) -> np.ndarray:
        """Target actions (N, 1) or (N,) in [-1, 1] → the env's actions (N, 1) in [-1, 1]."""
        t = np.clip(np.asarray(target, dtype=np.float64).reshape(self.num_envs), -1.0, 1.0) * self.max_omega
        self.omega = self.omega + np.clip(t - self.omega, -self.max_rate, self.max_rate)
        return (self.omega / self.max_omega).astype(np.float32).reshape(self.num_envs, 1)


class FrameStack:
    """The agent's observation: the last ``stack`` frames, oldest first, and the ω plane.

    ``frames`` (N, H, W, 1) uint8 in; ``(N, H, W, stack + 1)`` uint8 out. At an episode start
    (``reset(mask, frames)``) the history is filled with the first frame.
    """

    def __init__(self, num_envs: int, height: int, width: int, stack: int = 2, max_omega: float = 2.0) -> None:
        if stack < 1:
            raise ValueError(f"stack must be >= 1 frame, got {stack}")
        self.stack = stack
        self.max_omega = max_omega
        self.buf = np.zeros((num_envs, height, width, stack + 1), dtype=np.uint8)

    @property
    def shape(self) -> Tuple[int, int, int]:
        return tuple(self.buf.shape[1:])  # type: ignore[return-value]

    def omega_plane(self, omega: np.ndarray) -> np.ndarray:
        """ω (rad/s) → grey level: −max_omega → 0, 0 → 127.5, +max_omega → 255."""
        g = (np.asarray(omega, dtype=np.float64) / self.max_omega + 1.0) * 127.5
        return np.clip(np.rint(g), 0, 255).astype(np.uint8)

    def reset(self, frames: np.ndarray, omega: np.ndarray, mask: Optional[np.ndarray] = None) -> np.ndarray:
        idx = slice(None) if mask is None else np.flatnonzero(mask)
        f = np.asarray(frames)[idx, ..., 0]
        self.buf[idx, ..., : self.stack] = f[..., None]
        self.buf[idx, ..., self.stack] = self.omega_plane(np.asarray(omega)[idx])[:, None, None]
        return self.buf.copy()

    def push(self, frames: np.ndarray, omega: np.ndarray) -> np.ndarray:
        self.buf[..., : self.stack - 1] = self.buf[..., 1 : self.stack]
        self.buf[..., self.stack - 1] = np.asarray(frames)[..., 0]
        self.buf[..., self.stack] = self.omega_plane(omega)[:, None, None]
        return self.buf.copy()


class AgentState:
    """Frame stack + rate limiter for N envs: what turns the network into the shipped controller.

    :meth:`observe` after every reset/step (``starts``: envs whose episode just began), then
    :meth:`act` on the network's targets.
    """

    def __init__(self, num_envs: int, height: int = 60, width: int = 80, stack: int = 2,
                 max_omega: float = 2.0, max_rate: float = 0.03) -> None:
        self.limiter = RateLimiter(num_envs, max_omega, max_rate)
        self.frames = FrameStack(num_envs, height, width, stack, max_omega)

    def observe(self, frames: np.ndarray, starts: Optional[np.ndarray] = None) -> np.ndarray:
        out = self.frames.push(frames, self.limiter.omega)
        if starts is not None and np.any(starts):
            # an episode that just began has no history: fill it with its first frame, ω = 0
            self.limiter.reset(starts)
            out = self.frames.reset(frames, self.limiter.omega, starts)
        return out

    def act(self, targets: np.ndarray) -> np.ndarray:
        return self.limiter(targets)


def downsample(obs: np.ndarray, width: int = 80, height: int = 60) -> np.ndarray:
    """(N, H, W, 1) uint8 → (N, height, width, 1) uint8 by block means (the renderer's pixels are
    exact area averages, so a 320×240 frame block-averaged is the 80×60 frame up to rounding)."""
    n, h, w, _ = obs.shape
    if (h, w) == (height, width):
        return obs
    if h % height or w % width:
        raise ValueError(f"a {w}×{h} frame does not block-average to {width}×{height}")
    fy, fx = h // height, w // width
    return obs[..., 0].reshape(n, height, fy, width, fx).mean(axis=(2, 4)).round().astype(np.uint8)[..., None]


def episode_starts(info: Dict[str, Any]) -> np.ndarray:
    """Envs whose record is the first of an episode (``step == 0``)."""
    return np.asarray(info["step"]) == 0


def summarize(rows: List[Dict[str, Any]]) -> Dict[str, float]:
    """Mean |e| (mm), episodes lost, effort (rad/s per step) over benchmark rows."""
    return {
        "mean_abs_error_mm": 1000.0 * float(np.mean([r["mean_abs_error_m"] for r in rows])),
        "lost": int(sum(r["lost_at_s"] is not None for r in rows)),
        "episodes": len(rows),
        "effort": float(np.mean([r["effort"] for r in rows])),
    }
