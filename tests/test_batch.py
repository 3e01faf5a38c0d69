"""The batch under the native TorchRL and PufferLib adapters (torch-free, so CI runs it):
same-step autoreset into the caller's buffers, partial resets, seeds as the vector env's."""

import subprocess
import sys

import numpy as np
import pytest
from conftest import ROOT, SMALL
from linefollow import LineFollowVectorEnv
from linefollow.adapters._batch import Batch
from linefollow.errors import StepInterruptedError


def _outcome(n):
    return np.zeros(n, np.float32), np.zeros(n, bool), np.zeros(n, bool)


@pytest.fixture
def short():
    b = Batch(4, max_steps=3, **SMALL)
    yield b
    b.close()


def test_same_seed_gives_the_vector_envs_frames_bit_for_bit_and_steps_write_the_callers_buffers():
    b = Batch(3, **SMALL)
    v = LineFollowVectorEnv(num_envs=3, **SMALL)
    try:
        obs, _ = v.reset(seed=11)
        assert np.array_equal(np.asarray(b.reset(seed=11).frames), obs)
        a = np.array([[0.3], [-0.5], [1.0]], np.float32)
        rewards, term, trunc = _outcome(3)
        reply, final = b.step(a, rewards, term, trunc)
        obs, r, t, tr, _ = v.step(a)
        assert final is None
        assert np.array_equal(np.asarray(reply.frames), obs)
        assert np.array_equal(rewards, r.astype(np.float32)) and rewards.any()
        assert np.array_equal(term, t) and np.array_equal(trunc, tr)
    finally:
        b.close()
        v.close()


def test_an_ended_episode_reports_its_own_outcome_and_last_frame_and_its_reset_sends_nothing(short):
    short.reset(seed=0)
    rewards, term, trunc = _outcome(4)
    a = np.zeros((4, 1), np.float32)
    for _ in range(2):
        _, final = short.step(a, rewards, term, trunc)
        assert final is None
    reply, final = short.step(a, rewards, term, trunc)  # the third step reaches max_steps
    assert final is not None and final.all() and trunc.all() and not term.any()
    assert (rewards != 0).all(), "the ended episodes' reward, not the reset's 0"
    assert (reply.final_records["step"] == 3).all()
    assert (reply.records["step"] == 0).all(), "reset inside the step: a new episode each"
    assert not np.array_equal(np.asarray(reply.final_frames), np.asarray(reply.frames))
    assert short.pending.all()
    sent = short.venv._conn._sequence
    again = short.reset(np.array([True, True, False, False]))
    assert short.venv._conn._sequence == sent, "the server reset them already: nothing to send"
    assert again is reply
    assert short.pending.tolist() == [False, False, True, True]


def test_a_partial_reset_resets_only_the_masked_envs_and_the_others_keep_their_episode():
    b = Batch(3, **SMALL)
    try:
        b.reset(seed=5)
        rewards, term, trunc = _outcome(3)
        a = np.full((3, 1), 0.2, np.float32)
        for _ in range(4):
            reply, _ = b.step(a, rewards, term, trunc)
        kept = np.array(reply.frames[2])
        reply = b.reset(np.array([True, False, False]), seed=[100, None, None])
        assert reply.records["step"].tolist() == [0, 4, 4]
        assert np.array_equal(reply.frames[2], kept)
        fresh = LineFollowVectorEnv(num_envs=1, **SMALL)
        try:
            first, _ = fresh.reset(seed=100)
            assert np.array_equal(reply.frames[0], first[0]), "env 0 was reset with seed 100"
        finally:
            fresh.close()
    finally:
        b.close()


def test_bad_arguments_name_what_is_wrong():
    with pytest.raises(TypeError, match="autoreset_mode"):
        Batch(2, autoreset_mode="next_step", **SMALL)
    b = Batch(2, **SMALL)
    try:
        rewards, term, trunc = _outcome(2)
        with pytest.raises(RuntimeError, match="reset"):
            b.step(np.zeros((2, 1)), rewards, term, trunc)
        with pytest.raises(ValueError, match="seed"):
            b.reset(seed=-1)
        with pytest.raises(ValueError, match="2 entries"):
            b.reset(seed=[1, 2, 3])
    finally:
        b.close()


def test_a_step_in_two_halves_equals_one_step_and_an_interrupted_wait_refuses_the_next_step():
    b, whole = Batch(3, **SMALL), Batch(3, **SMALL)
    try:
        b.reset(seed=5)
        whole.reset(seed=5)
        a = np.array([[0.2], [-0.4], [0.9]], np.float32)
        out, out_whole = _outcome(3), _outcome(3)
        b.begin_step(a)
        reply, final = b.end_step(*out)
        reply_whole, final_whole = whole.step(a, *out_whole)
        assert final is None and final_whole is None
        assert np.array_equal(np.asarray(reply.frames), np.asarray(reply_whole.frames))
        for x, y in zip(out, out_whole, strict=True):
            assert np.array_equal(x, y)
        # interrupted while the reply is out: the caller never saw that transition
        conn = b.venv._conn
        b.begin_step(a)

        def interrupted(*args, **kwargs):
            raise KeyboardInterrupt

        real, conn._receive = conn._receive, interrupted
        with pytest.raises(KeyboardInterrupt):
            b.end_step(*out)
        conn._receive = real
        with pytest.raises(StepInterruptedError):
            b.step(a, *out)
        b.reset(seed=5)
        b.step(a, *out)
    finally:
        b.close()
        whole.close()


# A child process in which torch, torchrl and pufferlib cannot be imported.
_WITHOUT = """
import sys
for m in ("torch", "torchrl", "tensordict", "pufferlib"):
    sys.modules[m] = None
sys.path.insert(0, {path!r})
import linefollow
for mod in ("linefollow.adapters.torchrl", "linefollow.adapters.pufferlib"):
    try:
        __import__(mod)
    except ImportError as e:
        print("ImportError:", e)
"""


def test_the_adapters_import_lazily_and_name_their_extra_when_it_is_missing():
    code = _WITHOUT.format(path=str(ROOT / "python-client" / "python"))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert (
        "linefollow.adapters.torchrl needs torch: pip install 'linefollow[torchrl]'" in out.stdout
    )
    assert (
        "linefollow.adapters.pufferlib needs pufferlib: pip install 'linefollow[pufferlib]'"
        in out.stdout
    )
