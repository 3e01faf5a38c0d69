"""The RLlib env creator and model config, without ray or torch (tested without them;
:mod:`linefollow.adapters.rllib` registers them with ray).

RLlib's new API stack, with ``gym_env_vectorize_mode="vector_entry_point"``, calls a registered
creator with ``env_config | {"num_envs": N}`` once per env runner and uses the vector env it
returns as is. :func:`make_env` returns the native vector env (ONE server per runner, its service
name unique: pid, counter and random suffix) with three adaptations RLlib needs:

- frames as float32 in [0, 1]: RLlib's torch CNN does not cast uint8 (the runner crashes and
  ``train()`` silently returns 0 env steps); the cast is also the copy RLlib needs, since its
  episode buffer keeps references to the arrays it is given (zero-copy views into the server's
  shared memory would be overwritten by the next step);
- seeds: RLlib resets with one int, ``config.seed + worker_index``; env i of that runner gets
  ``(seed)·num_envs + i``, so no two envs of any two runners share a seed (the plain vector env's
  ``seed + i`` would give runner 1's env 0 the seed of runner 0's env 1);
- ``close()`` stops the server with its runner (and the server also stops by itself when the
  runner's process dies: it watches the client's pid).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorObservationWrapper

#: The name the creator is registered under (``config.environment(ENV_NAME, env_config=...)``).
ENV_NAME = "linefollow"
#: RLlib's name of the vectorize mode that uses :func:`make_env`'s vector env as is.
VECTORIZE_MODE = "vector_entry_point"


class ScaledFrames(VectorObservationWrapper):
    """uint8 frames → new float32 arrays in [0, 1] (the copy RLlib's buffers need)."""

    def __init__(self, env: gym.vector.VectorEnv) -> None:
        super().__init__(env)
        shape = env.single_observation_space.shape
        self.single_observation_space = spaces.Box(0.0, 1.0, shape, np.float32)
        self.observation_space = gym.vector.utils.batch_space(
            self.single_observation_space, env.num_envs
        )

    def observations(self, observations: np.ndarray) -> np.ndarray:
        return np.asarray(observations, dtype=np.float32) * np.float32(1.0 / 255.0)


class RunnerSeeds(gym.vector.VectorWrapper):
    """``reset(seed=s)`` (one int, RLlib's ``config.seed + worker_index``): env i gets
    ``s·N + i``."""

    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ):
        # gymnasium's vector envs take one seed per env; VectorEnv.reset's annotation says int
        seeds: Any = runner_seeds(seed, self.num_envs)
        return self.env.reset(seed=seeds, options=options)


def runner_seeds(
    seed: int | Sequence[int | None] | None, num_envs: int
) -> list[int] | Sequence[int | None] | None:
    """One int → ``[seed·num_envs + i]``; a list or None passes through."""
    if seed is None or not isinstance(seed, (int, np.integer)):
        return seed
    if seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed}")
    return [int(seed) * num_envs + i for i in range(num_envs)]


def make_env(env_config: Mapping[str, Any]) -> gym.vector.VectorEnv:
    """RLlib's env creator: ``env_config`` holds ``num_envs`` (RLlib adds it) and any environment
    keyword (``track``, ``width``, ``height``, ...; 80×60 unless given)."""
    options = dict(env_config)
    num_envs = int(options.pop("num_envs", 1))
    options.setdefault("width", 80)
    options.setdefault("height", 60)
    options.setdefault("threads", 1)  # a runner per core: one stepping thread per server
    venv = gym.make_vec(
        "LineFollow-v1", num_envs=num_envs, autoreset_mode=AutoresetMode.NEXT_STEP, **options
    )
    return ScaledFrames(RunnerSeeds(venv))


def conv_filters(width: int, height: int) -> list[list[Any]]:
    """RLlib ``conv_filters`` (``[channels, [kh, kw], stride]``) that take a ``width × height``
    frame
    to a few cells: RLlib has no default CNN for the env's resolutions (only 42², 64², 84², 10²)."""
    if width < 16 or height < 16:
        raise ValueError(
            f"frames of {width}×{height} are too small for the CNN: width and height must be >= 16"
        )
    filters: list[list[Any]] = [[16, [8, 8], 4], [32, [4, 4], 2]]
    w, h = (
        -(-width // 8),
        -(-height // 8),
    )  # RLlib's new-stack CNN pads "same": sides shrink by the strides
    while max(w, h) > 6:
        filters.append([64, [3, 3], 2])
        w, h = -(-w // 2), -(-h // 2)
    filters.append([64, [3, 3], 1])
    return filters


def model_config(width: int = 80, height: int = 60) -> dict[str, Any]:
    """Keywords of RLlib's ``DefaultModelConfig`` for the env's frames."""
    return {
        "conv_filters": conv_filters(width, height),
        "conv_activation": "relu",
        "head_fcnet_hiddens": [256],
        "vf_share_layers": False,
    }
