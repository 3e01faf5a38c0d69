#!/usr/bin/env python3
"""Fails when a locked dependency needs a newer Rust than the workspace declares.

Reads `cargo metadata --format-version 1 --locked` (run here, or a saved document given as the
first argument) and compares the largest `rust_version` of every package that is not a workspace
member with the members' own `rust-version` (the workspace's). Only one toolchain is installed
where CI runs, so this reads the declarations instead of building with the oldest compiler.
"""

from __future__ import annotations

import json
import subprocess
import sys
from typing import Any

Version = tuple[int, ...]


def parse(version: str) -> Version:
    """ "1.89" and "1.89.0" are the same minimum."""
    parts = [int(p) for p in version.split(".")]
    while len(parts) < 3:
        parts.append(0)
    return tuple(parts)


def check(metadata: dict[str, Any]) -> tuple[bool, str]:
    """(ok, report) for one `cargo metadata` document."""
    members = set(metadata["workspace_members"])
    declared: dict[str, str | None] = {}
    needs: list[tuple[Version, str]] = []
    for p in metadata["packages"]:
        if p["id"] in members:
            declared[p["name"]] = p.get("rust_version")
        elif p.get("rust_version"):
            needs.append((parse(p["rust_version"]), f"{p['name']} {p['version']}"))
    missing = sorted(name for name, v in declared.items() if not v)
    if missing:
        return False, f"workspace members without rust-version: {', '.join(missing)}"
    if len(set(map(parse, declared.values()))) != 1:
        return False, f"workspace members declare different rust-version: {declared}"
    ours = parse(next(iter(declared.values())))
    ours_text = next(iter(declared.values()))
    if not needs:
        return True, f"rust-version {ours_text}: no dependency declares one"
    top = max(v for v, _ in needs)
    top_text = ".".join(map(str, top))
    too_new = sorted(f"{who} needs {'.'.join(map(str, v))}" for v, who in needs if v > ours)
    if too_new:
        return False, (
            f"the workspace declares rust-version {ours_text}, but locked dependencies need up to "
            f"{top_text}:\n  "
            + "\n  ".join(too_new)
            + f"\nraise rust-version in Cargo.toml (and the README) to {top_text}"
        )
    at_top = sorted(who for v, who in needs if v == top)
    by = ", ".join(at_top[:3]) + (f" and {len(at_top) - 3} more" if len(at_top) > 3 else "")
    return (
        True,
        f"rust-version {ours_text} covers all {len(needs)} locked dependencies that declare one "
        f"(the newest need: {top_text}, by {by})",
    )


def main(argv: list[str]) -> int:
    if len(argv) > 1:
        with open(argv[1]) as f:
            metadata = json.load(f)
    else:
        out = subprocess.run(
            ["cargo", "metadata", "--format-version", "1", "--locked"],
            check=True,
            capture_output=True,
            text=True,
        ).stdout
        metadata = json.loads(out)
    ok, report = check(metadata)
    print(("msrv ok: " if ok else "msrv FAILED: ") + report)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
