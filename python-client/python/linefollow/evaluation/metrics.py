"""Per-episode metrics, read from the server's records.

The figures themselves are computed once, in Rust (``sim-server/src/metrics.rs``, ``EpisodeStats``):
every record carries the episode's figures so far, and ``sim-server run`` writes the same ones to
its ``metrics.json``. This module only reads the final record of an episode and adds the two
numbers that belong to the suite: the completion (against the suite's episode length) and when the
episode was lost (or, on an open track, reached the track's end: a completion, not a loss).
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

#: Record field → result key, for the figures the server computes (the keys of ``metrics.json``).
FIGURES = {
    "mean_abs_error": "mean_abs_error_m",
    "rms_error": "rms_error_m",
    "max_abs_error": "max_abs_error_m",
    "effort": "effort",
    "mean_speed": "mean_speed_m_s",
}
#: Record fields an episode's result is read from.
FINAL_FIELDS = ("step", "time", "progress", "laps", "laps_valid", "end_of_track", *FIGURES)


@dataclass
class Trace:
    """One episode: the states s₀…s_T and the commands applied between them (for the pictures),
    and the env's record of the last state (for the metrics).

    ``lateral_error``, ``progress``, ``x``, ``y``, ``t`` have T+1 entries (s₀ is the start);
    ``omega`` and ``v`` have T entries (the command applied after state k). ``terminated`` says
    whether the episode ended by the env's termination rule (the line out of view for
    ``lost_timeout_s``, P beyond ``max_lateral_m``, or P at the end of an open track) rather than
    by its time limit; :attr:`end_of_track` whether that termination was the track's end.
    """

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    lateral_error: np.ndarray
    progress: np.ndarray
    omega: np.ndarray
    v: np.ndarray
    terminated: bool
    #: The final record's values of :data:`FINAL_FIELDS`.
    final: dict[str, float] = field(default_factory=dict)

    @property
    def end_of_track(self) -> bool:
        """The episode terminated because P reached the end of an open track."""
        return self.terminated and bool(self.final["end_of_track"])

    @property
    def lost(self) -> bool:
        """The episode terminated by losing the line (out of view too long, or P too far)."""
        return self.terminated and not self.end_of_track


def episode_metrics(
    final: Mapping[str, Any], *, terminated: bool, ideal_progress_m: float
) -> dict[str, Any]:
    """The metrics of one episode (SI units) from its final record ``final``.

    - from the server (``EpisodeStats``): ``mean_abs_error_m``, ``rms_error_m``, ``max_abs_error_m``
      (|lateral error of P| over s₀…s_T), ``effort`` (mean |Δω| between consecutive applied
      commands, rad/s per step), ``mean_speed_m_s``, ``progress_m``, ``laps`` (closed tracks, else
      None);
    - ``completion``: progress / ``ideal_progress_m`` (an ideal follower at v0 over the
      episode length);
    - ``lost_at_s``: time at which the episode terminated by losing the line for good, None if
      never;
    - ``end_of_track_at_s``: time at which P reached the end of an open track (which terminates
      the episode, and is no loss), None if never.
    """
    progress = float(final["progress"])
    end_of_track = terminated and bool(final["end_of_track"])
    return {
        "steps": int(final["step"]),
        "duration_s": float(final["time"]),
        **{key: float(final[f]) for f, key in FIGURES.items()},
        "progress_m": progress,
        "completion": progress / ideal_progress_m if ideal_progress_m > 0 else float("nan"),
        "laps": float(final["laps"]) if final["laps_valid"] else None,
        "lost_at_s": float(final["time"]) if terminated and not end_of_track else None,
        "end_of_track_at_s": float(final["time"]) if end_of_track else None,
    }


def race_metrics(trace: Trace, length_m: float, closed: bool) -> dict[str, Any]:
    """The race's figures of one episode, from its per-step progress along the centre line.

    - ``progress_rate_m_s``: progress / duration (m/s; 0 for an episode of no steps);
    - ``first_lap_s``: on a closed track, the time of the first state whose progress reaches
      the track's length (None when the episode never completed a lap, and on open tracks).
    """
    duration = float(trace.t[-1] - trace.t[0]) if len(trace.t) > 1 else 0.0
    progress = float(trace.progress[-1] - trace.progress[0])
    lap = None
    if closed and length_m > 0:
        done = np.flatnonzero(trace.progress - trace.progress[0] >= length_m)
        if done.size:
            lap = float(trace.t[done[0]] - trace.t[0])
    return {
        "progress_rate_m_s": progress / duration if duration > 0 else 0.0,
        "first_lap_s": lap,
    }


def trace_digest(trace: Trace) -> str:
    """SHA-256 of a trace's states and commands (their float64 bytes, in a fixed order) and its
    end: two runs of an episode gave the same trace bit for bit when their digests are equal."""
    h = hashlib.sha256()
    for name in ("t", "x", "y", "lateral_error", "progress", "omega", "v"):
        h.update(name.encode())
        h.update(np.ascontiguousarray(getattr(trace, name), dtype=np.float64).tobytes())
    h.update(b"terminated" if trace.terminated else b"ran")
    return h.hexdigest()
