"""A line follower on raw pixels, distilled from a privileged teacher with DAgger (needs
``pip install 'linefollow[train]'``).

    python -m linefollow.learn.pixel --out runs/pixel [--max-wall-s 1800] [--seed 0]

(the command, :func:`linefollow.learn.commands.dagger`.) The teacher is section 6 with exact
perception (``reference_law = "section6"``, ``reference_perception = "exact"``): Z and the
curvature from the true line at its horizon, at constant V0, the student's own action space. The
server serves its ω on every frame (``info["reference_omega"]``), on the frame the student sees,
so every visited state is labelled: DAgger (Ross et al. 2011) trains the student on the states
its own mistakes lead to, where behaviour cloning would only see the teacher's.

What it does:
- two servers of ``num_envs`` robots each, every env on ``TRAIN_TRACKS[i % 8]`` (per-episode random
  tracks and tight bends, :mod:`linefollow.learn.tracks`): one in the randomized world at its
  ``full`` preset with the white objects of section 7 denser than the suite's ``distractors``
  (crossing lines, parallel lines and patches, ``distractor_rate`` per metre each), one in a mild
  world (lighting changes, pixel noise, the same white objects); ``gap_rate`` > 0 adds gaps in
  the line to both (up to ``gap_length_m`` long);
- at each episode start an env is driven by the teacher with probability β (1 at first, to 0 over
  ``beta_steps`` env-steps), by the student otherwise; both go through the same rate limiter;
- every frame goes into a buffer with the teacher's ω; the student (:class:`PixelNet`: the last
  ``stack`` 80×60 frames, each normalized by its own mean and spread, a small CNN) is fitted to
  it by a Huber loss, ``updates_per_step`` minibatches per step of the envs, Adam with a learning
  rate decaying linearly over the run's wall time (``max_wall_s``) to a tenth;
- every ``eval_every`` env-steps the student runs :data:`VALIDATION_TRACKS` under
  ``eval_conditions`` (``clean`` and ``distractors``; 80×60, 2 seeds × 20 s); the best (fewest
  lost, then lowest mean |e|) is ``best.pt``.

It writes ``best.pt`` (``python -m linefollow.benchmark --policy DIR/best.pt``, torch only),
``checkpoints/``, ``curve.json``, ``curve.png``, ``laws.json`` and ``summary.json`` (env-steps,
wall time, the versions, the network's inference cost per frame at batch 1 and 256).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import optional_dependency
from .recipes import DAggerRecipe

with optional_dependency("train", "linefollow.learn.dagger"):
    import torch

from . import nets, runs
from .agent import AgentState
from .runs import figures_by_condition
from .tracks import check_track_sets, validation_suite

#: The teacher: section 6 reading the true line (the server serves its ω per frame).
TEACHER: dict[str, Any] = {"reference_law": "section6", "reference_perception": "exact"}


def worlds(recipe: DAggerRecipe) -> list[dict[str, Any]]:
    """The two training worlds' env keywords (besides the tracks and the teacher)."""
    r = recipe.distractor_rate
    white: dict[str, float] = dict(
        crossing_rate_per_m=r, distractor_rate_per_m=r, patch_rate_per_m=r
    )
    if recipe.gap_rate > 0:
        white.update(gap_rate_per_m=recipe.gap_rate, gap_length_m=recipe.gap_length_m)
    lighting = dict(gain_jitter=0.3, offset_jitter=20.0, ramp_jitter=60.0)
    return [
        dict(randomization=dict(preset="full", line=white), sensor=dict(noise_std=8.0, **lighting)),
        dict(randomization=dict(line=white), sensor=dict(noise_std=5.0, **lighting)),
    ]


class Buffer:
    """The last ``size`` observations (the frame stack, uint8) with the teacher's target."""

    def __init__(self, size: int, shape: tuple[int, ...]) -> None:
        self.obs = np.zeros((size, *shape), dtype=np.uint8)
        self.target = np.zeros((size, 1), dtype=np.float32)
        self.size, self.count, self.at = size, 0, 0

    def add(self, obs: np.ndarray, target: np.ndarray) -> None:
        n = len(obs)
        idx = (self.at + np.arange(n)) % self.size
        self.obs[idx] = obs
        self.target[idx, 0] = target
        self.at = (self.at + n) % self.size
        self.count = min(self.size, self.count + n)

    def sample(self, rng: np.random.Generator, n: int) -> tuple[torch.Tensor, torch.Tensor]:
        idx = rng.integers(0, self.count, n)
        return torch.from_numpy(self.obs[idx]), torch.from_numpy(self.target[idx])


