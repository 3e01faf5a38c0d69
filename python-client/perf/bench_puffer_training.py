"""PuffeRL's training rate on the native PufferLib env, in the batch geometry and network size of
``linefollow.learn.train``: the other candidate of the training path, measured (needs
pufferlib-core, which pins its own torch: run it with ``.venv-puffer``).

    .venv-puffer/bin/python python-client/perf/bench_puffer_training.py [--seconds 30]

One server of 256 envs on ``linefollow.learn.train.TRAIN_TRACKS`` (the same env keywords), rollouts
of 32 steps (PuffeRL's ``bptt_horizon``: batches of 8,192), 4 epochs of minibatches of 2,048,
Adam at 1e-3, and a policy of the same size: each 80×60 frame pooled to 15 × 40 = 600 inputs
(the train path's row bands: 601), separate tanh MLPs 64-64 for the mean and the value, a
state-independent std. It prints env-steps/s over whole ``evaluate`` + ``train`` rounds after a
warm-up one, with PuffeRL's dashboard turned off (a display, not training), and the share of
the wall time spent in the env's ``send``/``recv``.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time

import numpy as np
import pufferlib
import pufferlib.pytorch
import pufferlib.vector
import torch
from linefollow.adapters.pufferlib import PUFFERL_DEFAULTS, LineFollowEnv
from linefollow.learn.tracks import TRAIN_TRACKS, TRAINING_ENV
from pufferlib.pufferl import PuffeRL
from torch import nn


def mlp(inputs: int, outputs: int, std: float) -> nn.Sequential:
    return nn.Sequential(
        pufferlib.pytorch.layer_init(nn.Linear(inputs, 64)),
        nn.Tanh(),
        pufferlib.pytorch.layer_init(nn.Linear(64, 64)),
        nn.Tanh(),
        pufferlib.pytorch.layer_init(nn.Linear(64, outputs), std=std),
    )


class PooledMLP(nn.Module):
    """PuffeRL's policy interface (``forward_eval`` → a Normal and the values), the train path's
    network size: a frame block-averaged 4 × 2 (600 inputs), two 64-64 tanh MLPs."""

    is_continuous = True

    def __init__(self, env: pufferlib.PufferEnv) -> None:
        super().__init__()
        h, w, _ = env.single_observation_space.shape
        self.inputs = (h // 4) * (w // 2)
        self.mean = mlp(self.inputs, env.single_action_space.shape[0], 0.01)
        self.value = mlp(self.inputs, 1, 1.0)
        self.log_std = nn.Parameter(torch.full((1, env.single_action_space.shape[0]), -1.5))

    def forward_eval(self, observations: torch.Tensor, state: object = None) -> tuple:
        x = observations.float().permute(0, 3, 1, 2) / 255.0
        x = nn.functional.avg_pool2d(x, (4, 2)).reshape(len(x), self.inputs)
        mean = self.mean(x)
        return torch.distributions.Normal(mean, self.log_std.exp().expand_as(mean)), self.value(x)

    def forward(self, observations: torch.Tensor, state: object = None) -> tuple:
        return self.forward_eval(observations, state)


def config(data_dir: str, total: int) -> dict:
    """PufferLib's defaults with the train path's settings (PPOTorchRLRecipe's values)."""
    return dict(
        PUFFERL_DEFAULTS,
        torch_deterministic=False,
        total_timesteps=total,
        learning_rate=1e-3,
        gamma=0.98,
        update_epochs=4,
        vf_coef=0.5,
        max_grad_norm=0.5,
        ent_coef=0.0,
        adam_beta1=0.9,
        adam_eps=1e-8,
        checkpoint_interval=10**9,
        minibatch_size=2048,
        prio_alpha=0.0,
        prio_beta0=1.0,
        data_dir=data_dir,
    )


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seconds", type=float, default=30.0)
    p.add_argument("--num-envs", type=int, default=256)
    p.add_argument("--threads", type=int, default=2, help="torch's threads (the train path's)")
    a = p.parse_args()
    torch.set_num_threads(a.threads)
    torch.manual_seed(0)
    env = dict(TRAINING_ENV)
    vecenv = pufferlib.vector.make(
        LineFollowEnv,
        env_kwargs=dict(num_envs=a.num_envs, track=list(TRAIN_TRACKS), **env),
    )
    # time in the env: PuffeRL calls the native env's send and recv
    env_s = [0.0]
    for name in ("send", "recv"):
        inner = getattr(vecenv, name)

        def timed(*args: object, _inner=inner) -> object:
            t0 = time.perf_counter()
            try:
                return _inner(*args)
            finally:
                env_s[0] += time.perf_counter() - t0

        setattr(vecenv, name, timed)
    policy = PooledMLP(vecenv.driver_env)
    trainer = PuffeRL(config(tempfile.mkdtemp(), 10**12), vecenv, policy)
    trainer.print_dashboard = lambda *args, **kwargs: None
    try:
        trainer.evaluate()
        trainer.train()  # warm-up
        step0, env0, t0 = trainer.global_step, env_s[0], time.perf_counter()
        evaluate_s = 0.0
        while time.perf_counter() - t0 < a.seconds:
            t1 = time.perf_counter()
            trainer.evaluate()
            evaluate_s += time.perf_counter() - t1
            trainer.train()
        wall = time.perf_counter() - t0
        steps = trainer.global_step - step0
        rate = steps / wall
        env_share = (env_s[0] - env0) / wall
    finally:
        trainer.close()
    versions = {"pufferlib": pufferlib.__version__, "torch": torch.__version__}
    print(
        json.dumps(
            {
                "path": f"PuffeRL ({a.num_envs} envs, pooled frame 600 inputs, MLP 64-64)",
                "train_steps_per_s": round(rate),
                "env_share": round(env_share, 3),
                "rollout_share": round(evaluate_s / wall, 3),
                "env_us_per_step": round(1e6 * (env_s[0] - env0) / max(1, steps), 2),
                "seconds": round(wall, 1),
                "loss_finite": bool(np.isfinite(trainer.losses.get("policy_loss", np.nan))),
                "versions": versions,
            }
        )
    )


if __name__ == "__main__":
    main()
