"""Which painted mark breaks which controller: the suite's `distractors` condition taken apart.

    python examples/marks_breakdown.py --policy section6 --policy kz \
        --policy models/ppo_linefollow.zip

The `distractors` condition puts three kinds of marks in view at 0.5 per metre each: lines
crossing the track (and junction stubs), parallel lines 5-15 cm beside it, and white patches
(paper sheets, tape strips, glare spots). This runs each kind alone, at the same rate, on the
suite's 16 tracks with its first `--seeds` seeds (60 s episodes, 320×240), and prints the mean
|e| and the episodes lost per (kind, policy). The PPO model needs the sb3 extra.
"""

from __future__ import annotations

import argparse
import dataclasses
import json

KINDS = (
    ("crossings", "crossing_rate_per_m"),
    ("parallel-lines", "distractor_rate_per_m"),
    ("patches", "patch_rate_per_m"),
)


def main() -> None:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--policy", action="append", required=True)
    p.add_argument("--seeds", type=int, default=4)
    p.add_argument("--rate", type=float, default=0.5, help="marks of each kind per metre of track")
    p.add_argument("--json", default=None, help="also write the figures here")
    p.add_argument("--tracks", nargs="+", default=None, help="only these suite tracks")
    p.add_argument("--duration", type=float, default=None, help="episode length (s)")
    a = p.parse_args()

    # the benchmark's run (not the evaluation core's): it loads saved policy files too
    from linefollow.benchmark import run_benchmark
    from linefollow.evaluation.suite import DEFAULT_SUITE, Condition

    conditions = tuple(
        Condition(f"only-{name}", randomization=(("line", ((item, a.rate),)),))
        for name, item in KINDS
    )
    changes = {} if a.duration is None else {"duration_s": a.duration}
    suite = dataclasses.replace(
        DEFAULT_SUITE.subset(tracks=a.tracks, **changes),
        conditions=conditions,
        seeds=DEFAULT_SUITE.seeds[: a.seeds],
    )
    res = run_benchmark(a.policy, suite, progress=False, keep_traces=False)
    figures = {}
    print(f"| marks ({a.rate}/m, alone) | policy | mean \\|e\\| (mm) | lost |")
    print("|---|---|---|---|")
    for c in conditions:
        for policy in res.policies():
            rows = res.select(condition=c.name, policy=policy)
            lost = sum(r["lost_at_s"] is not None for r in rows)
            mean_mm = 1000 * sum(r["mean_abs_error_m"] for r in rows) / len(rows)
            figures[f"{c.name} {policy}"] = {
                "mean_abs_error_mm": mean_mm,
                "lost": lost,
                "episodes": len(rows),
            }
            print(f"| {c.name[5:]} | {policy} | {mean_mm:.1f} | {lost}/{len(rows)} |")
    if a.json:
        with open(a.json, "w") as f:
            json.dump(figures, f, indent=1)


if __name__ == "__main__":
    main()
