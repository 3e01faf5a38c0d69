"""Tianshou 2: PPO on a DummyVectorEnv of gym.make envs, the procedural API of its documentation
(needs tianshou: scripts/test-rl.sh runs this, CI does not)."""

import gymnasium as gym
import linefollow  # noqa: F401  (registers LineFollow-v1)
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("tianshou")

from tianshou.algorithm import PPO  # noqa: E402
from tianshou.algorithm.modelfree.reinforce import ProbabilisticActorPolicy  # noqa: E402
from tianshou.algorithm.optim import AdamOptimizerFactory  # noqa: E402
from tianshou.data import Collector, VectorReplayBuffer  # noqa: E402
from tianshou.env import DummyVectorEnv  # noqa: E402
from tianshou.trainer import OnPolicyTrainerParams  # noqa: E402
from tianshou.utils.net.common import Net  # noqa: E402
from tianshou.utils.net.continuous import (  # noqa: E402
    ContinuousActorProbabilistic,
    ContinuousCritic,
)
from torch import nn  # noqa: E402
from torch.distributions import Independent, Normal  # noqa: E402

KW = dict(track="circle:radius=0.8", width=80, height=60, max_steps=200)


def test_ppo_on_a_dummy_vector_env_of_gym_make_envs_collects_and_updates():
    torch.manual_seed(0)
    env = gym.make("LineFollow-v1", **KW)
    train_envs = DummyVectorEnv([lambda: gym.make("LineFollow-v1", **KW) for _ in range(4)])
    train_envs.seed(0)
    shape = env.observation_space.shape
    actor = ContinuousActorProbabilistic(
        preprocess_net=Net(state_shape=shape, hidden_sizes=[64], activation=nn.Tanh),
        action_shape=env.action_space.shape,
        unbounded=True,
    )
    critic = ContinuousCritic(
        preprocess_net=Net(state_shape=shape, hidden_sizes=[64], activation=nn.Tanh)
    )

    def dist(loc_scale):
        loc, scale = loc_scale
        return Independent(Normal(loc, scale), 1)

    policy = ProbabilisticActorPolicy(
        actor=actor, dist_fn=dist, action_space=env.action_space, action_bound_method="clip"
    )
    algorithm = PPO(policy=policy, critic=critic, optim=AdamOptimizerFactory(lr=3e-4))
    collector = Collector(algorithm, train_envs, VectorReplayBuffer(4096, len(train_envs)))
    collector.reset()
    try:
        result = algorithm.run_training(
            OnPolicyTrainerParams(
                training_collector=collector,
                max_epochs=1,
                epoch_num_steps=2000,
                collection_step_num_env_steps=500,
                update_step_num_repetitions=2,
                batch_size=128,
                test_in_training=False,
            )
        )
    finally:
        train_envs.close()
        env.close()
    assert result.train_step >= 2000
    assert result.update_step >= 4
    assert result.train_episode >= 4, "episodes ended (max_steps=200) and were stored"
