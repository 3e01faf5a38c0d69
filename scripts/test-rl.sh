#!/usr/bin/env bash
# The RL extras' tests, outside CI (torch and ray are large): SB3 in one venv, Ray RLlib in another
# (Ray pins gymnasium 1.2.2). Loads the shipped PPO model and evaluates it briefly, runs 2 RLlib
# iterations. Usage: scripts/test-rl.sh   (venvs in .venv-sb3 and .venv-rllib, created if missing)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -p sim-server
export LINEFOLLOW_SERVER="$PWD/target/release/sim-server" PYTHONPATH="$PWD/python-client/python"
[ -x .venv-sb3/bin/python ] || { python3 -m venv .venv-sb3; .venv-sb3/bin/pip install -q "stable-baselines3>=2.3,<3" "gymnasium>=1.4,<2" numpy iceoryx2==0.10.0 pytest; }
[ -x .venv-rllib/bin/python ] || { python3 -m venv .venv-rllib; .venv-rllib/bin/pip install -q "ray[rllib]" torch iceoryx2==0.10.0 pytest; }
date -u
for v in .venv-sb3 .venv-rllib; do
  $v/bin/python -c "import sys, importlib.metadata as m; print('$v', sys.version.split()[0], *(f'{p}=={m.version(p)}' for p in ('torch','gymnasium','numpy') + (('stable-baselines3',) if 'sb3' in '$v' else ('ray',))))"
done
echo "== SB3: the shipped model"
.venv-sb3/bin/python -m pytest -q -p no:cacheprovider tests_rl
echo "== SB3: the benchmark CLI on the shipped model (1 seed, 2 tracks, clean)"
.venv-sb3/bin/python -m linefollow.benchmark --policy models/ppo_linefollow.zip --tracks straight circle:radius=0.6 \
  --conditions clean --seeds 1 --no-plots --quiet --out runs/test-rl-benchmark
echo "== SB3: the benchmark CLI on the published recipe-7 model (1 seed, 1 track, clean)"
.venv-sb3/bin/python -m linefollow.benchmark --policy models/ppo_linefollow_recipe7.zip --tracks circle:radius=0.6 \
  --conditions clean --seeds 1 --no-plots --quiet --out runs/test-rl-benchmark-recipe7
echo "== RLlib: 2 PPO iterations, 2 env runners x 8 envs"
.venv-rllib/bin/python examples/train_rllib.py --env-runners 2 --envs-per-runner 8 --iterations 2 2>&1 | grep -E '^\{|Error'
echo "test-rl: all passed"
