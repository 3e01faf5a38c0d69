"""What RL libraries rely on, checked the way they check it: Python's own wording for an unknown
keyword (TorchRL retries without ``frameskip`` on it), int64 integers in every info (TorchRL's
``masked_fill`` has no UInt32), no NaN or inf in any info (Tianshou refuses them), and the
vector env's ``call``/``get_attr``/``set_attr``/``render`` (skrl's trainer calls
``env.call("render")``)."""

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


#: The record's integer fields under their info names.
INTEGER_INFOS = {"step", "episode_index", "latency_steps", "track_index", "track_seed"}


def _run_until_done(envs, limit=300):
    for _ in range(limit):
        out = envs.step(np.ones((envs.num_envs, 1)))
        if (out[2] | out[3]).any():
            return out
    raise AssertionError("no episode ended")


def _integer_keys(infos):
    return {
        k
        for k, v in infos.items()
        if not k.startswith("_") and isinstance(v, np.ndarray) and v.dtype.kind in "iu"
    }


def test_every_integer_info_of_the_vector_env_is_int64_final_info_included():
    envs = gym.make_vec("LineFollow-v1", num_envs=3, autoreset_mode="same_step", **FAST_END)
    try:
        _, infos = envs.reset(seed=1)
        assert _integer_keys(infos) == INTEGER_INFOS
        assert all(infos[k].dtype == np.int64 for k in INTEGER_INFOS), {
            k: infos[k].dtype for k in INTEGER_INFOS
        }
        *_, infos = _run_until_done(envs)
        assert infos["_final_info"].any()
        for d in (infos, infos["final_info"]):
            assert _integer_keys(d) == INTEGER_INFOS
            assert all(d[k].dtype == np.int64 for k in INTEGER_INFOS), {
                k: d[k].dtype for k in INTEGER_INFOS
            }
        # masked_fill on the final infos (what TorchRL does at an episode end), in numpy
        fin = infos["final_info"]
        filled = np.where(infos["_final_info"], fin["step"], infos["step"])
        assert filled.dtype == np.int64
    finally:
        envs.close()


def test_every_integer_info_of_the_single_env_is_an_int64():
    env = gym.make("LineFollow-v1", **SMALL)
    try:
        _, info = env.reset(seed=0)
        _, _, _, _, info = env.step(env.action_space.sample())
        ints = {k for k, v in info.items() if isinstance(v, (int, np.integer))}
        ints -= {k for k, v in info.items() if isinstance(v, bool)}
        assert ints == INTEGER_INFOS - {"episode_index"}
        assert all(np.asarray(info[k]).dtype == np.int64 for k in ints)
    finally:
        env.close()
    # gymnasium's own vector env stacks the single env's infos: int64 there too
    envs = gym.make_vec("LineFollow-v1", num_envs=2, vectorization_mode="sync", **SMALL)
    try:
        envs.reset(seed=0)
        *_, infos = envs.step(envs.action_space.sample())
        assert {k: infos[k].dtype for k in ("step", "latency_steps")} == {
            "step": np.int64,
            "latency_steps": np.int64,
        }
    finally:
        envs.close()


def _non_finite(infos):
    """The info keys (final_info's too) holding NaN or inf anywhere."""
    bad = set()
    for k, v in infos.items():
        if k == "final_info":
            bad |= {f"final_info.{b}" for b in _non_finite(v)}
        elif isinstance(v, np.ndarray) and v.dtype.kind == "f" and not np.isfinite(v).all():
            bad.add(k)
    return bad


def _random_run(n, steps, **options):
    """``steps`` random steps of ``n`` envs under ``randomization="full"``, same-step autoreset:
    the info keys that held NaN or inf (final_info's too), the episode ends, and how many
    env-steps had Z at the horizon and how many had not."""
    envs = gym.make_vec(
        "LineFollow-v1",
        num_envs=n,
        autoreset_mode="same_step",
        randomization="full",
        width=80,
        height=60,
        max_steps=200,
        **options,
    )
    try:
        envs.action_space.seed(7)
        _, infos = envs.reset(seed=3)
        bad, ended, with_z, without_z = _non_finite(infos), 0, 0, 0
        for _ in range(steps):
            _, rew, term, trunc, infos = envs.step(envs.action_space.sample())
            bad |= _non_finite(infos)
            assert np.isfinite(rew).all()
            ended += int((term | trunc).sum())
            with_z += int(np.sum(infos.get("z_exact_valid", False)))
            without_z += int(np.sum(~infos.get("z_exact_valid", True)))
        return bad, ended, (with_z, without_z), infos, envs.unwrapped.track_closed
    finally:
        envs.close()


def test_no_nan_or_inf_in_any_info_over_100000_random_steps_of_the_full_randomization():
    t0 = time.perf_counter()
    bad, ended, (with_z, without_z), infos, _ = _random_run(64, 1563, track="circle:radius=0.8")
    assert not bad, sorted(bad)
    # the run reached what the guarantee is about: episode ends, and frames with and without Z
    assert ended > 100 and with_z > 1000 and without_z > 1000, (ended, with_z, without_z)
    assert infos["laps_valid"].all() and infos["reference_valid"].all()
    print(f"{64 * 1563} env-steps in {time.perf_counter() - t0:.1f} s, {ended} episode ends")