class Fleet:
    """The training servers, stepped one after the other, each with its agent (frame stack and
    rate limiter), the observation it is at, the teacher's ω on that observation, and which of
    its envs the teacher drives this episode."""

    def __init__(self, recipe: DAggerRecipe) -> None:
        from ..vector import LineFollowVectorEnv

        self.recipe = recipe
        self.rng = np.random.default_rng(recipe.seed)
        n = recipe.num_envs
        self.envs: list[Any] = []
        self.agents: list[AgentState] = []
        self.obs: list[np.ndarray] = []
        self.labels: list[np.ndarray] = []
        self.teacher: list[np.ndarray] = []
        for i, world in enumerate(worlds(recipe)):
            env = LineFollowVectorEnv(
                num_envs=n,
                autoreset_mode="same_step",
                track=list(recipe.train_tracks),
                threads=recipe.server_threads,
                **TEACHER,
                **recipe.env,
                **world,
            )
            self.envs.append(env)
            frames, info = env.reset(seed=recipe.seed * 1000 + 100 * i)
            agent = AgentState.from_recipe(n, recipe.as_dict())
            self.agents.append(agent)
            self.obs.append(agent.observe(frames, np.ones(n, dtype=bool)))
            self.labels.append(teacher_target(info, recipe.max_omega))
            self.teacher.append(np.ones(n, dtype=bool))
        #: seconds in the envs' steps (the servers and the client)
        self.env_s = 0.0
        self.episodes = 0
        self.lost = 0

    def step(self, student: np.ndarray, beta: float) -> None:
        """One step of every server: ``student`` is the student's target for every env (the
        servers' envs one after the other); an env the teacher drives takes the teacher's."""
        n = self.recipe.num_envs
        for k, env in enumerate(self.envs):
            target = np.where(self.teacher[k], self.labels[k], student[k * n : (k + 1) * n, 0])
            action = self.agents[k].act(target[:, None])
            t0 = time.perf_counter()
            frames, _, terminated, truncated, info = env.step(action)
            self.env_s += time.perf_counter() - t0
            starts = np.asarray(info["step"]) == 0
            self.obs[k] = self.agents[k].observe(frames, starts)
            self.labels[k] = teacher_target(info, self.recipe.max_omega)
            done = terminated | truncated
            if done.any():
                self.episodes += int(done.sum())
                self.lost += int(terminated.sum())
                self.teacher[k][done] = self.rng.random(int(done.sum())) < beta

    def close(self) -> None:
        for env in self.envs:
            env.close()


def teacher_target(info: dict[str, Any], max_omega: float) -> np.ndarray:
    """The teacher's ω on each env's current frame as a target action in [-1, 1] (0 where the
    law served none)."""
    w = np.nan_to_num(np.asarray(info["reference_omega"], dtype=np.float64), nan=0.0)
    return np.clip(w / max_omega, -1.0, 1.0)


def inference_cost(
    net: torch.nn.Module, recipe: dict[str, Any], repeats: int = 20
) -> dict[str, float]:
    """CPU time of the network per frame (µs) at batch 1 and 256, with the current thread count
    (the frame stack and the limiter are not counted: numpy, a few µs)."""
    e = recipe["env"]
    out = {}
    with torch.no_grad():
        for batch in (1, 256):
            x = torch.randint(0, 255, (batch, e["height"], e["width"], recipe["stack"] + 1))
            x = x.to(torch.uint8)
            net(x)
            reps = repeats if batch > 1 else 20 * repeats
            t0 = time.perf_counter()
            for _ in range(reps):
                net(x)
            out[f"batch_{batch}_us_per_frame"] = round(
                1e6 * (time.perf_counter() - t0) / reps / batch, 1
            )
    return out


