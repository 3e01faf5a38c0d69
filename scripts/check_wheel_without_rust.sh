#!/usr/bin/env bash
# The wheel installs and runs on a machine with no Rust toolchain: `check_wheel_without_rust.sh
# WHEEL` checks that it is manylinux-tagged, installs it into a fresh venv (.venv-norust), then,
# with an empty PATH (so no cargo or rustc can be found) and from outside the source tree, makes
# and steps an env whose server binary must be the one the wheel installed.
set -euo pipefail
cd "$(dirname "$0")/.."
WHEEL=$(realpath "$1")
case "$(basename "$WHEEL")" in
    *-manylinux_*) ;;
    *) echo "the wheel is not manylinux-tagged: $(basename "$WHEEL")" >&2; exit 1 ;;
esac
VENV=$PWD/.venv-norust
python3 -m venv --clear "$VENV"
"$VENV/bin/python" -m pip install --quiet --upgrade pip
"$VENV/bin/python" -m pip install --quiet "$WHEEL"

EMPTY=$(mktemp -d)
trap 'rm -rf "$EMPTY"' EXIT
cd "$EMPTY"
env -i PATH="$EMPTY" HOME="$EMPTY" VENV="$VENV" /bin/bash -c '
    if command -v cargo || command -v rustc; then
        echo "cargo or rustc is on PATH: this check needs them absent" >&2
        exit 1
    fi
    exec "$VENV/bin/python" - <<"PY"
import shutil
import sys

import gymnasium as gym
import linefollow

assert shutil.which("cargo") is None and shutil.which("rustc") is None
server = linefollow.find_server()
assert server.startswith(sys.prefix), f"the server is not the wheel'"'"'s: {server}"
env = gym.make("LineFollow-v1", width=80, height=60)
obs, info = env.reset(seed=0)
for _ in range(10):
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
assert obs.shape == (60, 80, 1) and info["step"] == 10, (obs.shape, info["step"])
env.close()
print(f"10 steps with no Rust toolchain, server {server}")
PY
'
