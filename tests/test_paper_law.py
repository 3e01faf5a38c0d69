"""The paper's full system through the Python client: the pan as an action component and the
``paper`` reference law replayed with its speed and pan."""

import linefollow
import numpy as np
import pytest
from conftest import SMALL
from linefollow import LineFollowEnv, LineFollowVectorEnv


def test_control_pan_adds_an_action_component_that_turns_the_camera_at_its_rate_limit():
    env = LineFollowEnv(control_pan=True, **SMALL)
    plain = LineFollowEnv(**SMALL)
    try:
        assert env.action_space.shape == (2,) and plain.action_space.shape == (1,)
        obs, info = env.reset(seed=0)
        plain.reset(seed=0)
        assert info["pan"] == 0.0
        rate = np.radians(env.config["camera"]["pan"]["rate_deg_s"]) * env.config["dt"]
        obs, _, _, _, info = env.step(np.array([0.0, 1.0]))  # towards the left end of the range
        assert info["pan"] == pytest.approx(
            min(rate, np.radians(env.config["camera"]["pan"]["range_deg"]))
        )
        obs_plain, _, _, _, info_plain = plain.step(np.array([0.0]))
        assert info_plain["pan"] == 0.0
        assert not np.array_equal(obs, obs_plain), "the panned camera sees another picture"
        with pytest.raises(ValueError, match="shape"):
            env.step(np.array([0.0]))
    finally:
        env.close()
        plain.close()


def test_reference_replays_the_paper_laws_speed_and_pan_around_a_circle_no_fixed_camera_follows():
    env = LineFollowEnv(
        track="circle:radius=0.2", reference_law="paper", control_speed=True, control_pan=True
    )
    try:
        assert env.reference_law == "paper"
        policy = linefollow.policies.Reference(env)
        obs, info = env.reset(seed=0)
        errors, speeds, pans = [], [], []
        for _ in range(400):
            wanted_v = info["reference_v"]
            obs, reward, terminated, truncated, info = env.step(policy(obs, info))
            assert not terminated
            errors.append(abs(info["lateral_error"]))
            speeds.append((info["v"], wanted_v))
            pans.append(info["pan"])
        # the applied speed is the law's (to rounding through the [-1, 1] action range)
        assert all(v == pytest.approx(w, abs=1e-9) for v, w in speeds[1:])
        assert max(errors[100:]) < 0.01 and info["progress"] > 2 * np.pi * 0.2
        assert max(np.abs(pans)) > 0.5, "the camera turned towards the line"
    finally:
        env.close()


def test_the_vector_env_serves_the_paper_law_per_env():
    envs = LineFollowVectorEnv(
        num_envs=2, reference_law="paper", control_speed=True, control_pan=True, **SMALL
    )
    try:
        assert envs.single_action_space.shape == (3,)
        policy = linefollow.policies.Reference(envs)
        obs, infos = envs.reset(seed=[1, 2])
        for _ in range(20):
            obs, rewards, terms, truncs, infos = envs.step(policy(obs, infos))
        assert np.all(np.isfinite(infos["reference_v"])) and np.all(
            np.isfinite(infos["reference_pan"])
        )
    finally:
        envs.close()
