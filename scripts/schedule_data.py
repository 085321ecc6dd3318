#!/usr/bin/env python
"""Constant couplings, and optionally `feedback` at fixed setpoints, on curves of the training
envelope: the data a schedule over what a controller knows is fitted to
(``scripts/fit_schedule.py``, docs/control.md section 5).

Every curve drawn from the training sampler (``Envelope.sample``, generator seed ``--seed``:
neither the envelope suite, whose irregularity seeds are disjoint, nor the validation set) is
run with the passive coupling k_psi = f x k_psi(eq. 7) of the nominal vehicle for each f of
``FACTORS`` and, with ``--setpoints-mrad``, with ``FeedbackController(offset_rad=delta)`` (the
PI holding radial + delta sign(kappa)) for each delta of the list; the plant carries the draw's
hidden deviations. One JSON line per curve: the observable scenario features (speed, radius,
cant, cant deficiency) and the totals per factor (``runs``) and per setpoint (``setpoint_runs``).
Resumable: curves already in ``--out`` (with the same factors and setpoints) are skipped.

    python scripts/schedule_data.py --draws 100 --workers 2 --out results/schedule/data.jsonl
    python scripts/schedule_data.py --draws 110 --seed 777 --setpoints-mrad=-16,0,16 --workers 2 --out FILE
"""
from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed

import numpy as np

FACTORS = (0.0, 0.25, 0.5, 0.75, 1.0, 1.5, 3.0)  # k_psi / k_psi(eq. 7) of the nominal vehicle
KEYS = ("wear_number_total_N", "flange_contact_share", "max_Y_over_Q", "score", "derailed")


def _run(job):
    """One run: ``(scenario, "f", factor)`` (the passive coupling) or ``(scenario, "sp", delta [mrad])``
    (`feedback` in torque mode holding radial + delta)."""
    from agents.controllers import PassiveController
    from agents.evaluate import evaluate_one
    from agents.feedback import FeedbackController
    from irw_gym.physics.theory import k_psi_eq7

    sc, kind, q = job
    ctrl = PassiveController(q * k_psi_eq7()) if kind == "f" else FeedbackController(offset_rad=q / 1000.0)
    t = evaluate_one(sc, ctrl, record=False)["totals"]
    return sc.name, (kind, q), {k: t[k] for k in KEYS}


def features(sc) -> dict:
    """The scenario quantities a sensor-only controller can know: speed, curvature, cant."""
    from irw_gym.physics.params import GRAVITY_M_S2
    from irw_gym.physics.track import CANT_BASE_M

    v = sc.speed_kmh / 3.6
    cant = np.arcsin(sc.cant_mm / 1000.0 / CANT_BASE_M)  # cant angle [rad] (physics/track.py)
    return {"speed_m_s": v, "radius_m": sc.radius_m, "cant_mm": sc.cant_mm,
            "cant_deficiency_m_s2": float(v * v / sc.radius_m - GRAVITY_M_S2 * np.sin(cant))}


def main(argv=None) -> int:
    from irw_gym.envs.envelope import default_envelope

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--draws", type=int, default=100, help="draws from the training sampler (tangents skipped)")
    ap.add_argument("--seed", type=int, default=777, help="generator seed of the draws")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--setpoints-mrad", default="",
                    help="comma list of feedback setpoints delta [mrad] beyond radial, |delta| <= 50 (default: none)")
    ap.add_argument("--out", default="results/schedule/data.jsonl")
    args = ap.parse_args(argv)
    if args.draws < 1 or args.workers < 1:
        ap.error("--draws and --workers must be >= 1")
    try:
        setpoints = [float(v) for v in args.setpoints_mrad.split(",") if v.strip()]
    except ValueError:
        ap.error(f"--setpoints-mrad {args.setpoints_mrad!r}: expected a comma list of numbers [mrad]")
    if any(not abs(v) <= 50.0 for v in setpoints) or len(set(setpoints)) != len(setpoints):
        ap.error(f"--setpoints-mrad {args.setpoints_mrad!r}: distinct values within -50 ... 50 mrad")
    jobs = [("f", f) for f in FACTORS] + [("sp", v) for v in setpoints]
    rng = np.random.default_rng(args.seed)
    env = default_envelope()
    curves = [s for s in (env.sample(rng).replace(name=f"sch{args.seed}_{i:03d}") for i in range(args.draws))
              if s.track != "tangent"]
    done = set()
    if os.path.exists(args.out):  # resume: only a file this script wrote (one curve per line)
        try:
            with open(args.out) as fh:
                rows = [json.loads(line) for line in fh if line.strip()]
            done = {r["name"] for r in rows
                    if r["factors"] == list(FACTORS) and r.get("setpoints_mrad", []) == setpoints}
        except (ValueError, KeyError, TypeError):  # not JSON lines, or lines of something else
            rows, done = None, set()
        if rows is None or len(done) != len(rows):
            print(f"schedule_data.py: error: --out {args.out} exists and is not a data file of this script with "
                  f"factors {list(FACTORS)} and setpoints {setpoints} mrad; give another --out", file=sys.stderr)
            return 2
    todo = [sc for sc in curves if sc.name not in done]
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    print(f"{len(curves)} curves of {args.draws} draws, {len(todo)} to run x {len(FACTORS)} factors"
          f" + {len(setpoints)} setpoints", flush=True)
    by_name = {sc.name: sc for sc in todo}
    acc: dict[str, dict] = {}
    t0 = time.perf_counter()
    with ProcessPoolExecutor(args.workers, mp_context=mp.get_context("spawn")) as pool, open(args.out, "a") as out:
        futs = [pool.submit(_run, (sc, *job)) for sc in todo for job in jobs]
        try:
            for n, fut in enumerate(as_completed(futs), 1):
                name, job, tot = fut.result()
                acc.setdefault(name, {})[job] = tot
                if len(acc[name]) == len(jobs):
                    sc, runs = by_name[name], acc.pop(name)
                    row = {"name": name, "scenario": sc.to_dict(), **features(sc),
                           "factors": list(FACTORS), "runs": [runs[("f", g)] for g in FACTORS]}
                    if setpoints:
                        row |= {"setpoints_mrad": setpoints, "setpoint_runs": [runs[("sp", v)] for v in setpoints]}
                    out.write(json.dumps(row, allow_nan=False) + "\n")
                    out.flush()
                label = f"f={job[1]:g}" if job[0] == "f" else f"setpoint {job[1]:+g} mrad"
                print(f"  {n}/{len(futs)} runs, {time.perf_counter() - t0:.0f} s: {name} {label} "
                      f"wear {tot['wear_number_total_N']:.0f} N", flush=True)
        except BaseException:  # a failed run or Ctrl-C: the runs not started are dropped, not waited for
            pool.shutdown(wait=False, cancel_futures=True)
            raise
    return 0


if __name__ == "__main__":
    sys.exit(main())
