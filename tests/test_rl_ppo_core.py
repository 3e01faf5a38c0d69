"""The PPO agent's torch-free parts (frame stack, rate limit, track sets) and the benchmark's
message for a .zip model without the sb3 extra; none of this needs torch."""

import subprocess
import sys

import gymnasium as gym
import linefollow.learn
import numpy as np
import pytest
from linefollow.benchmark.loaders import SB3_HINT, TORCH_HINT, resolve
from linefollow.evaluation.suite import TRACKS
from linefollow.learn.agent import (
    AgentState,
    FrameStack,
    RateLimiter,
    RowStack,
    block_mean,
    downsample,
    episode_starts,
    median_last,
)
from linefollow.learn.reward import peaked_reward
from linefollow.learn.tracks import SB3_TRAIN_TRACKS, VALIDATION_TRACKS, check_disjoint


def test_rate_limiter_bounds_each_change_and_reaches_the_target():
    lim = RateLimiter(2, max_omega=2.0, max_rate=0.05)
    omegas = [lim(np.array([1.0, -0.01])).ravel() * 2.0 for _ in range(100)]
    steps = np.abs(np.diff(np.vstack([[0.0, 0.0], *omegas]), axis=0))
    assert steps.max() <= 0.05 + 1e-6
    assert omegas[-1] == pytest.approx([2.0, -0.02], abs=1e-6)  # reached, and held
    lim.reset(np.array([True, False]))
    assert lim.omega.tolist() == pytest.approx([0.0, -0.02])


def test_rate_limiter_in_rate_mode_applies_the_output_as_the_change_of_omega_bounded_by_max_omega():
    lim = RateLimiter(2, max_omega=0.1, max_rate=0.03, mode="rate")
    assert (lim(np.array([1.0, -0.5])).ravel() * 0.1).tolist() == pytest.approx([0.03, -0.015])
    assert (lim(np.array([5.0, 0.0])).ravel() * 0.1).tolist() == pytest.approx(
        [0.06, -0.015]
    )  # clipped to ±1
    for _ in range(5):
        out = lim(np.array([1.0, -1.0]))
    assert lim.omega.tolist() == pytest.approx([0.1, -0.1]) and np.abs(out).max() <= 1.0
    with pytest.raises(ValueError, match="action mode"):
        RateLimiter(1, mode="jerk")


@pytest.mark.parametrize("bad", [0.0, -0.1, float("nan"), float("inf")])
def test_rate_limiter_refuses_a_bad_rate_naming_it(bad):
    with pytest.raises(ValueError, match="max_rate"):
        RateLimiter(1, max_rate=bad)


def test_frame_stack_keeps_the_last_frames_oldest_first_and_the_omega_plane():
    fs = FrameStack(1, 2, 3, stack=2, max_omega=2.0)
    f = lambda v: np.full((1, 2, 3, 1), v, np.uint8)  # noqa: E731
    o = fs.reset(f(10), np.array([0.0]))
    assert o[0, ..., 0].max() == 10 and o[0, ..., 1].max() == 10 and o[0, 0, 0, 2] == 128
    o = fs.push(f(20), np.array([2.0]))
    assert (o[0, ..., 0] == 10).all() and (o[0, ..., 1] == 20).all() and (o[0, ..., 2] == 255).all()
    o2 = fs.push(f(30), np.array([-2.0]))
    assert (
        (o2[0, ..., 0] == 20).all() and (o2[0, ..., 1] == 30).all() and (o2[0, ..., 2] == 0).all()
    )
    assert (o[0, ..., 1] == 20).all(), "an observation handed out must not change with later frames"


def test_row_stack_averages_row_blocks_removes_each_rows_ground_level_and_keeps_the_last_frames():
    rs = RowStack(1, 4, 3, stack=2, max_omega=2.0, row_block=2)
    frame = np.array([[10, 10, 74], [10, 10, 74], [50, 114, 50], [50, 114, 50]], np.uint8)[
        None, ..., None
    ]
    o = rs.reset(frame, np.array([1.0]))
    assert o.shape == (1, 2 * 2 * 3 + 1) and o.dtype == np.float32
    assert o[0, :6].tolist() == pytest.approx(
        [0, 0, 1, 0, 1, 0]
    )  # (row − its median) / 64, history = first frame
    assert o[0, 6:12].tolist() == o[0, :6].tolist() and o[0, -1] == pytest.approx(0.5)
    bright = np.clip(frame.astype(int) + 100, 0, 255).astype(np.uint8)
    o2 = rs.push(bright, np.array([-2.0]))
    assert o2[0, 6:12].tolist() == pytest.approx(o[0, :6].tolist()), "a lighting offset cancels"
    assert o2[0, -1] == pytest.approx(-1.0)
    last = rs.last_with(o2[0], np.zeros((4, 3, 1), np.uint8))
    assert last[:6].tolist() == pytest.approx(o2[0, 6:12].tolist()) and not last[6:12].any()
    with pytest.raises(ValueError, match="row_block"):
        RowStack(1, 5, 3, row_block=2)


