"""Needs torch and stable-baselines3 (scripts/test-rl.sh runs these; CI does not)."""

import json
from pathlib import Path

import numpy as np
import pytest
from linefollow.benchmark import DEFAULT_SUITE, resolve, run_benchmark
from linefollow.learn.ppo_sb3 import PPOController, PPOSB3Recipe, TrackMixVecEnv
from linefollow.learn.runs import summarize

ROOT = Path(__file__).resolve().parents[1]
MODEL = ROOT / "models" / "ppo_linefollow.zip"


def test_the_shipped_model_loads_and_follows_the_line_smoothly():
    card = json.loads(MODEL.with_suffix(".json").read_text())
    contender = resolve(str(MODEL))
    assert isinstance(contender.binder(None), PPOController)
    suite = DEFAULT_SUITE.subset(
        tracks=["straight", "circle:radius=0.6"],
        seeds=[0, 1],
        conditions=["clean"],
        duration_s=20.0,
    )
    figs = summarize(run_benchmark([contender], suite, progress=False, keep_traces=False).rows)
    assert figs["lost"] == 0
    assert figs["effort"] <= card["recipe"]["max_rate"] + 1e-6
    assert figs["mean_abs_error_mm"] < 60.0


def _track_mix(features, **kw):
    recipe = PPOSB3Recipe(
        train_tracks=("circle:radius=0.8",),
        envs_per_track=2,
        features=features,
        train_conditions=("clean",),
        env=dict(width=80, height=60, max_steps=5, lateral_std_m=0.0, heading_std_rad=0.0),
        **kw,
    )
    return TrackMixVecEnv(recipe)


def test_the_track_mix_env_hands_sb3_the_last_observation_of_an_ended_episode():
    venv = _track_mix("frames")
    try:
        obs = venv.reset()
        assert obs.shape == (2, 60, 80, 3) and obs.dtype == np.uint8
        for t in range(5):
            venv.step_async(np.zeros((2, 1), np.float32))
            nxt, rew, dones, infos = venv.step_wait()
            if t < 4:
                assert not dones.any()
                prev = nxt
        assert dones.all()
        for i in range(2):
            last = infos[i]["terminal_observation"]
            assert last.shape == (60, 80, 3)
            assert np.array_equal(last[..., 0], prev[i][..., 1])  # the stack shifted once more
            assert np.array_equal(
                nxt[i][..., 0], nxt[i][..., 1]
            )  # the new episode starts with a filled history
    finally:
        venv.close()


def test_the_row_observation_shifts_into_the_terminal_observation_and_restarts_filled():
    venv = _track_mix("rows")
    try:
        obs = venv.reset()
        per = venv.agent.frames.per_frame
        assert obs.shape == (2, 2 * per + 1) and obs.dtype == np.float32
        for t in range(5):
            venv.step_async(np.zeros((2, 1), np.float32))
            nxt, rew, dones, infos = venv.step_wait()
            if t < 4:
                prev = nxt
        assert dones.all()
        for i in range(2):
            last = infos[i]["terminal_observation"]
            assert np.array_equal(last[:per], prev[i][per : 2 * per])
            assert np.array_equal(nxt[i][:per], nxt[i][per : 2 * per])
    finally:
        venv.close()


def test_the_peaked_training_reward_is_the_env_progress_times_the_lateral_peak():
    start = dict(start=dict(lateral_offset_m=0.01))
    progress_only = TrackMixVecEnv(
        PPOSB3Recipe(
            train_tracks=("circle:radius=0.8",),
            envs_per_track=2,
            train_conditions=("clean",),
            reward_peak_m=0.0,
            env=dict(width=80, height=60, max_steps=50, reward=dict(lateral_weight=0.0), **start),
        )
    )
    peaked = TrackMixVecEnv(
        PPOSB3Recipe(
            train_tracks=("circle:radius=0.8",),
            envs_per_track=2,
            train_conditions=("clean",),
            reward_peak_m=0.05,
            env=dict(width=80, height=60, max_steps=50, **start),
        )
    )
    try:
        for v in (progress_only, peaked):
            v.seed(3)
            v.reset()
        for _ in range(10):
            out = []
            for v in (progress_only, peaked):
                v.step_async(np.full((2, 1), 0.3, np.float32))
                out.append(v.step_wait())
            (_, r0, _, i0), (_, r1, _, i1) = out
            e = np.array([d["lateral_error"] for d in i1])
            assert np.array([d["lateral_error"] for d in i0]) == pytest.approx(e)
            assert np.abs(e).min() > 0.001
            assert r1 == pytest.approx(r0 * np.maximum(0.0, 1.0 - np.abs(e) / 0.05), rel=1e-5)
    finally:
        progress_only.close()
        peaked.close()
