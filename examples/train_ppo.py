"""Train stable-baselines3 PPO on 80×60 camera frames and benchmark it against the paper's law.

Needs the optional extra: ``pip install "./python-client[sb3]"`` (torch is about 3 GB; it is not
part of CI). Not run in this repository: written against SB3 2.x's documented API.

    python examples/train_ppo.py --timesteps 200000 --out runs/ppo
    python -m linefollow.benchmark ...   # see --help; this script runs the benchmark itself

The policy sees 80×60 frames; the benchmark suite renders at 320×240, so evaluation averages
4×4 pixel blocks (the renderer's pixels are exact area averages: the same frame, up to rounding).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np


def downsample(obs: np.ndarray, width: int = 80, height: int = 60) -> np.ndarray:
    """(N, H, W, 1) uint8 → (N, height, width, 1) uint8 by block means."""
    n, h, w, _ = obs.shape
    fy, fx = h // height, w // width
    return obs[..., 0].reshape(n, height, fy, width, fx).mean(axis=(2, 4)).round().astype(np.uint8)[..., None]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--timesteps", type=int, default=200_000)
    p.add_argument("--num-envs", type=int, default=16)
    p.add_argument("--track", default="random:seed=1000", help="training track (the suite's tracks are held out)")
    p.add_argument("--out", default="runs/ppo")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--bench-seeds", type=int, default=4)
    a = p.parse_args()

    from stable_baselines3 import PPO

    from linefollow.benchmark import DEFAULT_SUITE, from_callable, run_benchmark, write_outputs
    from linefollow.learn.sb3 import LineFollowSB3VecEnv

    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    venv = LineFollowSB3VecEnv(
        num_envs=a.num_envs, track=a.track, width=80, height=60, max_steps=750,
        lateral_std_m=0.02, heading_std_rad=0.1, random_progress=True,
    )
    venv.seed(a.seed)
    model = PPO("CnnPolicy", venv, n_steps=256, batch_size=512, learning_rate=3e-4, seed=a.seed, verbose=1)
    model.learn(total_timesteps=a.timesteps)
    model.save(out / "ppo_linefollow")
    venv.close()

    def ppo_policy(obs: np.ndarray, info: dict) -> np.ndarray:
        actions, _ = model.predict(downsample(obs), deterministic=True)
        return np.asarray(actions, dtype=np.float32).reshape(len(obs), -1)

    ppo_policy.__name__ = "ppo"
    suite = DEFAULT_SUITE.subset(seeds=DEFAULT_SUITE.seeds[: a.bench_seeds])
    res = run_benchmark(["kz", "section6", from_callable(ppo_policy, "ppo")], suite, centre_lines=["paper"])
    paths = write_outputs(res, out / "benchmark")
    print(paths["markdown"].read_text())


if __name__ == "__main__":
    main()
