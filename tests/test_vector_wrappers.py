"""gymnasium's vector wrappers on the native vector env, through episode ends (autoreset)."""

import gymnasium as gym
import numpy as np
import pytest
from conftest import SMALL
from gymnasium.wrappers import vector as vw

# Episodes end within a few dozen steps: a tight lateral bound and a hard turn.
FAST_END = dict(SMALL, max_lateral_m=0.03)
N = 3


def _drive(envs, steps, turn=1.0):
    """Steps with a constant hard turn; returns every step's outputs."""
    return [envs.step(np.full((N, 1), turn, dtype=np.float32)) for _ in range(steps)]


def test_episode_counter_is_episode_index_not_gymnasiums_reserved_key():
    envs = gym.make_vec("LineFollow-v1", num_envs=N, **SMALL)
    try:
        _, infos = envs.reset(seed=0)
        assert "episode" not in infos and infos["episode_index"].tolist() == [1] * N
    finally:
        envs.close()


def test_record_episode_statistics_reports_each_finished_episode():
    envs = vw.RecordEpisodeStatistics(gym.make_vec("LineFollow-v1", num_envs=N, **FAST_END))
    try:
        envs.reset(seed=0)
        ended, lengths, returns = np.zeros(N, bool), np.zeros(N, int), np.zeros(N)
        for _ in range(200):
            _, rew, term, trunc, infos = envs.step(np.full((N, 1), 1.0, dtype=np.float32))
            lengths += ~ended
            returns += np.where(ended, 0.0, rew)
            done = term | trunc
            if done.any():
                assert "episode" in infos and infos["_episode"].tolist() == done.tolist()
                for i in np.flatnonzero(done & ~ended):
                    assert infos["episode"]["l"][i] == lengths[i]
                    assert np.isclose(infos["episode"]["r"][i], returns[i])
                ended |= done
            if ended.all():
                break
        assert ended.all()
        assert len(envs.return_queue) == N and len(envs.length_queue) == N
    finally:
        envs.close()


def test_normalize_reward_scales_rewards_and_keeps_the_flags():
    raw = gym.make_vec("LineFollow-v1", num_envs=N, **FAST_END)
    envs = vw.NormalizeReward(raw, gamma=0.99)
    try:
        envs.reset(seed=0)
        out = _drive(envs, 60)
        scaled = np.array([o[1] for o in out])
        assert np.isfinite(scaled).all()
        assert any((o[2] | o[3]).any() for o in out)  # crossed at least one episode end
        assert envs.return_rms.count > 1 and envs.return_rms.var.item() > 0
    finally:
        envs.close()
    # the same rollout unwrapped: the wrapper only rescaled the rewards
    raw = gym.make_vec("LineFollow-v1", num_envs=N, **FAST_END)
    try:
        raw.reset(seed=0)
        plain = np.array([o[1] for o in _drive(raw, 60)])
    finally:
        raw.close()
    assert not np.allclose(plain, scaled)
    nonzero = plain != 0
    assert (np.sign(plain[nonzero]) == np.sign(scaled[nonzero])).all()


def test_normalize_observation_gives_float_observations_of_the_batch_shape():
    envs = vw.NormalizeObservation(gym.make_vec("LineFollow-v1", num_envs=N, **FAST_END))
    try:
        obs, _ = envs.reset(seed=0)
        for o in _drive(envs, 40):
            obs = o[0]
        assert obs.shape == (N, 60, 80, 1) and obs.dtype.kind == "f" and np.isfinite(obs).all()
        assert envs.obs_rms.count > N  # updated at every step
        assert abs(float(obs.mean())) < 5.0
    finally:
        envs.close()


# gymnasium before 1.4 drops the channel axis of single-channel frames in ResizeObservation (OpenCV
# returns (h, w) for (h, w, 1)), so the vector version fails on any (H, W, 1) env; 1.4 reshapes.
RESIZE_KEEPS_CHANNEL = tuple(int(x) for x in gym.__version__.split(".")[:2]) >= (1, 4)


def test_resize_observation_resizes_batched_frames():
    if not RESIZE_KEEPS_CHANNEL:
        # Not this env's fault: say so, and check the way around it that the README gives
        # (the server renders at the wanted size).
        envs = vw.ResizeObservation(gym.make_vec("LineFollow-v1", num_envs=N, **FAST_END), (30, 40))
        try:
            with pytest.raises(ValueError, match="dimensionality"):
                envs.reset(seed=0)
        finally:
            envs.close()
        envs = gym.make_vec("LineFollow-v1", num_envs=N, **dict(FAST_END, width=40, height=30))
        try:
            assert envs.reset(seed=0)[0].shape == (N, 30, 40, 1)
        finally:
            envs.close()
        return
    envs = vw.ResizeObservation(gym.make_vec("LineFollow-v1", num_envs=N, **FAST_END), (30, 40))
    try:
        assert envs.single_observation_space.shape[:2] == (30, 40)
        obs, _ = envs.reset(seed=0)
        assert obs.shape[:3] == (N, 30, 40) and obs.dtype == np.uint8
        assert envs.observation_space.contains(obs)
        ended = False
        for o in _drive(envs, 60):
            assert o[0].shape[:3] == (N, 30, 40)
            ended |= bool((o[2] | o[3]).any())
        assert ended
        assert obs.max() > 150 and obs.min() < 80  # the bright line on the dark ground survives
    finally:
        envs.close()
