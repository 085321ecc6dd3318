#!/usr/bin/env python
"""Where the envelope suite's IRW wear is, and how much of it any coupling action reaches.

From an irw-eval results JSON of the envelope suite (the main job's
``results/benchmark/envelope/results.json``), on the curve scenarios:

1. eq. (7)'s total wear, and the sum over the scenarios of the smallest wear any controller of
   the file reached there (passive_best and the two extremes included): a floor of everything
   the project has, per scenario with hindsight;
2. the share of eq. (7)'s wear on scenarios where even that best run has flange contact on
   at least half of the samples (``flange_contact_share`` >= 0.5): common-mode flange running;
3. where passive_best's gain is: the curves on which, in a coupled pair whose two wheelsets
   both wear more than 500 N under eq. (7), passive_best leaves one of them with at most a
   third of the smaller of the two (one wheelset of the pair off the flange both run at), and
   the share of passive_best's total gain over eq. (7) on those curves;
4. ``--probe N``: on the N curves with the largest eq.-(7) wear, constant coupling torques of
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


def released_pairs(eq7_wear, other_wear, pairs, floor_N: float = 500.0, share: float = 1 / 3) -> int:
    """How many coupled pairs (IRW wheelset index pairs) have both wheelsets above ``floor_N``
    of mean wear number under eq. (7) [N] and one wheelset at most ``share`` x the smaller of
    the two under the other controller."""
    n = 0
    for a, b in pairs:
        ref = min(eq7_wear[a], eq7_wear[b])
        if ref > floor_N and min(other_wear[a], other_wear[b]) <= share * ref:
            n += 1
    return n


def constant_torque(torque_Nm):
    """``torque_Nm`` [N m]: one value for every coupling, or one per coupling front to back."""
    from agents.controllers import Controller

    torques = np.atleast_1d(np.asarray(torque_Nm, dtype=np.float64))

    class ConstantTorque(Controller):
        """Each coupling's actuator at a fixed torque over the eq.-(7) spring (a probe, not a controller)."""

        def __init__(self) -> None:
            super().__init__()
            self.name = "torque_" + "_".join(f"{t / 1e3:+g}" for t in torques) + "kNm"
            self.env_kwargs = {"action_mode": "torque", "coupling": "coupled_eq7", "observation_mode": "sensors"}

        def _act(self, obs, deterministic):
            return self.env.action_type.from_physical(np.broadcast_to(torques, (self.n_couplings,)).copy())

    return ConstantTorque()


def _probe(job):
    from agents.evaluate import evaluate_one
    from irw_gym.physics.scenario import Scenario

    fields, torque = job
    t = evaluate_one(Scenario.from_dict(fields), constant_torque(torque), record=False)["totals"]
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
    with_pb = [n for n in names if "passive_best" in by[n]]
    if with_pb:
        irw = {n: {c: [w["wear_number_mean_N"] for w in by[n][c]["wheelsets"] if w["irw"]]
                   for c in ("coupled_eq7", "passive_best")} for n in with_pb}
        from irw_gym.physics.vehicles import vehicle_layout

        pairs = vehicle_layout(by[with_pb[0]]["coupled_eq7"]["vehicle"]).coupling_irw_pairs
        rel = {n: released_pairs(irw[n]["coupled_eq7"], irw[n]["passive_best"], pairs) for n in with_pb}
        gain = {n: eq7[n] - by[n]["passive_best"]["totals"]["wear_number_total_N"] for n in with_pb}
        freed = [n for n in with_pb if rel[n] > 0]
        print(f"passive_best: gain over eq. 7 {sum(gain.values()):.0f} N on {len(with_pb)} curves; one wheelset of a "
              f"pair off the flange (<= 1/3 of eq. 7's wear, both > 500 N under eq. 7) on {len(freed)} curves "
              f"({sum(rel[n] for n in freed)} pairs), carrying {sum(gain[n] for n in freed):.0f} N = "
              f"{sum(gain[n] for n in freed) / sum(gain.values()):.1%} of the gain: "
              + ", ".join(f"{n} ({rel[n]})" for n in sorted(freed, key=lambda n: -gain[n])))
        if freed:
            k7 = by[freed[0]]["coupled_eq7"]["controller_info"].get("k_psi_N_m_per_rad")
            print("\nper IRW wheelset, front to back: mean wear number [N] and, on the circular curve, steady lateral "
                  "displacement [mm] / attack angle [mrad]\n")
            print("| scenario | eq. 7 [N] | passive_best [N] | its k_psi / eq. 7 | eq. 7 y / alpha | passive_best y / alpha |")
            print("|---|---|---|---|---|---|")

            def steady(r):
                return ", ".join(f"{w['steady_lateral_displacement_m'] * 1e3:+.1f} / {w['steady_attack_angle_rad'] * 1e3:+.1f}"
                                 if w["steady_lateral_displacement_m"] is not None else "-"
                                 for w in r["wheelsets"] if w["irw"])

            for n in sorted(freed, key=lambda n: -gain[n]):
                kp = by[n]["passive_best"]["controller_info"].get("k_psi_N_m_per_rad")
                f = f"{kp / k7:.2f}" if kp is not None and k7 else "-"
                print(f"| {n} | " + " / ".join(f"{w:.0f}" for w in irw[n]["coupled_eq7"]) + " | "
                      + " / ".join(f"{w:.0f}" for w in irw[n]["passive_best"])
                      + f" | {f} | {steady(by[n]['coupled_eq7'])} | {steady(by[n]['passive_best'])} |")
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
