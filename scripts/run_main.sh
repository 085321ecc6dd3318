#!/usr/bin/env bash
# Set up (scripts/setup.sh) and run the main job on its shipped defaults: the benchmark of the
# learned policies against the passive eq.-(7) bogie, the sensor-only feedback controllers, the
# classical schedule and the two extremes
#   - on the envelope suite (configs/eval/envelope.yaml, 64 scenarios), with passive_best (the
#     best constant k_psi per scenario, from its stored table) and every shipped training seed
#     (agents/pretrained/seeds/: the README's mean +- sd over seeds), -> results/benchmark/envelope;
#   - on the default suite (configs/eval/default.yaml, 14 scenarios) -> results/benchmark/default.
# Extra arguments go to both irw-eval runs (e.g. --force to overwrite earlier results).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
. .venv/bin/activate
export MUJOCO_GL=${MUJOCO_GL:-egl}
BASE=single_axle,two_axle,coupled_eq7,classical,feedback,feedback_stiffness,feedback_flange_passive,feedback_stiffness_flange_passive
SEEDS=$(ls agents/pretrained/seeds/*.zip | paste -sd, -)
irw-eval --suite envelope --controllers "$BASE,passive_best,$SEEDS" --workers 2 --out results/benchmark/envelope "$@"
irw-eval --suite default --controllers "$BASE,learned_torque,learned_stiffness" --workers 2 \
  --out results/benchmark/default "$@"
python scripts/seeds_table.py results/benchmark/envelope/results.json
