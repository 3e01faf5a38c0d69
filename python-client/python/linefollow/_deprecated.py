"""Old import paths kept working for a while: a module moved or renamed leaves behind a shim that
warns once, on import, and resolves every name on the new modules."""

from __future__ import annotations

import importlib
import warnings
from collections.abc import Callable, Mapping, Sequence
from typing import Any

#: The release whose shims are the last: in the one after it they are gone (see the CHANGELOG).
REMOVED_IN = "0.3.0"


def moved(
    old: str,
    new: Sequence[str],
    renames: Mapping[str, str] | None = None,
    warn: bool = True,
) -> Callable[[str], Any]:
    """Warns (``DeprecationWarning``, naming ``new[0]`` and the release that drops ``old``),
    imports the modules of ``new`` (so a missing optional package fails here, as it did) and
    returns the shim's module ``__getattr__``: a name, or its new name in ``renames``, looked up
    on the new modules in order. ``warn=False``: the shim runs as a command (``python -m``)."""
    if warn:
        warnings.warn(
            f"{old} moved to {new[0]}; the old path goes in linefollow {REMOVED_IN}",
            DeprecationWarning,
            stacklevel=3,
        )
    modules = [importlib.import_module(m) for m in new]
    renames = dict(renames or {})

    def __getattr__(name: str) -> Any:
        target = renames.get(name, name)
        for m in modules:
            if hasattr(m, target):
                return getattr(m, target)
        raise AttributeError(f"module {old!r} has no attribute {name!r} (it moved to {new[0]})")

    return __getattr__
