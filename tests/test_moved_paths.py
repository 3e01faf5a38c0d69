"""The import paths that moved keep working for a while: each warns (DeprecationWarning, naming
the new path and the release that drops it) and gives the new modules' objects. The paths whose
new module needs torch, ray or pufferlib are checked in tests_rl/test_moved_paths_torch.py."""

import importlib
import subprocess
import sys

import linefollow.adapters._rllib_env
import linefollow.adapters._sb3_steps
import linefollow.learn.agent
import linefollow.learn.linear
import linefollow.learn.reward
import linefollow.learn.runs
import linefollow.learn.tracks
import pytest
from conftest import ROOT
from linefollow._deprecated import REMOVED_IN

#: old path -> (new path named in the warning, a name, the object it must give)
TORCH_FREE = {
    "linefollow.learn.ppo_core": (
        "linefollow.learn.agent",
        {
            "AgentState": linefollow.learn.agent.AgentState,
            "peaked_reward": linefollow.learn.reward.peaked_reward,
            "VALIDATION_TRACKS": linefollow.learn.tracks.VALIDATION_TRACKS,
            # ppo_core's TRAIN_TRACKS were the SB3 learner's
            "TRAIN_TRACKS": linefollow.learn.tracks.SB3_TRAIN_TRACKS,
            "summarize": linefollow.learn.runs.summarize,
            "check_disjoint": linefollow.learn.tracks.check_disjoint,
        },
    ),
    "linefollow.learn.learned": (
        "linefollow.learn.linear",
        {"LinearPixelPolicy": linefollow.learn.linear.LinearPixelPolicy},
    ),
    "linefollow.learn.train_tracks": (
        "linefollow.learn.tracks",
        {
            "TRAIN_TRACKS": linefollow.learn.tracks.TRAIN_TRACKS,
            "HELD_OUT_TRACKS": linefollow.learn.tracks.HELD_OUT_TRACKS,
        },
    ),
    "linefollow.learn.sb3_core": (
        "linefollow.adapters._sb3_steps",
        {"SB3Steps": linefollow.adapters._sb3_steps.SB3Steps},
    ),
    "linefollow.learn.rllib_core": (
        "linefollow.adapters._rllib_env",
        {"make_env": linefollow.adapters._rllib_env.make_env},
    ),
}


def fresh_import(name):
    sys.modules.pop(name, None)
    parent, _, child = name.rpartition(".")
    if hasattr(sys.modules.get(parent), child):
        delattr(sys.modules[parent], child)
    return importlib.import_module(name)


@pytest.mark.parametrize("old", sorted(TORCH_FREE))
def test_an_old_torch_free_path_warns_naming_the_new_one_and_gives_its_objects(old):
    new, names = TORCH_FREE[old]
    with pytest.warns(DeprecationWarning, match=f"{old} moved to {new}.*{REMOVED_IN}"):
        module = fresh_import(old)
    for name, obj in names.items():
        assert getattr(module, name) is obj, name
    with pytest.raises(AttributeError, match=f"moved to {new}"):
        module.no_such_name  # noqa: B018


def test_cemconfig_warns_and_is_cemrecipe():
    from linefollow.learn import cem

    with pytest.warns(DeprecationWarning, match="CEMConfig is now CEMRecipe"):
        assert cem.CEMConfig is cem.CEMRecipe


def test_the_warning_points_at_the_importing_line():
    # stacklevel: the warning names the user's file, so Python's default filter shows it in
    # __main__ and a user sees where to change the import
    code = (
        f"import sys; sys.path.insert(0, {str(ROOT / 'python-client' / 'python')!r})\n"
        "import warnings; warnings.simplefilter('always')\n"
        "import linefollow.learn.learned\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert "<string>:3: DeprecationWarning: linefollow.learn.learned moved to" in out.stderr
