#!/usr/bin/env bash
# Each RL library's documented first use of the env (make it, check it, collect 2,000 steps, a few
# PPO updates), outside CI (torch and ray are large), in one venv per set of pins that agree:
#   .venv-torchrl  torch with TorchRL, Tianshou, skrl, stable-baselines3 (and the CleanRL pattern)
#   .venv-puffer   pufferlib-core (it pins its own torch)
#   .venv-rllib    Ray RLlib (it pins gymnasium 1.2.2)
# Each venv is created if missing. Every section runs; a summary with the versions ends the output
# and the exit status is non-zero if any section failed.
# Usage: scripts/test-rl.sh [SECTION ...]
#   (sections: torchrl tianshou skrl sb3 cleanrl puffer rllib train pixel race)
set -uo pipefail
cd "$(dirname "$0")/.."
cargo build --release -p sim-server || exit 1
export LINEFOLLOW_SERVER="$PWD/target/release/sim-server" PYTHONPATH="$PWD/python-client/python"
COMMON=("gymnasium>=1.4,<2" numpy iceoryx2==0.10.0 pytest)

venv() {  # venv DIR PACKAGE...: creates DIR with the packages unless it exists
  local dir=$1
  shift
  [ -x "$dir/bin/python" ] && return 0
  python3 -m venv "$dir" && "$dir/bin/pip" install -q "$@" || { rm -rf "$dir"; return 1; }
}

versions() {  # versions DIR PACKAGE...: one line, the interpreter's and each package's version
  local dir=$1
  shift
  "$dir/bin/python" - "$dir" "$@" <<'EOF'
import sys
from importlib import metadata as m

def v(p):
    try:
        return f"{p}=={m.version(p)}"
    except m.PackageNotFoundError:
        return f"{p} missing"

print(sys.argv[1], "python", sys.version.split()[0], *(v(p) for p in sys.argv[2:]))
EOF
}

