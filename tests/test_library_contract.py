"""What RL libraries rely on, checked the way they check it: Python's own wording for an unknown
keyword (TorchRL retries without ``frameskip`` on it), int64 integers in every info (TorchRL's
``masked_fill`` has no UInt32), no NaN or inf in any info (Tianshou refuses them), and the vector
env's ``call``/``get_attr``/``set_attr``/``render`` (skrl renders through ``env.call("render")``)."""

import time

import gymnasium as gym
import numpy as np
import pytest
from conftest import SMALL
from linefollow import LineFollowEnv, LineFollowVectorEnv

# Episodes end fast: a tight lateral bound.
FAST_END = dict(SMALL, max_lateral_m=0.03)
TORCHRL_WORDS = "got an unexpected keyword argument 'frameskip'"


def _make_single(**kw):
    return LineFollowEnv(**kw)


def _make_vector(**kw):
    return LineFollowVectorEnv(num_envs=2, **kw)


def _gym_make(**kw):
    return gym.make("LineFollow-v1", **kw)


def _gym_make_vec(**kw):
    return gym.make_vec("LineFollow-v1", num_envs=2, **kw)


def _gym_make_vec_sync(**kw):
    return gym.make_vec("LineFollow-v1", num_envs=2, vectorization_mode="sync", **kw)


def _attach(**kw):
    return LineFollowEnv(server_name="no-such-server", **kw)


@pytest.mark.parametrize(
    "make, owner",
    [
        (_make_single, "LineFollowEnv"),
        (_make_vector, "LineFollowVectorEnv"),
        (_gym_make, "LineFollowEnv"),
        (_gym_make_vec, "LineFollowVectorEnv"),
        (_gym_make_vec_sync, "LineFollowEnv"),
        (_attach, "LineFollowEnv"),
    ],
)
def test_unknown_keyword_has_pythons_wording_and_lists_the_options(make, owner):
    with pytest.raises(TypeError) as e:
        make(frameskip=4, **SMALL)
    msg = str(e.value)
    assert TORCHRL_WORDS in msg, msg  # TorchRL's GymEnv tests exactly this substring
    assert msg.startswith(f"{owner}.__init__() {TORCHRL_WORDS}"), msg
    assert "environment options are:" in msg and "max_lateral_m" in msg, msg


def test_torchrl_style_retry_without_frameskip_builds_the_env():
    """TorchRL's GymEnv: make with frameskip=, and on this TypeError make again without it."""
    kwargs = dict(SMALL, frameskip=4)
    try:
        env = gym.make("LineFollow-v1", **kwargs)
    except TypeError as err:
        if "unexpected keyword argument 'frameskip'" not in str(err):
            raise
        kwargs.pop("frameskip")
        env = gym.make("LineFollow-v1", **kwargs)
    try:
        obs, _ = env.reset(seed=0)
        assert obs.shape == (60, 80, 1)
    finally:
        env.close()


def test_several_unknown_keywords_name_the_first_given_in_pythons_form():
    with pytest.raises(TypeError) as e:
        LineFollowEnv(zzz=1, frameskip=4, **SMALL)
    msg = str(e.value)
    assert msg.startswith("LineFollowEnv.__init__() got an unexpected keyword argument 'zzz'"), msg
    assert "'frameskip'" in msg, msg  # the others are named too
