"""Per-episode metrics, computed the same way whichever route produced the episode."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Dict, Optional

import numpy as np


@dataclass
class Trace:
    """One episode: the states s₀…s_T and the commands applied between them.

    ``lateral_error``, ``progress``, ``x``, ``y``, ``t`` have T+1 entries (s₀ is the start);
    ``omega`` and ``v`` have T entries (the command applied after state k). ``terminated`` says
    whether the episode ended by the env's termination rule (the line out of view for
    ``lost_timeout_s`` or P beyond ``max_lateral_m``) rather than by its time limit.
    """

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    lateral_error: np.ndarray
    progress: np.ndarray
    omega: np.ndarray
    v: np.ndarray
    terminated: bool


def episode_metrics(trace: Trace, *, track_length_m: float, closed: bool, ideal_progress_m: float, max_omega: float) -> Dict[str, Any]:
    """The metrics of one episode (SI units).

    - ``mean_abs_error_m``, ``rms_error_m``, ``max_abs_error_m``: |lateral error of P| over s₀…s_T;
    - ``progress_m``; ``completion``: progress / the progress of an ideal follower at v0 over the
      full episode length; ``laps`` (closed tracks, else None);
    - ``lost_at_s``: time at which the episode terminated (the line lost for good), None if never;
    - ``effort``: mean |Δω| between consecutive commands (rad/s per step);
    - ``mean_speed_m_s``: mean commanded forward speed; ``omega_saturated``: fraction of commands at
      or beyond ``max_omega`` (a law run outside the env is not clipped: this says if that mattered).
    """
    e = np.abs(np.asarray(trace.lateral_error, dtype=np.float64))
    w = np.asarray(trace.omega, dtype=np.float64)
    progress = float(trace.progress[-1]) if len(trace.progress) else 0.0
    return {
        "steps": int(len(w)),
        "duration_s": float(trace.t[-1]) if len(trace.t) else 0.0,
        "mean_abs_error_m": float(e.mean()),
        "rms_error_m": float(np.sqrt(np.mean(e**2))),
        "max_abs_error_m": float(e.max()),
        "progress_m": progress,
        "completion": progress / ideal_progress_m if ideal_progress_m > 0 else float("nan"),
        "laps": progress / track_length_m if closed else None,
        "lost_at_s": float(trace.t[-1]) if trace.terminated else None,
        "effort": float(np.mean(np.abs(np.diff(w)))) if len(w) > 1 else 0.0,
        "mean_speed_m_s": float(np.mean(trace.v)) if len(trace.v) else 0.0,
        "omega_saturated": float(np.mean(np.abs(w) >= max_omega * (1 - 1e-9))) if len(w) else 0.0,
    }


def optional(x: Optional[float], scale: float = 1.0, fmt: str = "{:.1f}", none: str = "–") -> str:
    """Formats a number that may be None."""
    return none if x is None else fmt.format(x * scale)
