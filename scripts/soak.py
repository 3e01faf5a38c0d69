#!/usr/bin/env python3
"""Soak: 10 million env-steps through make_vec(64), sampling RSS, open fds and /dev/shm on both
sides.

    nice python scripts/soak.py [--env-steps 10000000] [--num-envs 64] [--resolution 32x24]

Passes when, after the first 20 % (warm-up), RSS stays within 5 % on both sides and the open file
descriptors and this user's /dev/shm entries never change.
"""

import argparse
import json
import os
import sys
from pathlib import Path

TESTS = Path(__file__).resolve().parents[1] / "tests"
# the fault-injection helpers are the package tests/faults; linefollow comes from the venv or
# from the source tree
sys.path[:0] = [str(TESTS), str(TESTS.parent / "python-client" / "python")]

from faults import soak  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--env-steps", type=int, default=10_000_000)
    ap.add_argument("--num-envs", type=int, default=64)
    ap.add_argument("--resolution", default="32x24")
    ap.add_argument("--samples", type=int, default=40)
    ap.add_argument("--json", help="write the full report (with the samples) here")
    args = ap.parse_args()
    w, h = (int(x) for x in args.resolution.lower().split("x"))
    os.nice(10)

    def progress(s):
        print(
            f"{s['env_steps']:>10} env-steps {s['t_s']:>7.1f} s  client RSS "
            f"{s['client_rss'] / 2**20:7.2f} MB fds {s['client_fds']}"
            f"  server RSS {s['server_rss'] / 2**20:7.2f} MB fds {s['server_fds']}  /dev/shm "
            f"{s['shm']}",
            flush=True,
        )

    report = soak.soak(
        args.env_steps,
        num_envs=args.num_envs,
        width=w,
        height=h,
        samples=args.samples,
        progress=progress,
    )
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=1))
    summary = {k: v for k, v in report.items() if k != "trace"}
    print(json.dumps(summary, indent=1))
    print(
        "PASS" if report["flat"] else "FAIL: RSS drifted more than 5 % or fds / shm entries changed"
    )
    return 0 if report["flat"] else 1


if __name__ == "__main__":
    sys.exit(main())
