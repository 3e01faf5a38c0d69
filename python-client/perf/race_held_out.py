"""The race's held-out table: each driver beside the laws on the same episodes of
``RACE_HELD_OUT_TRACKS`` (no training, validation or suite track: the held-out tracks and tight
circles both ways), clean and under ``full``, in the race's settings and in suite v3's
(``pip install "./python-client[train]"`` for the ``.pt`` drivers).

    python python-client/perf/race_held_out.py --out docs/rl-runs/race-driver/held_out.json \\
        runs/driver-s0/best.pt runs/driver-s1/best.pt

Prints a markdown table: per contender and cell, episodes lost, mean |e| and progress rate.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
from linefollow.benchmark.loaders import resolve
from linefollow.evaluation import CONDITIONS, DEFAULT_SUITE, run_suite
from linefollow.evaluation.suite import RACE_SUITE
from linefollow.learn.tracks import RACE_HELD_OUT_TRACKS

#: the laws beside the drivers in each setting
LAWS = {"race": ("section6-race", "paper-race"), "standard": ("section6", "paper")}
CELL_CONDITIONS = ("clean", "full")


def suites(seeds: int, duration_s: float) -> dict[str, Any]:
    """The two settings on the held-out tracks, clean and under ``full``."""
    conds = tuple(c for c in CONDITIONS if c.name in CELL_CONDITIONS)
    out = {}
    for name, base in (("race", RACE_SUITE), ("standard", DEFAULT_SUITE)):
        s = replace(base, conditions=conds, version=f"{base.version}+held-out")
        out[name] = replace(
            s.subset(tracks=list(RACE_HELD_OUT_TRACKS), seeds=range(seeds)), duration_s=duration_s
        )
    return out


def summarize(rows: list[dict[str, Any]]) -> dict[str, Any]:
    return {
        "episodes": len(rows),
        "lost": int(sum(r["lost_at_s"] is not None for r in rows)),
        "mean_abs_error_mm": 1000 * float(np.mean([r["mean_abs_error_m"] for r in rows])),
        "progress_rate_m_s": float(np.mean([r["progress_m"] / r["duration_s"] for r in rows])),
        "lost_on": sorted({r["track"] for r in rows if r["lost_at_s"] is not None}),
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("drivers", nargs="*", help="driver .pt files (or contender names)")
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--seeds", type=int, default=8)
    p.add_argument("--duration-s", type=float, default=20.0)
    p.add_argument(
        "--settings", nargs="+", choices=list(LAWS), default=list(LAWS), help="default: both"
    )
    a = p.parse_args(argv)
    table: dict[str, dict[str, Any]] = {}
    for setting, suite in suites(a.seeds, a.duration_s).items():
        if setting not in a.settings:
            continue
        specs = [*LAWS[setting], *a.drivers]
        contenders = [resolve(s) for s in specs]
        for spec, c in zip(specs, contenders, strict=True):
            c.name = spec  # the drivers' files, distinct even where the stems repeat
        rows = run_suite(contenders, suite, progress=False, keep_traces=False).rows
        for spec in specs:
            for cond in CELL_CONDITIONS:
                mine = [r for r in rows if r["policy"] == spec and r["condition"] == cond]
                table.setdefault(spec, {})[f"{setting}/{cond}"] = summarize(mine)
        print(f"{setting}: done", file=sys.stderr, flush=True)
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(json.dumps({"tracks": list(RACE_HELD_OUT_TRACKS), "table": table}, indent=1))
    cells = [f"{s}/{c}" for s in ("race", "standard") for c in CELL_CONDITIONS]
    print("| contender | " + " | ".join(cells) + " |")
    print("|---|" + "---|" * len(cells))
    for spec, by in table.items():
        out = []
        for cell in cells:
            f = by.get(cell)
            out.append(
                ""
                if f is None
                else f"{f['lost']}/{f['episodes']} lost, "
                f"{f['mean_abs_error_mm']:.1f} mm, {f['progress_rate_m_s']:.3f} m/s"
            )
        print(f"| {spec} | " + " | ".join(out) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
