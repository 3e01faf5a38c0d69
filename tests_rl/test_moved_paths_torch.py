"""The old import paths whose new modules need torch (TorchRL, stable-baselines3) warn, name the
new path, and give the new modules' objects; the documented commands under the old names run
without a warning (needs torch: scripts/test-rl.sh runs this, CI does not)."""

import importlib
import subprocess
import sys

import pytest

pytest.importorskip("torchrl")
pytest.importorskip("stable_baselines3")

from linefollow._deprecated import REMOVED_IN  # noqa: E402

#: old path -> (the new path the warning names, old name -> the new module and its name)
TORCH = {
    "linefollow.torchrl": ("linefollow.adapters.torchrl", {"LineFollowEnv": ("", "")}),
    "linefollow.learn.sb3": ("linefollow.adapters.sb3", {"LineFollowSB3VecEnv": ("", "")}),
    "linefollow.learn.train": (
        "linefollow.learn.ppo_torchrl",
        {
            "TrainRecipe": ("linefollow.learn.recipes", "PPOTorchRLRecipe"),
            "train": ("", ""),
            "Rollouts": ("", ""),
            "TRAIN_TRACKS": ("linefollow.learn.tracks", ""),
            "HELD_OUT_TRACKS": ("linefollow.learn.tracks", ""),
            "plot_curve": ("linefollow.learn.runs", ""),
            "process_started": ("linefollow.learn.runs", ""),
            "check_track_sets": ("linefollow.learn.tracks", ""),
        },
    ),
    "linefollow.learn.pixel": (
        "linefollow.learn.dagger",
        {
            "PixelRecipe": ("linefollow.learn.recipes", "DAggerRecipe"),
            "train": ("", ""),
            "Buffer": ("", ""),
            "teacher_target": ("", ""),
        },
    ),
    "linefollow.learn.ppo": (
        "linefollow.learn.ppo_sb3",
        {
            "Recipe": ("linefollow.learn.recipes", "PPOSB3Recipe"),
            "load": ("", ""),
            "PPOController": ("", ""),
        },
    ),
    "linefollow.learn.torch_agent": (
        "linefollow.learn.nets",
        {"load": ("", ""), "PixelNet": ("", ""), "FORMAT": ("", "")},
    ),
}


def fresh_import(name):
    sys.modules.pop(name, None)
    parent, _, child = name.rpartition(".")
    if hasattr(sys.modules.get(parent), child):
        delattr(sys.modules[parent], child)
    return importlib.import_module(name)


@pytest.mark.parametrize("old", sorted(TORCH))
def test_an_old_torch_path_warns_naming_the_new_one_and_gives_its_objects(old):
    new, names = TORCH[old]
    with pytest.warns(DeprecationWarning, match=f"{old} moved to {new}.*{REMOVED_IN}"):
        module = fresh_import(old)
    for name, (home, new_name) in names.items():
        expected = getattr(importlib.import_module(home or new), new_name or name)
        assert getattr(module, name) is expected, name


@pytest.mark.parametrize("command", ["linefollow.learn.train", "linefollow.learn.pixel"])
def test_the_documented_commands_run_under_their_names_without_a_warning(command):
    r = subprocess.run(
        [sys.executable, "-W", "error::DeprecationWarning", "-m", command, "--help"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr
    assert f"usage: python -m {command} [-h] --out OUT" in r.stdout
    assert "--max-wall-s" in r.stdout and "--seed" in r.stdout
