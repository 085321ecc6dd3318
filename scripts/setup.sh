#!/usr/bin/env bash
# Create .venv (if missing) and install irw_gym with its training, test and Ray extras.
# torch comes as the CPU build 2.13.0 (on this machine kind pip takes it from a local file).
#
# Two things keep a fresh machine's setup short (measured in README, "Tests"):
# * --no-compile: pip does not byte-compile the tens of thousands of files of torch, Ray and the
#   rest at install time; Python compiles the modules a run imports, once, on first import.
# * the physics core's compiled kernels (numba, cached on disk beside the sources) are built in
#   the background, on the second core, while pip installs the training and Ray extras; the
#   first run (the tests' two workers, or the benchmark) then loads them instead of compiling.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv .venv
fi
. .venv/bin/activate
pipq() { python -m pip install -q --disable-pip-version-check --no-compile "$@" 2>&1 | grep -v "^WARNING: Location" || true; }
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
