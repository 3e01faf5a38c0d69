#!/usr/bin/env bash
# Every test of the project, from a fresh clone (this is the README's test command; .ci/run calls it).
#   1. the Rust workspace: unit tests, the paper's predictions, determinism, bad input;
#   2. the criterion benchmark compiles (it is run by hand: `cargo bench -p sim-server`);
#   3. the Python client, installed into .venv from ./python-client (maturin builds the
#      sim-server binary into the wheel), tested end to end against the real server.
set -euo pipefail
cd "$(dirname "$0")/.."

cargo test --workspace --locked
cargo bench -p sim-server --locked --no-run

python3 -m venv .venv
.venv/bin/python -m pip install --quiet --upgrade pip
.venv/bin/python -m pip install --quiet ./python-client pytest
.venv/bin/python -m pytest -q tests
