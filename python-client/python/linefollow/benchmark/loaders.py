"""Saved policies as contenders: a :class:`~linefollow.learn.linear.LinearPixelPolicy` (``.npz``),
an agent of ``python -m linefollow.learn.train`` (``.pt``, with torch: the ``train`` extra) or a
PPO model (``.zip``, with the ``sb3`` extra). These sit above :mod:`linefollow.learn`, which
sits above :mod:`linefollow.evaluation`."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from ..evaluation import contenders
from ..evaluation.contenders import Contender, from_callable
from ..learn.agent import CONTROL_KEYS, agent_contender
from ..learn.linear import LinearPixelPolicy


def _contender(policy: Any, path: str | Path, name: str | None) -> Contender:
    c = from_callable(policy, name or Path(path).stem)
    c.description["file"] = str(path)
    return c


def from_file(path: str | Path, name: str | None = None) -> Contender:
    """A saved :class:`~linefollow.learn.linear.LinearPixelPolicy` (``.npz``)."""
    return _contender(LinearPixelPolicy.load(path), path, name)


#: What a user without the sb3 extra is told when asked to benchmark a PPO model.
SB3_HINT = (
    "benchmarking a stable-baselines3 model (.zip) needs the sb3 extra:"
    " pip install 'linefollow[sb3]' (torch, about 3 GB)"
)
#: What a user without torch is told when asked to benchmark a ``.pt`` agent.
TORCH_HINT = (
    "benchmarking an agent of linefollow.learn.train (.pt) needs torch:"
    " pip install 'linefollow[train]'"
)


def from_sb3_file(path: str | Path, name: str | None = None) -> Contender:
    """A PPO model saved by :mod:`linefollow.learn.ppo_sb3` (``.zip``, its recipe in the ``.json``
    beside it)."""
    try:
        from ..learn import ppo_sb3
    except ImportError as exc:
        raise ImportError(f"{SB3_HINT} ({exc})") from exc
    return _contender(ppo_sb3.load(path, name), path, name)


#: The env's action components, in order: ω always, then V (``control_speed``), then the pan
#: (``control_pan``).
CONTROLS = CONTROL_KEYS[:2]


def env_controls(env: dict[str, Any]) -> list[str]:
    """The action components the env of these options takes (``["ω", "V", "pan"]`` at most)."""
    return ["ω"] + [label for key, label in zip(CONTROLS, ("V", "pan")) if env.get(key)]


def check_action_size(path: str | Path, network_size: int, env: dict[str, Any]) -> None:
    """Refuses a driver whose network gives another number of action components than the env of
    its recipe takes, naming both sizes."""
    controls = env_controls(env)
    if network_size != len(controls):
        raise ValueError(
            f"{path}: the driver's network gives {network_size} action component(s), but the env"
            f" of its recipe takes {len(controls)} ({', '.join(controls)}; control_speed adds V,"
            " control_pan the pan): the driver does not fit these controls"
        )


def _network_output_size(state: dict[str, Any]) -> int:
    """The output size of a saved network: the rows of its last weight matrix (the actor's
    layers are saved in order)."""
    matrices = [v for k, v in state.items() if k.endswith("weight") and len(v.shape) == 2]
    if not matrices:
        raise ValueError("the saved actor has no weight matrix")
    return int(matrices[-1].shape[0])


def from_torch_file(path: str | Path, name: str | None = None) -> Contender:
    """An agent saved by :mod:`linefollow.learn.ppo_torchrl` or :mod:`linefollow.learn.dagger`
    (``.pt``; torch only). The recipe's env controls (``control_speed``, ``control_pan``) become
    the contender's; a network whose action size does not match them is refused here, before
    any episode runs."""
    try:
        import torch

        from ..learn import nets
    except ImportError as exc:
        raise ImportError(f"{TORCH_HINT} ({exc})") from exc
    data = torch.load(Path(path), map_location="cpu", weights_only=True)
    if isinstance(data, dict) and isinstance(data.get("actor"), dict) and "recipe" in data:
        env = dict(json.loads(data["recipe"]).get("env", {}))
        check_action_size(path, _network_output_size(data["actor"]), env)
    else:
        env = {}
    c = agent_contender(nets.load(path, name), name or Path(path).stem)
    c.description["file"] = str(path)
    return c


def resolve(spec: Any) -> Contender:
    """A contender from a law's name, a saved policy file (``.npz``, ``.pt`` or a PPO ``.zip``), a
    contender or a callable (names and callables as
    :func:`linefollow.evaluation.contenders.resolve`)."""
    if isinstance(spec, (str, Path)):
        s = str(spec)
        if s in contenders.NAMED:
            return contenders.NAMED[s]()
        if Path(s).is_file():
            if s.endswith(".zip"):
                return from_sb3_file(s)
            return from_torch_file(s) if s.endswith(".pt") else from_file(s)
        raise ValueError(
            f"unknown policy {s!r}: give one of {sorted(contenders.NAMED)} or the path of a saved"
            " policy (.npz, a .pt agent, or a PPO .zip)"
        )
    return contenders.resolve(spec)
