"""A progress bar: tqdm when it is installed, else a plain one on stderr."""

from __future__ import annotations

import sys
import time
from typing import Any, Optional


class Progress:
    """``Progress(total, desc)``; ``update(n)``; ``close()``. ``enabled=False`` shows nothing."""

    def __init__(self, total: int, desc: str = "", enabled: bool = True, unit: str = "ep") -> None:
        self.total, self.desc, self.enabled, self.unit = int(total), desc, enabled, unit
        self.n = 0
        self._bar: Optional[Any] = None
        self._t0 = time.perf_counter()
        self._last = 0.0
        if enabled:
            try:
                from tqdm import tqdm  # optional

                self._bar = tqdm(total=self.total, desc=desc, unit=unit, file=sys.stderr)
            except ImportError:
                self._draw()

    def set_description(self, desc: str) -> None:
        self.desc = desc
        if self._bar is not None:
            self._bar.set_description(desc)

    def update(self, n: int = 1) -> None:
        self.n += n
        if not self.enabled:
            return
        if self._bar is not None:
            self._bar.update(n)
        elif time.perf_counter() - self._last > 0.2 or self.n >= self.total:
            self._draw()

    def _draw(self) -> None:
        self._last = time.perf_counter()
        frac = self.n / self.total if self.total else 1.0
        width = 30
        fill = int(round(frac * width))
        elapsed = self._last - self._t0
        eta = elapsed / frac - elapsed if frac > 0 else float("nan")
        sys.stderr.write(f"\r{self.desc[:40]:<40} [{'#' * fill}{'.' * (width - fill)}] {self.n}/{self.total} {self.unit} {elapsed:5.1f}s eta {eta:5.1f}s")
        sys.stderr.flush()

    def close(self) -> None:
        if not self.enabled:
            return
        if self._bar is not None:
            self._bar.close()
        else:
            self._draw()
            sys.stderr.write("\n")
