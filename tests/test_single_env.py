import gymnasium as gym
import linefollow
import numpy as np
import pytest
from conftest import SMALL, make_env
from gymnasium.utils.env_checker import check_env
from linefollow import LineFollowEnv


@pytest.mark.parametrize("env_id", ["LineFollow-v1", "LineFollow-v0"])
def test_check_env_passes(env_id):
    env = make_env(env_id, **SMALL)
    try:
        check_env(env.unwrapped, skip_render_check=False)
    finally:
        env.close()


def test_spaces_metadata_and_step():
    env = LineFollowEnv(render_mode="rgb_array", dt=0.05, **SMALL)
    try:
        assert env.observation_space == gym.spaces.Box(0, 255, (60, 80, 1), np.uint8)
        assert env.action_space.shape == (1,)
        assert env.metadata["render_fps"] == pytest.approx(20.0)
        obs, info = env.reset(seed=3)
        assert obs.shape == (60, 80, 1) and obs.dtype == np.uint8 and obs.flags.owndata
        assert info["step"] == 0 and info["line_visible"]
        obs2, reward, terminated, truncated, info = env.step(np.array([0.0], np.float32))
        assert isinstance(reward, float) and not terminated and not truncated and info["step"] == 1
        assert not np.shares_memory(obs, obs2)
        frame = env.render()  # the server's picture at the default render_width (640)
        assert frame.dtype == np.uint8 and frame.shape == (320, 640, 3)
    finally:
        env.close()
        env.close()  # twice is fine


def test_truncation_at_max_steps_is_not_termination():
    env = LineFollowEnv(max_steps=5, **SMALL)
    try:
        env.reset(seed=0)
        flags = [env.step(np.zeros(1))[2:4] for _ in range(5)]
        assert flags[-1] == (False, True) and all(f == (False, False) for f in flags[:-1])
    finally:
        env.close()


def test_control_speed_and_clipping():
    env = LineFollowEnv(control_speed=True, max_omega=1.5, max_speed=0.3, **SMALL)
    try:
        assert env.action_space.shape == (2,)
        env.reset(seed=0)
        *_, info = env.step(np.array([7.0, 1.0]))  # clipped to [1, 1]
        assert info["omega"] == pytest.approx(1.5) and info["v"] == pytest.approx(0.3)
        *_, info = env.step(np.array([-1.0, -1.0]))
        assert info["omega"] == pytest.approx(-1.5) and info["v"] == pytest.approx(0.0)
    finally:
        env.close()


def test_kz_reference_policy_follows_the_circle():
    env = LineFollowEnv(**SMALL)
    try:
        policy = linefollow.policies.KZ(env)
        obs, info = env.reset(seed=0)
        errors = []
        for _ in range(300):
            obs, reward, terminated, truncated, info = env.step(policy(obs, info))
            assert not terminated
            errors.append(abs(info["lateral_error"]))
        assert max(errors[100:]) < 0.05
        # a different gain is the same law rescaled: same Z, k/reference_k times the ω
        half = linefollow.policies.KZ(env, k=env.reference_k / 2)
        assert half.omega(info) == pytest.approx(0.5 * info["reference_omega"])
    finally:
        env.close()


def test_section6_reference_replays_the_served_law_and_the_info_carries_the_episode_figures():
    env = LineFollowEnv(reference_law="section6", **SMALL)
    try:
        assert env.reference_law == "section6" and env.reference_k is None
        with pytest.raises(ValueError, match="section6"):
            linefollow.policies.KZ(env)  # k·Z rescaling makes no sense for another law
        policy = linefollow.policies.Reference(env)
        obs, info = env.reset(seed=0)
        errors, omegas = [abs(info["lateral_error"])], []
        for _ in range(300):
            obs, reward, terminated, truncated, info = env.step(policy(obs, info))
            assert not terminated
            errors.append(abs(info["lateral_error"]))
            omegas.append(info["omega"])
        # the applied ω is the law's exactly (float64 actions), and it steers
        assert omegas[-1] != 0.0 and max(errors[100:]) < 0.05
        # the server's running figures of this episode, checked against the trajectory
        assert info["mean_abs_error"] == pytest.approx(np.mean(errors), rel=1e-12)
        assert info["rms_error"] == pytest.approx(np.sqrt(np.mean(np.square(errors))), rel=1e-12)
        assert info["max_abs_error"] == max(errors)
        assert info["effort"] == pytest.approx(np.mean(np.abs(np.diff(omegas))), rel=1e-12)
        assert info["mean_speed"] == pytest.approx(env.config["v0"]) and info["laps"] > 0
    finally:
        env.close()


def test_bad_reference_law_is_refused_naming_the_field_and_the_choices():
    with pytest.raises(
        ValueError, match=r"invalid `reference_law`: 'pid' is not one of 'kz', 'section6'"
    ):
        LineFollowEnv(reference_law="pid", **SMALL)
    with pytest.raises(ValueError, match="reference_k.*section-6 law sets its own gain"):
        LineFollowEnv(reference_law="section6", reference_k=5.0, **SMALL)


def test_the_pictures_top_view_draws_the_servers_track_for_any_track_kind():
    # The track geometry lives in the server, which draws the picture; the handshake carries
    # its centre line too.
    env = LineFollowEnv(render_mode="rgb_array", track="paper", width=80, height=60)
    try:
        env.reset(seed=0)
        line = env.track_centre_line
        assert line.shape[1] == 2 and len(line) > 100
        top = env.render()[:, :320]
        # the painted line at its true width, in the line's grey (230) on the ground's (40)
        track_px = np.all(top == (230, 230, 230), axis=2).sum()
        assert track_px > 500, "the paper track's line is missing from the top view"
    finally:
        env.close()


def test_info_carries_every_record_field_of_the_handshake_but_the_steps_own_returns():
    # The record's field list is written once (protocol/src/record.rs); the info follows it.
    from linefollow._session import NOT_INFO

    env = LineFollowEnv(**SMALL)
    try:
        _, info = env.reset(seed=0)
        names = set(env._conn.record_dtype.names)
        assert {"world_blur_px", "world_line_width_m", "latency_steps"} <= names
        assert names - set(NOT_INFO) - {"episode"} <= set(info)
        assert not set(NOT_INFO) & set(info)
        vec = linefollow.LineFollowVectorEnv(num_envs=2, **SMALL)
        try:
            _, vinfo = vec.reset(seed=0)
            assert names - set(NOT_INFO) - {"episode"} | {"episode_index"} <= set(vinfo)
        finally:
            vec.close()
    finally:
        env.close()
