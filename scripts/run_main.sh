#!/usr/bin/env bash
# Set up (scripts/setup.sh) and run the main job on its shipped defaults: the benchmark of the
# shipped learned policies against the passive eq.-(7) bogie, passive_best (the best constant
# k_psi per scenario, from the stored search table), the sensor-only feedback controllers, the
# classical schedule and the two extremes, on the default suite (configs/eval/default.yaml)
# and on the envelope suite (configs/eval/envelope.yaml): results/benchmark/{default,envelope}.
# Extra arguments go to both irw-eval runs (e.g. --force to overwrite earlier results).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
. .venv/bin/activate
export MUJOCO_GL=${MUJOCO_GL:-egl}
CONTROLLERS=single_axle,two_axle,coupled_eq7,passive_best,classical,classical_stiffness,feedback,feedback_stiffness,learned_torque,learned_stiffness
for suite in default envelope; do
  irw-eval --suite "$suite" --controllers "$CONTROLLERS" --workers 2 --out "results/benchmark/$suite" "$@"
done
