"""The cost of watching: the step rate with and without a render mode (``render()`` not called),
this build's step against a baseline binary's, and one picture beside one step, all measured in
this run (interleaved repetitions; medians, spread as min–max).

    python python-client/perf/bench_render.py [--baseline OTHER/sim-server] [--reps 5]

- ``vector 16x(80x60)``: env-steps/s of a 16-env vector env, ``render_mode=None`` against
  ``"rgb_array"`` with no ``render()`` call: the picture is drawn only when asked;
- ``--baseline``: ``sim-server run`` steps/s (its ``metrics.json``) of this build against another
  binary (e.g. one without the trail's push per step), the same run, interleaved;
- ``picture``: ``render()`` at 640 px of a single env at 320x240, through the wire, beside that
  env's ``step()``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

import linefollow
import numpy as np
from linefollow._server import find_server


def spread(xs: list[float]) -> str:
    return f"{statistics.median(xs):,.0f} ({min(xs):,.0f}-{max(xs):,.0f})"


def vector_rate(render_mode: str | None, seconds: float) -> float:
    envs = linefollow.LineFollowVectorEnv(
        num_envs=16, render_mode=render_mode, track="paper", width=80, height=60
    )
    try:
        envs.reset(seed=0)
        actions = np.zeros((16, 1), np.float32)
        for _ in range(50):
            envs.step(actions)
        n, t0 = 0, time.perf_counter()
        while time.perf_counter() - t0 < seconds:
            envs.step(actions)
            n += 1
        return 16 * n / (time.perf_counter() - t0)
    finally:
        envs.close()


def run_rate(binary: str, out: Path) -> float:
    subprocess.run(
        [binary, "run", "--duration", "1000", "--quiet", "--out", str(out)],
        check=True,
        capture_output=True,
    )
    return float(json.loads((out / "metrics.json").read_text())["steps_per_second"])


def picture_cost(reps: int) -> tuple[float, float]:
    env = linefollow.LineFollowEnv(render_mode="rgb_array", track="paper")
    try:
        env.reset(seed=0)
        a = np.array([0.1], np.float32)
        for _ in range(30):
            env.step(a)
        t0 = time.perf_counter()
        for _ in range(reps):
            env.step(a)
        step = (time.perf_counter() - t0) / reps
        t0 = time.perf_counter()
        for _ in range(reps):
            env.render()
        return step, (time.perf_counter() - t0) / reps
    finally:
        env.close()


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--baseline", help="another sim-server binary to compare `run` with")
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--seconds", type=float, default=2.0)
    args = ap.parse_args()
    plain, rendering = [], []
    for _ in range(args.reps):
        plain.append(vector_rate(None, args.seconds))
        rendering.append(vector_rate("rgb_array", args.seconds))
    print(f"vector 16x(80x60) env-steps/s, render_mode=None:        {spread(plain)}")
    print(f"vector 16x(80x60) env-steps/s, render_mode='rgb_array': {spread(rendering)}")
    print(
        f"  ratio rgb_array / None: {statistics.median(rendering) / statistics.median(plain):.3f}"
    )
    if args.baseline:
        ours, base = [], []
        with tempfile.TemporaryDirectory() as tmp:
            for _ in range(args.reps):
                ours.append(run_rate(find_server(), Path(tmp)))
                base.append(run_rate(args.baseline, Path(tmp)))
        print(f"sim-server run steps/s, this build: {spread(ours)}")
        print(f"sim-server run steps/s, baseline:   {spread(base)}")
        print(f"  ratio this / baseline: {statistics.median(ours) / statistics.median(base):.3f}")
    costs = [picture_cost(200) for _ in range(args.reps)]
    step = statistics.median(c[0] for c in costs) * 1e6
    pic = statistics.median(c[1] for c in costs) * 1e6
    print(f"single env 320x240: step() {step:,.0f} us, render() at 640 px {pic:,.0f} us")


if __name__ == "__main__":
    main()
