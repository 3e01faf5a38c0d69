"""A line follower on raw pixels, distilled from a privileged teacher with DAgger (needs
``pip install 'linefollow[train]'``).

    python -m linefollow.learn.pixel --out runs/pixel [--max-wall-s 120] [--seed 0]

(the command, :func:`linefollow.learn.commands.dagger`.) The teacher is section 6 with exact
perception (``reference_law = "section6"``, ``reference_perception = "exact"``): Z and the
curvature from the true line at its horizon, at constant V0, the student's own action space. The
server serves its ω on every frame (``info["reference_omega"]``), on the frame the student sees,
so every visited state is labelled: DAgger (Ross et al. 2011) trains the student on the states
its own mistakes lead to, where behaviour cloning would only see the teacher's.

What it does:
- one server per entry of ``worlds``, ``num_envs`` robots each, every env on
  ``TRAIN_TRACKS[i % 8]`` (per-episode random tracks and tight bends,
  :mod:`linefollow.learn.tracks`): ``full``, the randomized world at its ``full`` preset with the
  white objects of section 7 denser than the suite's ``distractors`` (crossing lines, parallel
  lines and patches, ``distractor_rate`` per metre each), and ``mild`` (lighting changes, pixel
  noise, the same white objects); by default one of each; ``gap_rate`` > 0 adds gaps in the line
  to every world (up to ``gap_length_m`` long);
- at each episode start an env is driven by the teacher with probability β (1 at first, to 0 over
  ``beta_steps`` env-steps), by the student otherwise; both go through the same rate limiter;
- every frame goes into a buffer with the teacher's ω; the student (:class:`PixelNet`: the last
  ``stack`` 80×60 frames, each normalized by its own mean and spread, a small CNN) is fitted to
  it by a Huber loss, ``updates_per_step`` minibatches per step of the envs (run while the
  servers make the next step), Adam with a learning rate decaying linearly over the run's wall
  time (``max_wall_s``) to a tenth; a moving average of its weights (``weight_average``) is
  what is validated and saved;
- every ``eval_every`` env-steps those weights run :data:`VALIDATION_TRACKS` under
  ``eval_conditions`` (by default ``clean``, ``distractors`` and ``full``; 80×60, 4 seeds × 20 s);
  the best (fewest lost, the later point on a tie: ``later_wins_ties``) is ``best.pt``.

The defaults are the two-minute recipe; :data:`~linefollow.learn.recipes.SHIPPED_PIXEL_AGENT`
gives the 45-minute one of ``models/pixel_agent.pt``. With ``teacher`` (the path of a race
teacher, :class:`~linefollow.learn.recipes.DriverRecipe`, ``python -m linefollow.learn.driver``)
the teacher is that network on the exact state of every frame, its ω and V the labels, and the
student the race driver (:class:`~linefollow.learn.agent.DriverAgent`: a curvature and a speed),
trained and validated at the race's settings.

It writes ``best.pt`` (``python -m linefollow.benchmark --policy DIR/best.pt``, torch only),
``checkpoints/``, ``curve.json``, ``curve.png``, ``laws.json`` and ``summary.json`` (env-steps,
wall time, the versions, the network's inference cost per frame at batch 1 and 256, its compute
bound (:func:`compute_cost`) and the loop's share of it, the validations' cost); with
``--logger tensorboard`` (the command's default) or ``csv`` the curve in ``tensorboard/`` or
``csv/``, with ``--capture-video`` a video of one validation episode at each new best in
``videos/`` (:mod:`~linefollow.learn.watch`).
"""

from __future__ import annotations

import copy
import gc
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import optional_dependency
from .recipes import DAggerRecipe

with optional_dependency("train", "linefollow.learn.dagger"):
    import torch

from . import nets, runs
from .agent import DriverAgent, StateAgent, make_agent
from .runs import figures_by_condition
from .tracks import check_track_sets, validation_suite

#: The teacher: section 6 reading the true line (the server serves its ω per frame).
TEACHER: dict[str, Any] = {"reference_law": "section6", "reference_perception": "exact"}


