"""Train the PPO recipe (:mod:`linefollow.learn.ppo_sb3`) on 80×60 camera frames.

Needs the optional extra: ``pip install "./python-client[sb3]"`` (torch is about 3 GB; not part of
CI).

    python examples/train_ppo.py --timesteps 300000 --seed 0 --out runs/ppo-s0
    python -m linefollow.benchmark --policy kz --policy section6 --policy runs/ppo-s0/best.zip

Writes best.zip/best.json (best on the validation tracks), last.zip, curve.json and summary.json.
"""

from __future__ import annotations

import argparse
import json


def main() -> None:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    # None: the recipe's default (linefollow.learn.ppo_sb3.PPOSB3Recipe holds them, once)
    p.add_argument("--timesteps", type=int, default=None)
    p.add_argument("--seed", type=int, default=None)
    p.add_argument("--out", default="runs/ppo")
    p.add_argument("--eval-every", type=int, default=None, help="env-steps between validation runs")
    p.add_argument("--max-rate", type=float, default=None, help="action-rate limit, rad/s per step")
    p.add_argument("--torch-threads", type=int, default=None)
    p.add_argument(
        "--max-wall-s",
        type=float,
        default=None,
        help="stop after this many seconds (keeps the best model)",
    )
    p.add_argument(
        "--features",
        choices=("frames", "rows"),
        default=None,
        help="observation: stacked frames (CNN) or row bands (MLP)",
    )
    p.add_argument(
        "--action", choices=("target", "rate"), default=None, help="network output: target ω or Δω"
    )
    p.add_argument(
        "--row-norm",
        choices=("median", "ramp"),
        default=None,
        help="rows: how a band's ground is taken out",
    )
    p.add_argument(
        "--start-steps",
        type=int,
        default=None,
        help="an episode's first commands under --start-rate",
    )
    p.add_argument(
        "--start-rate",
        type=float,
        default=None,
        help="their rate limit, rad/s per step (inf: none)",
    )
    p.add_argument(
        "--train-conditions",
        type=lambda s: tuple(s.split(",")),
        default=None,
        help="e.g. clean,lighting",
    )
    p.add_argument("--eval-conditions", type=lambda s: tuple(s.split(",")), default=None)
    p.add_argument("--envs-per-track", type=int, default=None)
    p.add_argument("--n-epochs", type=int, default=None)
    p.add_argument("--n-steps", type=int, default=None)
    p.add_argument("--log-std-init", type=float, default=None)
    p.add_argument("--learning-rate", type=float, default=None)
    p.add_argument(
        "--reward-peak-m", type=float, default=None, help="> 0: the peaked training reward (m)"
    )
    p.add_argument("--lr-schedule", choices=("constant", "linear"), default=None)
    p.add_argument("--verbose", type=int, default=0)
    a = p.parse_args()

    from linefollow.learn.ppo_sb3 import PPOSB3Recipe, train

    given = {k: v for k, v in vars(a).items() if v is not None and k not in ("out", "verbose")}
    recipe = PPOSB3Recipe(**given)
    summary = train(a.out, recipe, verbose=a.verbose)
    print(json.dumps({k: summary[k] for k in ("wall_s", "env_steps", "best")}))


if __name__ == "__main__":
    main()
