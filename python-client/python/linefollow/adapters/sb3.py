"""A stable-baselines3 ``VecEnv`` over the native vector env (needs ``pip install
linefollow[sb3]``).

This module imports stable-baselines3 (and so torch) when it is imported; ``import linefollow``
never imports it. The step semantics live in :mod:`linefollow.adapters._sb3_steps` (tested
without SB3).
Written against SB3 2.x's documented ``VecEnv`` API; not run in this repository's CI.

    from linefollow.adapters.sb3 import LineFollowSB3VecEnv
    venv = LineFollowSB3VecEnv(num_envs=16, track="paper")      # 80×60 frames by default
    model = stable_baselines3.PPO("CnnPolicy", venv).learn(100_000)
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from ..errors import optional_dependency

with optional_dependency("sb3", "linefollow.adapters.sb3"):
    from stable_baselines3.common.vec_env.base_vec_env import (
        VecEnv,
        VecEnvIndices,
        VecEnvObs,
        VecEnvStepReturn,
    )

from ._sb3_steps import SB3Steps


class LineFollowSB3VecEnv(VecEnv):
    """N robots in ONE server, seen by SB3 as a ``VecEnv`` (same-step autoreset,
    ``terminal_observation`` and ``TimeLimit.truncated`` in the infos)."""

    def __init__(self, num_envs: int = 8, **env_kwargs: Any) -> None:
        self._steps = SB3Steps(num_envs, **env_kwargs)
        self._actions: np.ndarray | None = None
        super().__init__(
            self._steps.num_envs, self._steps.observation_space, self._steps.action_space
        )

    # -- the VecEnv API ------------------------------------------------------------------------
    def reset(self) -> VecEnvObs:
        seeds = [s for s in self._seeds]
        if any(s is not None for s in seeds):
            self._steps._seeds = seeds
        obs = self._steps.reset()
        self._reset_seeds()
        self._reset_options()
        self.reset_infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self) -> VecEnvStepReturn:
        if self._actions is None:
            raise RuntimeError("step_wait() without step_async()")
        out = self._steps.step(self._actions)
        self._actions = None
        return out

    def close(self) -> None:
        self._steps.close()

    def _indices(self, indices: VecEnvIndices) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        if isinstance(indices, int):
            return [indices]
        return list(indices)

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        # one server holds every env: attributes are shared (render_mode, config, ...)
        value = getattr(self._steps.venv, attr_name)
        return [value for _ in self._indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        raise AttributeError(
            f"cannot set {attr_name!r}: the environments' configuration is fixed when the server "
            "starts"
        )

    def env_method(
        self,
        method_name: str,
        *method_args: Any,
        indices: VecEnvIndices = None,
        **method_kwargs: Any,
    ) -> list[Any]:
        raise NotImplementedError(
            f"env_method({method_name!r}): the environments live in one server; there are no "
            "per-env objects"
        )

    def env_is_wrapped(
        self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None
    ) -> list[bool]:
        return [False for _ in self._indices(indices)]