def worlds(recipe: DAggerRecipe) -> list[dict[str, Any]]:
    """The training worlds' env keywords (besides the tracks and the teacher), one per entry of
    ``recipe.worlds``: ``full``, the randomized world at its ``full`` preset, and ``mild``,
    lighting changes and pixel noise; both with the recipe's white objects (and gaps)."""
    r = recipe.distractor_rate
    white: dict[str, float] = dict(
        crossing_rate_per_m=r, distractor_rate_per_m=r, patch_rate_per_m=r
    )
    if recipe.gap_rate > 0:
        white.update(gap_rate_per_m=recipe.gap_rate, gap_length_m=recipe.gap_length_m)
    lighting = dict(gain_jitter=0.3, offset_jitter=20.0, ramp_jitter=60.0)
    by_name = {
        "full": dict(
            randomization=dict(preset="full", line=white), sensor=dict(noise_std=8.0, **lighting)
        ),
        "mild": dict(randomization=dict(line=white), sensor=dict(noise_std=5.0, **lighting)),
    }
    return [by_name[w] for w in recipe.worlds]


class Buffer:
    """The last ``size`` observations (the frame stack, uint8) with the teacher's targets
    (``targets`` of them: 1, ω; the driver's 2)."""

    def __init__(self, size: int, shape: tuple[int, ...], targets: int = 1) -> None:
        self.obs = np.zeros((size, *shape), dtype=np.uint8)
        self.target = np.zeros((size, targets), dtype=np.float32)
        self.size, self.count, self.at = size, 0, 0

    def add(self, obs: np.ndarray, target: np.ndarray) -> None:
        n = len(obs)
        if n > self.size:  # only the last ``size`` fit
            obs, target, n = obs[-self.size :], target[-self.size :], self.size
        # at most two slices (the ring wraps once): copies, where an index array gathered
        head = min(n, self.size - self.at)
        target = np.asarray(target).reshape(n, -1)
        self.obs[self.at : self.at + head] = obs[:head]
        self.target[self.at : self.at + head] = target[:head]
        self.obs[: n - head] = obs[head:]
        self.target[: n - head] = target[head:]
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
        self.agents: list[Any] = []
        #: the race teacher (a driver's run): its network and, per server, its state agent
        self.teacher_net = None if not recipe.teacher else nets.load(recipe.teacher, "teacher")
        self.teacher_agents: list[StateAgent] = []
        self.obs: list[np.ndarray] = []
        self.labels: list[np.ndarray] = []
        self.teacher: list[np.ndarray] = []
        for i, world in enumerate(worlds(recipe)):
            env = LineFollowVectorEnv(
                num_envs=n,
                autoreset_mode="same_step",
                track=list(recipe.train_tracks),
                threads=recipe.server_threads,
                **(TEACHER if self.teacher_net is None else {}),
                **recipe.env,
                **world,
            )
            self.envs.append(env)
            frames, info = env.reset(seed=recipe.seed * 1000 + 100 * i)
            agent = make_agent(n, recipe.as_dict())
            self.agents.append(agent)
            if self.teacher_net is not None:
                self.teacher_agents.append(
                    StateAgent.from_recipe(
                        n,
                        self.teacher_net.recipe,
                        v0=agent.v0,
                        max_speed=agent.max_speed,
                        max_omega=agent.max_omega,
                    )
                )
            self.obs.append(agent.observe(frames, np.ones(n, dtype=bool)))
            self.labels.append(self.label(i, info))
            self.teacher.append(np.ones(n, dtype=bool))
        #: seconds the loop spent sending the steps and waiting for them (the servers' time that
        #: the updates did not hide)
        self.env_s = 0.0
        self.episodes = 0
        self.lost = 0

    def send(self, student: np.ndarray, beta: float) -> None:
        """Sends every server its step and returns while they run: ``student`` is the student's
        target for every env (the servers' envs one after the other); an env the teacher drives
        takes the teacher's."""
        n = self.recipe.num_envs
        t0 = time.perf_counter()
        for k, env in enumerate(self.envs):
            # a teacher's episode acts on its labels: the law's ω, or the race teacher's curvature
            # and speed, which the driver's agent maps back to its ω and V
            own = self.teacher[k][:, None]
            target = np.where(own, self.labels[k], student[k * n : (k + 1) * n])
            env.send_step(self.agents[k].act(target))
        self.env_s += time.perf_counter() - t0

    def receive(self, beta: float) -> None:
        """Waits for the steps :meth:`send` sent and takes in their frames and the teacher's ω;
        an env whose episode ended is driven by the teacher next with probability ``beta``."""
        for k, env in enumerate(self.envs):
            t0 = time.perf_counter()
            frames, _, terminated, truncated, reply, _ = env.wait_step()
            self.env_s += time.perf_counter() - t0
            rec = reply.records
            self.obs[k] = self.agents[k].observe(frames, rec["step"] == 0)
            self.labels[k] = self.label(k, rec)
            done = terminated | truncated
            if done.any():
                self.episodes += int(done.sum())
                self.lost += int(terminated.sum())
                self.teacher[k][done] = self.rng.random(int(done.sum())) < beta

    def label(self, k: int, info: Any) -> np.ndarray:
        """The teacher's targets (N, 1 or 2) on server ``k``'s current frames, from an info dict
        or a step's records: the law's ω, or the race teacher's ω and V as the driver's targets
        (:meth:`~linefollow.learn.agent.DriverAgent.targets_of`)."""
        if self.teacher_net is None:
            return teacher_target(info, self.recipe.max_omega)[:, None]
        state = self.teacher_agents[k]
        actions = state.act(self.teacher_net.targets(state.observe(info=info)))
        omega = actions[:, 0].astype(np.float64) * state.env_max_omega
        v = (actions[:, 1].astype(np.float64) + 1.0) * 0.5 * state.max_speed
        driver: DriverAgent = self.agents[k]
        return driver.targets_of(omega, v)

    def close(self) -> None:
        for env in self.envs:
            env.close()


