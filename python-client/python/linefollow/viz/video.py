"""Videos of episodes: :func:`write_video` writes pictures (``render()``'s) as an MP4 or a GIF at
the env's control rate, and :class:`RecordVideo` is gymnasium's wrapper, with an error that names
the ``viz`` extra when moviepy is missing. Both import their encoders only when used."""

from __future__ import annotations

import importlib
from collections.abc import Iterable
from pathlib import Path
from types import ModuleType
from typing import Any

import gymnasium as gym
import numpy as np

from ..errors import optional_dependency


def require_viz(module: str, what: str) -> ModuleType:
    """Imports ``module``, or raises :class:`linefollow.errors.MissingDependencyError` (gymnasium's
    ``DependencyNotInstalled``) naming it and ``pip install 'linefollow[viz]'``."""
    with optional_dependency("viz", what):
        return importlib.import_module(module)


def _checked(frames: Iterable[np.ndarray]) -> list[np.ndarray]:
    out = [np.asarray(f) for f in frames]
    if not out:
        raise ValueError("invalid `frames`: no picture to write")
    shape = out[0].shape
    for i, f in enumerate(out):
        if f.dtype != np.uint8 or f.ndim != 3 or f.shape[2] != 3 or f.shape != shape:
            raise ValueError(
                f"invalid `frames[{i}]`: {f.dtype} {f.shape}; every picture must be uint8 of "
                f"the first one's shape {shape} (H, W, 3)"
            )
    return [np.ascontiguousarray(f) for f in out]


def write_video(path: str | Path, frames: Iterable[np.ndarray], fps: float) -> Path:
    """Writes ``frames`` (``(H, W, 3) uint8`` pictures, e.g. ``render()``'s) to ``path``: an
    H.264 ``.mp4`` (through imageio-ffmpeg's ffmpeg; an odd height or width is padded by one edge
    pixel, as yuv420p needs even sizes) or a looping ``.gif``, at ``fps`` frames per second
    (``env.metadata["render_fps"]`` plays it in real time). The folder is made if missing."""
    path = Path(path)
    if not (np.isfinite(fps) and fps > 0):
        raise ValueError(f"invalid `fps`: {fps!r}; allowed: a positive number")
    suffix = path.suffix.lower()
    if suffix not in (".mp4", ".gif"):
        raise ValueError(f"invalid `path`: {str(path)!r}; allowed: a name ending in .mp4 or .gif")
    pictures = _checked(frames)
    h, w = pictures[0].shape[:2]
    path.parent.mkdir(parents=True, exist_ok=True)
    if suffix == ".mp4":
        if h % 2 or w % 2:
            pad = ((0, h % 2), (0, w % 2), (0, 0))
            pictures = [np.pad(p, pad, mode="edge") for p in pictures]
            h, w = h + h % 2, w + w % 2
        ffmpeg: Any = require_viz("imageio_ffmpeg", "an MP4 video")
        writer = ffmpeg.write_frames(
            str(path),
            (w, h),
            fps=float(fps),
            codec="libx264",
            pix_fmt_out="yuv420p",
            macro_block_size=1,
            ffmpeg_log_level="error",
        )
        writer.send(None)  # start ffmpeg
        try:
            for p in pictures:
                writer.send(p)
        finally:
            writer.close()
    else:
        image: Any = require_viz("PIL.Image", "a GIF video")
        first, *rest = (image.fromarray(p) for p in pictures)
        first.save(
            path,
            save_all=True,
            append_images=rest,
            duration=round(1000.0 / float(fps)),
            loop=0,
        )
    return path


class RecordVideo(gym.wrappers.RecordVideo):
    """gymnasium's ``RecordVideo`` (same arguments; it reads ``metadata["render_fps"]``, the
    control rate), raising ``DependencyNotInstalled`` with ``pip install 'linefollow[viz]'``
    when moviepy is missing instead of naming gymnasium's extra."""

    def __init__(self, env: gym.Env, *args: Any, **kwargs: Any) -> None:
        require_viz("moviepy", "RecordVideo")
        super().__init__(env, *args, **kwargs)
