"""Env-steps per second of the linefollow envs, next to a pure-numpy env and the memory bounds,
all measured in this run.

    python python-client/perf/bench.py            # every figure, 5 repetitions (~10 minutes)
    python python-client/perf/bench.py --quick    # shorter repetitions, a smaller sweep
    python python-client/perf/bench.py --table    # the README's table of docs/bench_results.json
    python python-client/perf/bench.py --clients  # RL libraries beside the raw env
    python python-client/perf/bench.py --clients-table  # docs/bench_clients.json
    python python-client/perf/bench.py --training  # SB3 recipe 4 beside linefollow.learn.train

Each figure is measured 5 times (``--reps``): the median, and the spread as min–max. Ratios to
the numpy baseline and to the bounds come from the same run, so they hold on a loaded machine
where the absolute rates do not. Sections need what they measure: the torch loop needs torch,
the SB3 row stable-baselines3, the plot matplotlib; a missing one is reported and skipped.
Writes the scaling plot to ``docs/scaling.png`` and every figure to ``docs/bench_results.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(Path(__file__).resolve().parent))
try:
    import linefollow
except ImportError:
    sys.path.insert(0, str(ROOT / "python-client" / "python"))
    import linefollow
from numpy_env import NumpyLineFollowEnv  # noqa: E402 - the pure-numpy env beside this script

TRACK = "circle:radius=0.8"
RESOLUTIONS = [(80, 60), (160, 120), (320, 240), (640, 480)]
#: The sweep skips batches whose frames alone would exceed this (the reply is one shared buffer).
MAX_BATCH_BYTES = 256 << 20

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


def training(secs: float, rounds: int = 3) -> None:
    """Training env-steps/s, side by side in one run: SB3 recipe 4 (linefollow.learn.ppo_sb3, 24
    one-env servers) and linefollow.learn.train (one server of 256 envs), each timed over whole
    updates after a warm-up one, with no validation, in ``rounds`` alternating turns of ``secs /
    rounds`` each (this machine's speed drifts by up to 2× within an hour: alternating puts both
    paths under the same drift); the new path's network alone (forward + update on random
    inputs: its compute bound, measured before each of its turns) and the env's share of its
    wall time."""
    import tempfile

    try:
        import torch
        from linefollow.learn import ppo_sb3 as ppo
        from linefollow.learn import ppo_torchrl as lt
        from linefollow.learn.runs import Run
    except ImportError as e:
        print(f"training   skipped: {e}")
        return

    def sb3_turn(model: Any, per_update: int) -> tuple[int, float]:
        torch.set_num_threads(1)  # recipe 4's setting (its 24 servers share the cores)
        t0, done = time.perf_counter(), 0
        while time.perf_counter() - t0 < secs / rounds or done == 0:
            model.learn(total_timesteps=per_update, reset_num_timesteps=False)
            done += per_update
        return done, time.perf_counter() - t0

    def new_turn(trainer: Any, ro: Any, recipe: Any) -> tuple[int, float, float]:
        env_before, t0, done = ro.env_s, time.perf_counter(), 0
        while time.perf_counter() - t0 < secs / rounds or done == 0:
            trainer.update(ro.collect(trainer.net))
            done += recipe.num_envs * recipe.rollout
        return done, time.perf_counter() - t0, ro.env_s - env_before

    torch.set_num_threads(1)
    model, venv = ppo.build(ppo.PPOSB3Recipe())
    per_update = model.n_steps * model.n_envs
    model.learn(total_timesteps=per_update)  # warm-up: the first rollout and update
    recipe = lt.PPOTorchRLRecipe(eval_every=10**12)
    trainer = lt.Trainer(recipe, Run(tempfile.mkdtemp()))
    env = lt.make_env(recipe)
    sb3_done = sb3_wall = new_done = new_wall = env_s = 0.0
    costs = []
    try:
        ro = lt.Rollouts(recipe, env, trainer.device)
        trainer.update(ro.collect(trainer.net))  # warm-up
        for k in range(rounds):
            d, w = sb3_turn(model, per_update)
            sb3_done, sb3_wall = sb3_done + d, sb3_wall + w
            # the train path's threads, for its cost and its turn (the SB3 turn set 1)
            torch.set_num_threads(recipe.torch_threads)
            costs.append(lt.compute_cost(recipe, trainer.device))
            d, w, e = new_turn(trainer, ro, recipe)
            new_done, new_wall, env_s = new_done + d, new_wall + w, env_s + e
            print(
                f"training   round {k + 1}: sb3 recipe 4 {sb3_done / sb3_wall:,.0f}, the new path"
                f" {new_done / new_wall:,.0f} env-steps/s (so far)",
                flush=True,
            )
    finally:
        env.close()
        venv.close()
    sb3, new = sb3_done / sb3_wall, new_done / new_wall
    forward = statistics.median(c["forward_us"] for c in costs)
    update = statistics.median(c["update_us"] for c in costs)
    bound = 1e6 / (forward + update)
    arch = "-".join(map(str, recipe.net_arch))
    rows = [
        ("SB3 PPO recipe 4 (24 servers x 1 env, MLP 256-256)", sb3),
        (f"linefollow.learn.train (1 server x {recipe.num_envs} envs, MLP {arch})", new),
    ]
    print("\n| training path | env-steps/s | × SB3 recipe 4 |\n|---|---|---|")
    for label, rate in rows:
        print(f"| {label} | {rate:,.0f} | {rate / sb3:.1f}× |")
    print(
        f"\nthe new path's network alone (median of {rounds}): forward {forward:.1f} µs + update"
        f" {update:.1f} µs per env-step, a compute bound of {bound:,.0f} env-steps/s; training"
        f" runs at {100 * new / bound:.0f}% of it; the env (server and adapter) is"
        f" {100 * env_s / new_wall:.0f}% of the wall time ({1e6 * env_s / new_done:.1f} µs per"
        " env-step)"
    )
    results.append(
        {
            "section": "training",
            "rounds": rounds,
            "seconds_per_path": secs,
            "sb3_recipe4_steps_per_s": sb3,
            "train_steps_per_s": new,
            "forward_us": forward,
            "update_us": update,
            "compute_bound_steps_per_s": bound,
            "env_share": env_s / new_wall,
            "env_us_per_step": 1e6 * env_s / new_done,
        }
    )


#: Each native adapter's target: this share of the raw native vector env's rate, same run.
CLIENT_TARGET = 0.8


def _versions(*names: str) -> dict[str, str]:
    from importlib import metadata

    out = {}
    for name in names:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            pass
    return out


def _torchrl_floor(like: Any) -> Any:
    """An EnvBase with ``like``'s specs and no env behind it: each step copies one constant batch
    of frames into new tensors, as the native env does, so its rate is TorchRL's own per-step
    cost (``step``, ``step_mdp``, ``maybe_reset``), the ceiling of any env under TorchRL."""
    import torch
    from tensordict import TensorDict
    from torchrl.envs import EnvBase

    n, shape = like.num_envs, like._frame_shape
    frames = np.asarray(like._batch.reset(seed=0).frames).copy()
    specs = (like.observation_spec.clone(), like.action_spec.clone(), like.reward_spec.clone())
    done_spec = like.done_spec.clone()
    like.close()

    class Floor(EnvBase):
        def __init__(self) -> None:
            super().__init__(batch_size=torch.Size([n]))
            self.observation_spec, self.action_spec, self.reward_spec = specs
            self.done_spec = done_spec

        def _set_seed(self, seed: int | None) -> None:
            pass

        def _fields(self) -> dict[str, Any]:
            pixels = torch.empty(shape, dtype=torch.uint8)
            np.copyto(pixels.numpy(), frames)
            flags = torch.zeros((n, 1), dtype=torch.bool)
            return {
                "pixels": pixels,
                "done": flags,
                "terminated": flags.clone(),
                "truncated": flags.clone(),
            }

        def _reset(self, tensordict: Any = None, **kwargs: Any) -> Any:
            return TensorDict(self._fields(), batch_size=self.batch_size)

        def _step(self, tensordict: Any) -> Any:
            tensordict.get("action").cpu().numpy()
            return TensorDict(
                {**self._fields(), "reward": torch.zeros((n, 1))}, batch_size=self.batch_size
            )

    return Floor()


def _client_loops(n: int, w: int, h: int, pool: np.ndarray) -> list[tuple[str, Any, Any]]:
    """``(name, make, run)`` for each client that imports here: ``make()`` builds it (reset
    included) and ``run(obj, seconds)`` steps it with the random actions of ``pool`` for about
    that long and returns env-steps/s. The first is the raw native vector env, the baseline."""
    kw = dict(track=TRACK, width=w, height=h)

    def timed(step: Callable[[int], None], seconds: float) -> float:
        k, t0 = 0, time.perf_counter()
        while True:
            for _ in range(5):
                step(k % len(pool))
                k += 1
            dt = time.perf_counter() - t0
            if dt > seconds:
                return k * n / dt

    def gym_vector(obj: Any, seconds: float) -> float:
        return timed(lambda i: obj.step(pool[i]), seconds)

    def make_raw() -> Any:
        envs = linefollow.LineFollowVectorEnv(num_envs=n, **kw)
        envs.reset(seed=0)
        return envs

    loops: list[tuple[str, Any, Any]] = [
        ("raw LineFollowVectorEnv (make_vec)", make_raw, gym_vector)
    ]

    def make_stats() -> Any:
        envs = gym.wrappers.vector.RecordEpisodeStatistics(
            linefollow.LineFollowVectorEnv(num_envs=n, **kw)
        )
        envs.reset(seed=0)
        return envs

    loops.append(("gymnasium vector RecordEpisodeStatistics", make_stats, gym_vector))
    try:
        import torch
        import torchrl  # noqa: F401
    except ImportError as e:
        print(f"clients    torchrl skipped: {e}")
    else:
        from linefollow.adapters.torchrl import LineFollowEnv as TorchRLEnv
        from torchrl.envs import GymWrapper

        tpool = torch.from_numpy(pool)

        def torchrl_loop(env: Any, seconds: float) -> float:
            td = env.reset()

            def step(i: int) -> None:
                nonlocal td
                td.set("action", tpool[i])
                _, td = env.step_and_maybe_reset(td)

            return timed(step, seconds)

        def make_native() -> Any:
            env = TorchRLEnv(num_envs=n, **kw)
            env.set_seed(0)
            return env

        def make_wrapper() -> Any:
            return GymWrapper(
                gym.make_vec("LineFollow-v1", num_envs=n, autoreset_mode="same_step", **kw)
            )

        def make_floor() -> Any:
            return _torchrl_floor(TorchRLEnv(num_envs=n, **kw))

        loops.append(
            ("native linefollow.adapters.torchrl.LineFollowEnv", make_native, torchrl_loop)
        )
        loops.append(("TorchRL's own cost: EnvBase over no env", make_floor, torchrl_loop))
        loops.append(("TorchRL GymWrapper(make_vec(same_step))", make_wrapper, torchrl_loop))
    try:
        import pufferlib  # noqa: F401
    except ImportError as e:
        print(f"clients    pufferlib skipped: {e}")
    else:
        import pufferlib.vector
        from linefollow.adapters.pufferlib import LineFollowEnv as PufferEnv

        def make_puffer() -> Any:
            vecenv = pufferlib.vector.make(PufferEnv, env_kwargs=dict(num_envs=n, **kw))
            vecenv.async_reset(0)
            return vecenv

        def puffer_loop(vecenv: Any, seconds: float) -> float:
            def step(i: int) -> None:
                vecenv.recv()
                vecenv.send(pool[i])

            return timed(step, seconds)

        loops.append(
            ("native linefollow.adapters.pufferlib.LineFollowEnv", make_puffer, puffer_loop)
        )
    try:
        import torch
        from skrl.envs.wrappers.torch import wrap_env
    except ImportError as e:
        print(f"clients    skrl skipped: {e}")
    else:
        tpool_skrl = torch.from_numpy(pool)

        def make_skrl() -> Any:
            env = wrap_env(
                gym.make_vec("LineFollow-v1", num_envs=n, autoreset_mode="same_step", **kw),
                verbose=False,
            )
            env.reset()
            return env

        def skrl_loop(env: Any, seconds: float) -> float:
            return timed(lambda i: env.step(tpool_skrl[i]), seconds)

        loops.append(("skrl wrap_env(make_vec(same_step))", make_skrl, skrl_loop))
    try:
        from tianshou.env import DummyVectorEnv
    except ImportError as e:
        print(f"clients    tianshou skipped: {e}")
    else:
        if n <= 64:  # one server per env: 16 of them, not n

            def make_tianshou() -> Any:
                venv = DummyVectorEnv([lambda: gym.make("LineFollow-v1", **kw) for _ in range(16)])
                venv.reset(seed=0)
                return venv

            def tianshou_loop(venv: Any, seconds: float) -> float:
                # counts 16 env-steps a step: the rate of its 16 envs, set beside the raw env's
                return timed(lambda i: venv.step(pool[i][:16]), seconds) * 16 / n

            loops.append(("Tianshou DummyVectorEnv(16 x gym.make)", make_tianshou, tianshou_loop))
    try:
        from linefollow.adapters.sb3 import LineFollowSB3VecEnv
    except ImportError as e:
        print(f"clients    sb3 skipped: {e}")
    else:

        def make_sb3() -> Any:
            venv = LineFollowSB3VecEnv(num_envs=n, **kw)
            venv.seed(0)
            venv.reset()
            return venv

        def sb3_loop(venv: Any, seconds: float) -> float:
            return timed(lambda i: venv.step(pool[i]), seconds)

        loops.append(("SB3 LineFollowSB3VecEnv", make_sb3, sb3_loop))
    return loops


def clients(secs: float, reps: int, sizes: list[int]) -> None:
    """Each RL library's way in, side by side with the raw native vector env at 80×60 with random
    actions: the repetitions interleave the clients, so load on the machine hits them alike, and
    each ratio is the median of the per-repetition ratios to the raw env."""
    w, h = 80, 60
    print(f"# clients: {json.dumps(_versions(*CLIENT_PACKAGES))}", flush=True)
    for n in sizes:
        pool = np.random.default_rng(0).uniform(-1, 1, (64, n, 1)).astype(np.float32)
        loops = _client_loops(n, w, h, pool)
        built: list[tuple[str, Any, Any]] = []
        for name, make, run in loops:
            try:
                obj = make()
                run(obj, 0.2)  # warm-up
            except Exception as e:  # a wrapper that fails on this env is a finding, not a crash
                print(f"clients    N={n} {name}: failed: {type(e).__name__}: {e}"[:300], flush=True)
                results.append(
                    {
                        "section": "clients",
                        "name": name,
                        "n": n,
                        "failed": f"{type(e).__name__}: {e}",
                    }
                )
                continue
            built.append((name, obj, run))
        rates: dict[str, list[float]] = {name: [] for name, _, _ in built}
        for _ in range(reps):
            for name, obj, run in list(built):
                try:
                    rates[name].append(run(obj, secs))
                except Exception as e:  # failed later on (an episode end, say): a finding too
                    why = f"{type(e).__name__}: {e}"
                    print(f"clients    N={n} {name}: failed: {why}"[:300], flush=True)
                    results.append({"section": "clients", "name": name, "n": n, "failed": why})
                    built.remove((name, obj, run))
        raw = rates[built[0][0]]
        for name, obj, _ in built:
            ratios = [r / b for r, b in zip(rates[name], raw, strict=True)]
            native = name.startswith("native ")
            report(
                "clients",
                f"80x60 N={n} {name}",
                rates[name],
                n=n,
                client=name,
                ratio=statistics.median(ratios),
                ratio_min=min(ratios),
                ratio_max=max(ratios),
                **({"ratio_target": CLIENT_TARGET} if native else {}),
            )
            verdict = ""
            if native:
                ok = statistics.median(ratios) >= CLIENT_TARGET
                verdict = f"  (target {CLIENT_TARGET}: {'met' if ok else 'not met'})"
            print(
                f"{'':10s} {'':44s} {statistics.median(ratios):5.2f}x raw "
                f"[{min(ratios):.2f} – {max(ratios):.2f}]{verdict}",
                flush=True,
            )
            obj.close()


#: The packages whose versions the clients section records.
CLIENT_PACKAGES = (
    "torch",
    "torchrl",
    "tensordict",
    "pufferlib-core",
    "stable-baselines3",
    "skrl",
    "tianshou",
    "gymnasium",
    "numpy",
)


def clients_table(doc: dict[str, Any]) -> str:
    """The adapter table of a clients results file (docs/bench_clients.json)."""
    rows = [
        "| N | client | env-steps/s (median) | min – max | × raw (median of reps) | target |",
        "|---:|---|---:|---:|---:|---|",
    ]
    for run in doc["runs"]:
        for r in run["results"]:
            if "failed" in r:
                rows.append(f"| {r['n']} | {r['name']} | failed: {r['failed'][:80]} | | | |")
                continue
            target = ""
            if "ratio_target" in r:
                met = "met" if r["ratio"] >= r["ratio_target"] else "not met"
                target = f"≥ {r['ratio_target']}: {met}"
            spread = f"{r['min']:,.0f} – {r['max']:,.0f}"
            ratio = f"{r['ratio']:.2f} ({r['ratio_min']:.2f} – {r['ratio_max']:.2f})"
            rows.append(
                f"| {r['n']} | {r['client']} | {r['median']:,.0f} | {spread} | {ratio} | {target} |"
            )
    return "\n".join(rows)


def save_clients(path: Path, start: dict[str, Any]) -> None:
    """Adds this run to the clients file, replacing an earlier run from the same set of packages
    (each venv's run keeps its own row set: the adapters need different torch versions)."""
    versions = _versions(*CLIENT_PACKAGES)
    key = sorted(k for k in versions if k in ("torchrl", "pufferlib-core", "stable-baselines3"))
    doc = json.loads(path.read_text()) if path.exists() else {"runs": []}
    doc["runs"] = [r for r in doc["runs"] if r.get("key") != key]
    doc["runs"].append(
        {
            "key": key,
            "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
            "machine": start,
            "versions": versions,
            "results": [r for r in results if r["section"] == "clients"],
        }
    )
    path.write_text(json.dumps(doc, indent=1))
    print(f"# wrote {path}")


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


def plot(path: Path) -> None:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as e:
        print(f"plot       skipped: {e}")
        return
    fig, ax = plt.subplots(figsize=(8, 5.5))
    for i, (w, h) in enumerate(RESOLUTIONS):
        res, colour = f"{w}x{h}", f"C{i}"
        for t, style in ((0, "-"), (1, ":")):
            rows = sorted(
                (
                    r
                    for r in results
                    if r["section"] == "sweep" and r.get("res") == res and r.get("threads") == t
                ),
                key=lambda r: r["n"],
            )
            if rows:
                ns = [r["n"] for r in rows]
                ax.plot(
                    ns,
                    [r["median"] for r in rows],
                    style,
                    marker="o",
                    ms=3,
                    color=colour,
                    label=f"{res} ({'all threads' if t == 0 else '1 thread'})",
                )
                ax.fill_between(
                    ns, [r["min"] for r in rows], [r["max"] for r in rows], color=colour, alpha=0.15
                )
        for r in results:
            if r["section"] == "bound" and r.get("res") == res:
                ax.axhline(
                    r["median"],
                    color=colour,
                    lw=0.8,
                    ls="--" if r["kind"] == "cold" else "-.",
                    alpha=0.7,
                )
    ax.set_xscale("log", base=2)
    ax.set_yscale("log")
    ax.set_xlabel("N (envs in one server)")
    ax.set_ylabel("env-steps/s (median of repetitions, band: min–max)")
    m = machine()
    ax.set_title(
        f"make_vec(N, copy=False) from Python; {m['cores']} cores, shared machine\n"
        "dashed: write-bandwidth bound (memset out of cache, all cores); dash-dot: memset in cache",
        fontsize=9,
    )
    ax.legend(fontsize=7, ncol=2)
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    print(f"wrote {path}")


def markdown_table(doc: dict[str, Any]) -> str:
    """The README's table of a results file: every figure but the sweep and the bounds (the
    plot's)."""
    rows = [
        "| section | figure | median | min – max | × numpy | target |",
        "|---|---|---:|---:|---:|---|",
    ]
    for r in doc["results"]:
        if r["section"] in ("sweep", "bound"):
            continue
        gb = r["unit"] == "GB/s read"
        fmt = (lambda x: f"{x:.2f}") if gb else (lambda x: f"{x:,.0f}")
        median = fmt(r["median"]) + (" GB/s read" if gb else "")
        x = f"{r['x_numpy']:.1f}" if "x_numpy" in r else ""
        target = (
            f"≥ {r['target']:,}: {'met' if r['median'] >= r['target'] else 'not met'}"
            if "target" in r
            else ""
        )
        name = re.sub(r"(\d+)x(\d+)", "\\1×\\2", r["name"])
        rows.append(
            f"| {r['section']} | {name} | {median} | {fmt(r['min'])} – {fmt(r['max'])} | {x} | "
            f"{target} |"
        )
    return "\n".join(rows)


def main() -> None:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument(
        "--table",
        nargs="?",
        type=Path,
        const=ROOT / "docs" / "bench_results.json",
        default=None,
        help="print the README's table of a results file (default docs/bench_results.json) and"
        " measure nothing",
    )
    p.add_argument("--quick", action="store_true", help="0.3 s per repetition and a smaller sweep")
    p.add_argument("--reps", type=int, default=5)
    p.add_argument(
        "--only", nargs="*", default=["issue", "torch", "sb3", "sweep"], help="sections to run"
    )
    p.add_argument("--out", type=Path, default=ROOT / "docs", help="where the plot and the JSON go")
    p.add_argument(
        "--clients",
        action="store_true",
        help="only the RL clients beside the raw vector env (N=64 and 1024, 80x60, random "
        "actions); adds this run to docs/bench_clients.json",
    )
    p.add_argument(
        "--training",
        action="store_true",
        help="only the training rates: SB3 recipe 4 beside linefollow.learn.train, the new"
        " path's compute bound and the env's share (needs the sb3 and train extras)",
    )
    p.add_argument(
        "--clients-table",
        nargs="?",
        type=Path,
        const=ROOT / "docs" / "bench_clients.json",
        default=None,
        help="print the adapter table of a clients file (default docs/bench_clients.json)",
    )
    args = p.parse_args()
    if args.table is not None:
        print(markdown_table(json.loads(args.table.read_text())))
        return
    if args.clients_table is not None:
        print(clients_table(json.loads(args.clients_table.read_text())))
        return
    secs = 0.3 if args.quick else 1.0
    start = machine()
    print(
        f"# {start['cpu']}, {start['cores']} cores, load average {start['load_average']}, python "
        f"{start['python']}, numpy {start['numpy']}, gymnasium {start['gymnasium']}",
        flush=True,
    )
    print(f"# {args.reps} repetitions of {secs} s each: median [min – max]", flush=True)
    if args.training:
        training(30.0 * secs)
        args.out.mkdir(parents=True, exist_ok=True)
        path = args.out / "bench_training.json"
        path.write_text(json.dumps({"machine": start, "results": results}, indent=1))
        print(f"# wrote {path}")
        return
    if args.clients:
        clients(secs, args.reps, [64, 1024])
        args.out.mkdir(parents=True, exist_ok=True)
        save_clients(args.out / "bench_clients.json", start)
        return
    if "issue" in args.only:
        issue_figures(secs, args.reps)
    if "torch" in args.only:
        torch_loop(secs, args.reps)
    if "sb3" in args.only:
        sb3_rate(secs, args.reps)
    if "sweep" in args.only:
        sizes = [1, 16, 256, 4096] if args.quick else [1, 4, 16, 64, 256, 1024, 4096]
        sweep(secs / 3, args.reps, sizes, [0, 1])
    args.out.mkdir(parents=True, exist_ok=True)
    end = machine()
    (args.out / "bench_results.json").write_text(
        json.dumps(
            {
                "machine": start,
                "load_average_end": end["load_average"],
                "seconds_per_rep": secs,
                "results": results,
            },
            indent=1,
        )
    )
    print(
        f"# load average at the end {end['load_average']}; wrote {args.out / 'bench_results.json'}"
    )
    if "sweep" in args.only:
        plot(args.out / "scaling.png")


if __name__ == "__main__":
    main()
