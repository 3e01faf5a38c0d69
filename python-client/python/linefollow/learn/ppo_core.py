"""The former import path of :mod:`linefollow.learn.agent`, kept until the shims go (a
``DeprecationWarning`` says when)."""

from typing import Any

from .._deprecated import moved

_lookup = moved(
    __name__,
    (
        "linefollow.learn.agent",
        "linefollow.learn.reward",
        "linefollow.learn.tracks",
        "linefollow.learn.runs",
    ),
    {"TRAIN_TRACKS": "SB3_TRAIN_TRACKS"},
)


def __getattr__(name: str) -> Any:
    return _lookup(name)
