"""The copy into torch (needs torch: scripts/test-rl.sh runs it, CI does not)."""

import warnings

import linefollow
import numpy as np
import pytest
import torch
from linefollow.tensors import copy_batch, empty_batch

SMALL = dict(track="circle:radius=0.8", width=80, height=60)


@pytest.fixture
def envs():
    e = linefollow.LineFollowVectorEnv(num_envs=8, copy=False, **SMALL)
    yield e
    e.close()


def test_a_zero_copy_batch_copies_into_a_tensor_bit_for_bit_without_a_warning(envs):
    obs, _ = envs.reset(seed=3)
    assert not obs.flags.writeable, "copy=False observations are read-only views"
    out = empty_batch(obs)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        copy_batch(obs, out)
    assert out.dtype == torch.uint8 and tuple(out.shape) == obs.shape
    assert np.array_equal(out.numpy(), obs)


def test_the_tensor_is_the_callers_own_an_in_place_op_and_later_steps_do_not_touch_each_other(envs):
    obs, _ = envs.reset(seed=0)
    out = copy_batch(obs, empty_batch(obs))
    kept = out.clone()
    for _ in range(3):  # the server reuses its reply buffers: the tensor must not follow them
        obs, *_ = envs.step(np.full((8, 1), 0.7, np.float32))
    assert torch.equal(out, kept)
    assert not np.array_equal(obs, kept.numpy()), "the steps should have changed the frames"
    out.mul_(0).add_(7)  # an in-place op on the copy: fine (on a view of the reply it would crash)
    assert int(out.sum()) == 7 * out.numel()
    assert obs.max() > 7, "the in-place op wrote to the tensor only"


def test_float_channels_first_output_converts_and_scales_in_the_same_copy(envs):
    obs, _ = envs.reset(seed=1)
    out = empty_batch(obs, dtype=torch.float32, channels_first=True)
    assert tuple(out.shape) == (8, 1, 60, 80)
    copy_batch(obs, out, scale=1 / 255)
    expected = torch.from_numpy(np.array(obs)).permute(0, 3, 1, 2).float() / 255
    assert torch.allclose(out, expected, atol=1e-7)


def test_bad_outputs_are_refused_naming_what_is_allowed(envs):
    obs, _ = envs.reset(seed=1)
    with pytest.raises(ValueError, match=r"shape \(8, 60, 81, 1\).*must be \(8, 60, 80, 1\)"):
        copy_batch(obs, torch.empty((8, 60, 81, 1), dtype=torch.uint8))
    with pytest.raises(ValueError, match="contiguous"):
        copy_batch(obs, torch.empty((8, 80, 60, 1), dtype=torch.uint8).transpose(1, 2))
    with pytest.raises(ValueError, match="allowed: torch.uint8"):
        copy_batch(obs, torch.empty(obs.shape, dtype=torch.int64))
    with pytest.raises(ValueError, match="floating-point"):
        copy_batch(obs, empty_batch(obs), scale=0.5)
    with pytest.raises(TypeError, match="torch.Tensor"):
        copy_batch(obs, np.empty(obs.shape, np.uint8))


def test_pinned_memory_is_pinned_where_an_accelerator_exists_and_refused_clearly_otherwise(envs):
    obs, _ = envs.reset(seed=2)
    if torch.cuda.is_available():
        out = copy_batch(obs, empty_batch(obs, pin_memory=True))
        assert out.is_pinned() and np.array_equal(out.numpy(), obs)
    else:
        with pytest.raises(ValueError, match="pin_memory=True needs an accelerator"):
            empty_batch(obs, pin_memory=True)
