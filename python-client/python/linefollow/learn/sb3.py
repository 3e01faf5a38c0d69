"""The former import path of :mod:`linefollow.adapters.sb3`, kept until the shims go (a
``DeprecationWarning`` says when)."""

from typing import Any

from .._deprecated import moved

_lookup = moved(__name__, ("linefollow.adapters.sb3",))


def __getattr__(name: str) -> Any:
    return _lookup(name)
