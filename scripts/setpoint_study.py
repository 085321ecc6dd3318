#!/usr/bin/env python
"""Would a differential yaw setpoint other than the radial one reach passive_best's gain?

On the curve scenarios of a suite (default: the envelope suite), the sensor-only ``feedback``
controller (agents/feedback.py) holding each coupled pair's relative yaw at the radial one plus
a constant offset delta x sign(curvature), for each delta of ``--offsets-mrad`` (0: ``feedback``
itself), beside ``coupled_eq7`` and ``passive_best``. Printed: the total IRW wear of each
delta and the curves it loses to eq. (7) by the benchmark's per-scenario rule
(agents.evaluate.TARGET_RULES), the sum over the scenarios of the best delta per scenario
(chosen with hindsight, as passive_best chooses its stiffness), and how that compares with
eq. 7 and passive_best, after a table of every curve's wear per controller. If
even the hindsight-best setpoint stays well above passive_best, the gain passive_best finds is
not a differential setpoint that a controller would only have to identify online.

    python scripts/setpoint_study.py [--suite envelope] [--offsets-mrad -1,-0.5,-0.25,0,0.25,0.5,1] [--workers 2]
"""
from __future__ import annotations

import argparse
import sys
from concurrent.futures import ProcessPoolExecutor, as_completed

import numpy as np


def _run(job):
    from agents.evaluate import evaluate_one
    from agents.feedback import FeedbackController

    scenario, what = job
    if isinstance(what, str):
        controller = what
    else:
        controller = FeedbackController(offset_rad=what * 1e-3, name=f"feedback_{what:+g}mrad")
    return evaluate_one(scenario, controller, record=False)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--suite", default="envelope", help="suite name or YAML file (default: envelope)")
    ap.add_argument("--offsets-mrad", default="-1,-0.5,-0.25,0,0.25,0.5,1",
                    help="setpoint offsets [mrad], comma-separated, each in [-20, 20]")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    try:
        offsets = [float(x) for x in args.offsets_mrad.split(",")]
    except ValueError:
        ap.error(f"--offsets-mrad must be comma-separated numbers, got {args.offsets_mrad!r}")
    if not offsets or any(not (-20.0 <= x <= 20.0) for x in offsets):
        ap.error(f"--offsets-mrad: each offset must be in [-20, 20] mrad, got {args.offsets_mrad!r}")
    if not (1 <= args.workers <= 64):
        ap.error(f"--workers must be in [1, 64], got {args.workers}")
    from agents.evaluate import load_suite, lost_scenarios, target_losses

    curves = [s for s in load_suite(args.suite)["scenarios"] if s.track != "tangent"]
    what = ["coupled_eq7", "passive_best", *offsets]
    jobs = [(s, w) for s in curves for w in what]
    print(f"{len(curves)} curve scenarios x {len(what)} controllers = {len(jobs)} runs on {args.workers} workers",
          flush=True)
    results = [None] * len(jobs)
    with ProcessPoolExecutor(args.workers) as pool:
        futures = {pool.submit(_run, job): i for i, job in enumerate(jobs)}
        for n, f in enumerate(as_completed(futures), start=1):
            results[futures[f]] = f.result()
            if n % max(1, len(jobs) // 20) == 0 or n == len(jobs):
                print(f"  {n}/{len(jobs)} runs", flush=True)
    wear = np.array([r["totals"]["wear_number_total_N"] for r in results]).reshape(len(curves), len(what))
    lost = target_losses(results)  # per controller and rule, the curves lost to eq. 7
    eq7, pb, fb = wear[:, 0], wear[:, 1], wear[:, 2:]
    total = eq7.sum()
    print("\n| scenario | eq. 7 [N] | passive_best [N] | " + " | ".join(f"{d:+g} mrad [N]" for d in offsets) + " |")
    print("|---" * (3 + len(offsets)) + "|")
    for i, s in enumerate(curves):
        print(f"| {s.name} | " + " | ".join(f"{w:.0f}" for w in wear[i]) + " |")
    print(f"\ntotal IRW wear on the {len(curves)} curves [N] (x eq. 7):")
    print(f"  coupled_eq7   {total:9.0f} (1.000)")
    names = [results[i]["controller"] for i in range(len(what))]

    def n_lost(name):
        return len(lost_scenarios(lost[name]))

    print(f"  passive_best  {pb.sum():9.0f} ({pb.sum() / total:.3f}), curves lost by the benchmark's rule: "
          f"{n_lost(names[1])}")
    for j, d in enumerate(offsets):
        print(f"  feedback, setpoint radial {d:+.2f} mrad  {fb[:, j].sum():9.0f} ({fb[:, j].sum() / total:.3f}), "
              f"curves lost: {n_lost(names[2 + j])} (wear {len(lost[names[2 + j]]['wear'])})")
    best = fb.min(axis=1)
    pick = [offsets[j] for j in fb.argmin(axis=1)]
    print(f"  best setpoint per scenario, with hindsight: {best.sum():9.0f} ({best.sum() / total:.3f})")
    both = np.minimum(best, pb)
    print(f"  better of that and passive_best per scenario: {both.sum():9.0f} ({both.sum() / total:.3f})")
    from collections import Counter

    print("  best offset per scenario [mrad]: " + ", ".join(f"{k:+g}: {n}" for k, n in sorted(Counter(pick).items())))
    print(f"  scenarios where the best setpoint beats passive_best: {int((best < pb).sum())} of {len(curves)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
