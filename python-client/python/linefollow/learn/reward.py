"""The peaked training reward of the PPO learners (numpy only)."""

from __future__ import annotations

import numpy as np


def peaked_reward(progress: np.ndarray, lateral_error_m: np.ndarray, peak_m: float) -> np.ndarray:
    """The peaked training reward (``Recipe.reward_peak_m`` > 0): the env's progress term (its
    reward with ``lateral_weight = 0``) times ``max(0, 1 − |e| / peak_m)``.

    Why not the env's square: inside ``max_lateral_m = 0.25`` m, ``(e / 0.25)²`` is 0.0003 at 4.5 mm
    and 0.02 at 35 mm against a progress of 1 per step, so PPO is paid for staying in view, not for
    precision (it settles about 35 mm from the line). This one has slope ``1/peak_m`` at e = 0
    (precision pays from the first millimetre) and is never negative, so ending an episode early
    never pays.
    """
    if not (peak_m > 0 and np.isfinite(peak_m)):
        raise ValueError(f"reward peak_m must be a finite number > 0 (m), got {peak_m!r}")
    e = np.abs(np.asarray(lateral_error_m, dtype=np.float64))
    return (np.asarray(progress, dtype=np.float64) * np.maximum(0.0, 1.0 - e / peak_m)).astype(
        np.float32
    )
