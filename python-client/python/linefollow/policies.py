"""Reference controllers that act on the same frames as a learned policy."""

from __future__ import annotations

from typing import Any

import numpy as np


class Reference:
    """Replays the server's reference law (``reference_law="kz"``, ``"section6"`` or ``"paper"``)
    as a policy.

    The server runs the law's Rust controller on the very frame the agent sees (the same code as
    ``sim-server run --controller LAW``, with its lost-line rule) and returns its ω as
    ``info["reference_omega"]``; this policy turns it into an action of the env's action range.
    The actions are float64, so the env applies exactly the law's ω (when it is within
    ``max_omega``): the episode is ``sim-server run``'s, bit for bit. Learned and reference
    controllers are thus compared on identical inputs.

    Args:
        env: a :class:`~linefollow.LineFollowEnv` or :class:`~linefollow.LineFollowVectorEnv`
            (wrappers are unwrapped) created with a reference law (``reference_k=None`` turns it
            off).

    Call it with the latest ``info``: ``action = policy(info)`` (or ``policy(obs, info)``).
    """

    def __init__(self, env: Any) -> None:
        base = getattr(env, "unwrapped", env)
        self.law = getattr(base, "reference_law", None)
        if self.law is None:
            raise ValueError(
                "the env was created with reference_k=None: it reports no reference_omega"
            )
        self._actions = base._actions
        self._batched = hasattr(base, "num_envs") and hasattr(base, "single_action_space")
        self._v0 = float(base.config["v0"])

    def omega(self, info: dict[str, Any]) -> np.ndarray:
        """ω (rad/s) of the law for each env in ``info``."""
        return np.asarray(info["reference_omega"], dtype=np.float64)

    def __call__(self, *args: Any) -> np.ndarray:
        info = args[-1]
        w = np.atleast_1d(self.omega(info))
        a = np.empty((w.shape[0], self._actions.dim), dtype=np.float64)
        a[:, 0] = np.clip(w / self._actions.max_omega, -1.0, 1.0)
        if self._actions.control_speed:
            # The law's own V (the paper law modulates it); V0 for laws that do not report one.
            v = np.atleast_1d(np.asarray(info.get("reference_v", self._v0), dtype=np.float64))
            v = np.where(np.isfinite(v), v, self._v0)
            a[:, 1] = np.clip(2.0 * v / self._actions.max_speed - 1.0, -1.0, 1.0)
        if self._actions.control_pan:
            # The pan the law asks for; a law that does not pan holds the camera where it is.
            pan = np.atleast_1d(np.asarray(info.get("reference_pan", np.nan), dtype=np.float64))
            now = np.atleast_1d(np.asarray(info.get("pan", 0.0), dtype=np.float64))
            a[:, -1] = np.clip(
                np.where(np.isfinite(pan), pan, now) / self._actions.max_pan, -1.0, 1.0
            )
        return a if self._batched else a[0]


class KZ(Reference):
    """The paper's law ω = k·Z (Coulaud et al. 2005, section 4), as a policy.

    Z is measured by the server on the horizon row ``reference_horizon_m`` (holding the last Z
    while the line is lost) and returned as ``info["reference_omega"] = reference_k·Z``; this
    policy rescales it to its own gain ``k``. The env must serve ``reference_law="kz"`` (the
    default).

    Args:
        env: as for :class:`Reference`.
        k: gain in rad/s per metre of Z (default: the env's ``reference_k``).
    """

    def __init__(self, env: Any, k: float | None = None) -> None:
        super().__init__(env)
        if self.law != "kz":
            raise ValueError(
                f"the env serves reference_law={self.law!r}, not 'kz': use "
                "linefollow.policies.Reference"
            )
        self.reference_k = float(getattr(env, "unwrapped", env).reference_k)
        self.k = float(k) if k is not None else self.reference_k

    def omega(self, info: dict[str, Any]) -> np.ndarray:
        w = super().omega(info)
        return w if self.k == self.reference_k else w * (self.k / self.reference_k)
