"""Train the numpy CEM learner (no torch) and save it; then benchmark it with

python -m linefollow.benchmark --policy kz --policy section6 --policy runs/cem.npz --policy random
"""

from __future__ import annotations

import argparse

from linefollow.benchmark import SUITE_VERSION
from linefollow.learn.cem import CEMRecipe, train_cem


def main() -> None:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--out", default="runs/cem.npz")
    p.add_argument("--iterations", type=int, default=CEMRecipe().iterations)
    p.add_argument("--seed", type=int, default=0)
    a = p.parse_args()
    result = train_cem(
        CEMRecipe(iterations=a.iterations, seed=a.seed), stamp={"suite_version": SUITE_VERSION}
    )
    path = result.policy.save(a.out)
    print(f"trained in {result.wall_s:.1f} s ({result.env_steps} env-steps); wrote {path}")


if __name__ == "__main__":
    main()
