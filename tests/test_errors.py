"""The error classes' one base, their built-in parents, and the helper every optional import goes
through (it names the package that failed and the extra that installs it)."""

import subprocess
import sys

import gymnasium as gym
import linefollow
import pytest
from conftest import ROOT
from linefollow import errors
from linefollow.errors import LineFollowError, MissingDependencyError, optional_dependency

#: each class and the built-in parent it had before the common base
BUILT_IN_PARENTS = {
    errors.ServerDiedError: RuntimeError,
    errors.ProtocolMismatchError: RuntimeError,
    errors.ServerError: RuntimeError,
    errors.SnapshotError: ValueError,
    errors.ServerBusyError: RuntimeError,
    errors.StepInterruptedError: RuntimeError,
    errors.ServerNotFoundError: FileNotFoundError,
    errors.MissingDependencyError: ImportError,
}


def test_every_error_class_derives_from_linefollowerror_and_keeps_its_built_in_parent():
    classes = {getattr(errors, n) for n in errors.__all__} - {LineFollowError}
    assert classes == set(BUILT_IN_PARENTS)
    for cls, parent in BUILT_IN_PARENTS.items():
        assert issubclass(cls, LineFollowError) and issubclass(cls, parent), cls
        with pytest.raises(parent):  # an old `except RuntimeError` (ValueError, ...) still catches
            raise cls("x") if cls is not MissingDependencyError else cls("x", "p", "e")


def test_a_missing_package_raises_gymnasiums_dependencynotinstalled_naming_package_and_extra():
    with pytest.raises(gym.error.DependencyNotInstalled) as e:
        with optional_dependency("sb3", "linefollow.some_module"):
            import linefollow_no_such_package  # noqa: F401
    err = e.value
    assert isinstance(err, ImportError) and isinstance(err, LineFollowError)
    assert (err.package, err.extra) == ("linefollow_no_such_package", "sb3")
    assert str(err).startswith(
        "linefollow.some_module needs linefollow_no_such_package: pip install 'linefollow[sb3]'"
    )
    assert isinstance(err.__cause__, ModuleNotFoundError)  # the original error is kept


def test_the_helper_names_the_submodule_s_package_not_the_first_import():
    # torch imports here (a stand-in module), tensordict does not: the message names tensordict
    code = (
        "import sys, types\n"
        "sys.modules['torch'] = types.ModuleType('torch')\n"
        "sys.modules['tensordict'] = None\n"
        f"sys.path.insert(0, {str(ROOT / 'python-client' / 'python')!r})\n"
        "from linefollow.errors import optional_dependency\n"
        "try:\n"
        "    with optional_dependency('torchrl', 'linefollow.adapters.torchrl'):\n"
        "        import torch\n"
        "        from tensordict import TensorDict\n"
        "except ImportError as e:\n"
        "    print(type(e).__name__, e.package, e.extra)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["MissingDependencyError", "tensordict", "torchrl"]


def test_a_nested_helpers_error_passes_through_the_outer_one_unchanged():
    with pytest.raises(MissingDependencyError) as first:
        with optional_dependency("train", "a"):
            import linefollow_no_such_package  # noqa: F401
    # a nested helper's error keeps the inner module's message, not the outer one's
    with pytest.raises(MissingDependencyError) as e:
        with optional_dependency("sb3", "outer"):
            raise first.value
    assert e.value is first.value


def test_linefollowerror_and_missingdependencyerror_are_public_at_the_top():
    assert linefollow.LineFollowError is LineFollowError
    assert linefollow.MissingDependencyError is MissingDependencyError
