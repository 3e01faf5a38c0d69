"""The env rates of ``perf/bench.py``: the measuring tools (repetitions, the report of each
figure, the machine), the issue's figures beside the pure-numpy env and the memory bounds, the
torch loop, the SB3 VecEnv's rate and the sweep over N and resolutions. Every figure goes into
:data:`results` as well as to stdout."""

from __future__ import annotations

import os
import platform
import statistics
import sys
import time
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import linefollow
import numpy as np
from numpy_env import NumpyLineFollowEnv  # the pure-numpy env beside these scripts

TRACK = "circle:radius=0.8"
RESOLUTIONS = [(80, 60), (160, 120), (320, 240), (640, 480)]
#: The sweep skips batches whose frames alone would exceed this (the reply is one shared buffer).
MAX_BATCH_BYTES = 256 << 20
#: every figure of this run, as written to the JSON files
results: list[dict[str, Any]] = []


def machine() -> dict[str, Any]:
    model = next(
        (x.split(":", 1)[1].strip() for x in open("/proc/cpuinfo") if x.startswith("model name")),
        platform.processor(),
    )
    return {
        "cpu": model,
        "cores": os.cpu_count(),
        "python": sys.version.split()[0],
        "numpy": np.__version__,
        "gymnasium": gym.__version__,
        "load_average": os.getloadavg(),
    }


def repeat(reps: int, measure: Callable[[], float]) -> list[float]:
    return [measure() for _ in range(reps)]


def report(
    section: str,
    name: str,
    rates: list[float],
    unit: str = "env-steps/s",
    baseline: float | None = None,
    target: float | None = None,
    **extra: Any,
) -> float:
    med = statistics.median(rates)
    row = {
        "section": section,
        "name": name,
        "unit": unit,
        "median": med,
        "min": min(rates),
        "max": max(rates),
        "reps": rates,
        **extra,
    }
    f = ",.0f" if med >= 100 else ".2f"
    note = f"{med:12{f}} {unit}  [{min(rates):{f}} – {max(rates):{f}}]"
    if baseline:
        row["x_numpy"] = med / baseline
        note += f"  {med / baseline:6.1f}x numpy"
    if target:
        row["target"] = target
        note += f"  (target {target:,.0f}: {'met' if med >= target else 'not met'})"
    results.append(row)
    print(f"{section:10s} {name:44s} {note}", flush=True)
    return med


def rate_single(env: Any, seconds: float) -> float:
    a = np.zeros(env.action_space.shape, np.float32)
    n, t0 = 0, time.perf_counter()
    while True:
        for _ in range(50):
            _, _, term, trunc, _ = env.step(a)
            if term or trunc:
                env.reset()
        n += 50
        dt = time.perf_counter() - t0
        if dt > seconds:
            return n / dt


def rate_vector(envs: Any, seconds: float, per_step: Callable[[Any], Any] | None = None) -> float:
    a = np.zeros(envs.action_space.shape, np.float32)
    n, t0 = 0, time.perf_counter()
    while True:
        for _ in range(5):
            obs, *_ = envs.step(a)
            if per_step is not None:
                per_step(obs)
        n += 5 * envs.num_envs
        dt = time.perf_counter() - t0
        if dt > seconds:
            return n / dt


def memset_rates(frame_len: int) -> dict[str, float]:
    """Frames per second one core could write at memset speed: filling 1 MiB over and over (in
    cache) and 512 MiB once (out of cache: the write bandwidth). Large fills, so that numpy's call
    overhead does not count."""
    out = {}
    for name, size, times in (("hot", 1 << 20, 200), ("cold", 512 << 20, 2)):
        buf = np.ones(size, np.uint8)
        t0 = time.perf_counter()
        for k in range(times):
            buf.fill(k & 0xFF)
        out[name] = size * times / (time.perf_counter() - t0) / frame_len
    return out


def numpy_baselines(config: dict[str, Any], secs: float, reps: int, res: str) -> float:
    best = 0.0
    env = NumpyLineFollowEnv(config)
    env.reset(seed=0)
    best = max(best, report("numpy", f"{res} single", repeat(reps, lambda: rate_single(env, secs))))
    for name, cls in (
        ("SyncVectorEnv", gym.vector.SyncVectorEnv),
        ("AsyncVectorEnv", gym.vector.AsyncVectorEnv),
    ):
        v = cls([lambda: NumpyLineFollowEnv(config)] * 16)
        v.reset(seed=0)
        best = max(
            best, report("numpy", f"{res} {name}(16)", repeat(reps, lambda: rate_vector(v, secs)))
        )
        v.close()
    return best


def vector(n: int, w: int, h: int, **kw: Any) -> Any:
    envs = linefollow.LineFollowVectorEnv(num_envs=n, track=TRACK, width=w, height=h, **kw)
    envs.reset(seed=0)
    return envs


