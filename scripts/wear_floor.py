#!/usr/bin/env python
"""Where the envelope suite's IRW wear is, and how much of it any coupling action reaches.

From an irw-eval results JSON of the envelope suite (the main job's
``results/benchmark/envelope/results.json``), on the curve scenarios:

1. eq. (7)'s total wear, and the sum over the scenarios of the smallest wear any controller of
   the file reached there (passive_best and the two extremes included): a floor of everything
   the project has, per scenario with hindsight;
2. the share of eq. (7)'s wear on scenarios where even that best run has flange contact on
   at least half of the samples (``flange_contact_share`` >= 0.5): common-mode flange running;
3. ``--probe N``: on the N curves with the largest eq.-(7) wear, constant coupling torques of
   -10, -5, +5, +10 kN m on every coupling over the eq.-(7) spring (the coupling's whole
   differential authority, either sign), beside eq. (7): if no torque lowers the wear much,
   the coupling has no handle on it.

    python scripts/wear_floor.py results/benchmark/envelope/results.json [--probe 6] [--workers 2]
"""
from __future__ import annotations

import argparse
import json
import sys
from concurrent.futures import ProcessPoolExecutor

import numpy as np

TORQUES_NM = (-10e3, -5e3, 5e3, 10e3)


def _constant_torque(torque_Nm: float):
    from agents.controllers import Controller

    class ConstantTorque(Controller):
        """Every coupling's actuator at a fixed torque over the eq.-(7) spring (a probe, not a controller)."""

        def __init__(self) -> None:
            super().__init__()
            self.name = f"torque_{torque_Nm / 1e3:+g}kNm"
            self.env_kwargs = {"action_mode": "torque", "coupling": "coupled_eq7", "observation_mode": "sensors"}

        def _act(self, obs, deterministic):
            u = self.env
            return u.action_type.from_physical(np.full(self.n_couplings, torque_Nm))

    return ConstantTorque()


def _probe(job):
    from agents.evaluate import evaluate_one
    from irw_gym.physics.scenario import Scenario

    fields, torque = job
    t = evaluate_one(Scenario.from_dict(fields), _constant_torque(torque), record=False)["totals"]
    return t["wear_number_total_N"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("json")
    ap.add_argument("--probe", type=int, default=0, help="curves to probe with constant torques (0: none)")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    from agents.evaluate import _is_tangent

    results = [r for r in json.loads(open(args.json).read())["results"] if "error" not in r and not _is_tangent(r)]
    by = {}
    for r in results:
        by.setdefault(r["scenario"], {})[r["controller"]] = r
    names = [n for n in by if "coupled_eq7" in by[n] and by[n]["coupled_eq7"]["totals"]["wear_number_total_N"] is not None]
    if not names:
        print("wear_floor: no curve scenario with coupled_eq7 in the file", file=sys.stderr)
        return 2
    eq7 = {n: by[n]["coupled_eq7"]["totals"]["wear_number_total_N"] for n in names}
    best = {}
    for n in names:
        runs = [(r["totals"]["wear_number_total_N"], c, r["totals"]["flange_contact_share"])
                for c, r in by[n].items() if r["totals"]["wear_number_total_N"] is not None]
        best[n] = min(runs)
    total, floor = sum(eq7.values()), sum(b[0] for b in best.values())
    flange = [n for n in names if best[n][2] >= 0.5]
    print(f"curve scenarios: {len(names)}; controllers in the file: {sorted({c for n in names for c in by[n]})}")
    print(f"eq. 7 total wear: {total:.0f} N")
    print(f"sum of the best run per scenario (any controller, with hindsight): {floor:.0f} N = {floor / total:.3f} x eq. 7")
    print(f"scenarios whose best run still has flange contact >= 50 % of the time: {len(flange)}, carrying "
          f"{sum(eq7[n] for n in flange):.0f} N = {sum(eq7[n] for n in flange) / total:.1%} of eq. 7's wear "
          f"(their best: {sum(best[n][0] for n in flange):.0f} N)")
    from collections import Counter

    print("best controller per scenario: " + ", ".join(f"{c} {k}" for c, k in Counter(b[1] for b in best.values())
                                                                   .most_common()))
    if args.probe > 0:
        worst = sorted(names, key=lambda n: -eq7[n])[:args.probe]
        jobs = [(by[n]["coupled_eq7"]["scenario_fields"] | {"name": n}, t) for n in worst for t in TORQUES_NM]
        with ProcessPoolExecutor(args.workers) as pool:
            w = np.array(list(pool.map(_probe, jobs))).reshape(len(worst), len(TORQUES_NM))
        print(f"\nconstant coupling torques on the {len(worst)} curves of largest eq.-(7) wear "
              f"({sum(eq7[n] for n in worst) / total:.1%} of eq. 7's total), total IRW wear [N]:\n")
        print("| scenario | eq. 7 | " + " | ".join(f"{t / 1e3:+g} kN m" for t in TORQUES_NM) + " | best run (controller) |")
        print("|---" * (len(TORQUES_NM) + 3) + "|")
        for i, n in enumerate(worst):
            print(f"| {n} | {eq7[n]:.0f} | " + " | ".join(f"{x:.0f}" for x in w[i]) + f" | {best[n][0]:.0f} ({best[n][1]}) |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
