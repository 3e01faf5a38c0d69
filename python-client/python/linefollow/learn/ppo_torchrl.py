"""PPO at the env's speed: one server, many tracks, TorchRL's loss and advantage (needs
``pip install 'linefollow[train]'``).

    python -m linefollow.learn.train --out runs/train [--max-wall-s 120] [--seed 0] [--device cpu]

(the command, :func:`linefollow.learn.commands.ppo_torchrl`.) What it does:

- one server of ``num_envs`` robots (:class:`linefollow.adapters.torchrl.LineFollowEnv`, same-step
  autoreset) runs every training track at once: env i runs ``train_tracks[i % len]``, where
  ``"random"`` draws a new random track at every reset and the fixed tracks are tight bends both
  ways (:data:`~linefollow.learn.tracks.TRAIN_TRACKS`), none of them a validation, suite or
  held-out track;
- the agent is :class:`~linefollow.learn.agent.AgentState` (row bands of the last 2 frames,
  columns pooled by ``col_block``, the applied ω, the action-rate limit) and a small tanh MLP
  (:mod:`~linefollow.learn.nets`); the network proposes a target ω, the limiter applies it;
- the reward is the env's progress term × max(0, 1 − |e| / 5 cm)
  (:func:`~linefollow.learn.reward.peaked_reward`), scaled by ``reward_scale``;
- advantages by TorchRL's :class:`~torchrl.objectives.value.GAE`, the update by its
  :class:`~torchrl.objectives.ClipPPOLoss` (clipped objective, value loss, entropy bonus), Adam
  with a learning rate decaying linearly over ``timesteps``;
- every ``eval_every`` env-steps the deterministic policy runs on
  :data:`~linefollow.learn.tracks.VALIDATION_TRACKS` (clean, 80×60); the best so far (fewest
  lost, then lowest mean |e|) is written to ``best.pt``, and a copy of each new best to
  ``checkpoints/`` with its wall time, from which :mod:`linefollow.learn.skill` measures the
  time to skill.

With :class:`~linefollow.learn.recipes.RaceTeacherRecipe` (``python -m linefollow.learn.teacher``)
the agent is :class:`~linefollow.learn.agent.StateAgent` instead: the exact state from the record
(``features="state"``), a correction of the full system's ω and V (``action="residual"``), the
race's settings in training and validation, the best point ranked by
:func:`~linefollow.learn.runs.race_score`.

It writes ``best.pt`` (``python -m linefollow.benchmark --policy DIR/best.pt`` loads it),
``curve.json`` and ``curve.png`` (validation figures against env-steps and wall time),
``summary.json`` (rates, the cost per env-step of the network and of the env) and ``laws.json``
(section 6 and k·Z on the validation episodes); with ``--logger tensorboard`` (the command's
default) or ``csv`` the curve in ``tensorboard/`` or ``csv/``, with ``--capture-video`` a video
of one validation episode at each new best in ``videos/`` (:mod:`~linefollow.learn.watch`).
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import optional_dependency
from .recipes import PPOTorchRLRecipe

with optional_dependency("train", "linefollow.learn.ppo_torchrl"):
    import torch
    from tensordict import TensorDict
    from tensordict.nn import TensorDictModule
    from torchrl.modules import IndependentNormal, ProbabilisticActor, ValueOperator
    from torchrl.objectives import ClipPPOLoss
    from torchrl.objectives.value import GAE

from . import nets, runs
from .agent import STATE_FIELDS, AgentState, StateAgent, agent_contender, make_agent
from .reward import peaked_reward
from .tracks import (
    VALIDATION_TRACKS,
    check_track_sets,
    validation_suite,
)


def make_env(recipe: PPOTorchRLRecipe) -> Any:
    from ..adapters.torchrl import LineFollowEnv

    env = dict(recipe.env)
    env["reward"] = dict(env.get("reward", {}), lateral_weight=0.0)  # the progress term alone
    keys: tuple[str, ...] = ("lateral_error",)
    if recipe.features == "state":  # the state agent reads its observation from the record
        keys = tuple(dict.fromkeys((*keys, *STATE_FIELDS)))
    # env i runs train_tracks[i % len], "random" entries a new track at every reset
    return LineFollowEnv(
        num_envs=recipe.num_envs,
        track=list(recipe.train_tracks),
        info_keys=keys,
        **env,
    )


def make_modules(recipe: PPOTorchRLRecipe, device: torch.device) -> tuple[Any, Any, nets.Actor]:
    """TorchRL's actor (a Gaussian over the target action) and critic over ``"observation"``."""
    d = nets.input_size(recipe.as_dict())
    outputs = nets.output_size(recipe.as_dict())
    net = nets.Actor(d, recipe.net_arch, recipe.log_std_init, outputs).to(device)
    actor = ProbabilisticActor(
        TensorDictModule(net, in_keys=["observation"], out_keys=["loc", "scale"]),
        in_keys=["loc", "scale"],
        distribution_class=IndependentNormal,
        return_log_prob=True,
    )
    critic = ValueOperator(nets.Critic(d, recipe.net_arch).to(device), in_keys=["observation"])
    return actor, critic, net


