import re

import gymnasium as gym
import linefollow
import numpy as np
import pytest
from conftest import SMALL
from gymnasium.vector import AutoresetMode
from linefollow import LineFollowEnv, LineFollowVectorEnv

# Episodes end fast: a tight lateral bound and a hard turn.
FAST_END = dict(SMALL, max_lateral_m=0.03)


def test_make_vec_uses_the_native_vector_env():
    envs = gym.make_vec("LineFollow-v1", num_envs=4, **SMALL)
    try:
        assert isinstance(envs, LineFollowVectorEnv)
        assert envs.observation_space.shape == (4, 60, 80, 1)
        assert envs.action_space.shape == (4, 1)
        assert envs.single_observation_space.shape == (60, 80, 1)
        assert envs.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
        obs, infos = envs.reset(seed=0)
        assert obs.shape == (4, 60, 80, 1) and infos["_x"].all()
        obs, rew, term, trunc, infos = envs.step(envs.action_space.sample())
        assert rew.shape == (4,) and rew.dtype == np.float64
        assert term.dtype == np.bool_ and trunc.dtype == np.bool_
        assert infos["step"].tolist() == [1, 1, 1, 1] and infos["_step"].all()
    finally:
        envs.close()


def _run_until_done(envs, turn=1.0, limit=200):
    for _ in range(limit):
        out = envs.step(np.full((envs.num_envs, 1), turn))
        if (out[2] | out[3]).any():
            return out
    raise AssertionError("no episode ended")


def test_next_step_autoreset():
    envs = gym.make_vec("LineFollow-v1", num_envs=3, autoreset_mode="next_step", **FAST_END)
    try:
        envs.reset(seed=1)
        obs, rew, term, trunc, infos = _run_until_done(envs)
        done = term | trunc
        obs, rew, term, trunc, infos = envs.step(np.zeros((3, 1)))
        assert (rew[done] == 0).all() and not term[done].any() and not trunc[done].any()
        assert (infos["step"][done] == 0).all()
        assert (infos["step"][~done] > 1).all()
    finally:
        envs.close()


def test_same_step_autoreset_has_final_obs_and_info():
    envs = gym.make_vec(
        "LineFollow-v1", num_envs=3, autoreset_mode=AutoresetMode.SAME_STEP, **FAST_END
    )
    try:
        assert envs.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
        envs.reset(seed=1)
        obs, rew, term, trunc, infos = _run_until_done(envs)
        done = term | trunc
        assert (infos["_final_obs"] == done).all() and (infos["_final_info"] == done).all()
        for i in np.flatnonzero(done):
            assert infos["final_obs"][i].shape == (60, 80, 1)
            assert not np.array_equal(
                infos["final_obs"][i], obs[i]
            )  # obs is already the new episode
            assert infos["final_info"]["step"][i] > 0 and infos["final_info"]["_step"][i]
        assert (infos["step"][done] == 0).all()
        assert all(infos["final_obs"][i] is None for i in np.flatnonzero(~done))
    finally:
        envs.close()


def test_disabled_autoreset_with_reset_mask():
    envs = gym.make_vec("LineFollow-v1", num_envs=3, autoreset_mode="disabled", **FAST_END)
    try:
        envs.reset(seed=[5, 6, 7])
        envs.step(np.zeros((3, 1)))
        envs.step(np.array([[1.0], [0.0], [0.0]]))
        before, *_, info_before = envs.step(np.array([[1.0], [0.0], [0.0]]))
        mask = np.array([True, False, False])
        obs, infos = envs.reset(options={"reset_mask": mask})
        assert infos["step"][0] == 0
        assert (infos["step"][1:] == info_before["step"][1:]).all()
        assert np.array_equal(obs[1:], before[1:])  # the others keep their observation
        with pytest.raises(ValueError, match="reset_mask"):
            envs.reset(options={"reset_mask": np.array([1, 0, 0])})
    finally:
        envs.close()


NOISY = dict(SMALL, lateral_std_m=0.02, heading_std_rad=0.1)


def _trajectory(envs, steps, actions):
    out = []
    for t in range(steps):
        obs, rew, *_ = envs.step(actions[t])
        out.append((np.array(obs), np.array(rew)))
    return out


def test_seeded_determinism_two_runs_and_batch_sizes():
    rng = np.random.default_rng(0)
    actions = rng.uniform(-0.3, 0.3, size=(20, 8, 1))
    runs = []
    for _ in range(2):
        envs = LineFollowVectorEnv(num_envs=8, **NOISY)
        try:
            obs0, _ = envs.reset(seed=100)
            runs.append((np.array(obs0), _trajectory(envs, 20, actions)))
        finally:
            envs.close()
    assert np.array_equal(runs[0][0], runs[1][0])
    for (o1, r1), (o2, r2) in zip(runs[0][1], runs[1][1]):
        assert np.array_equal(o1, o2) and np.array_equal(r1, r2)
    # env 3 of 8 (seed 103) against one env seeded 103
    single = LineFollowEnv(**NOISY)
    try:
        obs, _ = single.reset(seed=103)
        assert np.array_equal(obs, runs[0][0][3])
        for t in range(20):
            obs, rew, *_ = single.step(actions[t, 3])
            assert np.array_equal(obs, runs[0][1][t][0][3]) and rew == runs[0][1][t][1][3]
    finally:
        single.close()
    # different seeds differ
    envs = LineFollowVectorEnv(num_envs=2, **NOISY)
    try:
        obs, _ = envs.reset(seed=0)
        assert not np.array_equal(obs[0], obs[1])
    finally:
        envs.close()


