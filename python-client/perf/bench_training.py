"""``perf/bench.py --training``: the training rates, SB3 recipe 4 beside
``python -m linefollow.learn.train`` and ``python -m linefollow.learn.pixel``, alternating in one
process."""

from __future__ import annotations

import statistics
import time
from typing import Any

from bench_rates import results


class PixelPath:
    """linefollow.learn.pixel's loop (its default recipe, no validation) in turns: each turn
    first measures the network alone (:func:`linefollow.learn.dagger.compute_cost`), then steps
    the loop (the fleet, the student's action, its updates) for ``secs`` seconds."""

    def __init__(self, tempdir: str) -> None:
        from linefollow.learn import dagger
        from linefollow.learn.runs import Run

        self.dagger = dagger
        self.recipe = dagger.DAggerRecipe(eval_every=10**12, max_wall_s=1e9)
        self.trainer = dagger.Trainer(self.recipe, Run(tempdir))
        self.fleet = dagger.Fleet(self.recipe)
        self.buffer = self.trainer.buffer(self.fleet)
        self.losses: list[float] = []
        self.done = self.wall = self.env_s = 0.0
        self.costs: list[dict[str, float]] = []
        self.trainer.step(self.fleet, self.buffer, self.losses, 0.0)  # warm-up

    def turn(self, secs: float) -> None:
        import torch

        torch.set_num_threads(self.recipe.torch_threads)
        self.costs.append(self.dagger.compute_cost(self.trainer.net, self.recipe))
        steps, env_before = self.trainer.env_steps, self.fleet.env_s
        t0 = time.perf_counter()
        while time.perf_counter() - t0 < secs or self.trainer.env_steps == steps:
            self.trainer.step(self.fleet, self.buffer, self.losses, 0.0)
            self.losses.clear()
        self.wall += time.perf_counter() - t0
        self.done += self.trainer.env_steps - steps
        self.env_s += self.fleet.env_s - env_before

    def rate(self) -> float:
        return self.done / self.wall

    def label(self) -> str:
        r = self.recipe
        e = r.env
        net = "-".join(map(str, r.channels))
        return (
            f"linefollow.learn.pixel ({len(self.fleet.envs)} servers x {r.num_envs} envs,"
            f" CNN {net}+{r.hidden} on {e['width']}x{e['height']} frames)"
        )

    def figures(self) -> dict[str, float]:
        """The medians of the network's costs, its bound, the rate's share of it, the env's."""
        forward = statistics.median(c["forward_us"] for c in self.costs)
        update = statistics.median(c["update_us"] for c in self.costs)
        bound = 1e6 / (forward + update)
        return {
            "pixel_steps_per_s": self.rate(),
            "pixel_forward_us": forward,
            "pixel_update_us": update,
            "pixel_compute_bound_steps_per_s": bound,
            "pixel_bound_share": self.rate() / bound,
            "pixel_env_share": self.env_s / self.wall,
        }

    def close(self) -> None:
        self.fleet.close()


def training(secs: float, rounds: int = 3) -> None:
    """Training env-steps/s, side by side in one run: SB3 recipe 4 (linefollow.learn.ppo_sb3, 24
    one-env servers), linefollow.learn.train (one server of 256 envs) and linefollow.learn.pixel
    (:class:`PixelPath`), each timed over whole updates after a warm-up one, with no validation,
    in ``rounds`` alternating turns of ``secs / rounds`` each (this machine's speed drifts by up
    to 2× within an hour: alternating puts the paths under the same drift); each torch path's
    network alone (forward + update on random inputs: its compute bound, measured before each of
    its turns) and the env's share of its wall time."""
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
    pixel = PixelPath(tempfile.mkdtemp())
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
            pixel.turn(secs / rounds)
            print(
                f"training   round {k + 1}: sb3 recipe 4 {sb3_done / sb3_wall:,.0f}, the new path"
                f" {new_done / new_wall:,.0f}, the pixel path {pixel.rate():,.0f} env-steps/s"
                " (so far)",
                flush=True,
            )
    finally:
        env.close()
        venv.close()
        pixel.close()
    sb3, new = sb3_done / sb3_wall, new_done / new_wall
    forward = statistics.median(c["forward_us"] for c in costs)
    update = statistics.median(c["update_us"] for c in costs)
    bound = 1e6 / (forward + update)
    arch = "-".join(map(str, recipe.net_arch))
    rows = [
        ("SB3 PPO recipe 4 (24 servers x 1 env, MLP 256-256)", sb3),
        (f"linefollow.learn.train (1 server x {recipe.num_envs} envs, MLP {arch})", new),
        (pixel.label(), pixel.rate()),
    ]
    px = pixel.figures()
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
    print(
        f"the pixel path's network alone (median of {rounds}): forward"
        f" {px['pixel_forward_us']:.1f} µs + update {px['pixel_update_us']:.1f} µs per env-step,"
        f" a compute bound of {px['pixel_compute_bound_steps_per_s']:,.0f} env-steps/s; its loop"
        f" runs at {100 * px['pixel_bound_share']:.0f}% of it; the env is"
        f" {100 * px['pixel_env_share']:.0f}% of its wall time"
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
            **px,
        }
    )
