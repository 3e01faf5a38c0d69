"""Time to skill of training runs (needs torch: ``pip install 'linefollow[train]'``).

    python -m linefollow.learn.skill runs/train-s0 runs/train-s1 runs/train-s2 [--held-out]

Time to skill is the training wall time from the command until ``best`` has, on the benchmark
suite's clean condition (128 episodes, the suite's 320×240 frames), a mean |e| no larger than
section 6's with none of the 128 lost. Every new best of a run is kept in ``checkpoints/`` with
the wall time at which it was written; they are evaluated in the order they were written and the
first that passes gives the run's time. Nothing here feeds back into training: the suite is a
test set. ``--held-out`` also runs each run's final ``best.pt`` and section 6 on
:data:`~linefollow.learn.tracks.HELD_OUT_TRACKS` (clean, 8 seeds).

It prints a table and writes ``skill.json`` beside the first run.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
from pathlib import Path
from typing import Any

from ..evaluation import DEFAULT_SUITE, from_callable, section6
from . import nets
from .runs import figures
from .tracks import HELD_OUT_TRACKS


def clean_suite() -> Any:
    return DEFAULT_SUITE.subset(conditions=["clean"])


def held_out_suite() -> Any:
    return clean_suite().subset(tracks=list(HELD_OUT_TRACKS))


def time_to_skill(
    run: Path, reference: dict[str, Any], log: Any, suite: Any = None
) -> dict[str, Any]:
    """The first checkpoint of ``run`` that is as good as ``reference`` (mean |e| no larger, none
    lost) on ``suite`` (by default the clean suite)."""
    suite = suite or clean_suite()
    checkpoints = sorted((run / "checkpoints").glob("best-*.pt"))
    if not checkpoints:
        raise FileNotFoundError(f"{run}/checkpoints holds no best-*.pt: is it a training run?")
    tried = []
    for ck in checkpoints:
        ctl = nets.load(ck, "agent")
        wall = ctl.meta["training"]["validation"]["wall_s"]
        f: dict[str, Any] = dict(figures(from_callable(ctl, "agent"), suite))
        f.update(checkpoint=ck.name, wall_s=wall)
        tried.append(f)
        print(json.dumps(f), file=log, flush=True)
        if f["lost"] == 0 and f["mean_abs_error_mm"] <= reference["mean_abs_error_mm"]:
            return {"run": str(run), "time_to_skill_s": wall, "at": f, "tried": tried}
    return {"run": str(run), "time_to_skill_s": None, "at": None, "tried": tried}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m linefollow.learn.skill", description=__doc__)
    p.add_argument("runs", nargs="+", type=Path, help="training run folders")
    p.add_argument("--held-out", action="store_true", help="also the held-out tracks")
    a = p.parse_args(argv)
    log = sys.stdout
    ref = figures(section6(), clean_suite())
    print(f"section 6 on the clean suite: {json.dumps(ref)}", file=log, flush=True)
    results = [time_to_skill(run, ref, log) for run in a.runs]
    out: dict[str, Any] = {"section6_clean": ref, "runs": results}
    # a run that never got there counts as slower than every run that did
    times = [math.inf if r["time_to_skill_s"] is None else r["time_to_skill_s"] for r in results]
    median, worst = statistics.median(times), max(times)
    out["median_s"] = None if math.isinf(median) else median
    out["worst_s"] = None if math.isinf(worst) else worst
    if a.held_out:
        ref_h = figures(section6(), held_out_suite())
        out["section6_held_out"] = ref_h
        out["held_out"] = []
        for run in a.runs:
            ctl = nets.load(run / "best.pt", "agent")
            f: dict[str, Any] = dict(figures(from_callable(ctl, "agent"), held_out_suite()))
            f["ratio_to_section6"] = f["mean_abs_error_mm"] / ref_h["mean_abs_error_mm"]
            f["run"] = str(run)
            out["held_out"].append(f)
            print(json.dumps(f), file=log, flush=True)
    print("\n| run | time to skill (s) | clean mean abs e (mm) | lost |", file=log)
    print("|---|---|---|---|", file=log)
    for r in results:
        at = r["at"] or (r["tried"][-1] if r["tried"] else {})
        t = "not reached" if r["time_to_skill_s"] is None else f"{r['time_to_skill_s']:.0f}"
        print(
            f"| {r['run']} | {t} | {at.get('mean_abs_error_mm', float('nan')):.2f} |"
            f" {at.get('lost')} |",
            file=log,
        )
    print(f"| section 6 | | {ref['mean_abs_error_mm']:.2f} | {ref['lost']} |", file=log)

    def said(t: float | None) -> str:
        return "not reached" if t is None else f"{t:.0f} s"

    print(f"median {said(out['median_s'])}, worst {said(out['worst_s'])}", file=log)
    if a.held_out:
        n = out["section6_held_out"]["episodes"]
        print(
            f"\n| held-out tracks, clean ({n} episodes) | mean abs e (mm) | × section 6 | lost |",
            file=log,
        )
        print("|---|---|---|---|", file=log)
        for f in out["held_out"]:
            print(
                f"| {f['run']} | {f['mean_abs_error_mm']:.2f} | {f['ratio_to_section6']:.2f} |"
                f" {f['lost']} |",
                file=log,
            )
        ref_h = out["section6_held_out"]
        print(
            f"| section 6 | {ref_h['mean_abs_error_mm']:.2f} | 1.00 | {ref_h['lost']} |", file=log
        )
    (a.runs[0] / "skill.json").write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
