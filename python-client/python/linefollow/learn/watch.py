"""Watching a training run: its validation curve in TensorBoard or CSV files (TorchRL's loggers),
and a video of one validation episode at each new best (CleanRL's ``--capture-video``).

:class:`~linefollow.learn.runs.Run` owns one :class:`CurveLogger` and calls it at every
validation point; the learners call :func:`record_episode` and :func:`write_video` through
:meth:`Run.best_video <linefollow.learn.runs.Run.best_video>`. torch, TorchRL, tensorboard and
imageio are imported only when a logger or a video is asked for.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import optional_dependency

#: The values of ``--logger``: where the validation curve goes besides the printed lines.
LOGGERS: tuple[str, ...] = ("tensorboard", "csv", "none")
#: The command-line default (the Python API's is ``"none"``, today's behaviour).
DEFAULT_LOGGER = "tensorboard"


def check_logger(logger: str) -> str:
    """``logger`` if it is one of :data:`LOGGERS`; a ValueError naming the choices otherwise."""
    if logger not in LOGGERS:
        raise ValueError(f"logger must be one of {', '.join(LOGGERS)}; got {logger!r}")
    return logger


def scalars(figs: dict[str, Any], prefix: str = "") -> Iterator[tuple[str, float]]:
    """Every number of a curve point as (tag, value), nested dicts joined by ``/`` (a DAgger
    point's ``clean/mean_abs_error_mm``); ``env_steps`` is the x axis, not a scalar, and None
    (no episode ended yet), booleans and strings are left out."""
    for key, value in figs.items():
        tag = f"{prefix}{key}"
        if isinstance(value, dict):
            yield from scalars(value, tag + "/")
        elif tag != "env_steps" and isinstance(value, (int, float)) and not isinstance(value, bool):
            yield tag, float(value)


class CurveLogger:
    """The validation curve of a run in ``out/tensorboard/`` (TensorBoard event files) or
    ``out/csv/scalars/TAG.csv`` (TorchRL's CSV logger), one scalar per number of each point at
    step ``env_steps``; ``"none"`` logs nothing."""

    def __init__(self, kind: str, out: Path) -> None:
        self.kind = check_logger(kind)
        self.logger: Any = None
        if kind == "tensorboard":
            # imported here first: TorchRL's logger would only say torch.utils.tensorboard failed
            with optional_dependency("train", "--logger tensorboard (or use --logger csv)"):
                importlib.import_module("tensorboard")
                importlib.import_module("torch.utils.tensorboard")
                from torchrl.record.loggers import TensorboardLogger
            self.logger = TensorboardLogger(exp_name="tensorboard", log_dir=str(out))
        elif kind == "csv":
            with optional_dependency("train", "--logger csv"):
                from torchrl.record.loggers import CSVLogger
            self.logger = CSVLogger(exp_name="csv", log_dir=str(out))

    @property
    def where(self) -> Path | None:
        """The folder the logger writes (None for ``"none"``)."""
        return None if self.logger is None else Path(self.logger.experiment.log_dir)

    def point(self, figs: dict[str, Any]) -> None:
        if self.logger is None:
            return
        step = int(figs["env_steps"])
        for tag, value in scalars(figs):
            self.logger.log_scalar(tag, value, step=step)
        if self.kind == "tensorboard":
            self.logger.experiment.flush()  # a live `tensorboard --logdir` sees each point now

    def close(self) -> None:
        if self.kind == "tensorboard":
            self.logger.experiment.close()


def check_video_writer() -> None:
    """Raises :class:`~linefollow.errors.MissingDependencyError` (naming the ``viz`` extra)
    unless :func:`write_video` can run: checked when the run starts, not at its first best."""
    with optional_dependency("viz", "--capture-video"):
        for module in ("imageio", "imageio_ffmpeg"):  # imported by name: neither ships types
            importlib.import_module(module)


def write_video(path: Path, frames: Sequence[np.ndarray], fps: float) -> Path:
    """``frames`` (RGB uint8, all one size) as an H.264 mp4 at ``fps``, through
    :func:`linefollow.viz.write_video` (odd sizes padded by one edge pixel)."""
    from ..viz.video import write_video as write

    return write(path, frames, fps)


def record_episode(
    policy: Callable[[np.ndarray, dict[str, Any]], np.ndarray], suite: Any
) -> tuple[list[np.ndarray], float]:
    """One validation episode of ``suite`` (its first track, condition and seed, as long as in
    the validation) driven by the batched ``policy``, rendered at every step
    (``render_mode="rgb_array"``, the reset's picture first). Returns the pictures and the env's
    ``render_fps``."""
    from ..env import LineFollowEnv

    case, condition, seed = suite.tracks[0], suite.conditions[0], suite.seeds[0]
    longest = suite.max_steps(float("inf"), True)  # the closed-track length bounds every limit
    env = LineFollowEnv(
        render_mode="rgb_array",
        max_omega=suite.max_omega,
        **suite.env_options(case.track, longest, condition),
    )
    try:
        limit = suite.max_steps(env.track_length_m, env.track_closed)
        obs, info = env.reset(seed=int(seed))
        frames = [env.render()]
        for _ in range(limit):
            action = policy(obs[None], {k: np.asarray([v]) for k, v in info.items()})
            obs, _, terminated, truncated, info = env.step(np.asarray(action)[0])
            frames.append(env.render())
            if terminated or truncated:
                break
        fps = float(env.metadata["render_fps"])
    finally:
        env.close()
    return [np.asarray(f) for f in frames], fps
