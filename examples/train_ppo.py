"""Train the PPO recipe (:mod:`linefollow.learn.ppo`) on 80×60 camera frames.

Needs the optional extra: ``pip install "./python-client[sb3]"`` (torch is about 3 GB; not part of CI).

    python examples/train_ppo.py --timesteps 300000 --seed 0 --out runs/ppo-s0
    python -m linefollow.benchmark --policy kz --policy section6 --policy runs/ppo-s0/best.zip

Writes best.zip/best.json (best on the validation tracks), last.zip, curve.json and summary.json.
"""

from __future__ import annotations

import argparse
import json


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--timesteps", type=int, default=300_000)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default="runs/ppo")
    p.add_argument("--eval-every", type=int, default=25_000, help="env-steps between validation runs")
    p.add_argument("--max-rate", type=float, default=0.03, help="action-rate limit, rad/s per step")
    p.add_argument("--torch-threads", type=int, default=1)
    p.add_argument("--max-wall-s", type=float, default=0.0, help="stop after this many seconds (keeps the best model)")
    p.add_argument("--verbose", type=int, default=0)
    a = p.parse_args()

    from linefollow.learn.ppo import Recipe, train

    recipe = Recipe(timesteps=a.timesteps, seed=a.seed, eval_every=a.eval_every, max_rate=a.max_rate,
                    torch_threads=a.torch_threads, max_wall_s=a.max_wall_s)
    summary = train(a.out, recipe, verbose=a.verbose)
    print(json.dumps({k: summary[k] for k in ("wall_s", "env_steps", "best")}))


if __name__ == "__main__":
    main()
