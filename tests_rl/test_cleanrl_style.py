"""The CleanRL pattern (ppo_continuous_action.py): a gymnasium vector env with
RecordEpisodeStatistics, a hand-written PPO loop in plain torch reading ``infos["episode"]``
(needs torch: scripts/test-rl.sh runs this, CI does not)."""

import gymnasium as gym
import linefollow  # noqa: F401  (registers LineFollow-v1)
import numpy as np
import pytest

torch = pytest.importorskip("torch")
from torch import nn  # noqa: E402
from torch.distributions import Normal  # noqa: E402

KW = dict(track="circle:radius=0.8", width=80, height=60, max_steps=100)


class Agent(nn.Module):
    def __init__(self, obs_dim, act_dim):
        super().__init__()
        self.critic = nn.Sequential(nn.Linear(obs_dim, 64), nn.Tanh(), nn.Linear(64, 1))
        self.actor_mean = nn.Sequential(nn.Linear(obs_dim, 64), nn.Tanh(), nn.Linear(64, act_dim))
        self.actor_logstd = nn.Parameter(torch.zeros(1, act_dim))

    def get_value(self, x):
        return self.critic(x)

    def get_action_and_value(self, x, action=None):
        mean = self.actor_mean(x)
        probs = Normal(mean, self.actor_logstd.expand_as(mean).exp())
        if action is None:
            action = probs.sample()
        return action, probs.log_prob(action).sum(1), probs.entropy().sum(1), self.critic(x)


def ppo(envs, total=2048, steps=64, epochs=2, minibatches=4, gamma=0.99, lam=0.95):
    """CleanRL's loop, cut to its bones; returns (updates, episodes seen)."""
    n = envs.num_envs
    obs_dim = int(np.prod(envs.single_observation_space.shape))
    act_dim = int(np.prod(envs.single_action_space.shape))
    agent = Agent(obs_dim, act_dim)
    optim = torch.optim.Adam(agent.parameters(), lr=3e-4, eps=1e-5)
    obs_b = torch.zeros((steps, n, obs_dim))
    act_b = torch.zeros((steps, n, act_dim))
    logp_b, rew_b, done_b, val_b = (torch.zeros((steps, n)) for _ in range(4))

    def to_x(o):
        return torch.as_tensor(o, dtype=torch.float32).reshape(n, -1) / 255.0

    o, _ = envs.reset(seed=0)
    next_obs, next_done = to_x(o), torch.zeros(n)
    updates = episodes = 0
    for _ in range(total // (steps * n)):
        for t in range(steps):
            obs_b[t], done_b[t] = next_obs, next_done
            with torch.no_grad():
                action, logp, _, value = agent.get_action_and_value(next_obs)
            val_b[t], act_b[t], logp_b[t] = value.flatten(), action, logp
            o, r, term, trunc, infos = envs.step(action.numpy().clip(-1, 1))
            rew_b[t] = torch.as_tensor(r, dtype=torch.float32)
            next_obs, next_done = to_x(o), torch.as_tensor(term | trunc, dtype=torch.float32)
            if "episode" in infos:
                episodes += int(infos["_episode"].sum())
                assert np.isfinite(infos["episode"]["r"][infos["_episode"]]).all()
        with torch.no_grad():
            next_value = agent.get_value(next_obs).flatten()
            adv = torch.zeros_like(rew_b)
            last = 0
            for t in reversed(range(steps)):
                nonterm = 1.0 - (next_done if t == steps - 1 else done_b[t + 1])
                nv = next_value if t == steps - 1 else val_b[t + 1]
                delta = rew_b[t] + gamma * nv * nonterm - val_b[t]
                adv[t] = last = delta + gamma * lam * nonterm * last
            ret = adv + val_b
        b_obs, b_act = obs_b.reshape(-1, obs_dim), act_b.reshape(-1, act_dim)
        b_logp, b_adv, b_ret = logp_b.reshape(-1), adv.reshape(-1), ret.reshape(-1)
        idx = np.arange(steps * n)
        for _ in range(epochs):
            np.random.shuffle(idx)
            for mb in np.array_split(idx, minibatches):
                _, newlogp, entropy, newv = agent.get_action_and_value(b_obs[mb], b_act[mb])
                ratio = (newlogp - b_logp[mb]).exp()
                a = (b_adv[mb] - b_adv[mb].mean()) / (b_adv[mb].std() + 1e-8)
                pg = torch.max(-a * ratio, -a * ratio.clamp(0.8, 1.2)).mean()
                loss = pg + 0.5 * ((newv.flatten() - b_ret[mb]) ** 2).mean() - 0.0 * entropy.mean()
                optim.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(agent.parameters(), 0.5)
                optim.step()
                assert torch.isfinite(loss)
                updates += 1
    return updates, episodes


def test_ppo_on_make_vec_with_vector_record_episode_statistics():
    torch.manual_seed(0)
    envs = gym.wrappers.vector.RecordEpisodeStatistics(
        gym.make_vec("LineFollow-v1", num_envs=8, **KW)
    )
    try:
        updates, episodes = ppo(envs)
    finally:
        envs.close()
    assert updates == 4 * 2 * 4 and episodes >= 8  # iterations × epochs × minibatches


def test_ppo_on_sync_vector_env_of_single_envs_with_record_episode_statistics():
    torch.manual_seed(0)

    def make_env():
        return gym.wrappers.RecordEpisodeStatistics(gym.make("LineFollow-v1", **KW))

    envs = gym.vector.SyncVectorEnv([make_env for _ in range(4)])
    try:
        updates, episodes = ppo(envs)
    finally:
        envs.close()
    assert updates == 8 * 2 * 4 and episodes >= 4