_HALF_LOG_2PI = 0.5 * math.log(2 * math.pi)


class Rollouts:
    """Steps the env with the agent and keeps ``rollout`` steps of every env in preallocated
    tensors, laid out ``[N, T]`` as TorchRL's value estimators read them."""

    def __init__(self, recipe: PPOTorchRLRecipe, env: Any, device: torch.device) -> None:
        self.recipe, self.env, self.device = recipe, env, device
        n, t = recipe.num_envs, recipe.rollout
        self.agent = make_agent(n, recipe.as_dict())
        d = self.agent.frames.shape[0] if isinstance(self.agent, AgentState) else StateAgent.SIZE
        #: the record fields the agent reads (the state agent's), else none
        self.fields = STATE_FIELDS if isinstance(self.agent, StateAgent) else ()
        env.set_seed(recipe.seed)
        root = env.reset()
        self.obs = self.agent.observe(
            root["pixels"].numpy(), np.ones(n, dtype=bool), self._info(root)
        )
        self.observation = torch.zeros(n, t, d)
        self.next_observation = torch.zeros(n, t, d)
        self.action = torch.zeros(n, t, nets.output_size(recipe.as_dict()))
        self.log_prob = torch.zeros(n, t)
        self.reward = torch.zeros(n, t, 1)
        self.done = torch.zeros(n, t, 1, dtype=torch.bool)
        self.terminated = torch.zeros(n, t, 1, dtype=torch.bool)
        # numpy views of the same memory: the loop writes through them (no tensor indexing)
        self._np = {
            k: getattr(self, k).numpy()
            for k in ("observation", "next_observation", "action", "log_prob", "reward")
        }
        controls = 2 if recipe.env.get("control_speed") else 1
        self._step_td = TensorDict({"action": torch.zeros(n, controls)}, batch_size=[n])
        self.episode_return = np.zeros(n)
        #: returns of the episodes finished since the last validation
        self.finished: list[float] = []
        #: seconds spent in the env's step (the server and the adapter)
        self.env_s = 0.0

    def _info(self, td: Any) -> dict[str, np.ndarray] | None:
        """The record fields the agent reads, from a step's or a reset's TensorDict."""
        return {k: td[k].numpy() for k in self.fields} if self.fields else None

    def collect(self, net: nets.Actor) -> TensorDict:
        """``rollout`` steps of every env, the actions sampled from ``net``'s Gaussian (the
        distribution of the TorchRL actor that the loss reads: an independent normal, so the
        log-probability is the one :class:`~torchrl.objectives.ClipPPOLoss` computes)."""
        r = self.recipe
        n = r.num_envs
        torch.set_num_threads(r.rollout_threads)
        try:
            for t in range(r.rollout):
                self._step(net, t)
        finally:
            torch.set_num_threads(r.torch_threads)
        return TensorDict(
            {
                "observation": self.observation,
                "action": self.action,
                "action_log_prob": self.log_prob,
                "next": TensorDict(
                    {
                        "observation": self.next_observation,
                        "reward": self.reward,
                        "done": self.done,
                        "terminated": self.terminated,
                    },
                    batch_size=[n, r.rollout],
                ),
            },
            batch_size=[n, r.rollout],
        )

    def _step(self, net: nets.Actor, t: int) -> None:
        """Step ``t`` of the rollout: act on ``self.obs``, step the env, store the transition."""
        r, env, a = self.recipe, self.env, self._np
        step_td = self._step_td
        obs = self.obs
        a["observation"][:, t] = obs
        # the network called directly: a TensorDict actor's per-call overhead, 32 calls of
        # 256 rows per rollout, cost more than its arithmetic
        with torch.no_grad():
            loc, scale = net(torch.from_numpy(obs).to(self.device))
            noise = torch.randn_like(loc)
            action = loc + scale * noise
            # the normal's log-density at loc + scale · noise, in closed form
            log_prob = (-0.5 * noise.square() - scale.log() - _HALF_LOG_2PI).sum(-1)
        target = action.cpu().numpy()
        a["action"][:, t] = target
        a["log_prob"][:, t] = log_prob.cpu().numpy()
        step_td.set("action", torch.from_numpy(self.agent.act(target)))
        t0 = time.perf_counter()
        stepped, root = env.step_and_maybe_reset(step_td)
        self.env_s += time.perf_counter() - t0
        nxt = stepped["next"]
        done_t = nxt["done"]
        reward = peaked_reward(
            nxt["reward"].numpy()[:, 0], nxt["lateral_error"].numpy()[:, 0], r.reward_peak_m
        )
        # the next observation: the step's frame pushed in (an ended episode's last frame)
        next_obs = self.agent.observe(nxt["pixels"].numpy(), None, self._info(nxt))
        a["next_observation"][:, t] = next_obs
        a["reward"][:, t, 0] = reward * r.reward_scale
        self.done[:, t] = done_t
        self.terminated[:, t] = nxt["terminated"]
        self.episode_return += reward
        done = done_t.numpy()[:, 0]
        if done.any():
            self.finished += list(self.episode_return[done])
            self.episode_return[done] = 0.0
            # the new episodes' first frames (the server reset them inside the step)
            next_obs = self.agent.restart(root["pixels"].numpy(), done, self._info(root))
        self.obs = next_obs


