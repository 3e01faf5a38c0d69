"""Reference controllers that act on the same frames as a learned policy."""

from __future__ import annotations

from typing import Any, Dict, Optional

import numpy as np


class KZ:
    """The paper's law ω = k·Z (Coulaud et al. 2005, section 4), as a policy.

    Z is measured by the server's Rust controller on the very frame the agent sees (lateral offset
    of the line on the horizon row ``reference_horizon_m``, holding the last Z while the line is
    lost) and returned as ``info["reference_omega"] = reference_k·Z``; this policy rescales it to
    its own gain ``k`` and to the env's action range. Learned and reference controllers are thus
    compared on identical inputs.

    Args:
        env: a :class:`~linefollow.LineFollowEnv` or :class:`~linefollow.LineFollowVectorEnv`
            (wrappers are unwrapped), created with a ``reference_k`` (the default, 4·V0/H², is fine).
        k: gain in rad/s per metre of Z (default: the env's ``reference_k``).

    Call it with the latest ``info``: ``action = policy(info)`` (or ``policy(obs, info)``).
    """

    def __init__(self, env: Any, k: Optional[float] = None) -> None:
        base = getattr(env, "unwrapped", env)
        ref_k = getattr(base, "reference_k", None)
        if not ref_k:
            raise ValueError("the env was created with reference_k=None (or 0): it reports no reference_omega")
        self.reference_k = float(ref_k)
        self.k = float(k) if k is not None else self.reference_k
        self._actions = base._actions
        self._batched = hasattr(base, "num_envs") and hasattr(base, "single_action_space")
        self._v0 = float(base.config["v0"])

    def omega(self, info: Dict[str, Any]) -> np.ndarray:
        """ω (rad/s) of the law for each env in ``info``."""
        return np.asarray(info["reference_omega"], dtype=np.float64) * (self.k / self.reference_k)

    def __call__(self, *args: Any) -> np.ndarray:
        info = args[-1]
        w = np.atleast_1d(self.omega(info))
        a = np.empty((w.shape[0], self._actions.dim), dtype=np.float32)
        a[:, 0] = np.clip(w / self._actions.max_omega, -1.0, 1.0)
        if self._actions.control_speed:
            a[:, 1] = np.clip(2.0 * self._v0 / self._actions.max_speed - 1.0, -1.0, 1.0)
        return a if self._batched else a[0]
