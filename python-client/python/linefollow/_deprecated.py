"""Old import paths kept working for a while: a module moved or renamed leaves behind a shim of
one line, ``__getattr__ = moved(__name__, __spec__)``, that warns once, on import, and resolves
every name on the new modules listed here."""

from __future__ import annotations

import importlib
import sys
import warnings
from collections.abc import Callable
from typing import Any

#: The release whose shims are the last: in the one after it they are gone (see the CHANGELOG).
REMOVED_IN = "0.3.0"

#: old path -> (the new modules, the first named in the warning; names renamed, old -> new)
MOVED: dict[str, tuple[tuple[str, ...], dict[str, str]]] = {
    "linefollow.torchrl": (("linefollow.adapters.torchrl",), {}),
    "linefollow.pufferlib": (("linefollow.adapters.pufferlib",), {}),
    "linefollow.learn.sb3": (("linefollow.adapters.sb3",), {}),
    "linefollow.learn.sb3_core": (("linefollow.adapters._sb3_steps",), {}),
    "linefollow.learn.rllib": (("linefollow.adapters.rllib",), {}),
    "linefollow.learn.rllib_core": (("linefollow.adapters._rllib_env",), {}),
    "linefollow.learn.train": (
        ("linefollow.learn.ppo_torchrl", "linefollow.learn.tracks", "linefollow.learn.runs"),
        {"TrainRecipe": "PPOTorchRLRecipe"},
    ),
    "linefollow.learn.pixel": (
        ("linefollow.learn.dagger", "linefollow.learn.tracks", "linefollow.learn.runs"),
        {"PixelRecipe": "DAggerRecipe"},
    ),
    "linefollow.learn.ppo": (
        ("linefollow.learn.ppo_sb3", "linefollow.learn.runs"),
        {"Recipe": "PPOSB3Recipe"},
    ),
    "linefollow.learn.ppo_core": (
        (
            "linefollow.learn.agent",
            "linefollow.learn.reward",
            "linefollow.learn.tracks",
            "linefollow.learn.runs",
        ),
        # ppo_core's TRAIN_TRACKS were the SB3 learner's
        {"TRAIN_TRACKS": "SB3_TRAIN_TRACKS"},
    ),
    "linefollow.learn.torch_agent": (("linefollow.learn.nets",), {}),
    "linefollow.learn.learned": (("linefollow.learn.linear",), {}),
    "linefollow.learn.train_tracks": (("linefollow.learn.tracks",), {}),
}

#: old paths that are also the documented commands (``python -m``): run as one, the shim runs the
#: command's function in :mod:`linefollow.learn.commands` and does not warn
COMMANDS = {"linefollow.learn.train": "ppo_torchrl", "linefollow.learn.pixel": "dagger"}


def moved(name: str, spec: Any = None) -> Callable[[str], Any]:
    """The shim of the module ``name`` (its ``__name__``; ``"__main__"`` when it runs as a
    command, then its own ``spec``, ``__spec__``, names it: ``sys.modules["__main__"]`` is not
    the shim under a runner such as ``python -m cProfile -m``): warns (``DeprecationWarning``,
    naming the new path and the release that drops the old one), imports the new modules (so a
    missing optional package fails here, as it did) and returns the shim's module
    ``__getattr__``: a name, or its new name, looked up on the new modules in order."""
    old = name
    if name == "__main__":
        spec = spec if spec is not None else sys.modules["__main__"].__spec__
        old = spec.name if spec is not None else name
    new, renames = MOVED[old]
    if name != "__main__":
        warnings.warn(
            f"{old} moved to {new[0]}; the old path goes in linefollow {REMOVED_IN}",
            DeprecationWarning,
            stacklevel=3,
        )
    if name == "__main__" and old in COMMANDS:
        # the command first: it imports its learner (and torch) only when the training starts
        commands = importlib.import_module("linefollow.learn.commands")
        sys.exit(getattr(commands, COMMANDS[old])())
    modules = [importlib.import_module(m) for m in new]

    def __getattr__(attr: str) -> Any:
        target = renames.get(attr, attr)
        for m in modules:
            if hasattr(m, target):
                return getattr(m, target)
        raise AttributeError(f"module {old!r} has no attribute {attr!r} (it moved to {new[0]})")

    return __getattr__
