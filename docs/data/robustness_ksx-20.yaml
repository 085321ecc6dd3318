# The curves of scripts/robustness.py at k_sx -20 % (and R 100 m nominal), for the hindsight search of
# docs/control.md section 9 (scripts/coupling_reach.py); the plant only: eq. (7) stays the nominal one.
name: robust_reach
description: the robustness curves of scripts/robustness.py at k_sx -20 % (the plant only)
scenarios:
  - {name: r100_ksx-20, track: curve, radius_m: 100.0, speed_kmh: 30.0, cant_mm: 80.0, vehicle_overrides: {secondary_irw.kx_N_per_m: 96000.0}}
  - {name: paper_ksx-20, track: curve, radius_m: 200.0, speed_kmh: 40.0, cant_mm: 60.0, vehicle_overrides: {secondary_irw.kx_N_per_m: 96000.0}}
  - {name: r100_nominal, track: curve, radius_m: 100.0, speed_kmh: 30.0, cant_mm: 80.0}
