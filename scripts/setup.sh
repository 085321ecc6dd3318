#!/usr/bin/env bash
# Create .venv (if missing) and install irw_gym with its training, test and Ray extras.
# torch comes as the CPU build 2.13.0 (on this machine kind pip takes it from a local file).
# The physics core's compiled kernels (numba, cached on disk beside the sources; 40-55 s of one
# core on this machine kind) are built in the background while pip installs torch and the
# extras, so the first run (each of the tests' two workers, or the benchmark) loads them instead
# of compiling them. pip keeps byte-compiling what it installs: with PYTHONDONTWRITEBYTECODE set,
# as on this machine kind, Python would never write the byte-code of a module it imports.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv .venv
fi
. .venv/bin/activate
pipq() { python -m pip install -q --disable-pip-version-check "$@" 2>&1 | grep -v "^WARNING: Location" || true; }
pipq --upgrade pip
pipq -e .  # the core: numpy, numba, mujoco, gymnasium (what the kernels need)
# PYTHONPATH=. : the build reads the sources, not the editable install the next pip call replaces
PYTHONPATH=. MUJOCO_GL=${MUJOCO_GL:-egl} python -W ignore -c "
import gymnasium as gym
import irw_gym
for mode in ('torque', 'stiffness'):
    env = gym.make('irw_gym/CoupledBogie-v0', scenario='paper_curve_short', action_mode=mode)
    env.reset(seed=0)
    env.step(env.action_space.sample())
" > .venv/kernel_build.log 2>&1 &
build=$!
pipq "torch==2.13.0"
pipq -e ".[train,dev,ray]"
if ! wait "$build"; then
  cat .venv/kernel_build.log >&2
  echo "setup: building the compiled physics kernels failed (log above)" >&2
  exit 1
fi
python -c "import irw_gym, torch, stable_baselines3, mujoco, gymnasium; print('irw_gym', irw_gym.__version__, '| torch', torch.__version__, '| mujoco', mujoco.__version__)"
