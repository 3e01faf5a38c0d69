"""The former import path of :mod:`linefollow.learn.tracks`, kept until the shims go (a
``DeprecationWarning`` says when)."""

from typing import Any

from .._deprecated import moved

_lookup = moved(__name__, ("linefollow.learn.tracks",))


def __getattr__(name: str) -> Any:
    return _lookup(name)
