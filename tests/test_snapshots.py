"""State snapshots through the real server: ``get_state``/``set_state`` on the single and the
vector env restore an environment bit-exactly; a blob that does not fit raises and changes
nothing."""

import gymnasium as gym
import linefollow
import numpy as np
import pytest
from conftest import SMALL

#: Every random item on (sensor noise, lighting, the robot randomization): the round trip must
#: carry all their draws. The world's randomization keywords join here, one line each.
RANDOMIZED = dict(
    noise_std=6.0,
    gain_jitter=0.2,
    offset_jitter=10.0,
    ramp_jitter=20.0,
    slip=0.2,
    speed_noise_std=0.01,
    omega_noise_std=0.1,
    latency_min_steps=1,
    latency_max_steps=3,
    randomization="full",
    lateral_std_m=0.02,
    heading_std_rad=0.1,
    random_progress=True,
)


def actions(seed, steps, shape):
    return np.random.default_rng(seed).uniform(-0.6, 0.6, (steps, *shape)).astype(np.float32)


def replay(env, acts):
    """Steps through ``acts``: every (observation, reward, terminated, truncated, info)."""
    return [env.step(a) for a in acts]


def assert_equal(x, y, where):
    """Bit-equal, recursing into tuples, info dicts and object arrays (NaN equals NaN)."""
    if isinstance(x, dict):
        assert x.keys() == y.keys(), where
        for k in x:
            assert_equal(x[k], y[k], f"{where}[{k!r}]")
    elif isinstance(x, (tuple, list)) or (isinstance(x, np.ndarray) and x.dtype == object):
        assert len(x) == len(y), where
        for i, (p, q) in enumerate(zip(x, y)):
            assert_equal(p, q, f"{where}[{i}]")
    else:
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y), err_msg=where, strict=True)


def assert_same(a, b, what):
    assert len(a) == len(b)
    for t, (x, y) in enumerate(zip(a, b)):
        assert_equal(x, y, f"{what}: step {t}")


def test_single_env_replays_bit_exactly_after_a_restore():
    env = gym.make("LineFollow-v1", **SMALL, **RANDOMIZED, max_steps=40)
    try:
        env.reset(seed=3)
        replay(env, actions(0, 10, (1,)))
        blob = env.unwrapped.get_state()
        assert isinstance(blob, bytes) and blob.startswith(b"LFSNAP")
        acts = actions(1, 25, (1,))
        first = replay(env, acts)
        env.unwrapped.set_state(blob)
        again = replay(env, acts)
        assert_same(first, again, "single env")
        assert not np.array_equal(replay(env, acts[:1])[0][0], first[0][0]), (
            "the test would pass without a restore"
        )
    finally:
        env.close()


@pytest.mark.parametrize("mode", ["next_step", "same_step"])
def test_vector_env_replays_across_an_autoreset_after_a_restore(mode):
    # Episodes of 20 steps: the replayed stretch crosses an autoreset.
    envs = gym.make_vec(
        "LineFollow-v1",
        num_envs=4,
        vectorization_mode="vector_entry_point",
        autoreset_mode=mode,
        **SMALL,
        **RANDOMIZED,
        max_steps=20,
    )
    try:
        envs.reset(seed=10)
        replay(envs, actions(2, 12, (4, 1)))
        blobs = envs.get_state()
        assert len(blobs) == 4 and len(set(blobs)) == 4
        acts = actions(3, 16, (4, 1))
        first = replay(envs, acts)
        envs.set_state(blobs)
        again = replay(envs, acts)
        assert_same(first, again, f"vector env ({mode})")
    finally:
        envs.close()


def test_restoring_some_envs_replays_those_and_leaves_the_others_going():
    envs = linefollow.LineFollowVectorEnv(num_envs=4, **SMALL, **RANDOMIZED)
    try:
        envs.reset(seed=20)
        replay(envs, actions(4, 5, (4, 1)))
        blobs = envs.get_state()
        acts = actions(5, 10, (4, 1))
        first = replay(envs, acts)
        envs.set_state([None, blobs[1], None, blobs[3]])
        again = replay(envs, acts)
        for t in range(len(acts)):
            for i in (1, 3):
                assert np.array_equal(first[t][0][i], again[t][0][i]), (
                    f"restored env {i} differs at step {t}"
                )
        assert not np.array_equal(first[0][0][0], again[0][0][0]), (
            "env 0 was not restored but replayed"
        )
        assert not np.array_equal(first[0][0][2], again[0][0][2]), (
            "env 2 was not restored but replayed"
        )
    finally:
        envs.close()


