"""The race's speed picture: the path of each contender on the paper track (race settings, one
seed, the first lap), coloured by its speed command, side by side on one colour scale
(``pip install "./python-client[bench]"`` for matplotlib; a ``.pt`` contender needs torch).

    python python-client/perf/race_speed_picture.py --out docs/race-speed-paper.png \\
        paper-race models/driver.pt

Each panel's title gives the lap time, the mean and max |e| over the lap (and the max after the
first second: the start's perturbation is drawn per seed) and the speed command's range.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
from linefollow.benchmark.loaders import resolve
from linefollow.evaluation import run_suite
from linefollow.evaluation.suite import RACE_SUITE


def first_lap(trace, length_m: float) -> slice:
    """The states of the trace's first lap (all of it where it never laps)."""
    done = np.flatnonzero(trace.progress - trace.progress[0] >= length_m)
    return slice(0, int(done[0]) + 1 if len(done) else len(trace.t))


def main(argv: list[str] | None = None) -> int:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("policies", nargs="+", help="contenders: a name (paper-race) or a .pt file")
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--duration-s", type=float, default=10.0)
    a = p.parse_args(argv)
    suite = replace(RACE_SUITE.subset(tracks=["paper"], seeds=[a.seed]), duration_s=a.duration_s)
    contenders = [resolve(spec) for spec in a.policies]
    res = run_suite(contenders, suite, progress=False, centre_lines=["paper"])
    centre = res.centre_lines["paper"]
    length = float(res.rows[0]["track_length_m"])
    laps = []
    for c in contenders:
        tr = res.traces[(c.name, "paper", "clean", a.seed)]
        lap = first_lap(tr, length)
        laps.append((c.name, tr, lap))
    v_all = np.concatenate([tr.v[: max(1, lap.stop - 1)] for _, tr, lap in laps])
    lo, hi = float(v_all.min()), float(v_all.max())
    fig, axes = plt.subplots(
        1, len(laps), figsize=(5.6 * len(laps) + 1.2, 5.6), squeeze=False, layout="constrained"
    )
    for ax, (name, tr, lap) in zip(axes[0], laps, strict=True):
        xy = np.stack([tr.x[lap], tr.y[lap]], axis=1)
        v = tr.v[: len(xy) - 1]
        segments = np.stack([xy[:-1], xy[1:]], axis=1)
        ax.plot(centre[:, 0], centre[:, 1], color="0.88", lw=7, label="centre line", zorder=1)
        lines = LineCollection(segments, cmap="plasma", norm=plt.Normalize(lo, hi), lw=2.4)
        lines.set_array(v)
        ax.add_collection(lines)
        e = np.abs(tr.lateral_error[lap]) * 1000
        settled = e[tr.t[lap] >= 1.0]  # after the start's perturbation (drawn per seed)
        lapped = lap.stop < len(tr.t)
        lap_s = f"lap {tr.t[lap.stop - 1]:.2f} s" if lapped else "no lap"
        ax.set_title(
            f"{name}: {lap_s}, mean |e| {e.mean():.1f} mm\nmax |e| {e.max():.1f} mm"
            f" ({settled.max():.1f} after the first second), V {v.min():.2f}–{v.max():.2f} m/s",
            fontsize=9.5,
        )
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.grid(alpha=0.3)
    fig.colorbar(lines, ax=axes[0].tolist(), label="speed command V (m/s)", shrink=0.85)
    fig.suptitle(f"The race ({RACE_SUITE.version}) on the paper track, seed {a.seed}: first lap")
    a.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(a.out, dpi=110)
    print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
