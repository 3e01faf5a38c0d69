"""The randomized world from Python: the preset and per-item keywords, explicit items winning over
the preset, the draws in ``info``, and bad values named with their range."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from linefollow.config import FLAT, build_config


def test_the_preset_and_the_items_are_keywords_that_build_the_nested_config():
    assert FLAT["gap_rate_per_m"] == ("randomization", "line", "gap_rate_per_m")
    assert FLAT["k1"] == ("camera", "k1") and FLAT["k1_jitter"] == (
        "randomization",
        "camera",
        "k1_jitter",
    )
    cfg = build_config({"randomization": "full", "gap_rate_per_m": 0, "texture_contrast": 10.0})
    assert cfg == {
        "randomization": {
            "preset": "full",
            "line": {"gap_rate_per_m": 0},
            "ground": {"texture_contrast": 10.0},
        }
    }
    cfg = build_config({"randomization": dict(preset="none", camera=dict(exposure_ms=5))})
    assert cfg == {"randomization": {"preset": "none", "camera": {"exposure_ms": 5}}}
    with pytest.warns(DeprecationWarning, match="`randomization_preset` is deprecated.*`preset`"):
        assert build_config({"randomization_preset": "full"}) == {
            "randomization": {"preset": "full"}
        }


def test_bad_values_name_the_keyword_and_the_range():
    with pytest.raises(
        ValueError, match=r"width_jitter.*randomization\.line\.width_jitter.*\[0, 0\.9\]"
    ):
        build_config({"width_jitter": 2})
    with pytest.raises(ValueError, match=r"'most' is not one of 'none', 'full'"):
        build_config({"randomization": "most"})
    with pytest.raises(ValueError, match=r"randomization\.camera\.gain_jitter_db.*\[0, 40\]"):
        build_config({"randomization": dict(camera=dict(gain_jitter_db=50))})
    with pytest.raises(TypeError, match="unknown key 'gaps'"):
        build_config({"randomization": dict(line=dict(gaps=1))})


def _world(info):
    return {k: v for k, v in info.items() if k.startswith("world_")}


def test_full_randomization_changes_the_frames_and_reports_its_draws_and_explicit_items_win():
    clean = gym.make("LineFollow-v1", track="paper")
    full = gym.make("LineFollow-v1", track="paper", randomization="full", k1_jitter=0.0)
    try:
        obs_c, info_c = clean.reset(seed=4)
        obs_f, info_f = full.reset(seed=4)
        assert not np.array_equal(obs_c, obs_f)
        assert (
            info_c["world_line_width_m"] == 0.02
            and info_c["world_gaps"] == 0
            and info_c["world_tilt_deg"] == 45.0
        )
        w = _world(info_f)
        assert (
            w["world_line_width_m"] != 0.02
            and w["world_tilt_deg"] != 45.0
            and w["world_texture_contrast"] == 25.0
        )
        assert w["world_k1"] == 0.0, "k1_jitter=0 wins over the preset"
        for _ in range(5):
            obs_f, _, _, _, info_f = full.step(np.array([0.0], dtype=np.float32))
        assert info_f["world_blur_px"] > 0
        # The same seed gives the same world and frames again.
        again, info_again = full.reset(seed=4)
        assert _world(info_again) == w
    finally:
        clean.close()
        full.close()


def test_the_vector_env_takes_the_preset_and_gives_each_env_its_own_world():
    envs = gym.make_vec("LineFollow-v1", num_envs=3, track="paper", randomization="full")
    try:
        obs, info = envs.reset(seed=[10, 11, 10])
        assert len(set(info["world_line_width_m"])) == 2, info["world_line_width_m"]
        np.testing.assert_array_equal(obs[0], obs[2])
        assert not np.array_equal(obs[0], obs[1])
    finally:
        envs.close()
