"""What can be benchmarked: built-in laws, saved learned policies and any callable.

A contender runs by one of two routes:
- ``env``: through the native vector env (every learned policy, the k·Z law through the server's
  per-frame ``reference_omega``, any callable);
- ``cli``: through ``sim-server run`` with the env's effective configuration and the same seeds
  (the section-6 law, which only exists in Rust; see :mod:`linefollow.benchmark.cli_route`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Dict, List, Optional, Union

import numpy as np

from ..learn.learned import LinearPixelPolicy
from ..policies import KZ
from .cli_route import TrackInfo
from .env_route import BatchPolicy, Binder


@dataclass
class EnvContender:
    """A policy run in the vector env. ``binder(info)`` gives, per track, a function of the open env
    that returns the batched policy."""

    name: str
    binder: Callable[[TrackInfo], Binder]
    description: Dict[str, Any] = field(default_factory=dict)
    route: str = "env"


@dataclass
class CliContender:
    """A Rust law run by ``sim-server run --controller CONTROLLER`` plus ``args(info)``."""

    name: str
    controller: str
    args: Callable[[TrackInfo], List[str]]
    description: Dict[str, Any] = field(default_factory=dict)
    route: str = "cli"


Contender = Union[EnvContender, CliContender]


def kz(k: Optional[float] = None) -> EnvContender:
    """ω = k·Z on the suite's horizon row (default k = 4·V0/H², the paper's critically damped choice)."""
    return EnvContender(
        "kz",
        lambda info: (lambda envs: KZ(envs, k=info.kz_gain if k is None else k)),
        {"law": "k·Z (paper, section 4)", "k": "4·V0/H²" if k is None else k, "route": "env: the server's reference_omega"},
    )


def section6(horizon_m: float) -> CliContender:
    """The curvature-adaptive gain of section 6 (Rust ``controllers::Section6Law``)."""
    return CliContender(
        "section6", "section6", lambda info: ["--horizon-m", repr(horizon_m)],
        {"law": "section 6: k(c) = V0(1+√(1−H²c²))/H²", "route": "cli: sim-server run --controller section6"},
    )


def kz_cli(horizon_m: float) -> CliContender:
    """The k·Z law through the CLI: a cross-check that both routes see the same conditions."""
    return CliContender(
        "kz-cli", "kz", lambda info: ["--horizon-m", repr(horizon_m), "--k", repr(info.kz_gain)],
        {"law": "k·Z (paper, section 4)", "k": "4·V0/H²", "route": "cli: sim-server run --controller kz"},
    )


class RandomActions:
    """Uniform random actions in [-1, 1] (a floor for every metric), seeded."""

    def __init__(self, envs: Any, seed: int = 0) -> None:
        self._rng = np.random.default_rng(seed)
        self._shape = envs.action_space.shape

    def __call__(self, obs: np.ndarray, info: Any) -> np.ndarray:
        return self._rng.uniform(-1.0, 1.0, self._shape).astype(np.float32)


def random_policy(seed: int = 0) -> EnvContender:
    return EnvContender("random", lambda info: (lambda envs: RandomActions(envs, seed)), {"law": "uniform random actions", "seed": seed})


def straight_policy() -> EnvContender:
    return EnvContender("zero", lambda info: (lambda envs: (lambda obs, inf: np.zeros(envs.action_space.shape, np.float32))), {"law": "ω = 0"})


def from_callable(policy: Callable[..., np.ndarray], name: Optional[str] = None) -> EnvContender:
    """Any batched callable ``policy(obs, info) -> actions (N, dim)``."""
    label = name or getattr(policy, "name", None) or getattr(policy, "__name__", None) or type(policy).__name__
    desc: Dict[str, Any] = {"law": "callable", "type": type(policy).__name__}
    meta = getattr(policy, "meta", None)
    if meta:
        desc["meta"] = _short_meta(meta)
    return EnvContender(str(label), lambda info: (lambda envs: policy), desc)


def _short_meta(meta: Dict[str, Any]) -> Dict[str, Any]:
    return {k: v for k, v in meta.items() if k != "history"}


def from_file(path: Union[str, Path], name: Optional[str] = None) -> EnvContender:
    """A saved :class:`~linefollow.learn.learned.LinearPixelPolicy` (``.npz``)."""
    policy = LinearPixelPolicy.load(path)
    c = from_callable(policy, name or Path(path).stem)
    c.description["file"] = str(path)
    return c


def resolve(spec: Any, horizon_m: float) -> Contender:
    """A contender from a name (``kz``, ``section6``, ``kz-cli``, ``random``, ``zero``), a file path,
    a contender, or a callable."""
    if isinstance(spec, (EnvContender, CliContender)):
        return spec
    if isinstance(spec, (str, Path)):
        s = str(spec)
        named = {"kz": lambda: kz(), "section6": lambda: section6(horizon_m), "kz-cli": lambda: kz_cli(horizon_m),
                 "random": lambda: random_policy(), "zero": lambda: straight_policy()}
        if s in named:
            return named[s]()
        if Path(s).is_file():
            return from_file(s)
        raise ValueError(f"unknown policy {s!r}: give one of {sorted(named)} or the path of a saved policy (.npz)")
    if callable(spec):
        return from_callable(spec)
    raise TypeError(f"cannot benchmark {spec!r}: give a name, a file, a contender or a callable")
