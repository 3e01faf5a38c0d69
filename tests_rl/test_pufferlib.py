"""PufferLib (pufferlib-core): the native PufferEnv (linefollow.adapters.pufferlib) through
``pufferlib.vector.make`` and a short PuffeRL run (needs pufferlib-core, which pins its own torch:
scripts/test-rl.sh runs this in .venv-puffer, CI does not)."""

import numpy as np
import pytest

pytest.importorskip("pufferlib")
torch = pytest.importorskip("torch")

import pufferlib  # noqa: E402
import pufferlib.models  # noqa: E402
import pufferlib.vector  # noqa: E402
from linefollow import LineFollowVectorEnv  # noqa: E402
from linefollow.adapters.pufferlib import PUFFERL_DEFAULTS, LineFollowEnv  # noqa: E402

SMALL = dict(track="circle:radius=0.8", width=80, height=60)

#: PufferLib's train defaults, shortened to 2,048 steps.
TRAIN = dict(PUFFERL_DEFAULTS, total_timesteps=2048)


def test_the_native_env_writes_pufferlibs_buffers_with_the_vector_envs_frames():
    vecenv = pufferlib.vector.make(LineFollowEnv, env_kwargs=dict(num_envs=4, max_steps=5, **SMALL))
    ref = LineFollowVectorEnv(num_envs=4, autoreset_mode="same_step", max_steps=5, **SMALL)
    try:
        assert isinstance(vecenv, pufferlib.PufferEnv) and vecenv.num_agents == 4
        obs_buf = vecenv.observations
        vecenv.async_reset(3)
        obs, _ = ref.reset(seed=3)
        assert np.array_equal(vecenv.observations, obs)
        actions = np.linspace(-1, 1, 4, dtype=np.float32).reshape(4, 1)
        ended = []
        for _ in range(6):
            vecenv.send(actions)
            o, r, d, t, _, infos, _, _ = vecenv.recv()
            obs, rr, dd, tt, _ = ref.step(actions)
            assert o is obs_buf, "written in place into PufferLib's buffer"
            assert np.array_equal(o, obs) and np.allclose(r, rr) and (d == dd).all()
            assert (t == tt).all()
            ended += infos
        assert len(ended) == 1 and ended[0]["episode_length"] == 5
    finally:
        vecenv.close()
        ref.close()


def test_puffer_rl_trains_on_the_native_env(tmp_path):
    from pufferlib.pufferl import PuffeRL

    torch.manual_seed(0)
    vecenv = pufferlib.vector.make(
        LineFollowEnv, env_kwargs=dict(num_envs=16, max_steps=50, **SMALL)
    )
    policy = pufferlib.models.Default(vecenv.driver_env, hidden_size=64)
    before = [p.detach().clone() for p in policy.parameters()]
    trainer = PuffeRL(dict(TRAIN, data_dir=str(tmp_path)), vecenv, policy)
    try:
        stats = {}
        while trainer.global_step < TRAIN["total_timesteps"]:
            stats.update(trainer.evaluate())
            trainer.train()
    finally:
        trainer.close()
    assert trainer.global_step >= 2048 and trainer.epoch >= 4
    assert stats["episode_length"] and np.isfinite(trainer.losses["policy_loss"])
    assert any(not torch.equal(p, b) for p, b in zip(policy.parameters(), before, strict=True))


def test_the_puffer_training_rate_script_trains_and_reports_its_rate():
    import json
    import pathlib
    import subprocess
    import sys

    script = (
        pathlib.Path(__file__).parents[1] / "python-client" / "perf" / "bench_puffer_training.py"
    )
    out = subprocess.run(
        [sys.executable, str(script), "--seconds", "1", "--num-envs", "64"],
        capture_output=True,
        text=True,
        timeout=300,
        check=True,
    ).stdout
    doc = json.loads(out.strip().splitlines()[-1])
    assert doc["train_steps_per_s"] > 0 and doc["loss_finite"]
    assert 0 < doc["env_share"] < 1 and 0 < doc["rollout_share"] < 1
