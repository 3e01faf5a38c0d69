"""The README's Python quick start runs as written, and the package page carries the same one."""

import contextlib
import io
import re

from conftest import ROOT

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
