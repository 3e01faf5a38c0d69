"""The README's Python quick start runs as written and prints what the README says, the package
page carries the same one, the install routes paste whole, and the main command's output is the
one shown."""

import contextlib
import io
import re
import subprocess

from conftest import ROOT
from linefollow import find_server

#: The pages that tell how to install.
INSTALL_PAGES = ("README.md", "docs/getting-started.md", "python-client/README.md")

QUICKSTART = re.compile(
    r"<!-- --8<-- \[start:quickstart\] -->\n```python\n(.*?)```\n"
    r"<!-- --8<-- \[end:quickstart\] -->",
    re.S,
)


def quickstart():
    match = QUICKSTART.search((ROOT / "README.md").read_text())
    assert match, "README.md has no quick start between its quickstart markers"
    return match.group(1)


def test_the_package_page_has_the_readmes_quick_start():
    assert f"```python\n{quickstart()}```" in (ROOT / "python-client" / "README.md").read_text()


def test_the_readmes_quick_start_runs_and_follows_the_line():
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(quickstart(), "README.md quick start", "exec"), {"__name__": "quickstart"})
    printed = re.fullmatch(r"after 10 s: (-?\d+\.\d) mm from the line\n", out.getvalue())
    assert printed, out.getvalue()
    for page in ("README.md", "python-client/README.md"):  # the output shown beside it
        assert f"It prints `{printed.group(0).strip()}`" in (ROOT / page).read_text(), page
    # k·Z settles inside a 0.8 m circle, a few centimetres from the line, never lost in 10 s
    assert 0.0 < abs(float(printed.group(1))) < 60.0


def test_the_install_lines_name_the_wheels_declared_platform_tag():
    pyproject = (ROOT / "python-client" / "pyproject.toml").read_text()
    tag = re.search(r'^compatibility = "(manylinux_[0-9_]+)"$', pyproject, re.M)
    assert tag, "python-client/pyproject.toml declares no manylinux compatibility"
    for page in ("README.md", "docs/getting-started.md", "python-client/README.md"):
        text = (ROOT / page).read_text()
        assert f'--compatibility {tag.group(1)}"' in text, page
        assert f"{tag.group(1)}_x86_64.whl" in text, page


def _compatibility():
    pyproject = (ROOT / "python-client" / "pyproject.toml").read_text()
    return re.search(r'^compatibility = "(manylinux_[0-9_]+)"$', pyproject, re.M).group(1)


def test_the_wheel_to_install_is_the_file_the_build_writes():
    # the workspace's version (maturin reads it): the first `version =` of the root Cargo.toml
    version = re.search(r'^version = "([^"]+)"$', (ROOT / "Cargo.toml").read_text(), re.M).group(1)
    wheel = f"dist/linefollow-{version}-py3-none-{_compatibility()}_x86_64.whl"
    for page in INSTALL_PAGES:
        assert f'pip install "{wheel}[bench]"' in (ROOT / page).read_text(), page
    ignored = (ROOT / ".gitignore").read_text().splitlines()
    assert "/dist/" in ignored  # where `pip wheel -w dist` writes it


def test_each_install_route_starts_from_a_fresh_venv():
    readme = (ROOT / "README.md").read_text()
    section = readme.split("## Install\n")[1].split("\n## ")[0]
    routes = re.findall(r"```sh\n(.*?)```", section, re.S)
    assert len(routes) == 2, routes
    for route in routes:
        assert route.startswith("python3 -m venv .venv && . .venv/bin/activate\n"), route
        assert "#" not in route  # no comments: zsh, without interactive comments, would run them


def test_the_pages_spell_each_wheel_tag_one_way():
    allowed = {f"{_compatibility()}_x86_64", "linux_x86_64"}
    for page in INSTALL_PAGES:
        tags = re.findall(r"tag(?:ged)? `([^`]+)`", (ROOT / page).read_text())
        assert tags and set(tags) <= allowed, (page, tags)


def test_the_main_commands_summary_line_and_files_are_the_ones_shown(tmp_path):
    out = tmp_path / "paper"
    run = subprocess.run(
        [find_server(), "run", "--out", str(out), "--quiet"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, run.stderr
    summary = run.stdout.strip().splitlines()[-1].replace(str(out), "runs/paper")
    readme = (ROOT / "README.md").read_text()
    main = readme.split("## The main command\n")[1].split("\n## ")[0]
    for page, text in (("README.md", main), ("docs/cli.md", (ROOT / "docs/cli.md").read_text())):
        assert f"```text\n{summary}\n```" in text, page
    named = set(re.findall(r"`(\w+\.(?:json|csv|png))`", main))
    written = {p.name for p in out.iterdir()}
    # speed.png is named as written only where the speed varies: not by this constant-speed run
    assert "speed.png" not in written
    assert named == written | {"speed.png"}