@pytest.mark.parametrize(
    "options",
    [
        dict(reference_law="section6", track="paper", control_speed=True),
        dict(reference_law="paper", track="s-curve:radius=0.8,arc_deg=180", control_pan=True),
        dict(reference_k=None, track="straight", control_speed=True, control_pan=True),
    ],
    ids=["section6", "paper-law-open-track", "no-reference-open-track"],
)
def test_no_nan_or_inf_in_any_info_under_every_reference_law_and_open_tracks(options):
    bad, ended, (with_z, without_z), infos, closed = _random_run(16, 300, **options)
    assert not bad, sorted(bad)
    assert ended > 0 and with_z > 0 and without_z > 0, (ended, with_z, without_z)
    assert (infos["laps_valid"] == closed).all()
    assert (infos["reference_valid"] == ("reference_k" not in options)).all()


def test_missing_quantities_are_zero_with_a_boolean_beside_them_single_env_too():
    # No reference, an open track, and the robot driven off the line: Z, laps and the reference
    # do not exist; each reads 0.0 with its boolean False.
    env = LineFollowEnv(track="straight", reference_k=None, max_lateral_m=0.5, width=80, height=60)
    try:
        _, info = env.reset(seed=0)
        assert info["z_exact_valid"] and np.isfinite(info["z_exact"])
        assert not info["laps_valid"] and info["laps"] == 0.0
        assert not info["reference_valid"]
        assert (info["reference_omega"], info["reference_v"], info["reference_pan"]) == (0, 0, 0)
        for _ in range(60):
            *_, info = env.step(np.ones(1, np.float32))
            if not info["z_exact_valid"]:
                break
        assert not info["z_exact_valid"] and info["z_exact"] == 0.0
        assert all(np.isfinite(v) for v in info.values() if isinstance(v, float)), info
        assert type(info["z_exact_valid"]) is bool and type(info["laps_valid"]) is bool
    finally:
        env.close()


def test_vector_call_get_attr_and_set_attr_follow_gymnasiums_vector_envs():
    envs = gym.make_vec("LineFollow-v1", num_envs=3, render_mode="rgb_array", **SMALL)
    sync = gym.make_vec(
        "LineFollow-v1", num_envs=3, vectorization_mode="sync", render_mode="rgb_array", **SMALL
    )
    try:
        for e in (envs, sync):
            e.reset(seed=0)
        for name in ("render_mode", "track_length_m", "reference_law", "observation_space"):
            got, want = envs.get_attr(name), sync.get_attr(name)
            assert isinstance(got, tuple) and len(got) == 3, (name, got)
            assert got == want, (name, got, want)
        assert envs.call("render_mode") == ("rgb_array",) * 3  # an attribute: its values
        states = envs.call("get_state")
        assert isinstance(states, tuple) and len(states) == 3
        assert all(isinstance(s, bytes) for s in states)
        envs.set_attr("my_tag", "a")
        assert envs.get_attr("my_tag") == ("a", "a", "a")
        envs.set_attr("my_tag", ["b", "b", "b"])
        assert envs.get_attr("my_tag") == ("b", "b", "b")
        with pytest.raises(ValueError, match="3 environments"):
            envs.set_attr("my_tag", ["b", "b"])
        with pytest.raises(ValueError, match="my_tag"):
            envs.set_attr("my_tag", ["a", "b", "c"])  # one configuration: one value for all
        with pytest.raises(ValueError, match="spaces"):
            envs.set_attr("observation_space", envs.single_observation_space)
        with pytest.raises(AttributeError, match="no_such_thing"):
            envs.get_attr("no_such_thing")
        with pytest.raises(AttributeError, match="no_such_thing"):
            envs.call("no_such_thing")
        with pytest.raises(NotImplementedError, match="step"):
            envs.call("step", envs.action_space.sample())  # a batch method, not a per-env one
    finally:
        envs.close()
        sync.close()


def test_vector_render_gives_each_envs_picture_and_call_render_works():
    envs = gym.make_vec("LineFollow-v1", num_envs=3, render_mode="rgb_array", **SMALL)
    try:
        obs, _ = envs.reset(seed=0)
        obs, *_ = envs.step(envs.action_space.sample())
        frames = envs.render()
        assert isinstance(frames, tuple) and len(frames) == 3  # a sequence, like Sync's
        stack = np.stack(frames)
        assert stack.shape == (3, 320, 640, 3) and stack.dtype == np.uint8
        # each picture's inset is that env's camera frame, scaled 4x (the horizon row aside)
        inset = stack[:, 1:240:4, 321:640:4, 0]
        assert (inset == obs[..., 0]).mean() > 0.95
        called = envs.call("render")  # skrl's trainer
        assert len(called) == 3 and all((a == b).all() for a, b in zip(called, frames, strict=True))
    finally:
        envs.close()
    # without a render mode: gymnasium's warning and one None per env, as Sync gives
    envs = gym.make_vec("LineFollow-v1", num_envs=2, **SMALL)
    try:
        envs.reset(seed=0)
        with pytest.warns(UserWarning, match="render_mode"):
            assert envs.render() is None
        with pytest.warns(UserWarning, match="render_mode"):
            assert envs.call("render") == (None, None)
    finally:
        envs.close()
