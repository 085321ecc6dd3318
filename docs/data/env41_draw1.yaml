# env41 of irw_gym/configs/eval/envelope.yaml on its fresh irregularity draw 1 of
# scripts/realisation_study.py (seed: realisation_study.fresh_seed(2049856970, 1)); docs/control.md section 10.
name: env41_draw1
track: s-curve
speed_kmh: 11.9
initial_offset_m: -0.0021
friction: 0.38
irregularity: ore-low
seed: 1887143532
radius_m: 1894.3
hand: left
cant_mm: 57.0
tangent_m: 42.0
transition_m: 36.0
curve_m: 52.2
tangent_after_m: 37.7
middle_tangent_m: 15.2
vehicle_overrides:
  car.ixx_kg_m2: 19730.0
  car.iyy_kg_m2: 171200.0
  car.izz_kg_m2: 169700.0
  car.mass_kg: 15960.0
  contact.gauge_m: 1.438
  coupling.lag_s: 0.03959
  primary_irw.kx_N_per_m: 6456000.0
  primary_irw.ky_N_per_m: 3228000.0
  primary_irw.kz_N_per_m: 1211000.0
  secondary_irw.kx_N_per_m: 146600.0
  secondary_irw.ky_N_per_m: 123000.0
