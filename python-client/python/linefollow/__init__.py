"""Gymnasium environments for vision-based line following (Coulaud, Campion, Bastin & De Wan, 2005).

Quick start::

    import gymnasium as gym, linefollow
    env = gym.make("LineFollow-v1", track="circle:radius=0.8", width=80, height=60)
    obs, info = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
    envs = gym.make_vec("LineFollow-v1", num_envs=64, track="circle:radius=0.8")

The simulation runs in the Rust ``sim-server`` (bundled in the wheel), reached through iceoryx2
shared memory.
"""

from importlib.metadata import PackageNotFoundError, version

from gymnasium.envs.registration import register

from . import errors, policies
from ._protocol import PROTOCOL_VERSION
from ._server import find_server
from .env import LineFollowEnv
from .errors import (
    LineFollowError,
    MissingDependencyError,
    ProtocolMismatchError,
    ServerBusyError,
    ServerDiedError,
    ServerError,
    ServerNotFoundError,
    SnapshotError,
    StepInterruptedError,
)
from .vector import LineFollowVectorEnv

__all__ = [
    "LineFollowEnv",
    "LineFollowVectorEnv",
    "LineFollowError",
    "MissingDependencyError",
    "ProtocolMismatchError",
    "ServerBusyError",
    "ServerDiedError",
    "ServerError",
    "SnapshotError",
    "StepInterruptedError",
    "ServerNotFoundError",
    "PROTOCOL_VERSION",
    "errors",
    "find_server",
    "policies",
]

try:  # the installed distribution's version (maturin takes it from the workspace's Cargo.toml)
    __version__ = version("linefollow")
except PackageNotFoundError:  # imported from a source tree that was never installed
    __version__ = "0+unknown"

#: The env ids and their reward versions (``reward.version`` in EnvConfig; see CHANGELOG.md).
#: v1 (the default): the line is the reward's maximum on every curve; v0: the original reward,
#: which pays for cutting corners, kept so that old results can be reproduced.
ENV_IDS = {"LineFollow-v1": "v1", "LineFollow-v0": "v0"}

for _id, _reward in ENV_IDS.items():
    register(
        id=_id,
        entry_point="linefollow.env:LineFollowEnv",
        vector_entry_point="linefollow.vector:LineFollowVectorEnv",
        kwargs={"reward_version": _reward},
    )
