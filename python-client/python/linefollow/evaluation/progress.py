"""The benchmark's progress bar: tqdm's (the ``bench`` extra), else a count on one stderr line."""

from __future__ import annotations

import sys
from typing import Any


class _Count:
    """The plain fallback without tqdm: ``desc: n/total unit``, rewritten in place."""

    def __init__(self, total: int, desc: str, unit: str, enabled: bool) -> None:
        self.total, self.desc, self.unit, self.enabled, self.n = total, desc, unit, enabled, 0

    def set_description(self, desc: str) -> None:
        self.desc = desc

    def update(self, n: int = 1) -> None:
        self.n += n
        if self.enabled:
            sys.stderr.write(f"\r{self.desc}: {self.n}/{self.total} {self.unit}\033[K")

    def close(self) -> None:
        if self.enabled:
            sys.stderr.write("\n")


def Progress(total: int, desc: str = "", enabled: bool = True, unit: str = "ep") -> Any:
    """A bar with ``update(n)``, ``set_description(s)`` and ``close()`` on stderr; ``enabled=False``
    shows nothing."""
    try:
        from tqdm import tqdm
    except ImportError:
        return _Count(int(total), desc, unit, enabled)
    return tqdm(total=int(total), desc=desc, unit=unit, file=sys.stderr, disable=not enabled)
