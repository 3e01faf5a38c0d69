"""Choose which pixel agent ships, on the validation tracks alone, at the suite's settings.

    python examples/choose_pixel_agent.py models/pixel_agent.pt runs/pixel/seed0/best.pt \
        runs/pixel/seed1/best.pt --json runs/pixel/choice.json

A run's own validation (``linefollow.learn.pixel``: 80×60, 2 seeds × 20 s, 10 episodes per
condition) picks its ``best.pt``; it is too small to rank agents that differ by tenths of a
millimetre. This runs each candidate on ``VALIDATION_TRACKS`` (no suite or held-out track) as
the suite runs its tracks: 320×240, 60 s, 8 seeded starts, under clean, distractors and gaps
(40 episodes each), with section 6, the paper's full system and the exact-perception ceiling on
the same episodes. The choice: fewest episodes lost over the three, then the lowest mean |e|
over them. Candidates are named by their file's stem, so give them distinct names.
"""

from __future__ import annotations

import argparse
import json

from linefollow.benchmark.loaders import resolve
from linefollow.evaluation import DEFAULT_SUITE, run_suite
from linefollow.learn.runs import summarize
from linefollow.learn.tracks import VALIDATION_TRACKS

CONDITIONS = ("clean", "distractors", "gaps")
LAWS = ("section6", "paper", "paper-exact")


def main() -> None:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("candidates", nargs="+", help="pixel agents (.pt)")
    p.add_argument("--json", default=None, help="also write the table and the choice here")
    a = p.parse_args()
    suite = DEFAULT_SUITE.subset(tracks=list(VALIDATION_TRACKS), conditions=list(CONDITIONS))
    candidates = [resolve(c) for c in a.candidates]
    res = run_suite([*LAWS, *candidates], suite, progress=False, keep_traces=False)
    table: dict[str, dict[str, tuple[float, int]]] = {}
    for policy in res.policies():
        groups = {cond: res.select(policy=policy, condition=cond) for cond in CONDITIONS}
        groups["all"] = res.select(policy=policy)  # the conditions hold as many episodes each
        figures = {name: summarize(rows) for name, rows in groups.items()}
        row = {name: (f["mean_abs_error_mm"], f["lost"]) for name, f in figures.items()}
        table[policy] = row
        cells = ", ".join(f"{c} {e:.2f} mm, {n} lost" for c, (e, n) in row.items())
        print(f"{policy}: {cells}")
    chosen = min(
        (c.name for c in candidates), key=lambda n: (table[n]["all"][1], table[n]["all"][0])
    )
    print(f"chosen: {chosen}")
    if a.json:
        episodes = len(VALIDATION_TRACKS) * len(suite.seeds)
        with open(a.json, "w") as f:
            json.dump(
                {"table": table, "chosen": chosen, "episodes_per_condition": episodes}, f, indent=1
            )


if __name__ == "__main__":
    main()
