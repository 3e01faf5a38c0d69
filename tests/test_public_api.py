"""What a user imports: the version, the error classes, the env ids."""

import importlib.metadata
import re
from pathlib import Path

import linefollow
import pytest
from linefollow import errors

ROOT = Path(__file__).resolve().parents[1]


def workspace_version() -> str:
    text = (ROOT / "Cargo.toml").read_text()
    section = text.split("[workspace.package]", 1)[1]
    return re.search(r'^version\s*=\s*"([^"]+)"', section, re.M).group(1)


def test_version_is_the_installed_distributions_and_the_workspaces():
    try:
        installed = importlib.metadata.version("linefollow")
    except importlib.metadata.PackageNotFoundError:
        pytest.skip(
            "linefollow is imported from the source tree, not installed (the test command installs "
            "it)"
        )
    assert linefollow.__version__ == installed == workspace_version()


def test_every_error_class_is_public_in_linefollow_errors_and_at_the_top():
    for name in errors.__all__:
        cls = getattr(errors, name)
        assert issubclass(cls, Exception), name
        assert cls.__module__ == "linefollow.errors", name
        assert getattr(linefollow, name) is cls, name


def test_server_not_found_raises_the_public_class(tmp_path):
    with pytest.raises(errors.ServerNotFoundError, match="not an executable file"):
        linefollow.find_server(str(tmp_path / "no-such-sim-server"))
