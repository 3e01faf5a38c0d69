"""The race learners' learning curves: the teacher's and the driver's validation points against
wall time, beside the laws on the same validation episodes (``laws.json`` of each run), one line
per seed (``pip install "./python-client[bench]"`` for matplotlib).

    python python-client/perf/race_curves.py --out docs/race-learning-curves.png \\
        --teacher runs/teacher-s0 runs/teacher-s1 --driver runs/driver-s0 runs/driver-s1
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def main(argv: list[str] | None = None) -> int:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--teacher", nargs="+", type=Path, required=True)
    p.add_argument("--driver", nargs="+", type=Path, required=True)
    p.add_argument("--out", type=Path, required=True)
    a = p.parse_args(argv)
    fig, axes = plt.subplots(1, 3, figsize=(16, 4.6))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, run in enumerate(a.teacher):
        curve = json.loads((run / "curve.json").read_text())
        t = [p["wall_s"] for p in curve]
        axes[0].plot(
            t,
            [p["mean_abs_error_mm"] for p in curve],
            "o-",
            color=colours[i],
            label=f"teacher {run.name}",
        )
    laws = json.loads((a.teacher[0] / "laws.json").read_text())
    for k, (name, f) in enumerate(laws.items()):
        axes[0].axhline(f["mean_abs_error_mm"], ls="--", color=f"C{k + 5}", label=name)
    axes[0].set(
        title="teacher: race validation, mean |e| (0 lost at every point)",
        xlabel="wall time (s)",
        ylabel="mean |e| (mm)",
    )
    for i, run in enumerate(a.driver):
        curve = json.loads((run / "curve.json").read_text())
        t = [p["wall_s"] for p in curve]
        axes[1].plot(
            t,
            [p["clean"]["mean_abs_error_mm"] for p in curve],
            "o-",
            color=colours[i],
            label=f"driver {run.name}",
        )
        axes[2].plot(
            t,
            [p["full"]["lost"] for p in curve],
            "o-",
            color=colours[i],
            label=f"driver {run.name}",
        )
    dl = json.loads((a.driver[0] / "laws.json").read_text())
    episodes = json.loads((a.driver[0] / "curve.json").read_text())[0]["full"]["episodes"]
    for k, (name, f) in enumerate(dl.items()):
        by = f["by_condition"]
        axes[1].axhline(by["clean"]["mean_abs_error_mm"], ls="--", color=f"C{k + 5}", label=name)
        axes[2].axhline(by["full"]["lost"], ls="--", color=f"C{k + 5}", label=name)
    axes[1].set(
        title="driver: race validation, clean, mean |e|",
        xlabel="wall time (s)",
        ylabel="mean |e| (mm)",
    )
    axes[2].set(
        title=f"driver: race validation under full, lost of {episodes}",
        xlabel="wall time (s)",
        ylabel="episodes lost",
    )
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    a.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(a.out, dpi=100)
    print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
