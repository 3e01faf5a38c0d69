"""The torch learners' networks, their file (``.pt``) and the benchmark controller that loads it
(torch only: no TorchRL, no SB3): :class:`Actor` and :class:`Critic` of
:mod:`~linefollow.learn.ppo_torchrl`, :class:`PixelNet` of :mod:`~linefollow.learn.dagger`.

The controller is the network plus :class:`~linefollow.learn.agent.AgentState` (the row bands
of the last frames, the applied ω and the action-rate limit), the same object in training and in
evaluation, so what is evaluated is what was trained.

The file is ``torch.save`` of a dict of tensors and strings only, read back with
``weights_only=True`` (no pickled code): ``format``, ``format_version``, ``recipe`` (JSON: every
setting the agent needs) and ``actor`` (the policy network's weights).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import optional_dependency

with optional_dependency("train", "linefollow.learn.nets"):
    import torch
    from torch import nn

from .agent import AgentState, RecipeController, StateAgent

FORMAT = "linefollow-torch-agent"
FORMAT_VERSION = 1


def mlp(inputs: int, hidden: Sequence[int], outputs: int) -> nn.Sequential:
    """tanh MLP; the last layer's weights start small (a near-zero first policy and value)."""
    layers: list[nn.Module] = []
    width = inputs
    for h in hidden:
        layers += [nn.Linear(width, h), nn.Tanh()]
        width = h
    last = nn.Linear(width, outputs)
    nn.init.orthogonal_(last.weight, 0.01)
    nn.init.zeros_(last.bias)
    return nn.Sequential(*layers, last)


