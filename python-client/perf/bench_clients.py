"""``perf/bench.py --clients``: each RL library's documented path beside the raw vector env and
the adapters' floors, in one run, and the file of such runs (``docs/bench_clients.json``)."""

from __future__ import annotations

import json
import statistics
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import linefollow
import numpy as np
from bench_rates import TRACK, report, results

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
