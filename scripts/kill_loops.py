#!/usr/bin/env python3
"""Kill loops: every fault scenario of tests/scenarios.py, 100 runs each (``--runs``).

    python scripts/kill_loops.py [--runs 100] [--only server-sigkill,ctrl-c] [--json out.json]

Run as root, each scenario runs as the unprivileged user ``lf-test-a`` (created if missing), whose
iceoryx2 namespace is its own: the /dev/shm baseline then counts the scenario's files alone, even
with other servers running on the machine. Prints one table row per scenario.
"""

import argparse
import json
import os
import sys
import time
from pathlib import Path

TESTS = Path(__file__).resolve().parents[1] / "tests"
# the fault-injection helpers are the package tests/faults; linefollow comes from the venv or
# from the source tree
sys.path[:0] = [str(TESTS), str(TESTS.parent / "python-client" / "python")]

from faults import scenarios  # noqa: E402
from faults.sandbox import USERS, Sandbox, can_switch_users  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--runs", type=int, default=100)
    ap.add_argument("--only", default="", help="comma-separated scenario names (default: all)")
    ap.add_argument("--json", help="write every scenario's full result here")
    args = ap.parse_args()
    names = [n for n in args.only.split(",") if n] or list(scenarios.SCENARIOS)
    unknown = sorted(set(names) - set(scenarios.SCENARIOS))
    if unknown:
        ap.error(f"unknown scenarios {unknown}; known: {sorted(scenarios.SCENARIOS)}")
    import linefollow

    box = Sandbox(linefollow.find_server()) if can_switch_users() else None
    who = (
        f"as user {USERS[0]}"
        if box
        else f"as uid {os.geteuid()} (not root: other processes of this user may add files)"
    )
    print(f"kill loops, {args.runs} runs per scenario, {who}", flush=True)
    print("| scenario | runs | ok | worst figure | s |")
    print("|---|---|---|---|---|")
    results, failed = [], False
    try:
        for name in names:
            t0 = time.monotonic()
            doc = (
                box.scenario(USERS[0], name, str(args.runs), timeout=3600)
                if box
                else scenarios.SCENARIOS[name](args.runs)
            )
            doc["wall_s"] = round(time.monotonic() - t0, 1)
            results.append(doc)
            figures = ", ".join(
                f"{k} {v:.3f}" if isinstance(v, float) else f"{k} {v}"
                for k, v in doc.items()
                if k.startswith(("max_", "next_"))
            )
            print(
                f"| {doc['scenario']} | {doc['runs']} | {doc['ok']} | {figures or '-'} | "
                f"{doc['wall_s']} |",
                flush=True,
            )
            for failure in doc["failures"][:5]:
                print(f"    run {failure['run']}: {'; '.join(failure['problems'])[:400]}")
            failed |= doc["ok"] != doc["runs"]
    finally:
        if box:
            box.remove()
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=1))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
