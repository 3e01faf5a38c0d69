#!/usr/bin/env python3
"""Checks python-client's stated Python floor against what the package index offers.

`requires-python = ">=3.X"` is right when the package's dependencies (and its test extra) resolve
to wheels for Python 3.X and do not for 3.(X-1). pip resolves for another interpreter version
with `--python-version` (binary wheels only, nothing installed), so this runs where only one
interpreter is installed. It checks resolution, not running the tests on 3.X: CI runs them on
the interpreter it has.
"""

from __future__ import annotations

import re
import subprocess
import sys
import tempfile
from pathlib import Path

import tomllib

PYPROJECT = Path(__file__).resolve().parents[1] / "python-client" / "pyproject.toml"


def floor_and_requirements(pyproject: Path) -> tuple[tuple[int, int], list[str]]:
    project = tomllib.loads(pyproject.read_text())["project"]
    m = re.fullmatch(r">=\s*3\.(\d+)", project["requires-python"].strip())
    if not m:
        raise SystemExit(f"requires-python must read '>=3.X', got {project['requires-python']!r}")
    extras = project["optional-dependencies"]

    def expand(extra: str) -> list[str]:
        # An extra may name the package's own extras (`linefollow[bench]`): those are not on the
        # index.
        out: list[str] = []
        for req in extras.get(extra, []):
            own = re.fullmatch(rf"{re.escape(project['name'])}\[([^\]]+)\]", req.strip())
            out += [r for e in own.group(1).split(",") for r in expand(e.strip())] if own else [req]
        return out

    return (3, int(m.group(1))), list(project["dependencies"]) + expand("test")


def resolves(requirements: list[str], version: tuple[int, int]) -> tuple[bool, str]:
    with tempfile.TemporaryDirectory() as target:
        r = subprocess.run(
            [
                sys.executable,
                "-m",
                "pip",
                "install",
                "--quiet",
                "--dry-run",
                "--ignore-installed",
                "--only-binary=:all:",
                "--python-version",
                f"{version[0]}.{version[1]}",
                "--target",
                target,
                *requirements,
            ],
            capture_output=True,
            text=True,
        )
    return r.returncode == 0, (r.stderr.strip().splitlines() or [""])[-1]


def main() -> int:
    floor, reqs = floor_and_requirements(PYPROJECT)
    below = (floor[0], floor[1] - 1)
    ok_at, why_at = resolves(reqs, floor)
    ok_below, _ = resolves(reqs, below)

    def name(v):
        return f"{v[0]}.{v[1]}"

    if not ok_at:
        print(
            f"python floor FAILED: requires-python says >={name(floor)}, but the dependencies do "
            f"not resolve there: {why_at}"
        )
        return 1
    if ok_below:
        print(
            f"python floor FAILED: the dependencies also resolve on {name(below)}: the real floor "
            f"is lower than >={name(floor)}"
        )
        return 1
    print(f"python floor ok: {' '.join(reqs)} resolve on {name(floor)} and not on {name(below)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
