"""The pixel agent's recipe table: each choice of :data:`CHOICES` × seeds → time to skill.

    python python-client/perf/sweep_pixel.py --out runs/sweep [--seeds 3] [--max-wall-s 120]
        [--choices default 40x30 ...] [--skill-seeds 8] [--skill-duration-s 20]

Each run is its own ``python -m linefollow.learn.pixel`` command (so its wall time counts from
the command, the imports included, as a user's run does) in ``OUT/CHOICE-sSEED/``, with the
choice's flags after ``--base`` (flags every run gets: a short budget for a test). Then
:func:`linefollow.learn.skill.time_to_skill` measures each run (the pixel criteria: clean, then
``distractors`` and ``full``) against section 6 on the same suite; ``--skill-seeds`` and
``--skill-duration-s`` shrink that suite for a test (the real measure: the defaults, the suite's
8 seeds and 20 s). Writes ``OUT/sweep.json`` and ``OUT/sweep.md`` (one row per choice: each
seed's time, the median and the worst; a run that never got there is "not reached", slower
than any that did) and prints the table. Each run's own folder keeps its log (``log.txt``).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shlex
import statistics
import subprocess
import sys
from pathlib import Path
from typing import Any

#: one line per knob of issue 33's recipe table, each the flags that change it from the default
#: (the two-minute recipe)
CHOICES: dict[str, list[str]] = {
    "default": [],
    # the 45-minute recipe's settings (models/pixel_agent.pt) at this sweep's budget
    "shipped-recipe": [
        *("--batch", "128", "--eval-every", "250000", "--eval-seeds", "2"),
        *("--eval-conditions", "clean", "distractors", "--weight-average", "0"),
    ],
    "40x30": ["--frame", "40,30"],
    # the middle half of the rows; where the horizon row lies depends on the camera: check it
    # against the frames before the measuring session
    "crop-15-45": ["--crop-rows", "15,45"],
    "narrow": ["--channels", "8,16,16", "--hidden", "32"],
    "wide": ["--channels", "32,64,64", "--hidden", "128"],
    "deep": ["--channels", "16,32,32,32"],
    "updates-2": ["--updates-per-step", "2"],
    # each frame in two updates on average (64 robots per step), the 45-minute recipe's batch
    "batch-128": ["--batch", "128"],
    "buffer-50k": ["--buffer", "50000"],
    "beta-100k": ["--beta-steps", "100000"],
    "beta-50k": ["--beta-steps", "50000"],
    "worlds-full": ["--worlds", "full", "full"],
    "no-average": ["--weight-average", "0"],
    # the validation without full (the 45-minute recipe's conditions)
    "eval-clean-distractors": ["--eval-conditions", "clean", "distractors"],
}


def train_command(out: Path, seed: int, max_wall_s: float, flags: list[str]) -> list[str]:
    return [
        sys.executable,
        "-m",
        "linefollow.learn.pixel",
        "--out",
        str(out),
        "--seed",
        str(seed),
        "--max-wall-s",
        str(max_wall_s),
        "--logger",
        "none",
        *flags,
    ]


def skill_suites(seeds: int | None, duration_s: float | None) -> tuple[Any, Any]:
    """The clean suite and the pixel suite of :mod:`linefollow.learn.skill`, with fewer seeds or
    shorter episodes where asked."""
    from linefollow.learn import skill

    changes: dict[str, Any] = {}
    if seeds is not None:
        changes["seeds"] = list(range(seeds))
    if duration_s is not None:
        changes["duration_s"] = duration_s
    return skill.clean_suite().subset(**changes), skill.pixel_suite().subset(**changes)


def said(t: float | None) -> str:
    return "not reached" if t is None else f"{t:.0f}"


def table(rows: list[dict[str, Any]], seeds: int) -> str:
    head = "| choice | flags |" + "".join(f" seed {s} (s) |" for s in range(seeds))
    lines = [head + " median (s) | worst (s) |", "|---|---|" + "---|" * (seeds + 2)]
    for r in rows:
        times = "".join(f" {said(t)} |" for t in r["times_s"])
        lines.append(
            f"| {r['choice']} | `{' '.join(r['flags']) or '(the default recipe)'}` |{times}"
            f" {said(r['median_s'])} | {said(r['worst_s'])} |"
        )
    return "\n".join(lines)


def median_and_worst(times: list[float | None]) -> tuple[float | None, float | None]:
    inf = [math.inf if t is None else t for t in times]
    median, worst = statistics.median(inf), max(inf)
    return (None if math.isinf(median) else median), (None if math.isinf(worst) else worst)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--choices", nargs="+", default=list(CHOICES), choices=list(CHOICES))
    p.add_argument("--seeds", type=int, default=3)
    p.add_argument("--max-wall-s", type=float, default=120.0)  # the recipe's budget
    p.add_argument(
        "--base", default="", help="flags every run gets, one quoted string (a test's budget)"
    )
    p.add_argument("--skill-seeds", type=int, default=None)
    p.add_argument("--skill-duration-s", type=float, default=None)
    a = p.parse_args(argv)
    if a.seeds < 1:
        p.error(f"--seeds must be >= 1, got {a.seeds}")
    if not (a.max_wall_s > 0 and math.isfinite(a.max_wall_s)):
        p.error(f"--max-wall-s must be a finite number > 0, got {a.max_wall_s}")
    from linefollow.evaluation import section6
    from linefollow.learn import skill
    from linefollow.learn.runs import figures

    a.out.mkdir(parents=True, exist_ok=True)
    clean, hard = skill_suites(a.skill_seeds, a.skill_duration_s)
    reference = figures(section6(), clean)
    print(f"section 6 on the clean suite: {json.dumps(reference)}", flush=True)
    base = shlex.split(a.base)
    rows = []
    for choice in a.choices:
        flags = CHOICES[choice]
        times: list[float | None] = []
        runs = []
        for seed in range(a.seeds):
            run = a.out / f"{choice}-s{seed}"
            run.mkdir(parents=True, exist_ok=True)
            cmd = train_command(run, seed, a.max_wall_s, [*base, *flags])
            print(f"-- {choice} seed {seed}: {shlex.join(cmd)}", flush=True)
            with open(run / "log.txt", "w") as log:
                rc = subprocess.call(cmd, stdout=log, stderr=subprocess.STDOUT, env=os.environ)
            if rc != 0:
                print((run / "log.txt").read_text(), file=sys.stderr)
                raise SystemExit(f"sweep: the run {run} failed (exit {rc})")
            with open(run / "skill.txt", "w") as log:
                res = skill.time_to_skill(run, reference, log, clean, hard)
            summary = json.loads((run / "summary.json").read_text())
            res.update(
                wall_s=summary["wall_s"],
                train_steps_per_s=summary["train_steps_per_s"],
                bound_share=summary["bound_share"],
                validation=summary["validation"],
            )
            runs.append(res)
            times.append(res["time_to_skill_s"])
            print(f"   time to skill: {said(res['time_to_skill_s'])} s", flush=True)
        median, worst = median_and_worst(times)
        rows.append(
            dict(
                choice=choice, flags=flags, times_s=times, median_s=median, worst_s=worst, runs=runs
            )
        )
    md = table(rows, a.seeds)
    out = {
        "section6_clean": reference,
        "max_wall_s": a.max_wall_s,
        "base": base,
        "skill_suite": {"seeds": a.skill_seeds, "duration_s": a.skill_duration_s},
        "rows": rows,
    }
    (a.out / "sweep.json").write_text(json.dumps(out, indent=1))
    (a.out / "sweep.md").write_text(md + "\n")
    print("\n" + md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
