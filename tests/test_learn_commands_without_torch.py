"""The training commands where torch is missing: ``--help`` works, and a run ends with the
message naming the extra (exit 2), not a traceback. torch is hidden in the child
(``sys.modules["torch"] = None`` makes ``import torch`` fail): this holds whatever is installed."""

from __future__ import annotations

import subprocess
import sys

import pytest

HIDE_TORCH = (
    "import runpy, sys\n"
    "sys.modules['torch'] = None\n"
    "sys.argv = ['{module}', *{argv!r}]\n"
    "runpy.run_module('{module}', run_name='__main__', alter_sys=True)\n"
)

COMMANDS = [
    ("linefollow.learn.train", "ppo_torchrl"),
    ("linefollow.learn.pixel", "dagger"),
    ("linefollow.learn.teacher", "ppo_torchrl"),
]


def run_without_torch(module: str, argv: list[str]) -> subprocess.CompletedProcess[str]:
    code = HIDE_TORCH.format(module=module, argv=argv)
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("module,learner", COMMANDS)
def test_help_works_without_torch(module, learner):
    out = run_without_torch(module, ["--help"])
    assert out.returncode == 0, out.stderr
    assert f"usage: python -m {module}" in out.stdout
    assert "--capture-video" in out.stdout


@pytest.mark.parametrize("module,learner", COMMANDS)
def test_a_run_without_torch_names_the_extra_and_exits_2_without_a_traceback(
    module, learner, tmp_path
):
    out = run_without_torch(module, ["--out", str(tmp_path / "run"), "--max-wall-s", "1"])
    assert out.returncode == 2, (out.stdout, out.stderr)
    assert f"linefollow.learn.{learner} needs torch: pip install 'linefollow[train]'" in out.stderr
    assert "Traceback" not in out.stderr


@pytest.mark.parametrize("module,learner", COMMANDS)
def test_the_commands_run_under_a_runner_that_is_main_itself(module, learner, tmp_path):
    # python -m cProfile -m MODULE: sys.modules["__main__"] is cProfile's, not the shim's
    # (before: KeyError 'cProfile' from the shim)
    out = subprocess.run(
        [sys.executable, "-m", "cProfile", "-o", str(tmp_path / "p"), "-m", module, "--help"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr
    assert f"usage: python -m {module}" in out.stdout
