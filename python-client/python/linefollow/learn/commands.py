"""The learners' commands, one function each, on :func:`linefollow.learn.runs.main` (the options
are the recipe's fields); this module sits above the learners, which never import it:

- ``python -m linefollow.learn.train``: :func:`ppo_torchrl`;
- ``python -m linefollow.learn.pixel``: :func:`dagger`.

Each imports its learner (and torch) when it runs, not when this module is imported.
"""

from __future__ import annotations

from . import recipes, runs


def ppo_torchrl(argv: list[str] | None = None) -> int:
    """``python -m linefollow.learn.train``: :func:`linefollow.learn.ppo_torchrl.train`."""
    from .ppo_torchrl import train

    return runs.main(
        "python -m linefollow.learn.train",
        "Train a PPO line follower on one server of many tracks (TorchRL's ClipPPOLoss and GAE)."
        " Writes DIR/best.pt, curve.json, curve.png and summary.json.",
        recipes.PPOTorchRLRecipe,
        train,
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
    from .dagger import train

    return runs.main(
        "python -m linefollow.learn.pixel",
        "Train a line follower on raw 80×60 frames by DAgger from section 6 with exact"
        " perception. Writes DIR/best.pt, curve.json, curve.png and summary.json.",
        recipes.DAggerRecipe,
        train,
        {
            "timesteps": None,
            "num_envs": None,
            "eval_every": None,
            "torch_threads": None,
            "gap_rate": "gaps per metre added to both training worlds (0: none added)",
            "eval_conditions": "the validation's conditions",
        },
        argv,
        wall_may_be_0=False,
    )
