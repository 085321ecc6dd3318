#!/usr/bin/env python
"""The measurements behind the coupling controllers (docs/control.md), printed as markdown.

1. The knife edge: total IRW wear of constant couplings k_psi = f x eq. 7 on the
   R 200 m / 20 mm / 40 km/h curve (cant deficiency 0.49 m/s^2) with the nominal secondary
   kx and with kx 20 % lower and higher (the plant only), and of the sensor-only `feedback`.
2. The stiffness schedule of `classical` as part of `feedback`: total wear of eq. 7, the PI
   alone (`feedback`), the PI with the schedule and the PI with the flange-gated schedule on
   curves drawn from the training envelope (seed 12345: neither the envelope suite nor the
   validation set), with the count of curves where each loses to eq. 7 by more than 5 % + 20 N.
3. The PI gains of `feedback`: total IRW wear on the knife-edge curve summed over the three
   plants, for kp x ki on a grid.

    python scripts/control_study.py [--curves 30] [--workers 2]
"""
from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor

import numpy as np

KNIFE = dict(track="curve", radius_m=200.0, speed_kmh=40.0, cant_mm=20.0, tangent_m=40.0, transition_m=30.0,
             curve_m=100.0, tangent_after_m=30.0)
FACTORS = (0.6, 0.7, 0.75, 0.8, 0.85, 0.9, 1.0, 1.1, 1.2, 1.3)
PLANTS = {"kx nominal": 1.0, "kx -20 %": 0.8, "kx +20 %": 1.2}


def _controller(spec):
    from agents.controllers import PassiveController
    from agents.feedback import CLASSICAL_SCHEDULE, FeedbackController
    from irw_gym.physics.theory import k_psi_eq7

    kind, arg = spec
    if kind == "k":
        return PassiveController(arg * k_psi_eq7())
    if kind == "feedback":
        return FeedbackController()
    if kind == "gains":
        return FeedbackController(kp=arg[0], ki=arg[1])
    if kind == "feedback+schedule":
        return FeedbackController(schedule=CLASSICAL_SCHEDULE)
    if kind == "feedback+gated schedule":
        return FeedbackController(schedule=CLASSICAL_SCHEDULE, flange_gate_m=0.006)
    return "coupled_eq7"


def _wear(job):
    from agents.evaluate import evaluate_one

    sc, spec = job
    return evaluate_one(sc, _controller(spec), record=False)["totals"]["wear_number_total_N"]


def main(argv=None) -> None:
    from agents.evaluate import wear_allowance_N
    from irw_gym.envs.envelope import default_envelope
    from irw_gym.physics.scenario import Scenario

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--curves", type=int, default=30, help="draws from the envelope (tangents are skipped)")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    pool = ProcessPoolExecutor(args.workers)
    # 1. knife edge
    specs = [("k", f) for f in FACTORS] + [("feedback", None)]
    jobs = [(Scenario.from_dict({**KNIFE, "name": p, "vehicle_overrides": {"secondary_irw.kx_N_per_m": 120e3 * f}}), s)
            for p, f in PLANTS.items() for s in specs]
    w = list(pool.map(_wear, jobs))
    print("## 1. The knife edge: R 200 m, 20 mm cant, 40 km/h, total IRW wear [N]\n")
    print("| plant | " + " | ".join(f"{f:g} x eq. 7" for f in FACTORS) + " | feedback |")
    print("|---" * (len(FACTORS) + 2) + "|")
    n = len(specs)
    for i, p in enumerate(PLANTS):
        print(f"| {p} | " + " | ".join(f"{x:.0f}" for x in w[i * n:(i + 1) * n]) + " |")
    # 2. schedule on envelope curves
    rng = np.random.default_rng(12345)
    env = default_envelope()
    curves = [s for s in (env.sample(rng).replace(name=f"tr{i:02d}") for i in range(args.curves)) if s.track != "tangent"]
    kinds = ["coupled_eq7", "feedback", "feedback+schedule", "feedback+gated schedule"]
    jobs = [(sc, (k, None)) for sc in curves for k in kinds]
    w = np.array(list(pool.map(_wear, jobs))).reshape(len(curves), len(kinds))
    print(f"\n## 2. The cant-deficiency schedule on {len(curves)} curves of the training envelope (seed 12345)\n")
    print("| controller | total wear [N] | vs eq. 7 | curves lost to eq. 7 (> 5 % + 20 N) |")
    print("|---|---|---|---|")
    for j, k in enumerate(kinds):
        lost = int(np.sum(w[:, j] > wear_allowance_N(w[:, 0])))
        print(f"| {k} | {w[:, j].sum():.0f} | {w[:, j].sum() / w[:, 0].sum():.3f} | {lost} |")
    # 3. gains
    kps, kis = (5e4, 1e5, 2e5), (1e5, 3e5, 5e5, 1e6)
    jobs = [(Scenario.from_dict({**KNIFE, "name": p, "vehicle_overrides": {"secondary_irw.kx_N_per_m": 120e3 * f}}),
             ("gains", (kp, ki))) for kp in kps for ki in kis for p, f in PLANTS.items()]
    w = np.array(list(pool.map(_wear, jobs))).reshape(len(kps), len(kis), len(PLANTS)).sum(axis=2)
    print("\n## 3. PI gains: knife-edge curve, total IRW wear summed over the three plants [N]\n")
    print("| kp [N m/rad] \\ ki [N m/(rad s)] | " + " | ".join(f"{ki:.0e}" for ki in kis) + " |")
    print("|---" * (len(kis) + 1) + "|")
    for i, kp in enumerate(kps):
        print(f"| {kp:.0e} | " + " | ".join(f"{x:.0f}" for x in w[i]) + " |")
    pool.shutdown()


if __name__ == "__main__":
    main()
