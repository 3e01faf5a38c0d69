"""stable-baselines3: its documented first use (check_env, make_vec_env, PPO CnnPolicy) and the
one-server adapter (needs stable-baselines3: scripts/test-rl.sh runs this, CI does not)."""

import gymnasium as gym
import linefollow  # noqa: F401  (registers LineFollow-v1)
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from stable_baselines3 import PPO  # noqa: E402
from stable_baselines3.common.env_checker import check_env  # noqa: E402
from stable_baselines3.common.env_util import make_vec_env  # noqa: E402

KW = dict(track="circle:radius=0.8", width=80, height=60, max_steps=100)


def _learn(venv):
    model = PPO("CnnPolicy", venv, n_steps=128, batch_size=128, n_epochs=2, seed=0, device="cpu")
    before = [p.detach().clone() for p in model.policy.parameters()]
    model.learn(2048)
    assert model.num_timesteps >= 2048
    assert any(not (p == b).all() for p, b in zip(model.policy.parameters(), before, strict=True))
    ep = [e["r"] for e in model.ep_info_buffer]
    assert ep and np.isfinite(ep).all(), "episodes ended and were reported"


def test_check_env_then_ppo_cnn_policy_on_make_vec_env():
    env = gym.make("LineFollow-v1", **KW)
    check_env(env.unwrapped)
    env.close()
    venv = make_vec_env("LineFollow-v1", n_envs=4, env_kwargs=KW, seed=0)
    try:
        _learn(venv)
    finally:
        venv.close()


def test_ppo_cnn_policy_on_the_one_server_adapter():
    from linefollow.adapters.sb3 import LineFollowSB3VecEnv

    venv = LineFollowSB3VecEnv(num_envs=16, **KW)
    try:
        _learn(venv)
    finally:
        venv.close()