def issue_figures(secs: float, reps: int) -> None:
    for w, h in [(320, 240), (80, 60)]:
        res = f"{w}x{h}"
        probe = linefollow.LineFollowEnv(track=TRACK, width=w, height=h)
        config = probe.config
        probe.close()
        best = numpy_baselines(config, secs, reps, res)
        for spin, label in ((0, "block"), (50, "spin")):
            env = linefollow.LineFollowEnv(track=TRACK, width=w, height=h, spin_us=spin)
            env.reset(seed=0)
            target = {("320x240", "spin"): 25_000, ("80x60", "block"): 5_000}.get((res, label))
            report(
                "single",
                f"{res} LineFollowEnv ({label})",
                repeat(reps, lambda: rate_single(env, secs)),
                baseline=best,
                target=target,
            )
            env.close()
        if res == "320x240":
            for copy in (True, False):
                envs = vector(64, w, h, copy=copy)
                report(
                    "vector",
                    f"{res} make_vec(64, copy={copy})",
                    repeat(reps, lambda: rate_vector(envs, secs)),
                    baseline=best,
                    target=None if copy else 150_000,
                )
                if not copy:
                    # A loop that reads every pixel of every frame (sums it).
                    report(
                        "vector",
                        f"{res} make_vec(64, copy=False) + sum frames",
                        repeat(
                            reps, lambda: rate_vector(envs, secs, lambda o: o.sum(dtype=np.uint64))
                        ),
                        baseline=best,
                        target=100_000,
                    )
                envs.close()
        else:
            for n in (256, 1024, 4096):
                envs = vector(n, w, h, copy=False)
                report(
                    "vector",
                    f"{res} make_vec({n}, copy=False)",
                    repeat(reps, lambda: rate_vector(envs, secs)),
                    baseline=best,
                    target=1_000_000,
                )
                envs.close()


def torch_loop(secs: float, reps: int) -> None:
    """What a torch user feels at 80×60: obs → float tensor → a small MLP → actions back."""
    try:
        import torch
    except ImportError as e:
        print(f"torch      skipped: {e}")
        return
    from linefollow.tensors import copy_batch, empty_batch

    torch.set_num_threads(1)
    w, h = 80, 60
    policy = torch.nn.Sequential(
        torch.nn.Flatten(),
        torch.nn.Linear(w * h, 64),
        torch.nn.Tanh(),
        torch.nn.Linear(64, 1),
        torch.nn.Tanh(),
    )

    def run(envs: Any, to_tensor: Callable[[Any], Any]) -> float:
        obs, _ = envs.reset(seed=0)
        n, t0 = 0, time.perf_counter()
        with torch.no_grad():
            while time.perf_counter() - t0 < secs:
                for _ in range(5):
                    actions = policy(to_tensor(obs)).numpy()
                    obs, *_ = envs.step(actions)
                n += 5 * envs.num_envs
        return n / (time.perf_counter() - t0)

    probe = linefollow.LineFollowEnv(track=TRACK, width=w, height=h)
    config = probe.config
    probe.close()
    for n in (64, 1024):
        envs = vector(n, w, h, copy=True)
        report(
            "torch",
            f"80x60 N={n} copy=True, from_numpy().float()",
            repeat(reps, lambda: run(envs, lambda o: torch.from_numpy(o).float())),
        )
        envs.close()
        envs = vector(n, w, h, copy=False)
        out = empty_batch(envs.observation_space.sample(), dtype=torch.float32)
        report(
            "torch",
            f"80x60 N={n} copy=False, tensors.copy_batch",
            repeat(reps, lambda: run(envs, lambda o: copy_batch(o, out))),
        )
        # The copy alone: its cost per env-step and its bandwidth.
        obs, _ = envs.reset(seed=0)

        def copy_rate() -> float:
            t0, k = time.perf_counter(), 0
            while time.perf_counter() - t0 < secs / 3:
                copy_batch(obs, out)
                k += 1
            return k * obs.nbytes / (time.perf_counter() - t0) / 1e9

        report(
            "torch",
            f"80x60 N={n} copy_batch alone (uint8 → float32)",
            repeat(reps, copy_rate),
            unit="GB/s read",
        )
        envs.close()
        classes = (("SyncVectorEnv", gym.vector.SyncVectorEnv),) + (
            (("AsyncVectorEnv", gym.vector.AsyncVectorEnv),) if n <= 64 else ()
        )
        for name, cls in classes:
            v = cls([lambda: NumpyLineFollowEnv(config)] * n)
            report(
                "torch",
                f"80x60 N={n} numpy {name}, from_numpy().float()",
                repeat(reps, lambda: run(v, lambda o: torch.from_numpy(o).float())),
            )
            v.close()


def sb3_rate(secs: float, reps: int) -> None:
    try:
        from linefollow.adapters.sb3 import LineFollowSB3VecEnv
    except ImportError as e:
        print(f"sb3        skipped: {e}")
        return
    venv = LineFollowSB3VecEnv(num_envs=4, track=TRACK, width=80, height=60)
    venv.reset()
    actions = np.zeros((4, 1), np.float32)

    def measure() -> float:
        n, t0 = 0, time.perf_counter()
        while time.perf_counter() - t0 < secs:
            for _ in range(20):
                venv.step_async(actions)
                venv.step_wait()
            n += 80
        return n / (time.perf_counter() - t0)

    report("sb3", "80x60 LineFollowSB3VecEnv(4) step rate", repeat(reps, measure))
    venv.close()


def sweep(secs: float, reps: int, sizes: list[int], threads: list[int]) -> None:
    for w, h in RESOLUTIONS:
        fl = w * h
        bounds = memset_rates(fl)
        cores = os.cpu_count() or 1
        for kind in ("hot", "cold"):
            report(
                "bound",
                f"{w}x{h} memset {kind} x {cores} cores",
                [bounds[kind] * cores],
                unit="frames/s",
                res=f"{w}x{h}",
                kind=kind,
            )
        for t in threads:
            for n in sizes:
                if n * fl > MAX_BATCH_BYTES:
                    continue
                envs = vector(n, w, h, copy=False, threads=t)
                report(
                    "sweep",
                    f"{w}x{h} N={n} threads={t or 'all'}",
                    repeat(reps, lambda: rate_vector(envs, secs)),
                    res=f"{w}x{h}",
                    n=n,
                    threads=t,
                )
                envs.close()
