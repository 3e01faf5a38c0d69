"""The PPO learning curve over training seeds: env-steps → validation mean |e| and episodes lost.

    python examples/plot_ppo_curve.py runs/ppo-s0 runs/ppo-s1 runs/ppo-s2 \
        --out docs/rl-learning-curve.png

Reads each run's curve.json (written by linefollow.learn.ppo_sb3 every evaluation); draws the mean
over seeds and the min–max band, on the env-steps every seed reached (a run that went on longer is
drawn on its own as well).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np


def main() -> None:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("runs", nargs="+")
    p.add_argument("--out", default="docs/rl-learning-curve.png")
    p.add_argument(
        "--law-mm",
        type=float,
        default=None,
        help="section 6's mean |e| on the same validation episodes (a reference line)",
    )
    a = p.parse_args()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    curves = [json.loads((Path(r) / "curve.json").read_text()) for r in a.runs]
    n = min(len(c) for c in curves)
    steps = np.array([c[k]["env_steps"] for k in range(n) for c in curves[:1]])
    err = np.array([[c[k]["mean_abs_error_mm"] for k in range(n)] for c in curves])
    lost = np.array([[c[k]["lost"] for k in range(n)] for c in curves])
    eps = curves[0][0]["episodes"]
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 3.8))
    ax1.plot(steps, err.mean(0), "o-", color="C0", label=f"mean over {len(curves)} seeds")
    ax1.fill_between(steps, err.min(0), err.max(0), color="C0", alpha=0.25, label="min–max")
    # a run that went on past the others: its own curve, thin, over the whole run
    for k, (run, c) in enumerate(r for r in zip(a.runs, curves) if len(r[1]) > n):
        tail_steps = [p["env_steps"] for p in c]
        ax1.plot(
            tail_steps,
            [p["mean_abs_error_mm"] for p in c],
            "-",
            color=f"C{k + 1}",
            lw=1,
            alpha=0.8,
            label=f"{Path(run).name} alone",
        )
        ax2.plot(tail_steps, [p["lost"] for p in c], "-", color=f"C{k + 1}", lw=1, alpha=0.8)
    if a.law_mm:
        ax1.axhline(a.law_mm, color="k", ls="--", lw=1, label="section 6, same episodes")
    ax1.set(xlabel="env-steps", ylabel="mean |e| (mm)", title="validation tracks: lateral error")
    ax1.legend()
    ax2.plot(steps, lost.mean(0), "o-", color="C0")
    ax2.fill_between(steps, lost.min(0), lost.max(0), color="C0", alpha=0.25)
    ax2.set(
        xlabel="env-steps",
        ylabel=f"episodes lost (of {eps})",
        title="validation tracks: episodes lost",
    )
    fig.tight_layout()
    fig.savefig(a.out, dpi=110)
    print(a.out)


if __name__ == "__main__":
    main()
