#!/usr/bin/env bash
# Create .venv (if missing) and install irw_gym with its training, test and Ray extras.
# torch comes as the CPU build 2.13.0 (on this machine kind pip takes it from a local file).
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv .venv
fi
. .venv/bin/activate
python -m pip install -q --disable-pip-version-check --upgrade pip 2>&1 | grep -v "^WARNING: Location" || true
python -m pip install -q --disable-pip-version-check "torch==2.13.0" 2>&1 | grep -v "^WARNING: Location" || true
python -m pip install -q --disable-pip-version-check -e ".[train,dev,ray]" 2>&1 | grep -v "^WARNING: Location" || true
python -c "import irw_gym, torch, stable_baselines3, mujoco, gymnasium; print('irw_gym', irw_gym.__version__, '| torch', torch.__version__, '| mujoco', mujoco.__version__)"