def test_row_stack_ramp_norm_cancels_a_gain_offset_and_shadow_ramp_that_the_median_leaves():
    clean = np.full((1, 60, 80, 1), 40.0)
    clean[0, :, 30:34, 0] = 230.0
    u = (np.arange(80) + 0.5) / 80 - 0.5
    lit = (
        np.clip(0.7 * clean + 10.0 + 60.0 * u[None, None, :, None], 0, 255).round().astype(np.uint8)
    )
    clean = clean.astype(np.uint8)
    ramp, median = RowStack(1, 60, 80, row_norm="ramp"), RowStack(1, 60, 80, row_norm="median")
    assert np.abs(ramp.features(lit) - ramp.features(clean)).max() < 0.02
    assert np.abs(median.features(lit) - median.features(clean)).max() > 0.5
    assert ramp.features(clean).max() == pytest.approx(2.0)  # the line's peak, whatever the gain
    noise = (40 + np.random.default_rng(0).integers(0, 8, (1, 60, 80, 1))).astype(np.uint8)
    assert np.abs(ramp.features(noise)).max() < 0.25, (
        "no line in view: noise is not blown up to the line's level"
    )
    with pytest.raises(ValueError, match="row_norm"):
        RowStack(1, 60, 80, row_norm="mean")


def test_rate_limiter_bounds_an_episodes_first_commands_by_the_start_rate_then_the_rate():
    lim = RateLimiter(2, max_omega=2.0, max_rate=0.03, start_steps=2, start_rate=0.2)
    assert (lim(np.array([0.5, -0.05])).ravel() * 2.0).tolist() == pytest.approx([0.2, -0.1])
    assert (lim(np.array([0.5, -0.05])).ravel() * 2.0).tolist() == pytest.approx([0.4, -0.1])
    assert (lim(np.array([0.5, -0.05])).ravel() * 2.0).tolist() == pytest.approx([0.43, -0.1])
    lim.reset(np.array([False, True]))
    assert (lim(np.array([1.0, 1.0])).ravel() * 2.0).tolist() == pytest.approx([0.46, 0.2]), (
        "only the env that began anew"
    )
    free = RateLimiter(1, max_omega=2.0, max_rate=0.03, start_steps=1, start_rate=float("inf"))
    assert free(np.array([0.25])).ravel()[0] * 2.0 == pytest.approx(0.5)
    held = RateLimiter(1, max_omega=2.0, max_rate=0.03)
    assert held(np.array([0.25])).ravel()[0] * 2.0 == pytest.approx(0.03), (
        "without it the first command is limited too"
    )
    with pytest.raises(ValueError, match="start_rate"):
        RateLimiter(1, start_steps=3)


def test_peaked_reward_is_the_progress_at_the_line_falls_linearly_and_never_goes_negative():
    r = peaked_reward(np.array([1.0, 1.0, 1.0, 0.5]), np.array([0.0, -0.01, 0.2, 0.025]), 0.05)
    assert r.tolist() == pytest.approx([1.0, 0.8, 0.0, 0.25])
    with pytest.raises(ValueError, match="peak_m"):
        peaked_reward(np.ones(1), np.zeros(1), 0.0)


def test_agent_state_restarts_only_the_envs_whose_episode_began():
    agent = AgentState(2, 2, 2, stack=2, max_rate=0.1)

    def frames(a, b):
        return np.stack([np.full((2, 2, 1), a, np.uint8), np.full((2, 2, 1), b, np.uint8)])

    agent.observe(frames(1, 1), np.array([True, True]))
    agent.act(np.array([1.0, 1.0]))
    o = agent.observe(frames(2, 9), np.array([False, True]))
    assert o[0, 0, 0, :2].tolist() == [1, 2]  # env 0 goes on
    assert o[1, 0, 0, :2].tolist() == [9, 9]  # env 1 starts afresh, history = its first frame
    assert agent.limiter.omega.tolist() == pytest.approx([0.1, 0.0])


def test_downsample_block_averages_and_refuses_a_size_that_does_not_divide():
    big = np.repeat(np.repeat(np.arange(12, dtype=np.uint8).reshape(1, 3, 4, 1), 4, 1), 4, 2)
    assert (downsample(big, 4, 3) == np.arange(12).reshape(1, 3, 4, 1)).all()
    with pytest.raises(ValueError, match="block-average"):
        downsample(np.zeros((1, 10, 10, 1), np.uint8), 4, 3)


def test_training_validation_and_suite_tracks_are_disjoint():
    check_disjoint(SB3_TRAIN_TRACKS, VALIDATION_TRACKS, [t.track for t in TRACKS])
    with pytest.raises(
        ValueError, match="validation and benchmark suite tracks overlap: \\['paper'\\]"
    ):
        check_disjoint(SB3_TRAIN_TRACKS, ["paper"], [t.track for t in TRACKS])


