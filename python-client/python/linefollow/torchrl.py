"""The former import path of :mod:`linefollow.adapters.torchrl`, kept until the shims go (a
``DeprecationWarning`` says when)."""

from typing import Any

from ._deprecated import moved

_lookup = moved(__name__, ("linefollow.adapters.torchrl",))


def __getattr__(name: str) -> Any:
    return _lookup(name)
