"""End-to-end tests of the Python client against the real `sim-server` (no mocks).

The server binary is found like users find it (bundled in the installed wheel, $LINEFOLLOW_SERVER,
target/release/sim-server, PATH). Small frames keep the suite fast on 2 cores.
"""

import glob
import os
import sys
from pathlib import Path

import gymnasium as gym
import pytest

ROOT = Path(__file__).resolve().parents[1]
try:
    import linefollow  # noqa: F401
except ImportError:  # running from the source tree without installing
    sys.path.insert(0, str(ROOT / "python-client" / "python"))
    import linefollow  # noqa: F401

#: A track that exists in every build, at a small resolution.
SMALL = dict(track="circle:radius=0.8", width=80, height=60)


def make_env(env_id, **kwargs):
    """``gym.make``, asserting gymnasium's deprecation warning where the id is the old
    ``LineFollow-v0`` (kept for the old reward; pytest makes that warning an error elsewhere)."""
    if env_id != "LineFollow-v0":
        return gym.make(env_id, **kwargs)
    with pytest.warns(DeprecationWarning, match="LineFollow-v0 is out of date"):
        return gym.make(env_id, **kwargs)


@pytest.fixture
def small():
    return dict(SMALL)


def shm_files():
    """This user's iceoryx2 shared-memory files (its namespace's node-id counter excepted)."""
    from linefollow import _protocol as P

    prefix = P.namespace(os.geteuid())["prefix"]
    return {p for p in glob.glob(f"/dev/shm/{prefix}*") if not p.endswith("global_mgmt")}


@pytest.fixture
def shm_snapshot():
    return shm_files()


def pytest_configure(config):
    config.addinivalue_line(
        "markers", "slow: repeats a fault scenario or soaks (deselect with -m 'not slow')"
    )