class Trainer:
    """One run: the student, its optimizer and the :class:`~.runs.Run` that keeps the validation
    curve and the best model."""

    def __init__(self, recipe: DAggerRecipe, run: runs.Run) -> None:
        self.recipe, self.runlog = recipe, run
        self.out = run.out
        check_track_sets(recipe.train_tracks)
        torch.manual_seed(recipe.seed)
        torch.set_num_threads(recipe.torch_threads)
        self.rng = np.random.default_rng(recipe.seed + 1)
        self.net = nets.PixelNet.from_recipe(recipe.as_dict())
        self.opt = torch.optim.Adam(self.net.parameters(), lr=recipe.learning_rate)
        e = recipe.env
        self.suite = validation_suite(
            recipe.eval_seeds,
            recipe.eval_conditions,
            e["width"],
            e["height"],
            recipe.eval_duration_s,
        )
        self.env_steps = 0
        self.update_s = 0.0
        self.versions = runs.versions("torch")

    def run(self) -> dict[str, Any]:
        r, run = self.recipe, self.runlog
        (self.out / "checkpoints").mkdir(parents=True, exist_ok=True)
        fleet = Fleet(r)
        try:
            buffer = Buffer(r.buffer, fleet.obs[0].shape[1:])
            next_eval = r.eval_every
            losses: list[float] = []
            while self.env_steps < r.timesteps:
                elapsed = run.elapsed()
                if elapsed > r.max_wall_s:
                    break
                # the run is bounded by its wall time: the learning rate decays over it, to 10%
                for g in self.opt.param_groups:
                    g["lr"] = r.learning_rate * max(0.1, 1.0 - elapsed / r.max_wall_s)
                obs = np.concatenate(fleet.obs)
                buffer.add(obs, np.concatenate(fleet.labels))
                with torch.no_grad():
                    student, _ = self.net(torch.from_numpy(obs))
                beta = max(0.0, 1.0 - self.env_steps / r.beta_steps)
                fleet.step(student.numpy(), beta)
                self.env_steps += len(obs)
                t0 = time.perf_counter()
                for _ in range(r.updates_per_step):
                    losses.append(self.update(*buffer.sample(self.rng, r.batch)))
                self.update_s += time.perf_counter() - t0
                if self.env_steps >= next_eval:
                    next_eval += r.eval_every
                    self.validate(fleet, beta, losses)
                    losses = []
            if run.needs_last_point(self.env_steps):
                self.validate(fleet, 0.0, losses)
            env_s = fleet.env_s
        finally:
            fleet.close()
        return run.rates(self.env_steps, env_s, self.update_s)

    def update(self, obs: torch.Tensor, target: torch.Tensor) -> float:
        loc, _ = self.net(obs)
        loss = torch.nn.functional.huber_loss(loc, target, delta=self.recipe.huber_delta)
        self.opt.zero_grad()
        loss.backward()
        self.opt.step()
        return float(loss.detach())

    def controller(self) -> nets.TorchController:
        net = nets.PixelNet.from_recipe(self.recipe.as_dict())
        net.load_state_dict(self.net.state_dict())
        return nets.TorchController(net, self.recipe.as_dict())

    def validate(self, fleet: Fleet, beta: float, losses: list[float]) -> None:
        wall_s = self.runlog.elapsed()
        res = figures_by_condition(self.controller(), self.suite)
        figs: dict[str, Any] = {
            "env_steps": self.env_steps,
            "wall_s": round(wall_s, 1),
            "beta": round(beta, 3),
            "loss": round(float(np.mean(losses)), 6) if losses else None,
            "train_episodes": fleet.episodes,
            "train_lost": fleet.lost,
            **res,
            "lost": sum(v["lost"] for v in res.values()),
            "mean_abs_error_mm": float(np.mean([v["mean_abs_error_mm"] for v in res.values()])),
            "episodes": sum(v["episodes"] for v in res.values()),
        }
        meta = {
            "env_steps": self.env_steps,
            "wall_s": round(wall_s, 1),
            "validation": figs,
            "versions": self.versions,
            "teacher": TEACHER,
        }
        each = "; ".join(
            f"{name} {v['mean_abs_error_mm']:.2f} mm, {v['lost']} lost" for name, v in res.items()
        )
        line = (
            f"{self.env_steps:>9,} env-steps {wall_s:7.1f} s β {beta:.2f}"
            f" loss {figs['loss']}: {each}"
            f" (training episodes: {fleet.episodes} ended, {fleet.lost} terminated; an open"
            " track's end terminates)"
        )
        if self.runlog.point(figs, line):
            nets.save_best(self.out, self.net, self.recipe.as_dict(), meta, self.env_steps)


def law_figures(suite: Any) -> dict[str, dict[str, Any]]:
    """Section 6, the paper's system and the teacher (section 6 reading the true line) on the
    validation suite: mean |e| and lost over its conditions, and per condition (the curve's
    reference lines)."""
    laws = {}
    for name in ("section6", "paper", "section6-exact"):
        by = figures_by_condition(name, suite)
        laws[name] = {
            "mean_abs_error_mm": float(np.mean([v["mean_abs_error_mm"] for v in by.values()])),
            "lost": sum(v["lost"] for v in by.values()),
            "by_condition": by,
        }
    return laws


def train(out: str | Path, recipe: DAggerRecipe | None = None, **to_run: Any) -> dict[str, Any]:
    """Trains one pixel agent under ``out`` (see the module's docstring); ``to_run`` (``log``,
    ``started``) goes to :class:`~linefollow.learn.runs.Run`."""
    recipe = recipe or DAggerRecipe()
    run = runs.Run(out, **to_run)
    trainer = Trainer(recipe, run)
    run.write("laws.json", law_figures(trainer.suite))
    cost = inference_cost(trainer.net, recipe.as_dict())
    run.say(
        f"PixelNet {list(recipe.channels)}+{recipe.hidden}:"
        f" {sum(p.numel() for p in trainer.net.parameters()):,} parameters;"
        f" inference {cost['batch_1_us_per_frame']} µs per frame at batch 1,"
        f" {cost['batch_256_us_per_frame']} at 256 ({recipe.torch_threads} thread)"
    )
    return run.finish(trainer.run(), recipe.as_dict(), inference=cost, versions=trainer.versions)