def test_the_rate_limit_bounds_the_effort_the_server_measures(small):
    """A bang-bang target through the limiter: the server's effort stays within the limit."""
    n, rate = 4, 0.03
    envs = gym.make_vec(
        "LineFollow-v1", num_envs=n, autoreset_mode="disabled", max_steps=200, **small
    )
    try:
        agent = AgentState(n, 60, 80, stack=2, max_omega=2.0, max_rate=rate)
        obs, info = envs.reset(seed=list(range(n)))
        for _ in range(200):
            agent.observe(obs, episode_starts(info))
            obs, _, term, trunc, info = envs.step(
                agent.act(np.sign(info["reference_omega"]).reshape(n, 1))
            )
            if (term | trunc).all():
                break
        assert 0 < float(np.max(info["effort"])) <= rate + 1e-6
    finally:
        envs.close()


def test_a_zip_model_without_the_sb3_extra_names_the_extra(tmp_path, monkeypatch):
    model = tmp_path / "ppo.zip"
    model.write_bytes(b"PK")
    monkeypatch.setitem(sys.modules, "torch", None)  # as if torch were not installed
    monkeypatch.delitem(sys.modules, "linefollow.learn.ppo_sb3", raising=False)
    monkeypatch.delattr(linefollow.learn, "ppo_sb3", raising=False)
    with pytest.raises(ImportError, match=r"linefollow\[sb3\]"):
        resolve(str(model))


def test_a_pt_agent_without_torch_names_the_train_extra(tmp_path, monkeypatch):
    model = tmp_path / "best.pt"
    model.write_bytes(b"PK")
    monkeypatch.setitem(sys.modules, "torch", None)  # as if torch were not installed
    monkeypatch.delitem(sys.modules, "linefollow.learn.nets", raising=False)
    monkeypatch.delattr(linefollow.learn, "nets", raising=False)
    with pytest.raises(ImportError, match=r"linefollow\[train\]") as e:
        resolve(str(model))
    assert TORCH_HINT in str(e.value)


def test_the_benchmark_cli_says_which_extra_a_zip_model_needs(tmp_path):
    model = tmp_path / "ppo.zip"
    model.write_bytes(b"PK")
    code = (
        "import sys; sys.modules['torch'] = None; sys.modules['stable_baselines3'] = None\n"
        "from linefollow.benchmark.__main__ import main\n"
        f"sys.exit(main(['--policy', {str(model)!r}, '--tracks', 'straight', '--seeds', '1', "
        "'--no-plots', '--quiet']))"
    )
    env_path = [p for p in sys.path if p]
    r = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        timeout=120,
        env={**__import__("os").environ, "PYTHONPATH": ":".join(env_path)},
    )
    assert r.returncode == 2, r.stderr
    assert SB3_HINT in r.stderr and "Traceback" not in r.stderr


@pytest.mark.parametrize(
    "h,w,rb,cb", [(60, 80, 4, 1), (60, 80, 4, 4), (60, 80, 3, 5), (240, 320, 4, 1)]
)
def test_block_mean_and_median_last_give_the_bits_of_numpys_mean_and_median(h, w, rb, cb):
    f = np.random.default_rng(h + cb).integers(0, 256, (9, h, w), dtype=np.uint8)
    ref = np.asarray(f, dtype=np.float32).reshape(9, h // rb, rb, w // cb, cb).mean(axis=(2, 4))
    got = block_mean(f, rb, cb)
    assert got.dtype == np.float32 and np.array_equal(got, ref)
    for k in (7, 10, got.shape[-1]):
        x = got[..., :k]
        assert np.array_equal(median_last(x), np.median(x, axis=-1, keepdims=True))


def test_row_bands_pooled_by_col_block_average_each_bands_columns():
    frames = np.random.default_rng(3).integers(0, 256, (2, 60, 80, 1), dtype=np.uint8)
    fine = RowStack(2, 60, 80, row_norm="median")
    pooled = RowStack(2, 60, 80, row_norm="median", col_block=4)
    assert pooled.shape == (2 * 15 * 20 + 1,)
    bands = np.asarray(frames, np.float32)[..., 0].reshape(2, 15, 4, 20, 4).mean(axis=(2, 4))
    want = (bands - np.median(bands, axis=2, keepdims=True)) / RowStack.SCALE
    assert np.array_equal(pooled.features(frames), want.reshape(2, 300))
    assert fine.features(frames).shape == (2, 15 * 80)
    with pytest.raises(ValueError, match="col_block must divide the frame width 80"):
        RowStack(1, 60, 80, col_block=3)


def test_agent_restart_begins_only_the_given_episodes_with_their_first_frame():
    agent = AgentState(2, 60, 80, features="rows", row_norm="median", col_block=4)
    a = np.full((2, 60, 80, 1), 10, np.uint8)
    a[:, :, 40:44] = 200
    agent.observe(a, np.array([True, True]))
    agent.act(np.array([1.0, 1.0]))
    b = np.roll(a, 8, axis=2)
    before = agent.frames.buf.copy()
    out = agent.restart(b, np.array([False, True]))
    assert np.array_equal(out[0], before[0]) and agent.limiter.omega[0] > 0
    per = agent.frames.per_frame
    assert np.array_equal(out[1, :per], out[1, per : 2 * per]) and agent.limiter.omega[1] == 0