def test_a_vector_env_snapshot_restores_into_a_single_env():
    envs = linefollow.LineFollowVectorEnv(num_envs=2, **SMALL, **RANDOMIZED)
    env = linefollow.LineFollowEnv(**SMALL, **RANDOMIZED)
    try:
        envs.reset(seed=30)
        env.reset(seed=99)
        replay(envs, actions(6, 5, (2, 1)))
        blob = envs.get_state()[1]
        acts = actions(7, 10, (2, 1))
        first = replay(envs, acts)
        env.set_state(blob)
        single = replay(env, acts[:, 1])
        for t in range(len(acts)):
            assert np.array_equal(first[t][0][1], single[t][0]), f"step {t}"
            assert first[t][4]["x"][1] == single[t][4]["x"]
    finally:
        envs.close()
        env.close()


def test_bad_and_foreign_blobs_raise_a_clear_error_and_change_nothing():
    env = linefollow.LineFollowEnv(**SMALL, **RANDOMIZED)
    other = linefollow.LineFollowEnv(track="circle:radius=0.8", width=64, height=48, **RANDOMIZED)
    try:
        env.reset(seed=1)
        other.reset(seed=1)
        blob = env.get_state()
        for bad, words in [
            (b"", "not a linefollow state snapshot"),
            (b"\x00" * 300, "not a linefollow state snapshot"),
            (blob[:-7], "truncated"),
            (blob[:-1] + bytes([blob[-1] ^ 1]), "corrupt"),
            (other.get_state(), "camera.width is 64 in the snapshot, 80 here"),
        ]:
            with pytest.raises(linefollow.SnapshotError) as e:
                env.set_state(bad)
            assert words in str(e.value) and "states[0]" in str(e.value), str(e.value)
            assert env.get_state() == blob, "a refused restore changed the env"
        with pytest.raises(TypeError, match="bytes get_state"):
            env.set_state("not bytes")
        env.set_state(bytearray(blob))  # any bytes-like object is fine
    finally:
        env.close()
        other.close()


def test_vector_set_state_is_all_or_nothing_and_checks_its_length():
    envs = linefollow.LineFollowVectorEnv(num_envs=3, **SMALL)
    try:
        envs.reset(seed=0)
        before = envs.get_state()
        envs.step(np.zeros((3, 1), np.float32))
        moved = envs.get_state()
        with pytest.raises(linefollow.SnapshotError, match=r"states\[2\]"):
            envs.set_state([before[0], before[1], b"garbage"])
        assert envs.get_state() == moved, "a refused batch restored some envs"
        with pytest.raises(ValueError, match="needs 3 states"):
            envs.set_state(before[:2])
    finally:
        envs.close()


def test_many_envs_snapshots_grow_the_state_channel_and_still_round_trip():
    # 256 snapshots are several times the state channel's first segment (64 KiB) both ways.
    envs = linefollow.LineFollowVectorEnv(
        num_envs=256, track="circle:radius=0.8", width=16, height=12
    )
    try:
        envs.reset(seed=0)
        blobs = envs.get_state()
        assert sum(map(len, blobs)) > 4 * 65536
        acts = actions(8, 3, (256, 1))
        first = replay(envs, acts)
        envs.set_state(blobs)
        assert_same(first, replay(envs, acts), "256 envs")
    finally:
        envs.close()


def test_a_snapshot_taken_as_an_episode_ended_autoresets_after_a_restore():
    # NEXT_STEP: the step after the one that ended an episode resets that env; a restore to that
    # moment must do the same, though the env has reset since.
    envs = linefollow.LineFollowVectorEnv(num_envs=2, **SMALL, **RANDOMIZED, max_steps=4)
    try:
        envs.reset(seed=5)
        acts = actions(9, 6, (2, 1))
        replay(envs, acts[:4])
        blobs = envs.get_state()
        first = replay(envs, acts[4:])
        assert first[0][4]["step"].tolist() == [0, 0], "the step after the end resets"
        envs.set_state(blobs)
        assert_same(first, replay(envs, acts[4:]), "after an episode end")
    finally:
        envs.close()
