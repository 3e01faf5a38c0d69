"""The former import path of :mod:`linefollow.learn.ppo_sb3`, kept until the shims go (a
``DeprecationWarning`` says when)."""

from typing import Any

from .._deprecated import moved

_lookup = moved(
    __name__,
    (
        "linefollow.learn.ppo_sb3",
        "linefollow.learn.runs",
    ),
    {"Recipe": "PPOSB3Recipe"},
)


def __getattr__(name: str) -> Any:
    return _lookup(name)
