"""skrl 2: PPO on the native vector env through skrl's own wrapper, with the trainer's default
settings (it renders through ``env.call("render")`` unless ``headless``) (needs skrl:
scripts/test-rl.sh runs this, CI does not)."""

import gymnasium as gym
import linefollow  # noqa: F401  (registers LineFollow-v1)
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("skrl")

from skrl.agents.torch.ppo import PPO, PPO_CFG  # noqa: E402
from skrl.envs.wrappers.torch import wrap_env  # noqa: E402
from skrl.memories.torch import RandomMemory  # noqa: E402
from skrl.models.torch import DeterministicMixin, GaussianMixin, Model  # noqa: E402
from skrl.trainers.torch import SequentialTrainer  # noqa: E402
from torch import nn  # noqa: E402

KW = dict(track="circle:radius=0.8", width=80, height=60, max_steps=100)


class Policy(GaussianMixin, Model):
    def __init__(self, observation_space, action_space, device):
        Model.__init__(
            self, observation_space=observation_space, action_space=action_space, device=device
        )
        GaussianMixin.__init__(self, clip_actions=True)
        self.net = nn.Sequential(
            nn.Linear(self.num_observations, 64), nn.Tanh(), nn.Linear(64, self.num_actions)
        )
        self.log_std = nn.Parameter(torch.zeros(self.num_actions))

    def compute(self, inputs, role=""):
        return self.net(inputs["observations"] / 255.0), {"log_std": self.log_std}


class Value(DeterministicMixin, Model):
    def __init__(self, observation_space, action_space, device):
        Model.__init__(
            self, observation_space=observation_space, action_space=action_space, device=device
        )
        DeterministicMixin.__init__(self)
        self.net = nn.Sequential(nn.Linear(self.num_observations, 64), nn.Tanh(), nn.Linear(64, 1))

    def compute(self, inputs, role=""):
        return self.net(inputs["observations"] / 255.0), {}


def test_ppo_with_the_default_sequential_trainer_on_the_native_vector_env():
    torch.manual_seed(0)
    env = wrap_env(gym.make_vec("LineFollow-v1", num_envs=8, autoreset_mode="same_step", **KW))
    assert env.num_envs == 8
    models = {
        "policy": Policy(env.observation_space, env.action_space, env.device),
        "value": Value(env.observation_space, env.action_space, env.device),
    }
    before = [p.detach().clone() for p in models["policy"].parameters()]
    agent = PPO(
        models=models,
        memory=RandomMemory(memory_size=64, num_envs=env.num_envs, device=env.device),
        observation_space=env.observation_space,
        action_space=env.action_space,
        device=env.device,
        cfg=PPO_CFG(rollouts=64, learning_epochs=2, mini_batches=4),
    )
    # the trainer's defaults but the length: 256 steps of 8 envs, 2,048 env-steps, 4 updates;
    # its default (headless False) calls render() every step, which without a render mode
    # returns None with gymnasium's warning, as gymnasium's own envs do
    with pytest.warns(UserWarning, match=r"render\(\) called without render_mode"):
        SequentialTrainer(env=env, agents=agent, cfg={"timesteps": 256}).train()
    after = list(models["policy"].parameters())
    assert all(torch.isfinite(p).all() for p in after)
    assert any(not torch.equal(a, b) for a, b in zip(after, before, strict=True)), (
        "PPO updated the policy"
    )
