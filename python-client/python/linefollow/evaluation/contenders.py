"""What can be evaluated: the paper's laws, random and zero actions, and any callable.

Every contender runs through the native vector env on the same frames: a learned policy or a
callable acts on the observations; the paper's laws replay the ω the server computes on each
frame with the very Rust code of ``sim-server run --controller`` (``reference_law``), so a law
joins the benchmark by joining :class:`protocol::config::ReferenceLaw` and :data:`LAWS` below.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..policies import KZ, Reference
from .episodes import Binder


@dataclass
class Contender:
    """A policy run in the vector env: ``binder(envs)`` gives the batched policy for the open env,
    created with the suite's options plus ``env_options`` (e.g. the reference law it replays)."""

    name: str
    binder: Binder
    description: dict[str, Any] = field(default_factory=dict)
    env_options: dict[str, Any] = field(default_factory=dict)


def kz(k: float | None = None) -> Contender:
    """ω = k·Z on the suite's horizon row (default k = 4·V0/H², the paper's critically damped
    choice)."""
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


#: Section 6's race speed: the fastest constant V0 of the sweep that loses no episode of the race
#: (``python-client/perf/sweep_race.py``; the table in docs/benchmark.md, "Race"): the race's
#: 2 m/s ceiling itself since race-2 (race-1's ω clip of 2 rad/s held it to 0.8 m/s).
RACE_SECTION6_V0 = 2.0


def section6_race(v0: float = RACE_SECTION6_V0) -> Contender:
    """Section 6 at its race speed: constant ``v0`` below the race's 2 m/s ceiling."""
    c = section6()
    c.name = "section6-race"
    c.description = {**c.description, "v0": v0, "chosen": "the race sweep's fastest lossless V0"}
    c.env_options = {**c.env_options, "v0": v0}
    return c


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


#: The full system's race bound a (m/s², V = √(a/|c|)): the sweep's fastest that loses nothing;
#: above it the wheel limits bind (``python-client/perf/sweep_race.py``; docs/benchmark.md, "Race").
RACE_PAPER_LATERAL_ACCEL = 16.0


def paper_race(lateral_accel: float = RACE_PAPER_LATERAL_ACCEL) -> Contender:
    """The full system with the race's lateral-acceleration bound (the env's
    ``reference_lateral_accel``) under the race's 2 m/s ceiling; its default a = 0.15 m/s²
    crawls there."""
    c = paper()
    c.name = "paper-race"
    c.description = {
        **c.description,
        "lateral_accel": lateral_accel,
        "chosen": "the race sweep's fastest lossless a",
    }
    c.env_options = {**c.env_options, "reference_lateral_accel": lateral_accel}
    return c


def exact(law: Callable[[], Contender]) -> Contender:
    """A law with exact perception (``reference_perception="exact"``): Z and the curvature from
    the true line at its horizon, so no distractor, gap or lens fools it. ``exact(paper)`` is the
    suite's ceiling row (what control alone can do); ``exact(section6)`` at constant V0 is the
    teacher of :mod:`linefollow.learn.dagger`."""
    c = law()
    c.name = f"{c.name}-exact"
    c.description = {**c.description, "perception": "exact: Z from the true line, not the frame"}
    c.env_options = {**c.env_options, "reference_perception": "exact"}
    return c


#: The paper's laws by name (the server's ``reference_law`` values).
LAWS: dict[str, Callable[[], Contender]] = {"kz": kz, "section6": section6, "paper": paper}
#: The laws with exact perception, by name (``paper-exact``, ...).
EXACT_LAWS: dict[str, Callable[[], Contender]] = {
    f"{name}-exact": functools.partial(exact, law) for name, law in LAWS.items()
}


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


#: Every contender that has a name.
NAMED: dict[str, Callable[[], Contender]] = {
    **LAWS,
    **EXACT_LAWS,
    "section6-race": section6_race,
    "paper-race": paper_race,
    "paper-race-exact": functools.partial(exact, paper_race),
    "random": random_policy,
    "zero": straight_policy,
}


def resolve(spec: Any) -> Contender:
    """A contender from a name (``kz``, ``section6``, ``paper``, their ``-exact`` variants,
    ``random``, ``zero``), a
    contender, or a callable."""
    if isinstance(spec, Contender):
        return spec
    if isinstance(spec, str):
        s = spec
        if s in NAMED:
            return NAMED[s]()
        raise ValueError(
            f"unknown policy {s!r}: give one of {sorted(NAMED)}"
            " (a saved policy file is loaded by linefollow.benchmark)"
        )
    if callable(spec):
        return from_callable(spec)
    raise TypeError(f"cannot benchmark {spec!r}: give a name, a file, a contender or a callable")
