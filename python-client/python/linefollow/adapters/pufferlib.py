"""A native PufferLib environment: N robots of one server as one ``pufferlib.PufferEnv`` of N agents
(needs ``pip install linefollow[pufferlib]``, which brings ``pufferlib-core``; ``import linefollow``
never imports it).

    import pufferlib.vector
    from linefollow.adapters.pufferlib import LineFollowEnv
    vecenv = pufferlib.vector.make(LineFollowEnv, env_kwargs=dict(num_envs=64, width=80, height=60))
    # then pufferlib.pufferl.PuffeRL(train_config, vecenv, policy): evaluate() / train(), with
    # train_config = dict(PUFFERL_DEFAULTS, total_timesteps=..., data_dir=...)

Each step is one request to the server; the frames, rewards, terminals and truncations are written
in one batched copy each straight into PufferLib's buffers (``self.observations`` ``(N, H, W, 1)
uint8``, ``self.rewards``, ``self.terminals``, ``self.truncations``), which it allocates, or
which a ``buf`` from PufferLib's multiprocessing backend supplies. Resets are internal, as
PufferLib expects: an env whose episode ends is reset inside that same step, and its observation
is the new episode's first frame. ``step`` returns, in its info list, one dict per step in which
episodes ended: their mean ``episode_return``, ``episode_length``, ``mean_abs_error`` (m),
``laps`` and ``terminated`` (the share that left the line, the rest timed out).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import optional_dependency

with optional_dependency("pufferlib", "linefollow.adapters.pufferlib"):
    import pufferlib

from ._batch import Batch

__all__ = ["PUFFERL_DEFAULTS", "LineFollowEnv"]

#: PufferLib's train defaults (its ``config/default.ini``, which the core wheel does not ship), on
#: the CPU, with Adam (its default, Muon, needs heavyball): ``PuffeRL``'s config but
#: ``total_timesteps`` and ``data_dir``, which a run gives.
PUFFERL_DEFAULTS: dict[str, Any] = dict(
    seed=0,
    torch_deterministic=True,
    cpu_offload=False,
    device="cpu",
    optimizer="adam",
    precision="float32",
    learning_rate=3e-4,
    anneal_lr=True,
    gamma=0.99,
    gae_lambda=0.95,
    update_epochs=1,
    clip_coef=0.2,
    vf_coef=2.0,
    vf_clip_coef=0.2,
    max_grad_norm=1.5,
    ent_coef=0.001,
    adam_beta1=0.95,
    adam_beta2=0.999,
    adam_eps=1e-12,
    checkpoint_interval=200,
    batch_size="auto",
    bptt_horizon=32,
    minibatch_size=256,
    max_minibatch_size=32768,
    compile=False,
    compile_mode="default",
    compile_fullgraph=False,
    vtrace_rho_clip=1.0,
    vtrace_c_clip=1.0,
    prio_alpha=0.8,
    prio_beta0=0.2,
    use_rnn=False,
    env="LineFollow-v1",
)


class LineFollowEnv(pufferlib.PufferEnv):
    """N line-following robots in one server as a native PufferEnv (``num_agents = num_envs``).

    Arguments: ``num_envs``, ``buf`` (PufferLib's shared buffers, from its vector backends),
    ``seed`` (the default for ``reset``: env i gets ``seed + i``) and every keyword of
    :class:`linefollow.LineFollowVectorEnv` but ``autoreset_mode`` and ``copy``.
    """

    def __init__(
        self, num_envs: int = 1, buf: Any = None, seed: int | None = 0, **keywords: Any
    ) -> None:
        self._batch = Batch(num_envs, **keywords)
        self.single_observation_space = self._batch.single_observation_space
        self.single_action_space = self._batch.single_action_space
        self.num_agents = self._batch.num_envs
        self.config: dict[str, Any] = self._batch.config
        self.render_mode = None
        self._seed = seed
        try:
            super().__init__(buf)
        except BaseException:
            self._batch.close()
            raise
        self._returns = np.zeros(self.num_agents, dtype=np.float64)

    def reset(self, seed: int | None = None) -> tuple[np.ndarray, list[dict[str, Any]]]:
        reply = self._batch.reset(seed=self._seed if seed is None else seed)
        np.copyto(self.observations, reply.frames)
        self.rewards[:] = 0
        self.terminals[:] = False
        self.truncations[:] = False
        self._returns[:] = 0
        return self.observations, []

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        reply, final = self._batch.step(actions, self.rewards, self.terminals, self.truncations)
        np.copyto(self.observations, reply.frames)
        self._returns += self.rewards
        infos: list[dict[str, Any]] = []
        if final is not None:
            idx = np.flatnonzero(final)
            rec = reply.final_records[idx]
            infos.append(
                {
                    "episode_return": float(self._returns[idx].mean()),
                    "episode_length": float(rec["step"].mean()),
                    "mean_abs_error": float(rec["mean_abs_error"].mean()),
                    "laps": float(rec["laps"].mean()),
                    "terminated": float(rec["terminated"].mean()),
                }
            )
            self._returns[idx] = 0
        return self.observations, self.rewards, self.terminals, self.truncations, infos

    def close(self) -> None:
        self._batch.close()
