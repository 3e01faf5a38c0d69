"""Learning curves of pixel-agent runs (``python -m linefollow.learn.pixel``) side by side: the
validation mean |e| and episodes lost under each validation condition (the recipe's
``eval_conditions``) against wall time, with the laws on the same episodes (each run's
``laws.json``). Needs matplotlib.

    python examples/plot_pixel_curves.py runs/pixel/seed0 runs/pixel/seed1 runs/pixel/seed2 \
        --out docs/pixel-learning-curves.png
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("runs", nargs="+", type=Path)
    p.add_argument("--out", default="docs/pixel-learning-curves.png")
    a = p.parse_args()

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    laws = json.loads((a.runs[0] / "laws.json").read_text())
    conditions = list(laws["section6"]["by_condition"])
    k = len(conditions)
    fig, ax = plt.subplots(2, k, figsize=(5.5 * k, 6), sharex=True, squeeze=False)
    for run in a.runs:
        curve = json.loads((run / "curve.json").read_text())
        t = [c["wall_s"] / 60 for c in curve]
        for j, cond in enumerate(conditions):
            ax[0, j].plot(
                t, [c[cond]["mean_abs_error_mm"] for c in curve], "o-", ms=3, label=run.name
            )
            ax[1, j].plot(t, [c[cond]["lost"] for c in curve], "o-", ms=3, label=run.name)
    styles = {
        "section6": ("k", "--"),
        "paper": ("grey", ":"),
        "section6-exact": ("tab:green", "-."),
    }
    for j, cond in enumerate(conditions):
        for name, (color, ls) in styles.items():
            f = laws[name]["by_condition"][cond]
            ax[0, j].axhline(f["mean_abs_error_mm"], color=color, ls=ls, label=name)
            ax[1, j].axhline(f["lost"], color=color, ls=ls, label=name)
        episodes = laws["section6"]["by_condition"][cond]["episodes"]
        ax[0, j].set(title=f"validation, {cond}", ylabel="mean |e| (mm)", yscale="log")
        ax[1, j].set(xlabel="training wall time (min)", ylabel=f"lost (of {episodes})")
    ax[0, 0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(a.out, dpi=100)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
