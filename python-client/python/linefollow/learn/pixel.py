"""The former import path of :mod:`linefollow.learn.dagger`, kept until the shims go (a
``DeprecationWarning`` says when); ``python -m linefollow.learn.pixel`` stays its command."""

import sys
from typing import Any

from .._deprecated import moved

_lookup = moved(
    __name__,
    ("linefollow.learn.dagger", "linefollow.learn.tracks", "linefollow.learn.runs"),
    {"PixelRecipe": "DAggerRecipe"},
    warn=__name__ != "__main__",
)


def __getattr__(name: str) -> Any:
    return _lookup(name)


if __name__ == "__main__":
    sys.exit(_lookup("main")())