def _shm_ranges():
    ranges = []
    with open("/proc/self/maps") as f:
        for line in f:
            if "/dev/shm/iox2_" in line:
                lo, hi = (int(x, 16) for x in line.split()[0].split("-"))
                ranges.append((lo, hi))
    return ranges


def test_copy_false_returns_read_only_views_into_shared_memory():
    envs = LineFollowVectorEnv(num_envs=4, copy=False, **SMALL)
    try:
        obs, _ = envs.reset(seed=0)
        obs, *_ = envs.step(np.zeros((4, 1)))
        assert not obs.flags.owndata and not obs.flags.writeable
        addr = obs.__array_interface__["data"][0]
        assert any(lo <= addr and addr + obs.nbytes <= hi for lo, hi in _shm_ranges()), (
            "not inside an iceoryx2 mapping"
        )
        with pytest.raises(ValueError):
            obs[0, 0, 0, 0] = 1
        copied = LineFollowVectorEnv(num_envs=4, copy=True, **SMALL)
        try:
            c, _ = copied.reset(seed=0)
            c, *_ = copied.step(np.zeros((4, 1)))
            assert c.flags.owndata and c.flags.writeable and np.array_equal(c, obs)
            c_addr = c.__array_interface__["data"][0]
            assert not any(lo <= c_addr < hi for lo, hi in _shm_ranges())
        finally:
            copied.close()
        nxt, *_ = envs.step(np.zeros((4, 1)))
        assert not np.shares_memory(obs, nxt)
    finally:
        envs.close()


def test_views_survive_close_and_pinning_is_bounded(tmp_path):
    # In a subprocess: a segfault must fail the test, not kill pytest.
    import subprocess
    import sys
    import textwrap
    from pathlib import Path

    source = str(Path(__file__).resolve().parents[1] / "python-client" / "python")
    code = textwrap.dedent(
        f"""
        import sys, numpy as np
        sys.path.insert(0, {source!r})
        import linefollow
        envs = linefollow.LineFollowVectorEnv(
            num_envs=2, copy=False, track="circle:radius=0.8", width=80, height=60
        )
        kept = [envs.reset(seed=0)[0]]
        kept.append(envs.step(np.zeros((2, 1)))[0])
        total = int(kept[0].sum()) + int(kept[1].sum())
        try:
            for _ in range(10):
                kept.append(envs.step(np.zeros((2, 1)))[0])
            raise SystemExit("NO-LIMIT: keeping views never raised")
        except RuntimeError as e:
            assert "copy" in str(e), e
        envs.close()
        assert int(kept[0].sum()) + int(kept[1].sum()) == total
        print("OK", total)
        """
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and "OK" in r.stdout, (r.returncode, r.stdout, r.stderr)


def test_bad_actions_raise_clear_errors():
    envs = LineFollowVectorEnv(num_envs=2, **SMALL)
    try:
        envs.reset(seed=0)
        with pytest.raises(ValueError, match=re.escape("env 1")):
            envs.step(np.array([[0.0], [np.nan]]))
        with pytest.raises(ValueError, match="shape"):
            envs.step(np.zeros((3, 1)))
        with pytest.raises(TypeError, match="dtype"):
            envs.step(np.array([["a"], ["b"]]))
        obs, rew, term, trunc, infos = envs.step(np.array([[5.0], [-5.0]]))  # clipped
        assert infos["omega"].tolist() == [2.0, -2.0]
    finally:
        envs.close()


def test_send_and_wait_on_two_servers_match_stepping_each_in_turn():
    """send_step/wait_step keep several servers busy at once and change nothing in the outcome."""
    kw = dict(FAST_END, autoreset_mode=AutoresetMode.SAME_STEP)
    pairs = [[gym.make_vec("LineFollow-v1", num_envs=2, **kw) for _ in range(2)] for _ in range(2)]
    try:
        for envs in pairs:
            for k, e in enumerate(envs):
                e.reset(seed=10 * k)
        rng = np.random.default_rng(0)
        ended = 0
        for _ in range(60):
            a = [rng.uniform(-1, 1, (2, 1)).astype(np.float32) for _ in range(2)]
            in_turn = [e.step_records(x) for e, x in zip(pairs[0], a)]
            for e, x in zip(pairs[1], a):
                e.send_step(x)
            at_once = [e.wait_step() for e in pairs[1]]
            for (o1, r1, t1, u1, rep1, f1), (o2, r2, t2, u2, rep2, f2) in zip(in_turn, at_once):
                assert (
                    np.array_equal(o1, o2)
                    and np.array_equal(r1, r2)
                    and np.array_equal(t1, t2)
                    and np.array_equal(u1, u2)
                )
                assert (
                    rep1.records.tobytes() == rep2.records.tobytes()
                )  # bit for bit (NaN fields too)
                assert (f1 is None) == (f2 is None)
                ended += 0 if f1 is None else int(f1.sum())
        assert ended > 0, "no episode ended: the final records were not compared"
    finally:
        for envs in pairs:
            for e in envs:
                e.close()


def test_a_step_sent_and_never_awaited_makes_the_next_step_ask_for_a_reset():
    envs = gym.make_vec("LineFollow-v1", num_envs=2, **SMALL)
    try:
        envs.reset(seed=0)
        envs.send_step(np.zeros((2, 1), np.float32))
        # its transition was never seen: stepping on would silently skip it
        with pytest.raises(linefollow.StepInterruptedError, match="reset"):
            envs.step(np.zeros((2, 1), np.float32))
        envs.reset(seed=0)
        envs.step(np.zeros((2, 1), np.float32))
    finally:
        envs.close()