def teacher_target(info: Any, max_omega: float) -> np.ndarray:
    """The teacher's ω on each env's current frame as a target action in [-1, 1] (0 where the
    law served none), from an info dict or the step's records (NaN where none was served)."""
    w = np.asarray(info["reference_omega"], dtype=np.float64)
    w = np.where(np.isfinite(w), w, 0.0)
    return np.clip(w / max_omega, -1.0, 1.0)


def inference_cost(
    net: torch.nn.Module, recipe: dict[str, Any], repeats: int = 20
) -> dict[str, float]:
    """Time of the network per frame (µs) at batch 1 and 256 on its device, with the current
    thread count (the frame stack and the limiter are not counted: numpy, a few µs)."""
    e = recipe["env"]
    device = next(net.parameters()).device
    out = {}
    with torch.no_grad():
        for batch in (1, 256):
            x = torch.randint(0, 255, (batch, e["height"], e["width"], recipe["stack"] + 1))
            x = x.to(torch.uint8).to(device)
            net(x)
            reps = repeats if batch > 1 else 20 * repeats
            _sync(device)
            t0 = time.perf_counter()
            for _ in range(reps):
                net(x)
            _sync(device)
            out[f"batch_{batch}_us_per_frame"] = round(
                1e6 * (time.perf_counter() - t0) / reps / batch, 1
            )
    return out


