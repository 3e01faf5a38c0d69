"""The end of an open track is its own ending: the episode terminates with ``end_of_track`` in the
info, and the benchmark's rows count it as no loss. No episode of the suite gets there, so the
published rows read as before."""

import gymnasium as gym
import numpy as np
from linefollow import LineFollowEnv
from linefollow.evaluation import DEFAULT_SUITE, episode_metrics, run_suite
from linefollow.evaluation.episodes import track_info

#: A short straight: a robot driving straight on follows it exactly to its end.
SHORT = dict(track="straight:length=1", width=80, height=60)


def test_driving_to_the_end_of_an_open_track_terminates_with_end_of_track_in_the_info():
    env = LineFollowEnv(**SHORT)
    try:
        _, info = env.reset(seed=0, options=None)
        assert info["end_of_track"] is False
        steps = 0
        terminated = truncated = False
        while not (terminated or truncated):
            _, _, terminated, truncated, info = env.step(np.zeros(1, np.float32))
            steps += 1
            assert steps < 200, "the robot never reached the end"
        assert terminated and not truncated
        assert info["end_of_track"] is True
        # the end passed under the frame's bottom edge, about 0.2 m ahead of P
        assert 0.75 < info["progress"] < 1.0
    finally:
        env.close()


def test_losing_the_line_on_an_open_track_is_no_end_of_track():
    # Turning hard off a long straight loses the line long before its end.
    env = LineFollowEnv(track="straight", width=80, height=60)
    try:
        env.reset(seed=0)
        terminated = False
        for _ in range(500):
            _, _, terminated, _, info = env.step(np.ones(1, np.float32))
            if terminated:
                break
        assert terminated and info["end_of_track"] is False
    finally:
        env.close()


def test_the_vector_env_says_end_of_track_per_env_as_a_bool_array():
    envs = gym.make_vec(
        "LineFollow-v1",
        num_envs=2,
        track=["straight:length=1", "circle:radius=0.8"],
        width=80,
        height=60,
        autoreset_mode="disabled",
    )
    try:
        _, info = envs.reset(seed=0)
        assert info["end_of_track"].dtype == np.bool_ and not info["end_of_track"].any()
        for _ in range(200):
            _, _, term, _, info = envs.step(np.zeros((2, 1), np.float32))
            if term[0]:
                break
        assert term[0] and info["end_of_track"][0] and not info["end_of_track"][1]
    finally:
        envs.close()


def test_an_episode_that_reaches_the_end_is_no_loss_in_the_benchmarks_row():
    final = {
        "step": 125,
        "time": 5.0,
        "progress": 1.0,
        "laps": 0.0,
        "laps_valid": 0.0,
        "end_of_track": 1.0,
        "mean_abs_error": 0.0,
        "rms_error": 0.0,
        "max_abs_error": 0.0,
        "effort": 0.0,
        "mean_speed": 0.2,
    }
    m = episode_metrics(final, terminated=True, ideal_progress_m=1.0)
    assert m["lost_at_s"] is None and m["end_of_track_at_s"] == 5.0
    lost = episode_metrics({**final, "end_of_track": 0.0}, terminated=True, ideal_progress_m=1.0)
    assert lost["lost_at_s"] == 5.0 and lost["end_of_track_at_s"] is None


def test_no_episode_of_the_suite_reaches_the_end_of_an_open_track():
    """The suite's episodes on open tracks stop well before the line's end could leave the view,
    and k·Z (at V0 all the way, the fastest of the laws) ends every one of them (every seed and
    condition) short of it: no row of the suite changes with the new ending."""
    near = 0.25  # the default camera's frame starts 0.21 m ahead of P
    open_tracks = []
    for case in DEFAULT_SUITE.tracks:
        info = track_info(DEFAULT_SUITE.env_options(case.track, 1, DEFAULT_SUITE.conditions[0]))
        if not info.closed:
            open_tracks.append(case.track)
            steps = DEFAULT_SUITE.max_steps(info.length_m, info.closed)
            at_v0 = steps * DEFAULT_SUITE.dt * abs(DEFAULT_SUITE.v0)
            # a follower at V0 would need 5 % more progress than its path to get to the end
            assert info.length_m - near > 1.05 * at_v0, (case.track, info.length_m, at_v0)
    assert open_tracks == ["straight", "s-curve"]
    res = run_suite(
        ["kz"], DEFAULT_SUITE.subset(tracks=open_tracks), progress=False, keep_traces=False
    )
    assert len(res.rows) == 2 * len(DEFAULT_SUITE.seeds) * len(DEFAULT_SUITE.conditions)
    assert all(r["end_of_track_at_s"] is None for r in res.rows)
    assert all(r["progress_m"] < r["track_length_m"] - near for r in res.rows)
