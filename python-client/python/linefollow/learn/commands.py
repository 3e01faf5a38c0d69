"""The learners' commands, one function each, on :func:`linefollow.learn.runs.main` (the options
are the recipe's fields); this module sits above the learners, which never import it:

- ``python -m linefollow.learn.train``: :func:`ppo_torchrl`;
- ``python -m linefollow.learn.pixel``: :func:`dagger`;
- ``python -m linefollow.learn.teacher``: :func:`race_teacher`;
- ``python -m linefollow.learn.driver``: :func:`driver`.

Each imports its learner (and torch) only when the training starts, so ``--help`` works without
torch and a missing package ends the command with its message (exit 2), not a traceback.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any

from . import recipes, runs


def _train_of(learner: str) -> Callable[..., Any]:
    """``linefollow.learn.<learner>.train``, imported when called (inside ``runs.main``, which
    reports a missing package)."""

    def train(*args: Any, **kwargs: Any) -> Any:
        return importlib.import_module(f"{__package__}.{learner}").train(*args, **kwargs)

    return train


def ppo_torchrl(argv: list[str] | None = None) -> int:
    """``python -m linefollow.learn.train``: :func:`linefollow.learn.ppo_torchrl.train`."""
    return runs.main(
        "python -m linefollow.learn.train",
        "Train a PPO line follower on one server of many tracks (TorchRL's ClipPPOLoss and GAE)."
        " Writes DIR/best.pt, curve.json, curve.png and summary.json.",
        recipes.PPOTorchRLRecipe,
        _train_of("ppo_torchrl"),
        {
            "device": None,
            "timesteps": None,
            "num_envs": None,
            "net_arch": "hidden layer widths, comma-separated",
            "col_block": None,
            "eval_every": None,
        },
        argv,
        wall_may_be_0=True,
        choices={"device": ("cpu", "cuda")},
    )


def dagger(argv: list[str] | None = None) -> int:
    """``python -m linefollow.learn.pixel``: :func:`linefollow.learn.dagger.train`."""
    return runs.main(
        "python -m linefollow.learn.pixel",
        "Train a line follower on raw 80×60 frames by DAgger from section 6 with exact"
        " perception. Writes DIR/best.pt, curve.json, curve.png and summary.json.",
        recipes.DAggerRecipe,
        _train_of("dagger"),
        {
            "device": None,
            "timesteps": None,
            "num_envs": None,
            "worlds": "the training worlds, one server each: full (the randomized world) or"
            " mild (lighting and noise); default: full mild",
            "eval_every": None,
            "torch_threads": None,
            "gap_rate": "gaps per metre added to every training world (0: none added)",
            "eval_conditions": "the validation's conditions",
            "eval_seeds": "the validation's seeds per track and condition",
            "eval_duration_s": "the validation's episode length (s)",
            "frame": "the frame the agent sees, WIDTH,HEIGHT (the suite's 320×240 divided by one"
            " integer: 80,60 or 40,30 ...; default: 80,60)",
            "crop_rows": "the rows the network reads, FIRST,END (default: all)",
            "channels": "the convolutions' channels, comma-separated (their number: the depth)",
            "hidden": "the hidden layer's width",
            "updates_per_step": "updates per step of the fleet (one frame of every robot)",
            "batch": "frames per update",
            "buffer": "frames the replay buffer keeps",
            "beta_steps": "env-steps over which the teacher's share goes from 1 to 0",
            "weight_average": "decay per update of the average of the student's weights that is"
            " validated and saved (0: none)",
        },
        argv,
        wall_may_be_0=False,
        choices={"device": ("cpu", "cuda")},
    )


def driver(argv: list[str] | None = None) -> int:
    """``python -m linefollow.learn.driver``: :func:`linefollow.learn.dagger.train` with
    :class:`~linefollow.learn.recipes.DriverRecipe`."""
    return runs.main(
        "python -m linefollow.learn.driver",
        "Train the pixel driver on raw 80×60 frames by DAgger from the race teacher, commanding"
        " a curvature and a speed (ω and V) in the randomized worlds at the race's speeds."
        " Writes DIR/best.pt, curve.json, curve.png and summary.json.",
        recipes.DriverRecipe,
        _train_of("dagger"),
        {
            "teacher": "the race teacher's .pt (python -m linefollow.learn.teacher)",
            "device": None,
            "num_envs": None,
            "worlds": "the training worlds, one server each: full or mild",
            "eval_every": None,
            "eval_conditions": "the validation's conditions",
            "eval_seeds": "the validation's seeds per track and condition",
            "batch": "frames per update",
            "beta_steps": "env-steps over which the teacher's share goes from 1 to 0",
        },
        argv,
        wall_may_be_0=False,
        choices={"device": ("cpu", "cuda")},
    )


def race_teacher(argv: list[str] | None = None) -> int:
    """``python -m linefollow.learn.teacher``: :func:`linefollow.learn.ppo_torchrl.train` with
    :class:`~linefollow.learn.recipes.RaceTeacherRecipe`."""
    return runs.main(
        "python -m linefollow.learn.teacher",
        "Train the race's privileged teacher: PPO on the exact state (lateral error, Z at the"
        " horizon, curvature, V, ω and the full system's command), correcting the full system's"
        " ω and V in the race's settings (wheels <= 2 m/s, ceiling 2 m/s). Writes DIR/best.pt,"
        " curve.json, curve.png and summary.json.",
        recipes.RaceTeacherRecipe,
        _train_of("ppo_torchrl"),
        {
            "device": None,
            "timesteps": None,
            "num_envs": None,
            "net_arch": "hidden layer widths, comma-separated",
            "eval_every": None,
            "omega_residual": "the largest correction of the law's ω (rad/s)",
            "speed_residual": "the largest correction of the law's V (a share of it)",
            "learning_rate": None,
            "log_std_init": "the policy's initial log standard deviation",
        },
        argv,
        wall_may_be_0=True,
        choices={"device": ("cpu", "cuda")},
    )