def state_values(critic: torch.nn.Module, data: TensorDict) -> None:
    """Writes ``"state_value"`` and ``("next", "state_value")`` of a ``[N, T]`` rollout for
    :class:`~torchrl.objectives.value.GAE`, calling the critic once per observation: a step's next
    observation is the following step's observation, except where the episode ended (the ended
    episode's last frame) and at the rollout's last step, the only rows evaluated twice."""
    obs = data["observation"]
    nxt = data["next", "observation"]
    value = critic(obs)
    next_value = torch.empty_like(value)
    next_value[:, :-1] = value[:, 1:]
    own = data["next", "done"][..., 0].clone()
    own[:, -1] = True
    next_value[own] = critic(nxt[own])
    data.set("state_value", value)
    data.set(("next", "state_value"), next_value)


def compute_cost(
    recipe: PPOTorchRLRecipe, device: torch.device, repeats: int = 3
) -> dict[str, float]:
    """The network's cost per env-step, measured alone on random inputs: the rollout's forward
    pass (actor + critic, batch ``num_envs``) and the update (``epochs`` passes of forward and
    backward over minibatches), in µs per env-step. Their sum bounds the training rate."""
    actor, critic, net = make_modules(recipe, device)
    loss = ClipPPOLoss(actor, critic, clip_epsilon=recipe.clip_epsilon, normalize_advantage=True)
    loss.set_keys(sample_log_prob="action_log_prob")
    opt = torch.optim.Adam(loss.parameters(), lr=1e-4)
    n, t = recipe.num_envs, recipe.rollout
    d = nets.input_size(recipe.as_dict())
    obs = torch.randn(n, d, device=device)
    fwd = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        with torch.no_grad():
            for _ in range(t):
                net(obs)
                critic.module(obs)
        _sync(device)
        fwd.append((time.perf_counter() - t0) / (n * t))
    batch = TensorDict(
        {
            "observation": torch.randn(recipe.minibatch, d, device=device),
            "action": torch.randn(
                recipe.minibatch, nets.output_size(recipe.as_dict()), device=device
            )
            * 0.1,
            "action_log_prob": torch.zeros(recipe.minibatch, device=device),
            "advantage": torch.randn(recipe.minibatch, 1, device=device),
            "value_target": torch.randn(recipe.minibatch, 1, device=device),
        },
        batch_size=[recipe.minibatch],
    )
    upd = []
    steps = max(1, recipe.epochs * n * t // recipe.minibatch)
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(steps):
            out = loss(batch)
            total = out["loss_objective"] + out["loss_critic"] + out.get("loss_entropy", 0.0)
            opt.zero_grad()
            total.backward()
            opt.step()
        _sync(device)
        upd.append((time.perf_counter() - t0) / (n * t))
    f, u = 1e6 * min(fwd), 1e6 * min(upd)
    return {"forward_us": f, "update_us": u, "bound_steps_per_s": 1e6 / (f + u)}


def _sync(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize()


class Trainer:
    """One run: the networks, TorchRL's loss and advantage, and the :class:`~.runs.Run` that
    keeps the validation curve and the best model."""

    def __init__(self, recipe: PPOTorchRLRecipe, run: runs.Run) -> None:
        self.recipe, self.runlog = recipe, run
        self.out = run.out
        check_track_sets(recipe.train_tracks)
        if recipe.device == "cuda" and not torch.cuda.is_available():
            raise RuntimeError("--device cuda: torch sees no CUDA device here")
        self.device = torch.device(recipe.device)
        torch.manual_seed(recipe.seed)
        torch.set_num_threads(recipe.torch_threads)
        self.actor, self.critic, self.net = make_modules(recipe, self.device)
        self.critic_net = self.critic.module
        self.loss = ClipPPOLoss(
            self.actor,
            self.critic,
            clip_epsilon=recipe.clip_epsilon,
            entropy_coeff=recipe.entropy_coef,
            critic_coeff=recipe.value_coef,
            normalize_advantage=True,
        )
        self.loss.set_keys(sample_log_prob="action_log_prob")
        # the values come from state_values (each observation once), not from the estimator
        self.gae = GAE(
            gamma=recipe.gamma,
            lmbda=recipe.gae_lambda,
            value_network=None,
            average_gae=False,
        )
        self.opt = torch.optim.Adam(self.loss.parameters(), lr=recipe.learning_rate)
        e = recipe.env
        self.suite = validation_suite(
            recipe.eval_seeds,
            ("clean",),
            e["width"],
            e["height"],
            recipe.eval_duration_s,
            race=recipe.features == "state",
        )
        self.env_steps = 0
        self.update_s = 0.0
        #: the packages of this run, saved with every checkpoint
        self.versions = runs.versions("torch", "torchrl")

    def run(self) -> dict[str, Any]:
        r, run = self.recipe, self.runlog
        (self.out / "checkpoints").mkdir(parents=True, exist_ok=True)
        env = make_env(r)
        try:
            rollouts = Rollouts(r, env, self.device)
            next_eval = r.eval_every
            while self.env_steps < r.timesteps:
                if r.max_wall_s and run.elapsed() > r.max_wall_s:
                    break
                frac = 1.0 - self.env_steps / r.timesteps
                for g in self.opt.param_groups:
                    g["lr"] = r.learning_rate * frac
                data = rollouts.collect(self.net)
                self.env_steps += r.num_envs * r.rollout
                t0 = time.perf_counter()
                self.update(data)
                self.update_s += time.perf_counter() - t0
                if self.env_steps >= next_eval:
                    next_eval += r.eval_every
                    self.validate(run.elapsed(), rollouts)
            if run.needs_last_point(self.env_steps):
                self.validate(run.elapsed(), rollouts)
            env_s = rollouts.env_s
        finally:
            env.close()
        return run.rates(self.env_steps, env_s, self.update_s)

    def update(self, data: TensorDict) -> None:
        r = self.recipe
        dev = self.device
        data = data.to(dev) if dev.type != "cpu" else data
        with torch.no_grad():
            state_values(self.critic_net, data)
            self.gae(data)
        # only what the loss reads: each minibatch is a gather, and the next observations and
        # values would double its bytes
        keys = ("observation", "action", "action_log_prob", "advantage", "value_target")
        flat = data.select(*keys).reshape(-1)
        n = flat.shape[0]
        for _ in range(r.epochs):
            # one gather per epoch; the minibatches are then slices of it (views, no copies)
            shuffled = flat[torch.randperm(n, device=dev)]
            for i in range(0, n, r.minibatch):
                mb = shuffled[i : i + r.minibatch]
                out = self.loss(mb)
                total = out["loss_objective"] + out["loss_critic"]
                if "loss_entropy" in out.keys():
                    total = total + out["loss_entropy"]
                self.opt.zero_grad()
                total.backward()
                torch.nn.utils.clip_grad_norm_(self.loss.parameters(), r.max_grad_norm)
                self.opt.step()

    def controller(self) -> nets.TorchController:
        r = self.recipe.as_dict()
        actor = nets.Actor(nets.input_size(r), r["net_arch"], outputs=nets.output_size(r))
        actor.load_state_dict({k: v.cpu() for k, v in self.net.state_dict().items()})
        return nets.TorchController(actor, self.recipe.as_dict())

    def validate(self, wall_s: float, rollouts: Rollouts) -> None:
        figs: dict[str, Any] = dict(runs.figures(agent_contender(self.controller()), self.suite))
        returns = rollouts.finished[-200:]
        rollouts.finished = []
        figs.update(
            env_steps=self.env_steps,
            wall_s=round(wall_s, 1),
            train_return=round(float(np.mean(returns)), 2) if returns else None,
        )
        meta = {"validation": figs, "validation_tracks": list(VALIDATION_TRACKS)}
        meta["versions"] = self.versions
        if self.runlog.point(figs):
            nets.save_best(self.out, self.net, self.recipe.as_dict(), meta, self.env_steps)
            self.runlog.best_video(self.controller(), self.suite)


def train(out: str | Path, recipe: PPOTorchRLRecipe | None = None, **to_run: Any) -> dict[str, Any]:
    """Trains one agent under ``out`` (see the module's docstring for what it writes). ``to_run``
    goes to :class:`~linefollow.learn.runs.Run`: ``log`` (default stdout), ``started``, the
    ``time.perf_counter()`` that wall times and ``max_wall_s`` count from (default: now),
    ``logger`` and ``capture_video``."""
    recipe = recipe or PPOTorchRLRecipe()
    run = runs.Run(out, **to_run)
    trainer = Trainer(recipe, run)
    cost = compute_cost(recipe, trainer.device)
    run.write("laws.json", runs.law_figures(trainer.suite))
    run.say(
        f"network {list(recipe.net_arch)} on {nets.input_size(recipe.as_dict())} inputs:"
        f" forward {cost['forward_us']:.1f} µs + update {cost['update_us']:.1f} µs per env-step"
        f" (bound {cost['bound_steps_per_s']:,.0f} env-steps/s)"
    )
    return run.finish(trainer.run(), recipe.as_dict(), network=cost)
