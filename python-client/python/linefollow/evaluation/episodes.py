"""Running a policy on many seeds at once through the native vector env (one server for a list of
tracks).

Every contender runs this way: learned policies and callables act on the frames, the paper's
laws replay the server's per-frame reference (``reference_law``)."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from .metrics import FINAL_FIELDS, Trace

#: A batched policy: (observations (N, H, W, 1) uint8, infos dict of arrays) → actions (N, dim) in
#: [-1, 1].
BatchPolicy = Callable[[np.ndarray, dict[str, Any]], np.ndarray]
#: Something that makes a :data:`BatchPolicy` for an open vector env (it may read ``envs.config``).
Binder = Callable[[Any], BatchPolicy]

_FIELDS = ("time", "x", "y", "lateral_error", "progress", "omega", "v")


@dataclass(frozen=True)
class TrackInfo:
    """What the server says about a track and about the row the built-in laws look at."""

    track: str
    length_m: float
    closed: bool
    horizon_m: float
    kz_gain: float


def run_episodes(
    bind: Binder,
    env_options: Mapping[str, Any],
    seeds: Sequence[int],
    max_steps: int | Sequence[int],
    max_omega: float = 2.0,
    on_step: Callable[[int], None] | None = None,
    wrap: Callable[[Any], Any] | None = None,
) -> tuple[list[Trace], dict[str, Any]]:
    """One episode per seed, all in one vector env; returns the traces and the env's effective
    config. ``env_options["track"]`` may be a list (env i runs entry i), and ``max_steps`` one
    limit per env.

    Autoreset is disabled: each env runs until it terminates or reaches its ``max_steps`` (the
    server's limit is the largest), then its later steps are ignored; the batch stops when every
    env is done. An env's trace is the same as in a batch of its own: the envs do not interact.
    ``wrap(envs)`` gives a vector wrapper to step through instead (a recorder); the policy is
    bound to the env itself.
    """
    n = len(seeds)
    limits = np.broadcast_to(np.asarray(max_steps, dtype=np.int64), (n,)).copy()
    if (limits < 1).any():
        raise ValueError(f"max_steps must be at least 1 for every env, got {limits.min()}")
    longest = int(limits.max())
    envs: Any = gym.make_vec(  # a LineFollowVectorEnv: per-env seeds, .config
        "LineFollow-v1",
        num_envs=n,
        autoreset_mode="disabled",
        max_omega=max_omega,
        **{**env_options, "max_steps": longest},
    )
    stepper = envs
    try:
        policy = bind(envs)
        stepper = envs if wrap is None else wrap(envs)
        obs, info = stepper.reset(seed=[int(s) for s in seeds])
        cols: dict[str, list[np.ndarray]] = {
            k: [np.asarray(info[k], dtype=np.float64)] for k in _FIELDS
        }
        done = np.zeros(n, dtype=bool)
        end = limits.copy()
        terminated = np.zeros(n, dtype=bool)
        final: list[dict[str, float]] = [
            {k: float(info[k][i]) for k in FINAL_FIELDS} for i in range(n)
        ]
        step = 0
        while not done.all() and step < longest:
            actions = np.asarray(policy(obs, info))
            obs, _, term, trunc, info = stepper.step(actions)
            step += 1
            for k in _FIELDS:
                cols[k].append(np.asarray(info[k], dtype=np.float64))
            for j in np.flatnonzero(~done):
                final[j] = {k: float(info[k][j]) for k in FINAL_FIELDS}
            new = (term | trunc | (step >= limits)) & ~done
            end[new] = step
            terminated[new & term] = True
            done |= new
            if on_step is not None:
                on_step(int((~done).sum()) + int(new.sum()))
        config = dict(envs.config)
    finally:
        stepper.close()  # a wrapper closes the env too
        envs.close()
    arr = {k: np.stack(v) for k, v in cols.items()}
    traces = []
    for i in range(n):
        T = int(end[i])
        traces.append(
            Trace(
                t=arr["time"][: T + 1, i],
                x=arr["x"][: T + 1, i],
                y=arr["y"][: T + 1, i],
                lateral_error=arr["lateral_error"][: T + 1, i],
                progress=arr["progress"][: T + 1, i],
                # the record after step k carries the command applied in step k
                omega=arr["omega"][1 : T + 1, i],
                v=arr["v"][1 : T + 1, i],
                terminated=bool(terminated[i]),
                final=final[i],
            )
        )
    return traces, config


def _handshake(env_options: Mapping[str, Any], read: Callable[[Any], Any]) -> Any:
    envs = gym.make_vec("LineFollow-v1", num_envs=1, **env_options)
    try:
        return read(envs)
    finally:
        envs.close()


def track_info(env_options: Mapping[str, Any]) -> TrackInfo:
    """Length and closedness of the options' track, the effective horizon H of the reference row and
    the default k·Z gain 4·V0/H², all as the server computes them (from its handshake)."""

    def read(envs: Any) -> TrackInfo:
        ref = envs.reference
        return TrackInfo(
            str(envs.config["track"]),
            envs.track_length_m,
            bool(envs.track_closed),
            float(ref["horizon_m"]),
            float(ref["k"]),
        )

    return _handshake({**env_options, "reference_law": "kz"}, read)


def track_centre_line(env_options: Mapping[str, Any]) -> np.ndarray:
    """The track's centre line (``(M, 2)`` points) as the server's track model gives it."""
    return _handshake(env_options, lambda envs: envs.track_centre_line)
