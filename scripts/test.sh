#!/usr/bin/env bash
# Every test of the project, from a fresh clone (this is the README's test command; .ci/run calls it).
# It installs everything it needs itself (crates by cargo, Python packages into fresh venvs):
# --8<-- [start:steps]
#   0. the gates: cargo fmt, cargo clippy -D warnings (ruff format, ruff check and mypy come with
#      the first venv, in 6a);
#   1. the Rust toolchain floor: the workspace's rust-version against every locked dependency;
#   2. the Rust workspace: unit tests, the paper's predictions, determinism, bad input, the reward
#      (the golden frames twice: with the SIMD kernels and with the portable loops);
#   3. the criterion benchmark compiles (it is run by hand: `cargo bench -p sim-server`);
#   4. the Python client's wheel, built once (maturin puts the sim-server binary into it, and
#      tags it manylinux after its auditwheel check), and its sdist;
#   5. the stated Python floor (requires-python) against what the package index offers;
#   5b. Debian's chromium (as root), for the Rerun web viewer's screenshot test;
#   6. pytest end to end against the real server, once per supported gymnasium: the newest
#      (in .venv) and 1.2.2, the oldest supported (Ray RLlib pins it; in .venv-gym1.2.2);
#   7. the wheel installed into a fresh venv and stepped with no cargo or rustc on PATH;
#   8. the docs site: `mkdocs build --strict` (warnings, broken links included, fail it).
# --8<-- [end:steps]
set -euo pipefail
cd "$(dirname "$0")/.."

START=$SECONDS
section() { printf '\n========== %s  [%ds] ==========\n' "$*" "$((SECONDS - START))"; }

# A one-shot build gains nothing from incremental caches, and they are most of target/'s size
# (a CI run once died of a full disk in them). Debug info down to line tables, for the same reason.
export CARGO_INCREMENTAL=${CARGO_INCREMENTAL:-0}
export CARGO_PROFILE_DEV_DEBUG=${CARGO_PROFILE_DEV_DEBUG:-line-tables-only}
export CARGO_PROFILE_TEST_DEBUG=${CARGO_PROFILE_TEST_DEBUG:-line-tables-only}
echo "disk free where the build goes: $(df -h . | awk 'NR==2 {print $4}')"

# pytest's exit code 5 (no tests collected) is a failure too: say so instead of passing it by.
run_pytest() {
    local python=$1
    shift
    local rc=0
    "$python" -m pytest -q "$@" || rc=$?
    if [ "$rc" -eq 5 ]; then
        echo "pytest collected no tests: that is a failure" >&2
    fi
    return "$rc"
}

# A fresh venv with the wheel, its test extra, the plotting packages and any extra pins.
make_venv() {
    local dir=$1
    shift
    python3 -m venv --clear "$dir"
    "$dir/bin/python" -m pip install --quiet --upgrade pip
    # matplotlib and tqdm: named here until python-client has its `bench` extra
    local extras=test
    local plots=(matplotlib tqdm)
    if grep -Eq '^bench *=' python-client/pyproject.toml; then
        extras=test,bench
        plots=()
    fi
    "$dir/bin/python" -m pip install --quiet "linefollow[$extras] @ file://$WHEEL" "${plots[@]}" "$@"
    "$dir/bin/python" -c 'import gymnasium, linefollow, sys; print("python", sys.version.split()[0], "gymnasium", gymnasium.__version__, "linefollow", linefollow.__version__)'
}

section "0. Gates: cargo fmt --check, cargo clippy -D warnings"
cargo fmt --all --check
cargo clippy --workspace --all-targets --locked -- -D warnings

section "1. Rust toolchain floor (rust-version vs Cargo.lock)"
python3 scripts/check_msrv.py

section "2. Rust workspace tests"
cargo test --workspace --locked
# The randomized world's SIMD kernels must give the portable loops' bits: the golden frames again
# with the kernels turned off (the unit tests compare the kernels with the loops directly).
LINEFOLLOW_NO_SIMD=1 cargo test --workspace --locked --test golden_frames

section "3. criterion benchmark compiles"
cargo bench -p sim-server --locked --no-run

section "4. Python wheel (maturin, with the sim-server binary)"
WHEELS=$(mktemp -d)
trap 'rm -rf "$WHEELS"' EXIT
python3 -m venv --clear .venv
.venv/bin/python -m pip install --quiet --upgrade pip
# maturin's PEP 517 hook builds for this machine alone (tag `linux`) unless told otherwise, so that
# a build from the sdist works on any glibc; the distributable wheel asks for the platform tag
# that python-client/pyproject.toml declares (`compatibility`), and maturin's auditwheel check
# fails the build if the binary needs more than that tag allows.
TAG=$(python3 -c 'import tomllib; print(tomllib.load(open("python-client/pyproject.toml", "rb"))["tool"]["maturin"]["compatibility"])')
.venv/bin/python -m pip wheel --quiet --no-deps --wheel-dir "$WHEELS" \
    --config-settings=build-args="--compatibility $TAG" ./python-client
WHEEL=$(ls "$WHEELS"/linefollow-*.whl)
echo "built $(basename "$WHEEL")"
# The sdist builds from source: it must carry the whole Cargo workspace the binary needs.
.venv/bin/python -m pip install --quiet "maturin>=1.5,<2"
(cd python-client && ../.venv/bin/maturin sdist --out "$WHEELS" 2>&1 | tail -1)
SDIST=$(ls "$WHEELS"/linefollow-*.tar.gz)
tar -tzf "$SDIST" > "$WHEELS/sdist-files"
for f in Cargo.toml Cargo.lock protocol/src/lib.rs controllers/src/lib.rs sim-server/Cargo.toml; do
    grep -Eq "^linefollow-[^/]+/$f\$" "$WHEELS/sdist-files" || { echo "the sdist lacks $f" >&2; exit 1; }
done
echo "built $(basename "$SDIST")"

section "5. Python floor (requires-python vs the package index)"
.venv/bin/python scripts/check_python_floor.py

section "5b. Debian's chromium, for the Rerun web viewer's screenshot test"
# about 2 min here (apt-get update and some 30 packages); the test then must run, not skip
if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium chromium-driver >/dev/null
    export LINEFOLLOW_REQUIRE_CHROMIUM=1
else
    echo "not root with apt-get: the web viewer's screenshot test skips without chromium"
fi

section "6a. pytest, newest gymnasium (.venv)"
make_venv .venv
# The Python gates, configured in the root pyproject.toml (mypy needs the package's dependencies,
# which this venv has). The versions are pinned so that a new release cannot fail an old commit.
.venv/bin/python -m pip install --quiet "ruff==0.17.8" "mypy==2.5.0"
.venv/bin/ruff format --check .
.venv/bin/ruff check .
.venv/bin/mypy
run_pytest .venv/bin/python tests

section "6b. pytest, gymnasium 1.2.2 (.venv-gym1.2.2)"
make_venv .venv-gym1.2.2 "gymnasium==1.2.2"
run_pytest .venv-gym1.2.2/bin/python tests

section "7. the wheel without a Rust toolchain (.venv-norust)"
scripts/check_wheel_without_rust.sh "$WHEEL"

section "8. docs site (mkdocs build --strict, in .venv-docs)"
python3 -m venv --clear .venv-docs
.venv-docs/bin/python -m pip install --quiet --upgrade pip
.venv-docs/bin/python -m pip install --quiet -r docs/requirements.txt
NO_MKDOCS_2_WARNING=1 .venv-docs/bin/mkdocs build --strict --site-dir "$WHEELS/site"

section "all tests passed"
