"""A small learned controller: a linear map from pooled camera pixels to ω, saved as ``.npz``.

The frame is averaged over a ``rows × cols`` grid of equal cells (any resolution whose sides
those numbers divide: 80×60 and 320×240 give the same features up to rounding, because the
renderer's pixels are exact area averages), scaled to [0, 1], and the action is
``tanh(w · f + b)`` (ω = action · ``max_omega``).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

FORMAT = "linefollow-linear-pixels"
FORMAT_VERSION = 1


def pool(frames: np.ndarray, rows: int, cols: int) -> np.ndarray:
    """Mean grey level (in [0, 1]) of each cell of a ``rows × cols`` grid: (N, H, W[, 1]) → (N,
    rows·cols)."""
    f = np.asarray(frames)
    if f.ndim == 4:
        f = f[..., 0]
    if f.ndim == 2:
        f = f[None]
    n, h, w = f.shape
    if h % rows or w % cols:
        raise ValueError(f"a {w}×{h} frame does not split into {cols}×{rows} equal cells")
    cells = f.reshape(n, rows, h // rows, cols, w // cols).mean(axis=(2, 4), dtype=np.float64)
    return cells.reshape(n, rows * cols) / 255.0


@dataclass
class LinearPixelPolicy:
    """``action = tanh(features · weights + bias)`` with :func:`pool` features.

    Call it like any benchmark policy: ``policy(obs, info)`` with batched ``obs`` (N, H, W, 1)
    returns actions (N, 1); a single frame (H, W, 1) returns (1,).
    """

    weights: np.ndarray
    bias: float = 0.0
    rows: int = 3
    cols: int = 16
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def num_params(self) -> int:
        return self.rows * self.cols + 1

    @staticmethod
    def from_vector(
        theta: np.ndarray, rows: int, cols: int, meta: dict[str, Any] | None = None
    ) -> LinearPixelPolicy:
        theta = np.asarray(theta, dtype=np.float64)
        return LinearPixelPolicy(theta[:-1].copy(), float(theta[-1]), rows, cols, dict(meta or {}))

    def vector(self) -> np.ndarray:
        return np.concatenate([self.weights, [self.bias]])

    def __call__(self, obs: np.ndarray, info: Any = None) -> np.ndarray:
        single = np.asarray(obs).ndim == 3
        f = pool(obs, self.rows, self.cols)
        a = np.tanh(f @ self.weights + self.bias).astype(np.float32)[:, None]
        return a[0] if single else a

    def save(self, path: str | Path) -> Path:
        """Writes an ``.npz`` with the weights and a JSON header (format, grid, training metadata),
        creating the folders it needs."""
        path = Path(path)
        # A fresh clone has no runs/: training must not end in a missing folder.
        path.parent.mkdir(parents=True, exist_ok=True)
        header = {
            "format": FORMAT,
            "format_version": FORMAT_VERSION,
            "rows": self.rows,
            "cols": self.cols,
            "meta": self.meta,
        }
        with open(path, "wb") as f:
            np.savez(
                f,
                weights=self.weights,
                bias=np.array(self.bias),
                header=np.array(json.dumps(header)),
            )
        return path

    @staticmethod
    def load(path: str | Path) -> LinearPixelPolicy:
        """Reads a file written by :meth:`save`; refuses other formats."""
        with np.load(path, allow_pickle=False) as z:
            header = json.loads(str(z["header"]))
            if header.get("format") != FORMAT or header.get("format_version") != FORMAT_VERSION:
                raise ValueError(
                    f"{path} is not a {FORMAT} v{FORMAT_VERSION} file (header {header})"
                )
            return LinearPixelPolicy(
                np.array(z["weights"], dtype=np.float64),
                float(z["bias"]),
                int(header["rows"]),
                int(header["cols"]),
                header.get("meta", {}),
            )
