"""The torch-free half of the stable-baselines3 adapter: SB3's step semantics on the native vector
env.

SB3's ``VecEnv`` resets an environment inside the step that ended its episode and returns the
new episode's first observation, with the last one in ``infos[i]["terminal_observation"]``;
``dones = terminated | truncated``, and ``infos[i]["TimeLimit.truncated"]`` says a time limit
(not a failure) ended it. :class:`SB3Steps` produces exactly that from a
:class:`~linefollow.LineFollowVectorEnv` in ``SAME_STEP`` autoreset mode (the server resets in
the same step and ships the final frame and record). :mod:`linefollow.adapters.sb3` wraps it in
SB3's ``VecEnv`` class; this module imports neither SB3 nor torch, so it is tested without them.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode

from .._session import record_infos
from ..vector import LineFollowVectorEnv


class SB3Steps:
    """SB3-style ``reset()`` / ``step(actions)`` over one native vector env.

    ``step`` returns ``(obs, rewards float32 (N,), dones bool (N,), infos list of N dicts)``;
    each dict has the single env's info keys; that of an env whose episode just ended describes
    the step that ended it (not the reset after it) and carries ``terminal_observation`` (its last
    frame),
    ``TimeLimit.truncated`` and ``episode`` = ``{"r": return, "l": length}`` (what SB3's
    ``Monitor`` would report).
    """

    def __init__(self, num_envs: int = 8, **env_kwargs: Any) -> None:
        env_kwargs.setdefault("width", 80)
        env_kwargs.setdefault("height", 60)
        self.venv: LineFollowVectorEnv = gym.make_vec(  # type: ignore[assignment]
            "LineFollow-v1", num_envs=num_envs, autoreset_mode=AutoresetMode.SAME_STEP, **env_kwargs
        )
        self.num_envs = self.venv.num_envs
        self.observation_space = self.venv.single_observation_space
        self.action_space = self.venv.single_action_space
        self._seeds: list[int | None] = [None] * self.num_envs
        self._ret = np.zeros(self.num_envs)
        self._len = np.zeros(self.num_envs, dtype=np.int64)

    def seed(self, seed: int | None) -> list[int | None]:
        """Seeds for the next ``reset`` (env i gets ``seed + i``), as SB3's ``VecEnv.seed``."""
        self._seeds = [None if seed is None else int(seed) + i for i in range(self.num_envs)]
        return list(self._seeds)

    def reset(self) -> np.ndarray:
        obs, _ = self.venv.reset(seed=self._seeds)
        self._seeds = [None] * self.num_envs
        self._ret[:] = 0
        self._len[:] = 0
        return obs

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        self.send(actions)
        return self.wait()

    def send(self, actions: np.ndarray) -> None:
        """:meth:`step`'s first half: the actions go out and the server steps while the caller
        goes on (e.g. sends to other servers); :meth:`wait` returns what :meth:`step` would."""
        self.venv.send_step(np.asarray(actions, dtype=np.float32).reshape(self.num_envs, -1))

    def wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        obs, rewards, term, trunc, reply, final = self.venv.wait_step()
        dones = term | trunc
        self._ret += rewards
        self._len += 1
        # One dict per env straight from the records (the vector env's info arrays are not built).
        infos = record_infos(reply.records)
        if final is not None:
            # SB3 wants the info of the step that ended the episode, not of the reset after it.
            last = record_infos(reply.final_records)
            for i in np.flatnonzero(final):
                infos[i] = last[i]
                infos[i]["terminal_observation"] = np.array(reply.final_frames[i])
        for i in np.flatnonzero(dones):
            infos[i]["TimeLimit.truncated"] = bool(trunc[i] and not term[i])
            infos[i]["episode"] = {"r": float(self._ret[i]), "l": int(self._len[i])}
            self._ret[i] = 0
            self._len[i] = 0
        return obs, rewards.astype(np.float32), dones, infos

    def close(self) -> None:
        self.venv.close()