def _sync(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize()


def robots(recipe: DAggerRecipe) -> int:
    """Env-steps per step of the fleet: every server's envs."""
    return len(worlds(recipe)) * recipe.num_envs


def compute_cost(
    net: torch.nn.Module, recipe: DAggerRecipe, repeats: int = 3, steps: int = 10
) -> dict[str, float]:
    """The student's cost per env-step, measured alone on random frames on its device (a copy of
    ``net``, so its weights and optimizer stay as they were): the forward pass that acts (batch:
    every robot of the fleet) and the ``updates_per_step`` updates of ``batch`` frames that
    follow each step, in µs per env-step, the best of ``repeats``. Their sum bounds the
    training rate, as :func:`~linefollow.learn.ppo_torchrl.compute_cost` does for PPO."""
    import copy

    device = next(net.parameters()).device
    net = copy.deepcopy(net)
    opt = torch.optim.Adam(net.parameters(), lr=1e-6)
    e, n = recipe.env, robots(recipe)
    gen = torch.Generator().manual_seed(0)  # random frames without touching torch's own seed

    def frames(count: int) -> torch.Tensor:
        shape = (count, e["height"], e["width"], recipe.stack + 1)
        return torch.randint(0, 256, shape, generator=gen).to(torch.uint8).to(device)

    acting, batch = frames(n), frames(recipe.batch)
    target = torch.zeros(recipe.batch, nets.output_size(recipe.as_dict()), device=device)
    fwd, upd = [], []
    for k in range(repeats + 1):  # the first round warms up
        _sync(device)
        t0 = time.perf_counter()
        with torch.no_grad():
            for _ in range(steps):
                net(acting)
        _sync(device)
        t1 = time.perf_counter()
        for _ in range(steps * recipe.updates_per_step):
            loc, _ = net(batch)
            loss = torch.nn.functional.huber_loss(loc, target, delta=recipe.huber_delta)
            opt.zero_grad()
            loss.backward()
            opt.step()
        _sync(device)
        t2 = time.perf_counter()
        if k:
            fwd.append((t1 - t0) / (steps * n))
            upd.append((t2 - t1) / (steps * n))
    f, u = 1e6 * min(fwd), 1e6 * min(upd)
    return {"forward_us": f, "update_us": u, "bound_steps_per_s": 1e6 / (f + u)}


def check_device(device: str) -> torch.device:
    """The recipe's device, or a RuntimeError naming the flag where torch sees no CUDA."""
    if device == "cuda" and not torch.cuda.is_available():
        raise RuntimeError(
            "--device cuda: torch sees no CUDA device here (torch"
            f" {torch.__version__}, built with CUDA {torch.version.cuda}); use --device cpu"
        )
    return torch.device(device)


class Trainer:
    """One run: the student, its optimizer and the :class:`~.runs.Run` that keeps the validation
    curve and the best model."""

    def __init__(self, recipe: DAggerRecipe, run: runs.Run) -> None:
        self.recipe, self.runlog = recipe, run
        self.out = run.out
        check_track_sets(recipe.train_tracks)
        self.device = check_device(recipe.device)
        torch.manual_seed(recipe.seed)
        torch.set_num_threads(recipe.torch_threads)
        self.rng = np.random.default_rng(recipe.seed + 1)
        self.net = nets.PixelNet.from_recipe(recipe.as_dict()).to(self.device)
        self.opt = torch.optim.Adam(self.net.parameters(), lr=recipe.learning_rate)
        #: the weights validated and saved: an exponential moving average of the student's
        #: (``weight_average`` > 0), or the student itself
        self.kept = copy.deepcopy(self.net) if recipe.weight_average > 0 else self.net
        #: the averaged parameters and the student's, in the same order (listed once)
        self._averaged = list(self.kept.parameters()), list(self.net.parameters())
        self.updates = 0
        e = recipe.env
        self.suite = validation_suite(
            recipe.eval_seeds,
            recipe.eval_conditions,
            e["width"],
            e["height"],
            recipe.eval_duration_s,
            race=bool(recipe.teacher),
        )
        self.env_steps = 0
        self.update_s = 0.0
        #: seconds of the training loop's steps (set when it ends)
        self.loop_s = 0.0
        #: seconds of each validation (the student on the validation suite)
        self.validation_s: list[float] = []
        self.versions = runs.versions("torch")

    def run(self) -> dict[str, Any]:
        r, run = self.recipe, self.runlog
        (self.out / "checkpoints").mkdir(parents=True, exist_ok=True)
        fleet = Fleet(r)
        try:
            buffer = self.buffer(fleet)
            next_eval = r.eval_every
            losses: list[float] = []
            started = time.perf_counter()
            while self.env_steps < r.timesteps:
                elapsed = run.elapsed()
                if elapsed > r.max_wall_s:
                    break
                beta = self.step(fleet, buffer, losses, elapsed)
                if self.env_steps >= next_eval:
                    next_eval += r.eval_every
                    self.validate(fleet, beta, losses)
                    losses = []
            # the loop's own seconds: its steps, without the validations between them
            self.loop_s = time.perf_counter() - started - sum(self.validation_s)
            if run.needs_last_point(self.env_steps):
                self.validate(fleet, 0.0, losses)
            env_s = fleet.env_s
        finally:
            fleet.close()
        return run.rates(self.env_steps, env_s, self.update_s)

    def buffer(self, fleet: Fleet) -> Buffer:
        """The recipe's replay buffer for the fleet's observations."""
        return Buffer(self.recipe.buffer, fleet.obs[0].shape[1:], fleet.labels[0].shape[1])

    def step(self, fleet: Fleet, buffer: Buffer, losses: list[float], elapsed: float) -> float:
        """One step of the loop at ``elapsed`` s of the run: the fleet's frames into ``buffer``,
        the student acts, the fleet steps, then ``updates_per_step`` updates (their losses
        appended to ``losses``). Returns the teacher's share β of this step."""
        r = self.recipe
        # the run is bounded by its wall time: the learning rate decays over it, to 10%
        for g in self.opt.param_groups:
            g["lr"] = r.learning_rate * max(0.1, 1.0 - elapsed / r.max_wall_s)
        obs = np.concatenate(fleet.obs)
        buffer.add(obs, np.concatenate(fleet.labels))
        with torch.no_grad():
            student, _ = self.net(torch.from_numpy(obs).to(self.device))
        beta = max(0.0, 1.0 - self.env_steps / r.beta_steps)
        # the servers step while the student learns (the update follows the act, as before:
        # the next act sees the updated student), each on a core of its own
        fleet.send(student.cpu().numpy(), beta)
        self.env_steps += len(obs)
        t0 = time.perf_counter()
        for _ in range(r.updates_per_step):
            obs_t, target = buffer.sample(self.rng, r.batch)
            losses.append(self.update(obs_t.to(self.device), target.to(self.device)))
        self.update_s += time.perf_counter() - t0
        fleet.receive(beta)
        return beta

    def update(self, obs: torch.Tensor, target: torch.Tensor) -> float:
        loc, _ = self.net(obs)
        loss = torch.nn.functional.huber_loss(loc, target, delta=self.recipe.huber_delta)
        self.opt.zero_grad()
        loss.backward()
        self.opt.step()
        self.updates += 1
        if self.kept is not self.net:
            # the average's decay warms up, so that it does not hold on to the first weights
            decay = min(self.recipe.weight_average, (1 + self.updates) / (10 + self.updates))
            with torch.no_grad():
                torch._foreach_lerp_(*self._averaged, 1.0 - decay)
        return float(loss.detach())

    def controller(self) -> nets.TorchController:
        net = nets.PixelNet.from_recipe(self.recipe.as_dict())
        net.load_state_dict({k: v.cpu() for k, v in self.kept.state_dict().items()})
        return nets.TorchController(net, self.recipe.as_dict())

    def validate(self, fleet: Fleet, beta: float, losses: list[float]) -> None:
        wall_s = self.runlog.elapsed()
        t0 = time.perf_counter()
        res = figures_by_condition(self.controller(), self.suite)
        self.validation_s.append(time.perf_counter() - t0)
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
        rates = [v["progress_rate_m_s"] for v in res.values() if "progress_rate_m_s" in v]
        if rates:  # a race: its points rank by their progress too (runs.point_key)
            figs["progress_rate_m_s"] = float(np.mean(rates))
        meta = {
            "env_steps": self.env_steps,
            "wall_s": round(wall_s, 1),
            "validation": figs,
            "versions": self.versions,
            "teacher": self.recipe.teacher or TEACHER,
        }
        each = "; ".join(
            f"{name} {v['mean_abs_error_mm']:.2f} mm, {v['lost']} lost" for name, v in res.items()
        )
        line = (
            f"{self.env_steps:>9,} env-steps {wall_s:7.1f} s β {beta:.2f}"
            f" loss {figs['loss']}: {each}; validation {self.validation_s[-1]:.1f} s"
            f" (training episodes: {fleet.episodes} ended, {fleet.lost} terminated; an open"
            " track's end terminates)"
        )
        if self.runlog.point(figs, line):
            nets.save_best(self.out, self.kept, self.recipe.as_dict(), meta, self.env_steps)
            self.runlog.best_video(self.controller(), self.suite)


def law_figures(suite: Any) -> dict[str, dict[str, Any]]:
    """Section 6, the paper's system and the teacher (section 6 reading the true line) on the
    validation suite: mean |e| and lost over its conditions, and per condition (the curve's
    reference lines)."""
    laws = {}
    names = ("section6-race", "paper-race", "paper-race-exact") if suite.is_race() else None
    for name in names or ("section6", "paper", "section6-exact"):
        by = figures_by_condition(name, suite)
        laws[name] = {
            "mean_abs_error_mm": float(np.mean([v["mean_abs_error_mm"] for v in by.values()])),
            "lost": sum(v["lost"] for v in by.values()),
            "by_condition": by,
        }
    return laws


def train(out: str | Path, recipe: DAggerRecipe | None = None, **to_run: Any) -> dict[str, Any]:
    """Trains one pixel agent under ``out`` (see the module's docstring); ``to_run`` (``log``,
    ``started``, ``logger``, ``capture_video``) goes to :class:`~linefollow.learn.runs.Run`."""
    recipe = recipe or DAggerRecipe()
    if recipe.teacher and not Path(recipe.teacher).is_file():
        raise ValueError(
            f"{type(recipe).__name__}.teacher: no file {recipe.teacher!r} (the default,"
            " models/race_teacher.pt, is the repository's: run from its root, or give --teacher"
            " the best.pt of a python -m linefollow.learn.teacher run)"
        )
    run = runs.Run(out, later_wins_ties=recipe.later_wins_ties, **to_run)
    # torch's objects live as long as the run: spare them the scan of every gc.collect (the
    # client's close collects, and the validation opens and closes servers)
    gc.freeze()
    try:
        return _train(recipe, run)
    finally:
        gc.unfreeze()


def _train(recipe: DAggerRecipe, run: runs.Run) -> dict[str, Any]:
    trainer = Trainer(recipe, run)
    e = recipe.env
    run.say(
        f"PixelNet {list(recipe.channels)}+{recipe.hidden} on {e['width']}×{e['height']}"
        f" (rows {list(recipe.crop_rows) or 'all'}):"
        f" {sum(p.numel() for p in trainer.net.parameters()):,} parameters, {robots(recipe)}"
        f" robots ({recipe.num_envs} in each of the worlds {' '.join(recipe.worlds)}),"
        f" {recipe.updates_per_step} × batch {recipe.batch} per step, {recipe.device}"
    )
    rates = trainer.run()
    # after the training, so that none of this counts in its wall time (nor in its time to
    # skill): the network's costs, measured alone (the bound: long enough to be steady), and
    # the laws' reference lines for the curve
    cost = inference_cost(trainer.net, recipe.as_dict())
    bound = compute_cost(trainer.net, recipe, repeats=5, steps=30)
    run.say(
        f"the network alone: inference {cost['batch_1_us_per_frame']} µs per frame at batch 1,"
        f" {cost['batch_256_us_per_frame']} at 256 ({recipe.torch_threads} thread); forward"
        f" {bound['forward_us']:.1f} µs + update {bound['update_us']:.1f} µs per env-step: a"
        f" compute bound of {bound['bound_steps_per_s']:,.0f} env-steps/s"
    )
    run.write("laws.json", law_figures(trainer.suite))
    # the loop's rate against the bound; the run's (train_steps_per_s) also counts its start and
    # its validations
    rates["loop_steps_per_s"] = round(trainer.env_steps / max(trainer.loop_s, 1e-9))
    rates["bound_share"] = round(rates["loop_steps_per_s"] / bound["bound_steps_per_s"], 3)
    v = trainer.validation_s
    validation = {
        "count": len(v),
        "episodes": run.curve[-1]["episodes"] if run.curve else 0,
        "seconds_each": round(sum(v) / len(v), 2) if v else None,
        "total_s": round(sum(v), 1),
    }
    summary = run.finish(
        rates,
        recipe.as_dict(),
        inference=cost,
        network=bound,
        validation=validation,
        versions=trainer.versions,
    )
    run.say(
        f"the loop ran at {100 * rates['bound_share']:.0f}% of the network's bound"
        f" ({rates['loop_steps_per_s']:,} of {bound['bound_steps_per_s']:,.0f} env-steps/s; the"
        f" run {rates['train_steps_per_s']:,} over its wall time, its start and validations"
        f" included); {validation['count']} validations of {validation['episodes']} episodes,"
        f" {validation['seconds_each']} s each ({validation['total_s']} s in all)"
    )
    return summary
