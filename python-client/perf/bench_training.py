"""``perf/bench.py --training``: the training rates, SB3 recipe 4 beside
``python -m linefollow.learn.train``, alternating in one process."""

from __future__ import annotations

import statistics
import time
from typing import Any

from bench_rates import results


def training(secs: float, rounds: int = 3) -> None:
    """Training env-steps/s, side by side in one run: SB3 recipe 4 (linefollow.learn.ppo_sb3, 24
    one-env servers) and linefollow.learn.train (one server of 256 envs), each timed over whole
    updates after a warm-up one, with no validation, in ``rounds`` alternating turns of ``secs /
    rounds`` each (this machine's speed drifts by up to 2× within an hour: alternating puts both
    paths under the same drift); the new path's network alone (forward + update on random
    inputs: its compute bound, measured before each of its turns) and the env's share of its
    wall time."""
    import tempfile

    try:
        import torch
        from linefollow.learn import ppo_sb3 as ppo
        from linefollow.learn import ppo_torchrl as lt
        from linefollow.learn.runs import Run
    except ImportError as e:
        print(f"training   skipped: {e}")
        return

    def sb3_turn(model: Any, per_update: int) -> tuple[int, float]:
        torch.set_num_threads(1)  # recipe 4's setting (its 24 servers share the cores)
        t0, done = time.perf_counter(), 0
        while time.perf_counter() - t0 < secs / rounds or done == 0:
            model.learn(total_timesteps=per_update, reset_num_timesteps=False)
            done += per_update
        return done, time.perf_counter() - t0

    def new_turn(trainer: Any, ro: Any, recipe: Any) -> tuple[int, float, float]:
        env_before, t0, done = ro.env_s, time.perf_counter(), 0
        while time.perf_counter() - t0 < secs / rounds or done == 0:
            trainer.update(ro.collect(trainer.net))
            done += recipe.num_envs * recipe.rollout
        return done, time.perf_counter() - t0, ro.env_s - env_before

    torch.set_num_threads(1)
    model, venv = ppo.build(ppo.PPOSB3Recipe())
    per_update = model.n_steps * model.n_envs
    model.learn(total_timesteps=per_update)  # warm-up: the first rollout and update
    recipe = lt.PPOTorchRLRecipe(eval_every=10**12)
    trainer = lt.Trainer(recipe, Run(tempfile.mkdtemp()))
    env = lt.make_env(recipe)
    sb3_done = sb3_wall = new_done = new_wall = env_s = 0.0
    costs = []
    try:
        ro = lt.Rollouts(recipe, env, trainer.device)
        trainer.update(ro.collect(trainer.net))  # warm-up
        for k in range(rounds):
            d, w = sb3_turn(model, per_update)
            sb3_done, sb3_wall = sb3_done + d, sb3_wall + w
            # the train path's threads, for its cost and its turn (the SB3 turn set 1)
            torch.set_num_threads(recipe.torch_threads)
            costs.append(lt.compute_cost(recipe, trainer.device))
            d, w, e = new_turn(trainer, ro, recipe)
            new_done, new_wall, env_s = new_done + d, new_wall + w, env_s + e
            print(
                f"training   round {k + 1}: sb3 recipe 4 {sb3_done / sb3_wall:,.0f}, the new path"
                f" {new_done / new_wall:,.0f} env-steps/s (so far)",
                flush=True,
            )
    finally:
        env.close()
        venv.close()
    sb3, new = sb3_done / sb3_wall, new_done / new_wall
    forward = statistics.median(c["forward_us"] for c in costs)
    update = statistics.median(c["update_us"] for c in costs)
    bound = 1e6 / (forward + update)
    arch = "-".join(map(str, recipe.net_arch))
    rows = [
        ("SB3 PPO recipe 4 (24 servers x 1 env, MLP 256-256)", sb3),
        (f"linefollow.learn.train (1 server x {recipe.num_envs} envs, MLP {arch})", new),
    ]
    print("\n| training path | env-steps/s | × SB3 recipe 4 |\n|---|---|---|")
    for label, rate in rows:
        print(f"| {label} | {rate:,.0f} | {rate / sb3:.1f}× |")
    print(
        f"\nthe new path's network alone (median of {rounds}): forward {forward:.1f} µs + update"
        f" {update:.1f} µs per env-step, a compute bound of {bound:,.0f} env-steps/s; training"
        f" runs at {100 * new / bound:.0f}% of it; the env (server and adapter) is"
        f" {100 * env_s / new_wall:.0f}% of the wall time ({1e6 * env_s / new_done:.1f} µs per"
        " env-step)"
    )
    results.append(
        {
            "section": "training",
            "rounds": rounds,
            "seconds_per_path": secs,
            "sb3_recipe4_steps_per_s": sb3,
            "train_steps_per_s": new,
            "forward_us": forward,
            "update_us": update,
            "compute_bound_steps_per_s": bound,
            "env_share": env_s / new_wall,
            "env_us_per_step": 1e6 * env_s / new_done,
        }
    )
