"""The evaluation core: the suite (tracks, seeds, conditions), episodes through the native vector
env, their metrics, and the contenders that need no file (the paper's laws, random, zero, any
callable).

It sits below :mod:`linefollow.learn` (which validates on it) and below
:mod:`linefollow.benchmark` (the command line, the reports, the pictures and the loaders of saved
policies); it imports neither.
"""

from __future__ import annotations

from .contenders import (
    LAWS,
    NAMED,
    Contender,
    from_callable,
    kz,
    paper,
    random_policy,
    resolve,
    section6,
    straight_policy,
)
from .metrics import Trace, episode_metrics
from .runner import Results, run_suite
from .suite import CONDITIONS, DEFAULT_SUITE, SUITE_VERSION, TRACKS, Condition, Suite, TrackCase

__all__ = [
    "CONDITIONS",
    "DEFAULT_SUITE",
    "LAWS",
    "NAMED",
    "SUITE_VERSION",
    "TRACKS",
    "Condition",
    "Contender",
    "Results",
    "Suite",
    "Trace",
    "TrackCase",
    "episode_metrics",
    "from_callable",
    "kz",
    "paper",
    "random_policy",
    "resolve",
    "run_suite",
    "section6",
    "straight_policy",
]
