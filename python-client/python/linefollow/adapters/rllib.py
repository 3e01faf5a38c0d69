"""Ray RLlib (new API stack) on the native vector env: ``pip install "ray[rllib]" torch`` beside
linefollow (Ray pins gymnasium 1.2.2, which linefollow supports). The torch- and ray-free parts
(creator, seeds, scaling, conv filters) are in :mod:`linefollow.adapters._rllib_env`.

    from linefollow.adapters.rllib import ppo_config
    algo = ppo_config(num_env_runners=2, num_envs_per_env_runner=8).build_algo()
    algo.train()
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ..errors import optional_dependency

with optional_dependency("rllib", "linefollow.adapters.rllib"):
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig
    from ray.tune.registry import register_env

from ._rllib_env import ENV_NAME, VECTORIZE_MODE, make_env, model_config


def register() -> str:
    """Registers :func:`~linefollow.adapters._rllib_env.make_env` with Ray under
    :data:`ENV_NAME`."""
    register_env(ENV_NAME, make_env)
    return ENV_NAME


def ppo_config(
    num_env_runners: int = 2,
    num_envs_per_env_runner: int = 8,
    env_config: Mapping[str, Any] | None = None,
    seed: int = 0,
    rollout_fragment_length: int = 128,
    num_epochs: int = 4,
    minibatch_size: int = 256,
) -> PPOConfig:
    """RLlib PPO on the native vector env: one server per env runner, conv filters for its
    frames."""
    env_config = {
        "track": "random:seed=1000",
        "width": 80,
        "height": 60,
        "max_steps": 750,
        "random_progress": True,
        **dict(env_config or {}),
    }
    train_batch = max(1, num_env_runners) * num_envs_per_env_runner * rollout_fragment_length
    return (
        PPOConfig()
        .environment(register(), env_config=env_config)
        .env_runners(
            num_env_runners=num_env_runners,
            num_envs_per_env_runner=num_envs_per_env_runner,
            gym_env_vectorize_mode=VECTORIZE_MODE,
            rollout_fragment_length=rollout_fragment_length,
            num_cpus_per_env_runner=1,
        )
        .training(
            train_batch_size_per_learner=train_batch,
            minibatch_size=min(minibatch_size, train_batch),
            num_epochs=num_epochs,
            lr=3e-4,
            gamma=0.99,
        )
        .rl_module(
            model_config=DefaultModelConfig(
                **model_config(env_config["width"], env_config["height"])
            )
        )
        .debugging(seed=seed)
    )


def runner_nodes(algo: Any) -> dict[int, str]:
    """Remote env runner index → the Ray node it runs on."""
    import ray

    ids = algo.env_runner_group.foreach_env_runner(
        lambda r: (r.worker_index, ray.get_runtime_context().get_node_id()), local_env_runner=False
    )
    return dict(ids)
