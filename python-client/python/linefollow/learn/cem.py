"""Training :class:`~linefollow.learn.linear.LinearPixelPolicy` by the cross-entropy method (numpy
only).

Each iteration draws ``population`` parameter vectors from a diagonal Gaussian, runs every
candidate on ``episodes_per_track`` episodes of each training track (all candidates of a track
in ONE native vector env, the same seeds for every candidate), keeps the ``elite`` best by mean
return and refits the Gaussian to them. The return is the env's own reward (progress along the
line minus a squared-lateral-error penalty, weighted up by ``lateral_weight``) minus an effort
penalty on |Δaction|, summed until the episode ends.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from .linear import LinearPixelPolicy, pool
from .recipes import CEMRecipe
from .tracks import check_track_sets


@dataclass
class CEMResult:
    policy: LinearPixelPolicy
    history: list[dict[str, float]] = field(default_factory=list)
    wall_s: float = 0.0
    env_steps: int = 0


def _batched_actions(features: np.ndarray, thetas: np.ndarray, per: int) -> np.ndarray:
    """Candidate c acts on envs [c·per, (c+1)·per): tanh(f · w_c + b_c)."""
    w = np.repeat(thetas, per, axis=0)  # (N, P+1)
    a = np.tanh(np.einsum("np,np->n", features, w[:, :-1]) + w[:, -1])
    return a[:, None]


def _returns(
    envs: Any,
    thetas: np.ndarray,
    per: int,
    seeds: list[int],
    steps: int,
    rows: int,
    cols: int,
    effort_weight: float,
) -> tuple[np.ndarray, int]:
    """Mean return (minus the effort penalty) per candidate on its ``per`` episodes, and the
    env-steps spent."""
    n = envs.num_envs
    obs, _ = envs.reset(seed=seeds)
    total = np.zeros(n)
    alive = np.ones(n, dtype=bool)
    used = 0
    last = None
    for _ in range(steps):
        a = _batched_actions(pool(obs, rows, cols), thetas, per)
        obs, r, term, trunc, _ = envs.step(a)
        if last is not None:
            r = r - effort_weight * np.abs(a[:, 0] - last)
        last = a[:, 0]
        used += int(alive.sum())
        total += np.where(alive, r, 0.0)
        alive &= ~(term | trunc)
        if not alive.any():
            break
    return total.reshape(-1, per).mean(axis=1), used


def train_cem(
    config: CEMRecipe | None = None,
    log: Callable[[str], None] | None = None,
    stamp: dict[str, Any] | None = None,
) -> CEMResult:
    """Trains a linear pixel policy; returns it with the per-iteration history. ``stamp`` is added
    to the saved policy's metadata (e.g. the benchmark suite version it is meant for); ``config``
    defaults to :class:`~linefollow.learn.recipes.CEMRecipe`'s defaults."""
    log = log or (lambda s: print(s, file=sys.stderr))
    c = config or CEMRecipe()
    check_track_sets(c.tracks)
    rng = np.random.default_rng(c.seed)
    dim = c.rows * c.cols + 1
    mean = np.zeros(dim)
    std = np.full(dim, c.init_std)
    per = c.episodes_per_track
    n = c.population * per
    started = time.perf_counter()
    envs_list = [
        gym.make_vec(
            "LineFollow-v1",
            num_envs=n,
            autoreset_mode="disabled",
            track=t,
            width=c.width,
            height=c.height,
            max_steps=c.episode_steps,
            max_omega=c.max_omega,
            lateral_std_m=c.lateral_std_m,
            heading_std_rad=c.heading_std_rad,
            random_progress=True,
            reference_k=None,
            lateral_weight=c.lateral_weight,
        )
        for t in c.tracks
    ]
    history: list[dict[str, float]] = []
    env_steps = 0
    best_score = -np.inf
    try:
        for it in range(c.iterations):
            thetas = mean + std * rng.standard_normal((c.population, dim))
            thetas[0] = mean  # the current mean competes too (and is the one reported)
            score = np.zeros(c.population)
            for k, envs in enumerate(envs_list):
                base = 100_000 * it + 1000 * k
                seeds = [
                    base + j for _ in range(c.population) for j in range(per)
                ]  # same seeds for every candidate
                ret, used = _returns(
                    envs, thetas, per, seeds, c.episode_steps, c.rows, c.cols, c.effort_weight
                )
                score += ret / len(envs_list)
                env_steps += used
            order = np.argsort(score)[::-1]
            elite = thetas[order[: c.elite]]
            if score[order[0]] > best_score:
                best_score = float(score[order[0]])
            mean = elite.mean(axis=0)
            std = np.maximum(elite.std(axis=0), c.min_std)
            row = {
                "iteration": it,
                "best": float(score[order[0]]),
                "mean_of_elite": float(score[order[: c.elite]].mean()),
                "score_of_mean": float(score[0]),
            }
            history.append(row)
            log(
                f"cem {it + 1}/{c.iterations}: best {row['best']:.1f}, elite "
                f"{row['mean_of_elite']:.1f}, mean policy {row['score_of_mean']:.1f} (mean return "
                f"per episode of {c.episode_steps} steps; at most about 1 per step)"
            )
    finally:
        for envs in envs_list:
            envs.close()
    wall = time.perf_counter() - started
    # The policy is the final mean (the average of the last elite), not the best single draw.
    meta = {
        **(stamp or {}),
        "trainer": "cem",
        "config": asdict(c),
        "wall_s": wall,
        "env_steps": env_steps,
        "best_score": best_score,
        "history": history,
    }
    policy = LinearPixelPolicy.from_vector(mean, c.rows, c.cols, meta)
    return CEMResult(policy, history, wall, env_steps)


def __getattr__(name: str) -> Any:
    # the settings' former name, until the shims go (linefollow._deprecated.REMOVED_IN)
    if name == "CEMConfig":
        import warnings

        from .._deprecated import REMOVED_IN

        warnings.warn(
            f"linefollow.learn.cem.CEMConfig is now CEMRecipe; the old name goes in linefollow "
            f"{REMOVED_IN}",
            DeprecationWarning,
            stacklevel=2,
        )
        return CEMRecipe
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
