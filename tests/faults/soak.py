"""Soak: many env-steps through ``gym.make_vec``, sampling RSS, open fds and /dev/shm on both sides.

After warm-up, RSS must stay within 5 % of its first post-warm-up sample, and the open file
descriptors and this user's /dev/shm entries must not change at all. Used by
tests/test_reliability.py (short) and scripts/soak.py (long).
"""

from __future__ import annotations

import os
import time
from typing import Any

import gymnasium as gym
import linefollow  # noqa: F401 - registers the env ids
import numpy as np
from linefollow import _protocol as P


def rss_bytes(pid: int) -> int:
    with open(f"/proc/{pid}/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def open_fds(pid: int) -> int:
    return len(os.listdir(f"/proc/{pid}/fd"))


def shm_entries() -> int:
    prefix = P.namespace(os.geteuid())["prefix"]
    return sum(1 for f in os.listdir("/dev/shm") if f.startswith(prefix))


def sample(client: int, server: int) -> dict[str, int]:
    return {
        "client_rss": rss_bytes(client),
        "server_rss": rss_bytes(server),
        "client_fds": open_fds(client),
        "server_fds": open_fds(server),
        "shm": shm_entries(),
    }


def soak(
    env_steps: int,
    num_envs: int = 64,
    width: int = 32,
    height: int = 24,
    samples: int = 20,
    warmup: float = 0.2,
    progress: Any = None,
) -> dict[str, Any]:
    """Runs ``env_steps`` env-steps (``env_steps / num_envs`` vector steps) with random actions."""
    envs = gym.make_vec(
        "LineFollow-v1",
        num_envs=num_envs,
        vectorization_mode="vector_entry_point",
        track="circle:radius=0.8",
        width=width,
        height=height,
    )
    conn = envs.unwrapped._conn if hasattr(envs, "unwrapped") else envs._conn
    client, server = os.getpid(), conn.server_pid
    rng = np.random.default_rng(0)
    steps = max(1, env_steps // num_envs)
    every = max(1, steps // samples)
    trace: list[dict[str, Any]] = []
    envs.reset(seed=0)
    t0 = time.monotonic()
    try:
        for i in range(steps):
            envs.step(rng.uniform(-1, 1, size=(num_envs, 1)).astype(np.float32))
            if i % every == 0 or i == steps - 1:
                trace.append(
                    {
                        "env_steps": (i + 1) * num_envs,
                        "t_s": round(time.monotonic() - t0, 2),
                        **sample(client, server),
                    }
                )
                if progress:
                    progress(trace[-1])
    finally:
        envs.close()
    wall = time.monotonic() - t0
    after = trace[int(len(trace) * warmup) :] or trace[-1:]
    ref = after[0]
    report: dict[str, Any] = {
        "env_steps": steps * num_envs,
        "num_envs": num_envs,
        "resolution": f"{width}x{height}",
        "wall_s": round(wall, 1),
        "env_steps_per_s": round(steps * num_envs / wall),
        "samples": len(trace),
        "trace": trace,
    }
    for side in ("client", "server"):
        rss = [s[f"{side}_rss"] for s in after]
        report[f"{side}_rss_mb"] = [round(min(rss) / 2**20, 2), round(max(rss) / 2**20, 2)]
        report[f"{side}_rss_drift"] = (
            max(abs(r - ref[f"{side}_rss"]) for r in rss) / ref[f"{side}_rss"]
        )
        report[f"{side}_fds"] = sorted({s[f"{side}_fds"] for s in after})
    report["shm"] = sorted({s["shm"] for s in after})
    report["flat"] = (
        report["client_rss_drift"] <= 0.05
        and report["server_rss_drift"] <= 0.05
        and len(report["client_fds"]) == 1
        and len(report["server_fds"]) == 1
        and len(report["shm"]) == 1
    )
    return report
