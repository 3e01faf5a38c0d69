"""The race's law sweeps (docs/benchmark.md, "Race"): the fastest setting of each law that loses
nothing on the race's tracks × seeds.

- section 6 at constant speeds: the race suite (:data:`linefollow.evaluation.suite.RACE_SUITE`)
  with its ``v0`` set to each speed, run through the benchmark's vector env;
- the paper's full system (V = √(a/|c|) up to the 2 m/s ceiling, pan, wheels ≤ 2 m/s) with its
  lateral-acceleration bound ``a`` swept: the race suite with the env's
  ``reference_lateral_accel`` set to each ``a`` (the ``paper-race`` contender), the same
  episodes.

Simulation only (deterministic): a loaded machine changes the wall time, not the table. Writes
``race_sweep.md`` and ``race_sweep.json`` into ``--out``.

    nice python python-client/perf/sweep_race.py --out /tmp/race
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np
from linefollow.evaluation import run_suite
from linefollow.evaluation.contenders import paper_race
from linefollow.evaluation.suite import RACE_SUITE, Suite

SECTION6_SPEEDS = (0.8, 0.9, 1.0, 1.2, 1.4, 1.6, 1.8, 2.0)
PAPER_ACCELS = (1.0, 2.0, 4.0, 8.0, 16.0, 32.0)


def summarise(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The race figures over a sweep point's episodes."""
    laps = [r["first_lap_s"] for r in rows if r["first_lap_s"] is not None]
    return {
        "episodes": len(rows),
        "lost": sum(r["lost_at_s"] is not None for r in rows),
        "progress_rate_m_s": float(np.mean([r["progress_rate_m_s"] for r in rows])),
        "mean_abs_error_m": float(np.mean([r["mean_abs_error_m"] for r in rows])),
        "max_abs_error_m": float(np.max([r["max_abs_error_m"] for r in rows])),
        "paper_first_lap_s": next(
            (r["first_lap_s"] for r in rows if r["track"] == "paper" and r["first_lap_s"]), None
        ),
        "mean_first_lap_s": float(np.mean(laps)) if laps else None,
    }


def sweep_section6(suite: Suite, speeds: tuple[float, ...]) -> list[dict[str, Any]]:
    out = []
    for v in speeds:
        res = run_suite(["section6"], suite.subset(v0=v), progress=False, keep_traces=False)
        out.append({"v0_m_s": v, **summarise(res.rows)})
        print(f"section6 V0 = {v}: {out[-1]}", flush=True)
    return out


def sweep_paper(suite: Suite, accels: tuple[float, ...]) -> list[dict[str, Any]]:
    out = []
    for a in accels:
        rows = run_suite([paper_race(a)], suite, progress=False, keep_traces=False).rows
        out.append({"lateral_accel_m_s2": a, **summarise(rows)})
        print(f"paper a = {a}: {out[-1]}", flush=True)
    return out


def _mm(x: float) -> str:
    return f"{1000 * x:.1f} mm"


def _lap(x: float | None) -> str:
    return "-" if x is None else f"{x:.2f} s"


def table(rows: list[dict[str, Any]], key: str, label: str) -> str:
    lines = [
        f"| {label} | lost | progress rate | mean \\|e\\| | max \\|e\\|"
        " | paper track's first lap |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r[key]} | {r['lost']} of {r['episodes']} | {r['progress_rate_m_s']:.3f} m/s"
            f" | {_mm(r['mean_abs_error_m'])} | {_mm(r['max_abs_error_m'])}"
            f" | {_lap(r['paper_first_lap_s'])} |"
        )
    return "\n".join(lines)


def fastest_lossless(rows: list[dict[str, Any]], key: str, tie: float = 1e-4) -> Any:
    """The first sweep point (the grid is in increasing order) that loses nothing and whose
    progress rate is within ``tie`` (relative) of the best lossless one: where the wheel limits
    bind, a larger setting gains nothing (None if every point loses)."""
    ok = [r for r in rows if r["lost"] == 0]
    if not ok:
        return None
    best = max(r["progress_rate_m_s"] for r in ok)
    return next(r[key] for r in ok if r["progress_rate_m_s"] >= best * (1 - tie))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--seeds", type=int, default=None, help="only the first N seeds")
    p.add_argument("--tracks", nargs="+", default=None)
    p.add_argument("--speeds", type=float, nargs="+", default=SECTION6_SPEEDS)
    p.add_argument("--accels", type=float, nargs="+", default=PAPER_ACCELS)
    a = p.parse_args()
    seeds = None if a.seeds is None else RACE_SUITE.seeds[: a.seeds]
    suite = RACE_SUITE.subset(tracks=a.tracks, seeds=seeds)
    s6 = sweep_section6(suite, tuple(a.speeds))
    paper = sweep_paper(suite, tuple(a.accels))
    result = {
        "suite": suite.describe(),
        "section6": s6,
        "paper": paper,
        "chosen": {
            "section6_v0_m_s": fastest_lossless(s6, "v0_m_s"),
            "paper_lateral_accel_m_s2": fastest_lossless(paper, "lateral_accel_m_s2"),
        },
    }
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / "race_sweep.json").write_text(json.dumps(result, indent=1))
    md = (
        f"Section 6 at constant V0 (race {suite.version}):\n\n{table(s6, 'v0_m_s', 'V0 (m/s)')}"
        f"\n\nThe paper's full system, lateral-acceleration bound a:\n\n"
        f"{table(paper, 'lateral_accel_m_s2', 'a (m/s²)')}\n\nChosen: {result['chosen']}\n"
    )
    (a.out / "race_sweep.md").write_text(md)
    print(md)


if __name__ == "__main__":
    main()
