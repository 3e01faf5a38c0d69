"""The robot randomization through the Python env: the keyword reaches the server, and the
episode's draws and the motion actually made are in ``info``."""

import linefollow
import numpy as np
import pytest
from conftest import SMALL


def test_robot_draws_and_motion_are_reported_in_info_and_are_zero_when_off():
    on = linefollow.LineFollowEnv(
        **SMALL, slip=0.3, omega_noise_std=0.1, latency_min_steps=2, latency_max_steps=2
    )
    off = linefollow.LineFollowEnv(**SMALL)
    try:
        _, info = on.reset(seed=4)
        assert 0.0 < info["slip"] <= 0.3 and info["latency_steps"] == 2
        *_, info = on.step(np.array([0.5], np.float32))
        assert info["omega"] == 0.0, "the action waits out the latency"
        assert info["v_actual"] == pytest.approx((1 - info["slip"]) * info["v"])
        assert info["omega_actual"] != 0.0, "noise on ω"
        off.reset(seed=4)
        *_, info = off.step(np.array([0.5], np.float32))
        assert (info["slip"], info["latency_steps"]) == (0.0, 0)
        assert (info["v_actual"], info["omega_actual"]) == (info["v"], info["omega"]) == (0.2, 1.0)
    finally:
        on.close()
        off.close()


def test_a_robot_value_out_of_range_is_refused_naming_the_field():
    with pytest.raises(ValueError, match=r"randomization\.robot\.slip.*\[0, 0\.5\]"):
        linefollow.LineFollowEnv(**SMALL, slip=0.9)


def test_the_full_preset_turns_the_robot_items_on_and_an_explicit_item_wins():
    draws = []
    for kw in (
        dict(randomization="full"),
        dict(randomization="full", slip=0.0, latency_max_steps=0),
    ):
        env = linefollow.LineFollowEnv(**SMALL, **kw)
        try:
            slips = []
            for seed in range(4):
                _, info = env.reset(seed=seed)
                slips.append(info["slip"])
            draws.append(slips)
        finally:
            env.close()
    assert all(0.0 < s <= 0.1 for s in draws[0]), draws  # the preset's slip range is [0, 0.1]
    assert draws[1] == [0.0] * 4
