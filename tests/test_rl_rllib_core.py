"""The RLlib env creator without ray or torch: what RLlib's new stack needs from it."""

import gymnasium as gym
import numpy as np
import pytest
from linefollow._server import process_alive
from linefollow.adapters._rllib_env import (
    ENV_NAME,
    VECTORIZE_MODE,
    conv_filters,
    make_env,
    model_config,
    runner_seeds,
)

SMALL = dict(track="circle:radius=0.8", width=80, height=60)


def test_the_creator_takes_rllibs_env_config_and_gives_float_frames_in_0_1():
    env = make_env({"num_envs": 3, **SMALL})  # RLlib calls it with env_config | {"num_envs": N}
    try:
        assert (
            env.num_envs == 3
            and env.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP
        )
        assert env.single_observation_space == gym.spaces.Box(0.0, 1.0, (60, 80, 1), np.float32)
        obs, _ = env.reset(seed=1)
        assert (
            obs.dtype == np.float32
            and obs.shape == (3, 60, 80, 1)
            and 0.0 <= obs.min()
            and obs.max() <= 1.0
            and obs.max() > 0.5
        )
        assert env.observation_space.contains(obs)
    finally:
        env.close()


def test_observations_are_fresh_arrays_that_later_steps_do_not_overwrite():
    env = make_env({"num_envs": 2, **SMALL})
    try:
        obs, _ = env.reset(seed=0)
        kept = obs.copy()
        for _ in range(5):
            nxt, *_ = env.step(np.full((2, 1), 0.8, np.float32))
            assert not np.shares_memory(obs, nxt)
        assert np.array_equal(obs, kept), "a kept observation changed under RLlib's feet"
    finally:
        env.close()


def test_runner_seeds_never_collide_across_runners():
    n = 8
    seeds = [runner_seeds(base + worker, n) for base in (0, 7) for worker in (1, 2, 3)]
    flat = [s for ss in seeds[:3] for s in ss]
    assert len(set(flat)) == len(flat)
    assert runner_seeds(None, n) is None and runner_seeds([1, None], 2) == [1, None]
    with pytest.raises(ValueError, match="seed"):
        runner_seeds(-1, n)


def test_a_runner_seed_gives_the_frames_of_the_plain_env_with_the_derived_seeds():
    env = make_env({"num_envs": 2, **SMALL, "lateral_std_m": 0.03})
    plain = gym.make_vec("LineFollow-v1", num_envs=2, **SMALL, lateral_std_m=0.03)
    try:
        obs, _ = env.reset(seed=5)  # runner seed 5 → env seeds 10, 11
        ref, _ = plain.reset(seed=[10, 11])
        assert np.array_equal(np.rint(obs * 255.0).astype(np.uint8), ref)
        assert not np.array_equal(obs[0], obs[1])
    finally:
        env.close()
        plain.close()


def test_closing_the_creators_env_stops_its_server():
    env = make_env({"num_envs": 1, **SMALL})
    proc = env.unwrapped._conn.proc
    assert process_alive(proc.pid)
    env.close()
    proc.wait(timeout=10)
    assert not process_alive(proc.pid)
    env.close()  # twice is fine


@pytest.mark.parametrize("w,h", [(80, 60), (160, 120), (320, 240), (16, 16)])
def test_conv_filters_bring_every_resolution_down_to_a_few_cells(w, h):
    filters = conv_filters(w, h)
    for ch, (kh, kw), stride in filters:
        assert ch > 0 and kh == kw and stride >= 1
        w, h = -(-w // stride), -(-h // stride)  # "same" padding
    assert max(w, h) <= 6
    assert model_config()["conv_filters"] == conv_filters(80, 60)


def test_conv_filters_refuse_frames_too_small_naming_the_sizes():
    with pytest.raises(ValueError, match="width and height must be >= 16"):
        conv_filters(8, 60)


def test_names_rllib_uses():
    assert VECTORIZE_MODE == gym.VectorizeMode.VECTOR_ENTRY_POINT.value and ENV_NAME == "linefollow"
