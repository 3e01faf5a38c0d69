"""Time to skill of training runs (needs torch: ``pip install 'linefollow[train]'``).

    python -m linefollow.learn.skill runs/train-s0 runs/train-s1 runs/train-s2 [--held-out]

Time to skill is the training wall time from the command until ``best`` has, on the benchmark
suite's clean condition (128 episodes, the suite's 320×240 frames), a mean |e| no larger than
section 6's with none of the 128 lost. Every new best of a run is kept in ``checkpoints/`` with
the wall time at which it was written; they are evaluated in the order they were written and the
first that passes gives the run's time. Nothing here feeds back into training: the suite is a
test set.

A pixel run's checkpoints (``linefollow.learn.pixel``: the recipe's network is the CNN) must also
keep the white objects and the full randomization at bay: each is run under ``full``, then
``distractors`` (128 episodes each), then ``clean``, and passes if at most
:data:`PIXEL_LOST_SHARE` of each further condition (8 of 128) are lost and the clean test holds;
a checkpoint's tests stop at the first it fails (``full`` is the one early checkpoints fail).
``--held-out`` also runs each run's model at its time to skill (its ``best.pt`` where it never
got there), section 6 and the paper's full system on
:data:`~linefollow.learn.tracks.HELD_OUT_TRACKS`, clean and under distractors (8 seeds each).

A race run (``linefollow.learn.teacher``'s, ``linefollow.learn.driver``'s) is measured on the race
instead: its time to skill is that of the first checkpoint that loses none of the race's 128
episodes, with a mean |e| no larger than the full system's at its race bound
(:data:`RACE_REFERENCE`) at a progress rate of at least :data:`RACE_PACE` of its.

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

from ..evaluation import DEFAULT_SUITE, NAMED, section6
from ..evaluation.suite import RACE_SUITE
from . import nets
from .runs import as_contender, figures, figures_by_condition
from .tracks import HELD_OUT_TRACKS

#: the conditions a pixel agent must also hold, and the share of their episodes it may lose, in
#: the order :func:`time_to_skill` tries them (the one early checkpoints fail first)
PIXEL_LOST_SHARE: dict[str, float] = {"full": 8 / 128, "distractors": 8 / 128}


def clean_suite() -> Any:
    return DEFAULT_SUITE.subset(conditions=["clean"])


def pixel_suite() -> Any:
    """The suite of a pixel agent's further tests: :data:`PIXEL_LOST_SHARE`'s conditions."""
    return DEFAULT_SUITE.subset(conditions=list(PIXEL_LOST_SHARE))


def is_pixel(controller: Any) -> bool:
    """Whether a loaded agent reads frames (a :mod:`~linefollow.learn.dagger` run's CNN)."""
    return bool(controller.recipe.get("network") == "cnn")


def holds_pixel_conditions(
    by_condition: dict[str, Any], conditions: Any = PIXEL_LOST_SHARE
) -> bool:
    """Whether each of ``conditions`` (by default all of :data:`PIXEL_LOST_SHARE`'s) lost at
    most its share."""
    return all(
        by_condition[c]["lost"] <= PIXEL_LOST_SHARE[c] * by_condition[c]["episodes"]
        for c in conditions
    )


#: the held-out tracks' conditions, each with the law a learned agent is held against there
HELD_OUT_LAWS: dict[str, str] = {"clean": "section6", "distractors": "paper"}


def held_out_suite() -> Any:
    """:data:`~linefollow.learn.tracks.HELD_OUT_TRACKS` under :data:`HELD_OUT_LAWS`' conditions
    (the suite's 8 seeds, 20 s, 320×240)."""
    return DEFAULT_SUITE.subset(conditions=list(HELD_OUT_LAWS), tracks=list(HELD_OUT_TRACKS))


def skilled_model(result: dict[str, Any]) -> Path:
    """The model a :func:`time_to_skill` result stands for: the checkpoint at its time to skill,
    or the run's ``best.pt`` where it never got there."""
    run = Path(result["run"])
    at = result["at"]
    return run / "checkpoints" / at["checkpoint"] if at else run / "best.pt"


def held_out(results: list[dict[str, Any]], log: Any, suite: Any = None) -> dict[str, Any]:
    """Each result's :func:`skilled_model` and the laws of :data:`HELD_OUT_LAWS` on the held-out
    tracks (``suite``, by default :func:`held_out_suite`), per condition; each model's clean mean
    |e| as a ratio to section 6's and its lost beside the paper's under distractors."""
    suite = suite or held_out_suite()
    laws = {law: figures_by_condition(law, suite) for law in sorted(set(HELD_OUT_LAWS.values()))}
    rows = []
    for r in results:
        model = skilled_model(r)
        by = figures_by_condition(nets.load(model, "agent"), suite)
        row: dict[str, Any] = {"run": r["run"], "model": str(model), **by}
        row["clean_ratio_to_section6"] = (
            by["clean"]["mean_abs_error_mm"] / laws["section6"]["clean"]["mean_abs_error_mm"]
        )
        rows.append(row)
        print(json.dumps(row), file=log, flush=True)
    return {"laws": laws, "runs": rows}


def held_out_table(h: dict[str, Any]) -> str:
    """:func:`held_out`'s figures as a markdown table: a row per model, then the laws'."""
    conds = list(HELD_OUT_LAWS)
    head = "".join(f" {c} mean abs e (mm) | {c} lost |" for c in conds)
    n = h["laws"]["section6"]["clean"]["episodes"]
    lines = [
        f"| held-out tracks ({n} episodes per condition) |{head} clean × section 6 |",
        "|---|" + "---|---|" * len(conds) + "---|",
    ]

    def cells(by: dict[str, Any]) -> str:
        return "".join(f" {by[c]['mean_abs_error_mm']:.2f} | {by[c]['lost']} |" for c in conds)

    for row in h["runs"]:
        ratio = row["clean_ratio_to_section6"]
        lines.append(f"| {row['model']} |{cells(row)} {ratio:.2f} |")
    for law, by in h["laws"].items():
        ratio = (
            by["clean"]["mean_abs_error_mm"] / h["laws"]["section6"]["clean"]["mean_abs_error_mm"]
        )
        lines.append(f"| {law} |{cells(by)} {ratio:.2f} |")
    return "\n".join(lines)


def time_to_skill(
    run: Path, reference: dict[str, Any], log: Any, suite: Any = None, hard: Any = None
) -> dict[str, Any]:
    """The first checkpoint of ``run`` that is as good as ``reference`` (mean |e| no larger, none
    lost) on ``suite`` (by default the clean suite) and, for a pixel run, holds
    :data:`PIXEL_LOST_SHARE` on ``hard`` (by default :func:`pixel_suite`; run only for the
    checkpoints that pass the clean test)."""
    suite, hard = suite or clean_suite(), hard or pixel_suite()
    checkpoints = sorted((run / "checkpoints").glob("best-*.pt"))
    if not checkpoints:
        raise FileNotFoundError(f"{run}/checkpoints holds no best-*.pt: is it a training run?")
    tried = []
    for ck in checkpoints:
        ctl = nets.load(ck, "agent")
        f: dict[str, Any] = dict(
            checkpoint=ck.name, wall_s=ctl.meta["training"]["validation"]["wall_s"]
        )
        ok = True
        if is_pixel(ctl) and "progress_rate_m_s" not in reference:
            # the hardest condition first: an early checkpoint fails it, and its other tests
            # need not run (a checkpoint passes all of them or it does not pass)
            for condition in PIXEL_LOST_SHARE:
                f.update(figures_by_condition(ctl, hard.subset(conditions=[condition])))
                ok = holds_pixel_conditions(f, [condition])
                if not ok:
                    break
        if ok:
            f.update(figures(as_contender(ctl), suite))
            ok = f["lost"] == 0 and f["mean_abs_error_mm"] <= reference["mean_abs_error_mm"]
            if "progress_rate_m_s" in reference:  # a race: and as fast, within RACE_PACE
                ok = ok and f["progress_rate_m_s"] >= RACE_PACE * reference["progress_rate_m_s"]
        tried.append(f)
        print(json.dumps(f), file=log, flush=True)
        if ok:
            return {"run": str(run), "time_to_skill_s": f["wall_s"], "at": f, "tried": tried}
    return {"run": str(run), "time_to_skill_s": None, "at": None, "tried": tried}


#: what a race run must match (:func:`is_race_run`): the full system at its race bound, reading
#: the camera as a learned racer must
RACE_REFERENCE = "paper-race"
#: the share of :data:`RACE_REFERENCE`'s progress rate a race run must keep: it runs at 97% of
#: the race's 2 m/s ceiling (the wheel limits bind in the bends), so no controller is more than
#: 3% faster, and "as fast" is within 1%
RACE_PACE = 0.99


def is_race_run(run: Path) -> bool:
    """Whether a run's agent races (the race teacher's state agent, the pixel driver): its time
    to skill is then taken on the race, against :data:`RACE_REFERENCE`."""
    best = run / "best.pt"
    if not best.is_file():
        best = next(iter(sorted((run / "checkpoints").glob("best-*.pt"))), best)
    recipe = nets.load(best, "agent").recipe
    return bool(recipe.get("features") == "state" or recipe.get("action") == "drive")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m linefollow.learn.skill", description=__doc__)
    p.add_argument("runs", nargs="+", type=Path, help="training run folders")
    p.add_argument("--held-out", action="store_true", help="also the held-out tracks")
    a = p.parse_args(argv)
    log = sys.stdout
    if is_race_run(a.runs[0]):
        ref = figures(NAMED[RACE_REFERENCE](), RACE_SUITE)
        print(f"{RACE_REFERENCE} on the race: {json.dumps(ref)}", file=log, flush=True)
        results = [time_to_skill(run, ref, log, RACE_SUITE) for run in a.runs]
        out: dict[str, Any] = {"race_reference": {RACE_REFERENCE: ref}, "runs": results}
    else:
        ref = figures(section6(), clean_suite())
        print(f"section 6 on the clean suite: {json.dumps(ref)}", file=log, flush=True)
        results = [time_to_skill(run, ref, log) for run in a.runs]
        out = {"section6_clean": ref, "runs": results}
    # a run that never got there counts as slower than every run that did
    times = [math.inf if r["time_to_skill_s"] is None else r["time_to_skill_s"] for r in results]
    median, worst = statistics.median(times), max(times)
    out["median_s"] = None if math.isinf(median) else median
    out["worst_s"] = None if math.isinf(worst) else worst
    if a.held_out:
        out["held_out"] = held_out(results, log)
    race = "race_reference" in out

    def more(f: dict[str, Any]) -> str:
        if race:
            rate = f.get("progress_rate_m_s")
            return f" {'' if rate is None else f'{rate:.4f}'} |"
        return "".join(f" {f[c]['lost'] if c in f else ''} |" for c in PIXEL_LOST_SHARE)

    if race:
        print(
            "\n| run | time to skill (s) | race mean abs e (mm) | lost | progress rate (m/s) |",
            file=log,
        )
        print("|---|---|---|---|---|", file=log)
    else:
        hard = "".join(f" {c} lost |" for c in PIXEL_LOST_SHARE)
        print(f"\n| run | time to skill (s) | clean mean abs e (mm) | lost |{hard}", file=log)
        print("|---|---|---|---|" + "---|" * len(PIXEL_LOST_SHARE), file=log)
    for r in results:
        at = r["at"] or (r["tried"][-1] if r["tried"] else {})
        t = "not reached" if r["time_to_skill_s"] is None else f"{r['time_to_skill_s']:.0f}"
        print(
            f"| {r['run']} | {t} | {at.get('mean_abs_error_mm', float('nan')):.2f} |"
            f" {at.get('lost')} |{more(at)}",
            file=log,
        )
    label = RACE_REFERENCE if race else "section 6"
    blank = more(ref) if race else " |" * len(PIXEL_LOST_SHARE)
    print(f"| {label} | | {ref['mean_abs_error_mm']:.2f} | {ref['lost']} |{blank}", file=log)

    def said(t: float | None) -> str:
        return "not reached" if t is None else f"{t:.0f} s"

    print(f"median {said(out['median_s'])}, worst {said(out['worst_s'])}", file=log)
    if a.held_out:
        print("\n" + held_out_table(out["held_out"]), file=log)
    (a.runs[0] / "skill.json").write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
