"""What can be benchmarked: the paper's laws, saved learned policies and any callable.

Every contender runs through the native vector env on the same frames: a learned policy or a
callable acts on the observations; the paper's laws replay the ω the server computes on each
frame with the very Rust code of ``sim-server run --controller`` (``reference_law``), so a law
joins the benchmark by joining :class:`protocol::config::ReferenceLaw` and :data:`LAWS` below.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..learn.learned import LinearPixelPolicy
from ..policies import KZ, Reference
from .env_route import Binder


@dataclass
class Contender:
    """A policy run in the vector env: ``binder(envs)`` gives the batched policy for the open env,
    created with the suite's options plus ``env_options`` (e.g. the reference law it replays)."""

    name: str
    binder: Binder
    description: dict[str, Any] = field(default_factory=dict)
    env_options: dict[str, Any] = field(default_factory=dict)


def kz(k: float | None = None) -> Contender:
    """ω = k·Z on the suite's horizon row (default k = 4·V0/H², the paper's critically damped choice)."""
    return Contender(
        "kz",
        lambda envs: KZ(envs, k=k),
        {
            "law": "k·Z (paper, section 4)",
            "k": "4·V0/H²" if k is None else k,
            "route": "the server's reference_omega",
        },
        {"reference_law": "kz"},
    )


def section6() -> Contender:
    """The curvature-adaptive gain of section 6 (Rust ``controllers::Section6Law``)."""
    return Contender(
        "section6",
        Reference,
        {"law": "section 6: k(c) = V0(1+√(1−H²c²))/H²", "route": "the server's reference_omega"},
        {"reference_law": "section6"},
    )


def paper() -> Contender:
    """The paper's full system (Rust ``controllers::PaperLaw``): section 6 with camera pan, speed
    modulation, adaptive horizon and the width check; it drives V and the pan as well as ω."""
    return Contender(
        "paper",
        Reference,
        {
            "law": "sections 6-8: pan, speed from the curvature, adaptive horizon, width check",
            "route": "the server's reference_omega, reference_v, reference_pan",
        },
        {"reference_law": "paper", "control_speed": True, "control_pan": True},
    )


#: The paper's laws by name (the server's ``reference_law`` values).
LAWS: dict[str, Callable[[], Contender]] = {"kz": kz, "section6": section6, "paper": paper}


class RandomActions:
    """Uniform random actions in [-1, 1] (a floor for every metric), seeded."""

    def __init__(self, envs: Any, seed: int = 0) -> None:
        self._rng = np.random.default_rng(seed)
        self._shape = envs.action_space.shape

    def __call__(self, obs: np.ndarray, info: Any) -> np.ndarray:
        return self._rng.uniform(-1.0, 1.0, self._shape).astype(np.float32)


def random_policy(seed: int = 0) -> Contender:
    return Contender(
        "random",
        lambda envs: RandomActions(envs, seed),
        {"law": "uniform random actions", "seed": seed},
    )


def straight_policy() -> Contender:
    return Contender(
        "zero",
        lambda envs: lambda obs, inf: np.zeros(envs.action_space.shape, np.float32),
        {"law": "ω = 0"},
    )


def from_callable(policy: Callable[..., np.ndarray], name: str | None = None) -> Contender:
    """Any batched callable ``policy(obs, info) -> actions (N, dim)``."""
    label = (
        name
        or getattr(policy, "name", None)
        or getattr(policy, "__name__", None)
        or type(policy).__name__
    )
    desc: dict[str, Any] = {"law": "callable", "type": type(policy).__name__}
    meta = getattr(policy, "meta", None)
    if meta:
        desc["meta"] = _short_meta(meta)
    return Contender(str(label), lambda envs: policy, desc)


def _short_meta(meta: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in meta.items() if k != "history"}


def from_file(path: str | Path, name: str | None = None) -> Contender:
    """A saved :class:`~linefollow.learn.learned.LinearPixelPolicy` (``.npz``)."""
    policy = LinearPixelPolicy.load(path)
    c = from_callable(policy, name or Path(path).stem)
    c.description["file"] = str(path)
    return c


#: What a user without the sb3 extra is told when asked to benchmark a PPO model.
SB3_HINT = "benchmarking a stable-baselines3 model (.zip) needs the sb3 extra: pip install 'linefollow[sb3]' (torch, about 3 GB)"


def from_sb3_file(path: str | Path, name: str | None = None) -> Contender:
    """A PPO model saved by :mod:`linefollow.learn.ppo` (``.zip``, its recipe in the ``.json`` beside it)."""
    try:
        from ..learn import ppo
    except ImportError as exc:
        raise ImportError(f"{SB3_HINT} ({exc})") from exc
    c = from_callable(ppo.load(path, name), name or Path(path).stem)
    c.description["file"] = str(path)
    return c


def resolve(spec: Any) -> Contender:
    """A contender from a name (``kz``, ``section6``, ``random``, ``zero``), a file path, a
    contender, or a callable."""
    if isinstance(spec, Contender):
        return spec
    if isinstance(spec, (str, Path)):
        s = str(spec)
        named: dict[str, Callable[[], Contender]] = {
            **LAWS,
            "random": random_policy,
            "zero": straight_policy,
        }
        if s in named:
            return named[s]()
        if Path(s).is_file():
            return from_sb3_file(s) if s.endswith(".zip") else from_file(s)
        raise ValueError(
            f"unknown policy {s!r}: give one of {sorted(named)} or the path of a saved policy (.npz, or a PPO .zip)"
        )
    if callable(spec):
        return from_callable(spec)
    raise TypeError(f"cannot benchmark {spec!r}: give a name, a file, a contender or a callable")
