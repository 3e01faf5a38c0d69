#!/usr/bin/env python3
"""Fuzz the wire: a raw iceoryx2 client sends malformed requests to a fresh server.

    python scripts/fuzz_wire.py [--requests 100000] [--seed 0] [--num-envs 3]

Every malformed request must be answered with an error, the server must stay up, and a
well-formed client must then get the same frames as from an untouched server.
"""

import argparse
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

TESTS = Path(__file__).resolve().parents[1] / "tests"
# the fault-injection helpers are the package tests/faults; linefollow comes from the venv or
# from the source tree
sys.path[:0] = [str(TESTS), str(TESTS.parent / "python-client" / "python")]

import linefollow  # noqa: E402
import numpy as np  # noqa: E402
from faults import fuzz  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--requests", type=int, default=100_000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--num-envs", type=int, default=3)
    args = ap.parse_args()
    n, name = args.num_envs, f"fuzz-script-{os.getpid()}"
    small = ["--track", "circle:radius=0.8", "--resolution", "80x60"]
    proc = subprocess.Popen(
        [linefollow.find_server(), "serve", "--name", name, "--num-envs", str(n), *small, "--quiet"]
    )
    try:
        deadline = time.monotonic() + 10
        while True:
            try:
                fuzz.RawClient(name, n).close()
                break
            except Exception:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.02)
        t0 = time.monotonic()
        result = fuzz.fuzz(name, n, args.requests, seed=args.seed)
        result["wall_s"] = round(time.monotonic() - t0, 1)
        result["server_alive"] = proc.poll() is None
        good = linefollow.LineFollowVectorEnv(num_envs=n, server_name=name)
        fresh = linefollow.LineFollowVectorEnv(
            num_envs=n, track="circle:radius=0.8", width=80, height=60
        )
        a, _ = good.reset(seed=list(range(n)))
        b, _ = fresh.reset(seed=list(range(n)))
        same = np.array_equal(a, b)
        for _ in range(20):
            same &= np.array_equal(
                good.step(np.full((n, 1), 0.3))[0], fresh.step(np.full((n, 1), 0.3))[0]
            )
        good.close()
        fresh.close()
        result["well_formed_client_after"] = (
            "same frames as an untouched server" if same else "FRAMES DIFFER"
        )
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=10)
    print(json.dumps(result, indent=1))
    ok = not result["problems"] and result["server_alive"] and same
    print("PASS" if ok else "FAIL")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
