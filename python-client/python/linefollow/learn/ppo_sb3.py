"""PPO by stable-baselines3 on the camera's pixels (needs ``pip install linefollow[sb3]``).

What it does and why (the guide: ``docs/rl.md``; the runs: ``docs/results/ppo-sb3.md``):

- observation (:class:`~linefollow.learn.agent.AgentState`): by default ``"rows"``, the 80×60
  frame as 15 row bands (each minus the line through its two halves' medians and scaled by the
  frame's contrast, so a lighting offset, gain and shadow ramp cancel) for the last 2 frames, plus
  the applied ω, into an MLP policy (256, 256) with a separate value MLP; or
  ``"frames"``, 2 stacked frames + an ω plane into SB3's CnnPolicy;
- the network proposes a target ω; the action-rate limit (0.03 rad/s per step, part of the
  controller in training and evaluation) moves the applied ω towards it, so the effort is bounded;
- training reward: the env's progress term × max(0, 1 − |e| / 5 cm)
  (:func:`~linefollow.learn.reward.peaked_reward`): the env's (e / 0.25 m)² is too flat near the
  line to pay for millimetres; ``VecNormalize(norm_obs=False, norm_reward=True)``;
- ``target_kl`` stops an update that moves the policy too far (without it one update can
  collapse the policy); the learning rate decays linearly to 0;
- training on :data:`~linefollow.learn.tracks.SB3_TRAIN_TRACKS` × the suite's clean, lighting and
  sensor-noise conditions (one server each); every ``eval_every`` env-steps the deterministic
  policy runs on the validation tracks (disjoint from training, the held-out tracks and the
  suite; clean and lighting) and the best model so far (fewest lost, then lowest mean |e|) is kept.

    from linefollow.learn.ppo_sb3 import PPOSB3Recipe, train
    train(out="runs/ppo", recipe=PPOSB3Recipe(seed=0))
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import spaces

from ..errors import optional_dependency
from .recipes import PPOSB3Recipe

with optional_dependency("sb3", "linefollow.learn.ppo_sb3"):
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import VecNormalize
    from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from ..adapters._sb3_steps import SB3Steps
from ..evaluation import from_callable
from . import runs, tracks
from .agent import AgentState, RecipeController
from .reward import peaked_reward
from .tracks import (
    VALIDATION_TRACKS,
    check_track_sets,
    conditions_named,
)


class TrackMixVecEnv(VecEnv):
    """One SB3 ``VecEnv`` over several servers (one per training track), seen through the agent's
    frame stack and rate limiter: its actions are the network's targets."""

    def __init__(self, recipe: PPOSB3Recipe) -> None:
        self.recipe = recipe
        conditions = conditions_named(recipe.train_conditions)
        env = dict(recipe.env)
        if recipe.reward_peak_m > 0:
            env["reward"] = dict(env.get("reward", {}), lateral_weight=0.0)
        self.parts = [
            SB3Steps(recipe.envs_per_track, track=t, threads=1, **env, **c.env_options())
            for t in recipe.train_tracks
            for c in conditions
        ]
        n = sum(p.num_envs for p in self.parts)
        self.agent = AgentState.from_recipe(n, recipe.as_dict())
        if recipe.features == "frames":
            obs_space: spaces.Box = spaces.Box(0, 255, self.agent.frames.shape, np.uint8)
        else:
            obs_space = spaces.Box(-np.inf, np.inf, self.agent.frames.shape, np.float32)
        super().__init__(n, obs_space, spaces.Box(-1.0, 1.0, (1,), np.float32))
        self._targets: np.ndarray | None = None

    def reset(self) -> np.ndarray:
        seed = self._seeds[0] if self._seeds and self._seeds[0] is not None else self.recipe.seed
        frames = []
        for k, p in enumerate(self.parts):
            p.seed(int(seed) + 1000 * k)
            frames.append(p.reset())
        self._reset_seeds()
        self.reset_infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        return self.agent.observe(np.concatenate(frames), np.ones(self.num_envs, dtype=bool))

    def step_async(self, actions: np.ndarray) -> None:
        self._targets = np.asarray(actions)

    def step_wait(self):
        applied = self.agent.act(self._targets)
        i0 = 0
        # every server steps at once: all the actions go out before the first reply is awaited
        for p in self.parts:
            p.send(applied[i0 : i0 + p.num_envs])
            i0 += p.num_envs
        outs = [p.wait() for p in self.parts]
        frames = np.concatenate([o[0] for o in outs])
        rewards = np.concatenate([o[1] for o in outs])
        dones = np.concatenate([o[2] for o in outs])
        infos: list[dict[str, Any]] = [d for o in outs for d in o[3]]
        if self.recipe.reward_peak_m > 0:
            # infos of a done env describe the step that ended it (SB3Steps), as the reward does
            rewards = peaked_reward(
                rewards, np.array([d["lateral_error"] for d in infos]), self.recipe.reward_peak_m
            )
        before = self.agent.frames.buf.copy()
        obs = self.agent.observe(frames, dones)
        for i in np.flatnonzero(dones):
            # the last observation of the episode, as the agent would have seen it
            infos[i]["terminal_observation"] = self.agent.frames.last_with(
                before[i], infos[i]["terminal_observation"]
            )
        return obs, rewards, dones, infos

    def close(self) -> None:
        for p in self.parts:
            p.close()

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        return [getattr(self, attr_name) for _ in self._idx(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        raise AttributeError(
            f"cannot set {attr_name!r}: the environments' configuration is fixed when the servers "
            "start"
        )

    def env_method(
        self, method_name: str, *args: Any, indices: Any = None, **kwargs: Any
    ) -> list[Any]:
        raise NotImplementedError(f"env_method({method_name!r}): the environments live in servers")

    def env_is_wrapped(self, wrapper_class: Any, indices: Any = None) -> list[bool]:
        return [False for _ in self._idx(indices)]

    def _idx(self, indices: Any) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        return [indices] if isinstance(indices, int) else list(indices)


class PPOController(RecipeController):
    """A trained PPO network + the agent's frame stack and rate limiter, as a benchmark policy
    (:class:`~linefollow.learn.agent.RecipeController`)."""

    def __init__(self, model: Any, recipe: dict[str, Any], name: str = "ppo") -> None:
        super().__init__(recipe, name)
        # model: a PPO model or its policy (both have predict(obs, deterministic=True))
        self.model = model

    def targets(self, observations: np.ndarray) -> np.ndarray:
        targets, _ = self.model.predict(observations, deterministic=True)
        return np.asarray(targets)


def load(path: str | Path, name: str | None = None) -> PPOController:
    """A saved model (``.zip``, with or without its optimizer state; its recipe is in the ``.json``
    beside it) as a benchmark policy. Only the policy network is rebuilt: evaluation needs nothing
    else."""
    from stable_baselines3.common.save_util import load_from_zip_file

    path = Path(path)
    recipe_path = path.with_suffix(".json")
    if not recipe_path.is_file():
        raise FileNotFoundError(
            f"{recipe_path}: the recipe of {path.name} (stack, rate limit) must sit beside it"
        )
    recipe = json.loads(recipe_path.read_text())["recipe"]
    # the recipe's thread count (1): torch's default, one per core, spins on busy cores
    torch.set_num_threads(int(recipe.get("torch_threads", 1)))
    data, params, _ = load_from_zip_file(str(path), device="cpu")
    policy = data["policy_class"](
        data["observation_space"], data["action_space"], lambda _: 0.0, **data["policy_kwargs"]
    )
    missing, unexpected = policy.load_state_dict(params["policy"], strict=False)
    # a shipped model may leave out the value network (evaluation never reads it); nothing else
    absent = [k for k in missing if not _is_value_part(k)]
    if absent or unexpected:
        raise ValueError(
            f"{path.name}: the weights do not fit its policy (missing {absent}, unexpected "
            f"{unexpected})"
        )
    policy.set_training_mode(False)
    return PPOController(policy, recipe, name or path.stem)


def _is_value_part(key: str) -> bool:
    """Whether a policy weight belongs to the value function (only training reads it)."""
    return key.startswith(("value_net.", "mlp_extractor.value_net.", "vf_features_extractor."))


def strip_for_shipping(src: str | Path, dst: str | Path) -> Path:
    """Copies a saved model without what evaluation never reads: the optimizer state and the value
    network (together about half to two thirds of the file). :func:`load` accepts it; training
    cannot resume from it (keep the original for that)."""
    import io
    import zipfile

    dst = Path(dst)
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            if item.filename == "policy.optimizer.pth":
                continue
            data = zin.read(item.filename)
            if item.filename == "policy.pth":
                weights = torch.load(io.BytesIO(data), map_location="cpu", weights_only=True)
                buf = io.BytesIO()
                torch.save({k: v for k, v in weights.items() if not _is_value_part(k)}, buf)
                data = buf.getvalue()
            zout.writestr(item, data)
    return dst


def validation_suite(recipe: PPOSB3Recipe) -> Any:
    """The validation set as a benchmark suite at the training resolution (the recipe's
    ``eval_conditions``)."""
    return tracks.validation_suite(
        recipe.eval_seeds,
        recipe.eval_conditions,
        recipe.env["width"],
        recipe.env["height"],
        recipe.eval_duration_s,
    )


class ValidationCallback(BaseCallback):
    """Every ``every`` env-steps: the validation figures; saves the best model (fewest lost, then
    mean |e|)."""

    def __init__(self, recipe: PPOSB3Recipe, run: runs.Run) -> None:
        super().__init__()
        self.recipe, self.runlog = recipe, run
        self.out = run.out
        self.suite = validation_suite(recipe)
        self.next_eval = recipe.eval_every

    @property
    def curve(self) -> list[dict[str, Any]]:
        return self.runlog.curve

    @property
    def best(self) -> tuple[float, ...] | None:
        return self.runlog.best

    def _on_step(self) -> bool:
        if self.num_timesteps >= self.next_eval:
            self.next_eval += self.recipe.eval_every
            self.run_eval()
        return not (self.recipe.max_wall_s and self.runlog.elapsed() > self.recipe.max_wall_s)

    def run_eval(self) -> None:
        controller = PPOController(self.model, self.recipe.as_dict())
        figs: dict[str, Any] = dict(runs.figures(from_callable(controller, "ppo"), self.suite))
        figs.update(env_steps=int(self.num_timesteps), wall_s=round(self.runlog.elapsed(), 1))
        if self.runlog.point(figs):
            self.model.save(self.out / "best")
            write_recipe(self.out / "best.json", self.recipe, figs)


def _policy(recipe: PPOSB3Recipe) -> tuple[str, dict[str, Any]]:
    """SB3's policy class name and keywords for the recipe's observation."""
    if recipe.features == "frames":
        return "CnnPolicy", dict(
            share_features_extractor=False,
            log_std_init=recipe.log_std_init,
            features_extractor_kwargs=dict(features_dim=recipe.features_dim),
        )
    arch = list(recipe.net_arch)
    return "MlpPolicy", dict(
        net_arch=dict(pi=arch, vf=list(arch)), log_std_init=recipe.log_std_init
    )


def write_recipe(path: Path, recipe: PPOSB3Recipe, figures: dict[str, Any]) -> None:
    path.write_text(
        json.dumps(
            {
                "recipe": recipe.as_dict(),
                "validation_tracks": list(VALIDATION_TRACKS),
                "validation": figures,
                "versions": runs.versions("stable_baselines3", "torch", "gymnasium", "numpy"),
            },
            indent=1,
        )
    )


def train(
    out: str | Path, recipe: PPOSB3Recipe | None = None, log: Any = None, verbose: int = 0
) -> dict[str, Any]:
    """Trains one PPO agent; writes ``best.zip`` + ``best.json`` (the best validation model),
    ``last.zip`` and ``curve.json`` (env-steps → validation figures) under ``out``."""
    recipe = recipe or PPOSB3Recipe()
    run = runs.Run(out, log)
    torch.set_num_threads(recipe.torch_threads)
    check_track_sets(recipe.train_tracks)
    model, venv = build(recipe, verbose)
    cb = ValidationCallback(recipe, run)
    run.write("laws.json", runs.law_figures(cb.suite))
    try:
        model.learn(total_timesteps=recipe.timesteps, callback=cb)
        if run.needs_last_point(model.num_timesteps):
            cb.run_eval()
    finally:
        venv.close()
    model.save(run.out / "last")
    summary = {
        "wall_s": round(run.elapsed(), 1),
        "env_steps": int(model.num_timesteps),
        "best": run.best,
        "curve": run.curve,
    }
    run.write("summary.json", summary)
    return summary


def build(recipe: PPOSB3Recipe, verbose: int = 0) -> tuple[Any, VecNormalize]:
    """The recipe's PPO model and its environment (the servers are started; close the env)."""
    raw = TrackMixVecEnv(recipe)
    raw.seed(recipe.seed)
    venv = VecNormalize(raw, norm_obs=False, norm_reward=True, gamma=recipe.gamma)
    policy, policy_kwargs = _policy(recipe)
    if recipe.lr_schedule not in ("constant", "linear"):
        venv.close()
        raise ValueError(f"lr_schedule must be 'constant' or 'linear', got {recipe.lr_schedule!r}")
    lr0 = recipe.learning_rate
    learning_rate = (lambda remaining: lr0 * remaining) if recipe.lr_schedule == "linear" else lr0
    # the recipe's PPO settings, under SB3's names
    ppo_settings = ("n_steps", "batch_size", "n_epochs", "gamma", "gae_lambda", "clip_range")
    model = PPO(
        policy,
        venv,
        learning_rate=learning_rate,
        ent_coef=recipe.ent_coef,
        target_kl=recipe.target_kl,
        seed=recipe.seed,
        device="cpu",
        verbose=verbose,
        policy_kwargs=policy_kwargs,
        **{k: getattr(recipe, k) for k in ppo_settings},
    )
    return model, venv
