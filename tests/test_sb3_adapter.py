"""The torch-free SB3 adapter's infos: every info key of the env, and on a done step the info of
the step that ended the episode (SB3's VecEnv convention), not of the reset after it."""

import numpy as np
from linefollow import LineFollowEnv
from linefollow.adapters._sb3_steps import SB3Steps


def test_infos_carry_every_env_info_key_including_curvature():
    env = LineFollowEnv(track="circle:radius=0.8", width=80, height=60)
    try:
        _, env_info = env.reset(seed=0)
    finally:
        env.close()
    steps = SB3Steps(num_envs=2, track="circle:radius=0.8", max_steps=50)
    try:
        steps.reset()
        _, _, _, infos = steps.step(np.zeros((2, 1)))
        for info in infos:
            assert set(env_info) <= set(info)
            assert abs(info["curvature"] - 1 / 0.8) < 1e-9
            assert info["step"] == 1
    finally:
        steps.close()


def test_done_info_describes_the_step_that_ended_the_episode():
    steps = SB3Steps(num_envs=2, track="circle:radius=0.8", max_steps=5)
    try:
        steps.reset()
        for _ in range(4):
            _, _, _, before = steps.step(np.full((2, 1), 0.3))
        _, _, dones, infos = steps.step(np.full((2, 1), 0.3))
        assert dones.all()
        for i, info in enumerate(infos):
            # the fifth step of the episode, not step 0 of the next one
            assert info["progress"] > before[i]["progress"] > 0
            assert info["step"] == 5 and info["time"] > before[i]["time"]
            assert info["omega"] != 0.0  # a reset record has ω = 0
            assert info["TimeLimit.truncated"] is True and "terminal_observation" in info
        _, _, _, after = steps.step(np.full((2, 1), 0.3))
        assert [info["step"] for info in after] == [1, 1]
    finally:
        steps.close()