SECTIONS=("$@")
[ ${#SECTIONS[@]} -eq 0 ] && SECTIONS=(torchrl tianshou skrl sb3 cleanrl puffer rllib train pixel race)
declare -A RESULT
run() {  # run NAME COMMAND...: one section, its outcome kept for the summary
  local name=$1
  shift
  echo "== $name"
  local t0=$SECONDS
  if "$@"; then RESULT[$name]="passed ($((SECONDS - t0)) s)"; else RESULT[$name]="FAILED"; fi
}

PYTEST=(-m pytest -q -p no:cacheprovider --disable-warnings)
TORCH_PKGS=(torch torchrl tensordict tianshou skrl stable-baselines3)
# the training's TensorBoard logger (train extra) and its video writer (viz extra)
WATCH_PKGS=(tensorboard imageio imageio-ffmpeg)
needs_torch=0
for s in "${SECTIONS[@]}"; do
  case $s in torchrl | tianshou | skrl | sb3 | cleanrl | train | pixel | race) needs_torch=1 ;; esac
done
if [ $needs_torch = 1 ]; then
  venv .venv-torchrl torch "torchrl>=0.14" tensordict "tianshou>=2" "skrl>=2" \
    "stable-baselines3>=2.3,<3" "${WATCH_PKGS[@]}" "${COMMON[@]}" \
    || echo "test-rl: could not create .venv-torchrl"
fi

watched() {  # the train and pixel sections log to TensorBoard and write videos: added to an older venv
  .venv-torchrl/bin/python -c "import tensorboard, imageio, imageio_ffmpeg" 2>/dev/null \
    || .venv-torchrl/bin/pip install -q "${WATCH_PKGS[@]}" || return 1
  .venv-torchrl/bin/python "${PYTEST[@]}" "$@"
}

sb3() {
  .venv-torchrl/bin/python "${PYTEST[@]}" tests_rl/test_sb3_first_use.py tests_rl/test_sb3_model.py \
    tests_rl/test_tensors.py || return 1
  echo "-- the benchmark CLI on the shipped model (1 seed, 2 tracks, clean)"
  .venv-torchrl/bin/python -m linefollow.benchmark --policy models/ppo_linefollow.zip \
    --tracks straight circle:radius=0.6 --conditions clean --seeds 1 --no-plots --quiet \
    --out runs/test-rl-benchmark || return 1
  echo "-- the benchmark CLI on the published recipe-7 model (1 seed, 1 track, clean)"
  .venv-torchrl/bin/python -m linefollow.benchmark --policy models/ppo_linefollow_recipe7.zip \
    --tracks circle:radius=0.6 --conditions clean --seeds 1 --no-plots --quiet \
    --out runs/test-rl-benchmark-recipe7
}

puffer() {
  venv .venv-puffer "pufferlib-core>=3.0.23" "${COMMON[@]}" || return 1
  .venv-puffer/bin/python "${PYTEST[@]}" tests_rl/test_pufferlib.py
}

rllib() {
  venv .venv-rllib "ray[rllib]" torch iceoryx2==0.10.0 pytest || return 1
  echo "-- 2 PPO iterations, 2 env runners x 8 envs"
  local out
  out=$(.venv-rllib/bin/python examples/train_rllib.py --env-runners 2 --envs-per-runner 8 \
    --iterations 2 2>&1)
  local rc=$?
  grep -E '^\{|Error' <<<"$out"
  return $rc
}

date -u
for s in "${SECTIONS[@]}"; do
  case $s in
    torchrl) run "TorchRL: native env, GymEnv by id, GymWrapper(make_vec(same_step)), the old paths" \
      .venv-torchrl/bin/python "${PYTEST[@]}" tests_rl/test_torchrl.py tests_rl/test_moved_paths_torch.py ;;
    tianshou) run "Tianshou: PPO on DummyVectorEnv of gym.make" \
      .venv-torchrl/bin/python "${PYTEST[@]}" tests_rl/test_tianshou.py ;;
    skrl) run "skrl: PPO, SequentialTrainer defaults, native vector env" \
      .venv-torchrl/bin/python "${PYTEST[@]}" tests_rl/test_skrl.py ;;
    sb3) run "SB3: check_env, make_vec_env + PPO CnnPolicy, the adapter, the shipped models" sb3 ;;
    cleanrl) run "CleanRL-style: make_vec / SyncVectorEnv + RecordEpisodeStatistics, PPO" \
      .venv-torchrl/bin/python "${PYTEST[@]}" tests_rl/test_cleanrl_style.py ;;
    puffer) run "PufferLib: native PufferEnv, PuffeRL" puffer ;;
    rllib) run "RLlib: PPO, new API stack, native vector env" rllib ;;
    train) run "linefollow.learn.train: a short run, its best.pt in the benchmark, time to skill, TensorBoard, videos" \
      watched tests_rl/test_train.py ;;
    pixel) run "linefollow.learn.pixel: a short DAgger run, the pixel agent in the benchmark, TensorBoard, videos; the measuring tools (compute bound, validation cost, --device, knobs, time to skill, bench row, sweep)" \
      watched tests_rl/test_pixel.py tests_rl/test_pixel_measuring.py ;;
    race) run "the race's learners: a short teacher run (PPO on the exact state) and a short driver run from it, both in the race and the standard suite" \
      watched tests_rl/test_race_learners.py tests_rl/test_driver_load.py ;;
    *) echo "test-rl: unknown section $s (torchrl tianshou skrl sb3 cleanrl puffer rllib train pixel race)"
      exit 2 ;;
  esac
done

echo "== summary ($(date -u '+%Y-%m-%d %H:%M UTC'))"
[ -x .venv-torchrl/bin/python ] && versions .venv-torchrl "${TORCH_PKGS[@]}" "${WATCH_PKGS[@]}" gymnasium numpy
[ -x .venv-puffer/bin/python ] && versions .venv-puffer pufferlib-core torch gymnasium numpy
[ -x .venv-rllib/bin/python ] && versions .venv-rllib ray torch gymnasium numpy
failed=0
for name in "${!RESULT[@]}"; do
  echo "${RESULT[$name]}: $name"
done | sort
for name in "${!RESULT[@]}"; do [ "${RESULT[$name]}" = FAILED ] && failed=1; done
if [ $failed = 1 ]; then
  echo "test-rl: some sections failed"
  exit 1
fi
echo "test-rl: all passed"
