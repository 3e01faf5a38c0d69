"""The former import path of :mod:`linefollow.learn.ppo_torchrl`, kept until the shims go (a
``DeprecationWarning`` says when); ``python -m linefollow.learn.train`` stays its command."""

import sys
from typing import Any

from .._deprecated import moved

_lookup = moved(
    __name__,
    ("linefollow.learn.ppo_torchrl", "linefollow.learn.tracks", "linefollow.learn.runs"),
    {"TrainRecipe": "PPOTorchRLRecipe"},
    warn=__name__ != "__main__",
)


def __getattr__(name: str) -> Any:
    return _lookup(name)


if __name__ == "__main__":
    sys.exit(_lookup("main")())
