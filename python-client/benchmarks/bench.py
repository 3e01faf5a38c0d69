"""Steps per second of the linefollow envs next to a pure-numpy env in Sync/AsyncVectorEnv.

    python python-client/benchmarks/bench.py            # full table (~2 minutes)
    python python-client/benchmarks/bench.py --quick    # shorter runs

Every number is measured in this run, on this machine; the ratio column divides by the best
numpy baseline at the same resolution.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

import gymnasium as gym

sys.path.insert(0, str(Path(__file__).resolve().parent))
try:
    import linefollow
except ImportError:
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "python"))
    import linefollow
from numpy_env import NumpyLineFollowEnv

TRACK = "circle:radius=0.8"


def rate_single(env, seconds: float) -> float:
    env.reset(seed=0)
    a = np.zeros(1, np.float32)
    for _ in range(50):
        env.step(a)
    n, t0 = 0, time.perf_counter()
    while True:
        for _ in range(100):
            _, _, term, trunc, _ = env.step(a)
            if term or trunc:
                env.reset()
        n += 100
        dt = time.perf_counter() - t0
        if dt > seconds:
            return n / dt


def rate_vector(envs, seconds: float) -> float:
    envs.reset(seed=0)
    a = np.zeros(envs.action_space.shape, np.float32)
    for _ in range(5):
        envs.step(a)
    n, t0 = 0, time.perf_counter()
    while True:
        for _ in range(10):
            envs.step(a)
        n += 10 * envs.num_envs
        dt = time.perf_counter() - t0
        if dt > seconds:
            return n / dt


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--quick", action="store_true", help="0.5 s per measurement instead of 1.5 s")
    p.add_argument("--spin-us", type=int, default=50, help="spin time of the spinning rows (µs)")
    p.add_argument("--sizes", default="1,16,64,256")
    args = p.parse_args()
    secs = 0.5 if args.quick else 1.5
    sizes = [int(s) for s in args.sizes.split(",")]
    rows = []
    print(f"# {os.cpu_count()} cores, python {sys.version.split()[0]}, numpy {np.__version__}, gymnasium {gym.__version__}", flush=True)
    for (w, h) in [(320, 240), (80, 60)]:
        res = f"{w}x{h}"
        base = {}
        # numpy baseline (config from the server, so the camera geometry is the same)
        probe = linefollow.LineFollowEnv(track=TRACK, width=w, height=h)
        config = probe.config
        probe.close()
        e = NumpyLineFollowEnv(config)
        base["numpy single"] = rate_single(e, secs)
        for n in [16]:
            for name, cls in [("SyncVectorEnv", gym.vector.SyncVectorEnv), ("AsyncVectorEnv", gym.vector.AsyncVectorEnv)]:
                v = cls([lambda: NumpyLineFollowEnv(config)] * n)
                base[f"numpy {name}({n})"] = rate_vector(v, secs)
                v.close()
        best = max(base.values())
        for k, r in base.items():
            rows.append((res, k, r, r / best))
            print(f"{res:8s} {k:36s} {r:12,.0f} steps/s", flush=True)
        for spin in (0, args.spin_us):
            label = "spin" if spin else "block"
            env = linefollow.LineFollowEnv(track=TRACK, width=w, height=h, spin_us=spin)
            r = rate_single(env, secs)
            env.close()
            rows.append((res, f"LineFollowEnv ({label})", r, r / best))
            print(f"{res:8s} {'LineFollowEnv (' + label + ')':36s} {r:12,.0f} steps/s  {r / best:6.1f}x", flush=True)
            for n in sizes:
                envs = gym.make_vec("LineFollow-v1", num_envs=n, track=TRACK, width=w, height=h, spin_us=spin)
                r = rate_vector(envs, secs)
                envs.close()
                k = f"make_vec({n}) ({label})"
                rows.append((res, k, r, r / best))
                print(f"{res:8s} {k:36s} {r:12,.0f} steps/s  {r / best:6.1f}x", flush=True)
            envs = linefollow.LineFollowVectorEnv(num_envs=64, track=TRACK, width=w, height=h, spin_us=spin, copy=False)
            r = rate_vector(envs, secs)
            envs.close()
            k = f"make_vec(64, copy=False) ({label})"
            rows.append((res, k, r, r / best))
            print(f"{res:8s} {k:36s} {r:12,.0f} steps/s  {r / best:6.1f}x", flush=True)
    print("\n| resolution | env | env-steps/s | × best numpy |\n|---|---|---:|---:|")
    for res, k, r, x in rows:
        print(f"| {res} | {k} | {r:,.0f} | {x:.1f} |")


if __name__ == "__main__":
    main()
