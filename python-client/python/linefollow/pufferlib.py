"""The former import path of :mod:`linefollow.adapters.pufferlib`, kept until the shims go (a
``DeprecationWarning`` says when)."""

from typing import Any

from ._deprecated import moved

_lookup = moved(__name__, ("linefollow.adapters.pufferlib",))


def __getattr__(name: str) -> Any:
    return _lookup(name)
