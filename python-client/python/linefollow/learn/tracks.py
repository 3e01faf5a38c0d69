"""The track sets of every learner: training, validation (keeping the best model) and held out
(reported, never tuned on), one check that they and the benchmark suite share no track, and the
training episodes' env keywords (numpy only; the PuffeRL rate measurement reads them in a venv of
its own)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

#: The torch learners' training tracks (:mod:`~linefollow.learn.ppo_torchrl`,
#: :mod:`~linefollow.learn.dagger`): per-episode random tracks (half the envs) and tight bends
#: both ways, which random tracks alone rarely hold. None of them is a suite, validation or
#: held-out track.
TRAIN_TRACKS: tuple[str, ...] = (
    "random",
    "circle:radius=0.35",
    "random",
    "circle:radius=0.45,clockwise=true",
    "random",
    "s-curve:radius=0.4,arc_deg=120",
    "random",
    "circle:radius=0.75,clockwise=true",
)
#: Held-out tracks: used by no training, validation or suite run; reported, never tuned on.
HELD_OUT_TRACKS: tuple[str, ...] = (
    "circle:radius=0.38,clockwise=true",
    "circle:radius=0.8",
    "s-curve:radius=0.45,arc_deg=100",
    "s-curve:radius=0.6,arc_deg=170",
    *(f"random:seed={5000 + i}" for i in range(6)),
)
#: The race's held-out tracks (the driver's, :mod:`~linefollow.learn.dagger`'s race runs): the
#: held-out tracks and tight circles both ways between the training's 0.35 m and the suite's
#: 0.4 m, where every constant-speed agent loses starts (0.38 m clockwise: the shipped pixel agent,
#: section 6 and the exact-Z ceiling each lose 3 of 80).
RACE_HELD_OUT_TRACKS: tuple[str, ...] = (
    *HELD_OUT_TRACKS,
    "circle:radius=0.36,clockwise=true",
    "circle:radius=0.37",
    "circle:radius=0.39",
)
#: The SB3 PPO learner's training tracks (:mod:`~linefollow.learn.ppo_sb3`): four random tracks
#: (the suite uses random:seed=0..9) and tight bends both ways (random tracks alone do not teach
#: the paper track's 0.4 m right-hand dent): circles of 0.35 m (left), 0.45 m and 0.75 m (right),
#: and an S-curve of 0.4 m, 120° each way. None of them is a suite, validation or held-out track.
SB3_TRAIN_TRACKS: tuple[str, ...] = (
    *(f"random:seed={1000 + i}" for i in range(4)),
    "circle:radius=0.35",
    "circle:radius=0.45,clockwise=true",
    "circle:radius=0.75,clockwise=true",
    "s-curve:radius=0.4,arc_deg=120",
)
#: Validation tracks, for keeping the best model: disjoint from the training tracks and the suite
#: (a right-then-left S-curve of 0.5 m, 150°, so that choosing the best model looks at tight bends
#: too).
VALIDATION_TRACKS: tuple[str, ...] = (
    "circle:radius=0.5",
    "s-curve:radius=0.5,arc_deg=150",
    *(f"random:seed={2000 + i}" for i in range(3)),
)

#: The training episodes' env keywords, shared by the PPO learners and DAgger:
#: 80×60 frames, 30 s episodes, a start 2 cm and 0.1 rad off (standard deviations) anywhere on the
#: track.
TRAINING_ENV: dict[str, Any] = dict(
    width=80,
    height=60,
    max_steps=750,
    lateral_std_m=0.02,
    heading_std_rad=0.1,
    random_progress=True,
)


def check_disjoint(train: Sequence[str], validation: Sequence[str], suite: Sequence[str]) -> None:
    """Raises ValueError naming any track shared by two of the three sets."""
    for a_name, a, b_name, b in (
        ("training", train, "validation", validation),
        ("training", train, "suite", suite),
        ("validation", validation, "suite", suite),
    ):
        shared = sorted(set(a) & set(b))
        if shared:
            raise ValueError(f"{a_name} and {suite_name(b_name)} tracks overlap: {shared}")


def suite_name(name: str) -> str:
    return "benchmark suite" if name == "suite" else name


def check_track_sets(
    train_tracks: Sequence[str], validation: Sequence[str] = VALIDATION_TRACKS
) -> None:
    """The check every learner runs at its start: raises ValueError naming any track shared by
    two of the training, validation, held-out and benchmark-suite sets."""
    from ..evaluation import DEFAULT_SUITE

    suite_tracks = [t.track for t in DEFAULT_SUITE.tracks]
    check_disjoint(train_tracks, validation, suite_tracks)
    check_disjoint(train_tracks, RACE_HELD_OUT_TRACKS, suite_tracks)
    check_disjoint(validation, RACE_HELD_OUT_TRACKS, [])


def conditions_named(names: Sequence[str]) -> tuple[Any, ...]:
    """Benchmark conditions by name (ValueError naming the known ones)."""
    from ..evaluation import CONDITIONS

    by_name = {c.name: c for c in CONDITIONS}
    unknown = [n for n in names if n not in by_name]
    if unknown:
        raise ValueError(f"unknown condition(s) {unknown}: known are {sorted(by_name)}")
    return tuple(by_name[n] for n in names)


def validation_suite(
    seeds: int,
    conditions: Sequence[str],
    width: int,
    height: int,
    duration_s: float,
    race: bool = False,
) -> Any:
    """:data:`VALIDATION_TRACKS` as a benchmark suite at the training resolution: ``seeds``
    seeds under the named conditions, episodes of ``duration_s``; with ``race`` in the race's
    settings (its wheels, speed ceiling and ω range)."""
    from dataclasses import replace

    from ..evaluation import DEFAULT_SUITE
    from ..evaluation.suite import RACE_SUITE

    base = RACE_SUITE if race else DEFAULT_SUITE
    return replace(
        base,
        version=f"{base.version}+validation",
        tracks=tuple(DEFAULT_SUITE.subset(tracks=VALIDATION_TRACKS).tracks),
        seeds=tuple(range(seeds)),
        conditions=conditions_named(conditions),
        width=width,
        height=height,
        duration_s=duration_s,
    )