class Actor(nn.Module):
    """Observation → (loc, scale) of a Gaussian over the target action; the scale is one learned
    parameter (state-independent, as SB3's and CleanRL's PPO)."""

    def __init__(
        self, inputs: int, hidden: Sequence[int], log_std_init: float = -2.0, outputs: int = 1
    ) -> None:
        super().__init__()
        self.body = mlp(inputs, hidden, outputs)
        self.log_std = nn.Parameter(torch.full((outputs,), float(log_std_init)))

    def forward(self, observation: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        loc = self.body(observation)
        return loc, self.log_std.exp().expand_as(loc)


class Critic(nn.Module):
    def __init__(self, inputs: int, hidden: Sequence[int]) -> None:
        super().__init__()
        self.body = mlp(inputs, hidden, 1)

    def forward(self, observation: torch.Tensor) -> torch.Tensor:
        out: torch.Tensor = self.body(observation)
        return out


class PixelNet(nn.Module):
    """The raw-pixel agent of :mod:`linefollow.learn.dagger`: the frame stack ``(N, H, W, stack +
    1) uint8`` (the last channel, the ω plane, is not read: a student that sees its own command
    learns to copy it) → (loc, scale) of the target action, as :class:`Actor`.

    Each frame is cropped to the rows ``crop_rows`` (first, end; () all), normalized by its own
    mean and spread (a lighting gain and offset cancel), then a 4×4 stride-4 convolution (patches
    of the frame), 3×3 stride-2 ones (one per further entry of ``channels``) and a hidden layer.
    """

    def __init__(
        self,
        stack: int,
        channels: Sequence[int],
        hidden: int,
        height: int,
        width: int,
        crop_rows: Sequence[int] = (),
        outputs: int = 1,
    ) -> None:
        super().__init__()
        self.stack = stack
        self.rows = slice(*crop_rows) if crop_rows else slice(None)
        if crop_rows:
            height = crop_rows[1] - crop_rows[0]
        layers: list[nn.Module] = []
        c_in = stack
        for i, c in enumerate(channels):
            layers += [
                nn.Conv2d(c_in, c, 4, 4) if i == 0 else nn.Conv2d(c_in, c, 3, 2, 1),
                nn.ReLU(),
            ]
            c_in = c
        self.convs = nn.Sequential(*layers, nn.Flatten())
        flat = int(self.convs(torch.zeros(1, stack, height, width)).shape[1])
        self.head = nn.Sequential(nn.Linear(flat, hidden), nn.ReLU(), nn.Linear(hidden, outputs))
        nn.init.zeros_(self.head[-1].bias)

    @classmethod
    def from_recipe(cls, recipe: dict[str, Any]) -> PixelNet:
        e = recipe["env"]
        return cls(
            recipe["stack"],
            recipe["channels"],
            recipe["hidden"],
            e["height"],
            e["width"],
            recipe.get("crop_rows", ()),
            output_size(recipe),
        )

    def forward(self, observation: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        x = observation[:, self.rows, :, : self.stack].permute(0, 3, 1, 2).contiguous().float()
        # by hand: x.std(dim=(2, 3)) is several times slower on the CPU
        flat = x.flatten(2)
        centred = flat - flat.mean(dim=2, keepdim=True)
        spread = centred.square().mean(dim=2, keepdim=True).sqrt()
        # + 4 grey levels: a frame of noise alone (no line in view) is not blown up
        loc = self.head(self.convs((centred / (spread + 4.0)).view_as(x)))
        return loc, torch.zeros_like(loc)


def input_size(recipe: dict[str, Any]) -> int:
    """The length of the agent's observation for a recipe (row bands × stack + the applied ω; the
    state's :data:`~linefollow.learn.agent.StateAgent.SIZE`)."""
    if recipe.get("features") == "state":
        return StateAgent.SIZE
    agent = AgentState.from_recipe(1, recipe)
    return int(agent.frames.shape[0])


def output_size(recipe: dict[str, Any]) -> int:
    """The number of targets the recipe's network gives: 2 (ω and V) for the state agent's
    residual and the driver's curvature and speed, 1 (ω) otherwise."""
    return 2 if recipe.get("action") in ("residual", "drive") else 1


def save(path: str | Path, actor: nn.Module, recipe: dict[str, Any], meta: dict[str, Any]) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    state = {k: v.detach().cpu().clone() for k, v in actor.state_dict().items()}
    torch.save(
        {
            "format": FORMAT,
            "format_version": FORMAT_VERSION,
            "recipe": json.dumps(recipe),
            "meta": json.dumps(meta),
            "actor": state,
        },
        path,
    )
    return path


def save_best(
    out: Path, net: nn.Module, recipe: dict[str, Any], meta: dict[str, Any], env_steps: int
) -> None:
    """A new best of a run: ``out/best.pt``, and a copy in ``out/checkpoints/`` named by its
    env-steps (from which :mod:`linefollow.learn.skill` measures the time to skill)."""
    save(out / "best.pt", net, recipe, meta)
    save(out / "checkpoints" / f"best-{env_steps:09d}.pt", net, recipe, meta)


class TorchController(RecipeController):
    """A saved agent as a benchmark policy (:class:`~linefollow.learn.agent.RecipeController`):
    deterministic, the Gaussian's mean.

    The network runs on ``threads`` torch threads (default 1), the caller's setting restored
    after each call: on a batch of a few envs with the server busy on the same cores, two threads
    made a 20 s episode of the pixel agent 77 s instead of 4.7 s on the 2-core machine.
    """

    def __init__(
        self, actor: nn.Module, recipe: dict[str, Any], name: str = "agent", threads: int = 1
    ) -> None:
        super().__init__(recipe, name)
        self.actor = actor.eval()
        self.threads = threads

    def targets(self, observations: np.ndarray) -> np.ndarray:
        before = torch.get_num_threads()
        if before != self.threads:
            torch.set_num_threads(self.threads)
        try:
            with torch.no_grad():
                loc, _ = self.actor(torch.from_numpy(observations))
        finally:
            if before != self.threads:
                torch.set_num_threads(before)
        out: np.ndarray = loc.numpy()
        return out


def load(path: str | Path, name: str | None = None) -> TorchController:
    """A file written by :func:`save` as a benchmark policy; refuses other formats."""
    path = Path(path)
    data = torch.load(path, map_location="cpu", weights_only=True)
    if (
        not isinstance(data, dict)
        or data.get("format") != FORMAT
        or data.get("format_version") != FORMAT_VERSION
    ):
        raise ValueError(f"{path} is not a {FORMAT} v{FORMAT_VERSION} file")
    recipe = json.loads(data["recipe"])
    actor: nn.Module
    if recipe.get("network") == "cnn":
        actor = PixelNet.from_recipe(recipe)
    else:
        actor = Actor(input_size(recipe), recipe["net_arch"], outputs=output_size(recipe))
    actor.load_state_dict(data["actor"])
    controller = TorchController(actor, recipe, name or path.stem)
    controller.meta["training"] = json.loads(data.get("meta", "{}"))
    return controller
