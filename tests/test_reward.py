"""The reward versions through the registry and the real server: ``LineFollow-v1`` (the default)
has its maximum on the line, ``LineFollow-v0`` keeps the old reward that pays for cutting corners.
The full sweep over e and κ is the Rust test ``sim-server/tests/reward.rs``; here the rewards are
read from the server as a user gets them."""

import json
import os
import subprocess

import gymnasium as gym
import linefollow
import numpy as np
import pytest
from conftest import SMALL, make_env

MAX_OMEGA = 4.0
V0 = 0.2


def _rewards(env_id, radius, e, steps=10):
    """Rewards of `steps` steps driven on the arc concentric with a `radius` circle at offset e."""
    env = make_env(
        env_id,
        track=f"circle:radius={radius}",
        width=80,
        height=60,
        lateral_offset_m=e,
        max_omega=MAX_OMEGA,
    )
    try:
        env.reset(seed=0)
        a = np.array([V0 / (radius - e) / MAX_OMEGA], dtype=np.float32)
        out = []
        for _ in range(steps):
            _, r, term, _, info = env.step(a)
            assert not term and abs(info["lateral_error"] - e) < 1e-6
            out.append(r)
        return np.array(out)
    finally:
        env.close()


def test_ids_select_the_reward_version():
    for env_id, version in (("LineFollow-v1", "v1"), ("LineFollow-v0", "v0")):
        env = make_env(env_id, **SMALL)
        try:
            assert env.unwrapped.config["reward"]["version"] == version
        finally:
            env.close()
    # other reward settings leave the id's version alone
    env = make_env("LineFollow-v0", reward=dict(lateral_weight=2.0), **SMALL)
    try:
        assert env.unwrapped.config["reward"] == {
            "version": "v0",
            "progress_weight": 1.0,
            "lateral_weight": 2.0,
        }
    finally:
        env.close()


@pytest.mark.parametrize("radius", [0.4, 0.8])
def test_v1_is_highest_on_the_line_and_v0_pays_for_running_inside(radius):
    on_line = {v: _rewards(f"LineFollow-{v}", radius, 0.0) for v in ("v0", "v1")}
    inside = {v: _rewards(f"LineFollow-{v}", radius, 0.045) for v in ("v0", "v1")}
    outside = _rewards("LineFollow-v1", radius, -0.045)
    assert np.allclose(on_line["v0"], 1.0) and np.allclose(on_line["v1"], 1.0)
    assert (inside["v1"] < on_line["v1"]).all() and (outside < on_line["v1"]).all()
    assert (inside["v0"] > on_line["v0"]).all()  # the v0 reward's flaw, kept for old results
    # v0 on a 0.4 m circle, 45 mm inside: 1.094 per step
    assert np.allclose(inside["v0"], radius / (radius - 0.045) - (0.045 / 0.25) ** 2, atol=1e-6)


def test_attaching_with_the_wrong_reward_version_is_refused():
    name = f"reward-{os.getpid()}"
    proc = subprocess.Popen(
        [
            linefollow.find_server(),
            "serve",
            "--name",
            name,
            "--num-envs",
            "1",
            "--quiet",
            "--config-json",
            json.dumps(
                {
                    "track": "circle:radius=0.8",
                    "camera": {"width": 80, "height": 60},
                    "reward": {"version": "v0"},
                }
            ),
        ]
    )
    try:
        with pytest.raises(ValueError, match="reward.version 'v0'.*'v1'"):
            gym.make("LineFollow-v1", server_name=name)
        env = make_env("LineFollow-v0", server_name=name)
        env.reset(seed=0)
        env.close()
    finally:
        proc.terminate()
        proc.wait(timeout=5)


def test_a_config_whose_reward_version_contradicts_the_id_is_refused():
    with pytest.raises(ValueError, match="reward.version 'v0'.*LineFollow-v0"):
        gym.make("LineFollow-v1", config={"reward": {"version": "v0"}}, **SMALL)
    env = make_env(
        "LineFollow-v0", config={"reward": {"version": "v0", "lateral_weight": 3.0}}, **SMALL
    )
    try:
        assert (
            env.unwrapped.config["reward"]["version"] == "v0"
            and env.unwrapped.config["reward"]["lateral_weight"] == 3.0
        )
    finally:
        env.close()
