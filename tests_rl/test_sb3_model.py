"""Needs torch and stable-baselines3 (scripts/test-rl.sh runs these; CI does not)."""

import json
from pathlib import Path

import numpy as np

from linefollow.benchmark import DEFAULT_SUITE, run_benchmark
from linefollow.benchmark.contenders import resolve
from linefollow.learn.ppo import Recipe, TrackMixVecEnv, PPOController
from linefollow.learn.ppo_core import summarize

ROOT = Path(__file__).resolve().parents[1]
MODEL = ROOT / "models" / "ppo_linefollow.zip"


def test_the_shipped_model_loads_and_follows_the_line_smoothly():
    card = json.loads(MODEL.with_suffix(".json").read_text())
    contender = resolve(str(MODEL))
    assert isinstance(contender.binder(None), PPOController)
    suite = DEFAULT_SUITE.subset(tracks=["straight", "circle:radius=0.6"], seeds=[0, 1], conditions=["clean"], duration_s=20.0)
    figs = summarize(run_benchmark([contender], suite, progress=False, keep_traces=False).rows)
    assert figs["lost"] == 0
    assert figs["effort"] <= card["recipe"]["max_rate"] + 1e-6
    assert figs["mean_abs_error_mm"] < 60.0


def test_the_track_mix_env_hands_sb3_the_last_observation_of_an_ended_episode():
    recipe = Recipe(train_tracks=("circle:radius=0.8",), envs_per_track=2,
                    env=dict(width=80, height=60, max_steps=5, lateral_std_m=0.0, heading_std_rad=0.0))
    venv = TrackMixVecEnv(recipe)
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
            assert np.array_equal(last[..., 0], prev[i][..., 1])        # the stack shifted once more
            assert np.array_equal(nxt[i][..., 0], nxt[i][..., 1])       # the new episode starts with a filled history
    finally:
        venv.close()
