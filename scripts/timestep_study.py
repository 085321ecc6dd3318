"""Accuracy of the physics against the time step (issue "Speed and scale", item 2).

    python scripts/timestep_study.py [--dt-ms 0.125,0.25,0.5,...] [--ref-ms 0.25] [--workers 2] [--json PATH]

Runs the paper's curve (R 200 m, 40 km/h, 60 mm) and tangent (5 mm offset) cases for the
three passive configurations, a 10 km/h curve (R 150 m, cant excess: the stiffest creep
damping) and a 70 km/h curve (R 600 m: the fastest motions) at each time step, and prints a
markdown table of, per case: the steady angle of attack of every IRW wheelset with
|alpha| > 1 mrad, the IRW wear number (sum of the four IRW wheelsets' means over the curve,
or the run on tangent track) and the IRW wheelsets' restoring distances (tangent), each
with its relative change against the smallest time step. All runs record every 30 ms (a
multiple of every time step studied) so that the sampling is the same for all of them; a
run that diverges is marked. The reference is 0.25 ms (the issue's); 0.125 ms is run too,
to show how far the reference itself is from convergence. Time steps above 2 ms are outside
``SimulationParams.timestep_s``'s range.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from irw_gym.physics.params import VehicleParams
from irw_gym.physics.scenario import PAPER_CURVE, PAPER_TANGENT, Scenario
from irw_gym.physics.simulator import Simulator
from irw_gym.physics.summary import summarize

RECORD_S = 0.030  # sampling interval of every run [s]
ALPHA_MIN_RAD = 1e-3  # steady angles of attack below this are not compared (issue item 2)
MAX_CHANGE = 0.01  # the accepted largest |relative change| against the reference (issue item 2)
CONTROL_HZ = 50.0  # the environment's default control frequency: its period must be whole steps
DEFAULT_DT_MS = (0.125, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 2.0)

R150_V10 = Scenario(name="r150_v10", track="curve", radius_m=150.0, speed_kmh=10.0, cant_mm=60.0, tangent_m=40.0,
                    transition_m=30.0, curve_m=40.0, tangent_after_m=30.0)
R600_V70 = Scenario(name="r600_v70", track="curve", radius_m=600.0, speed_kmh=70.0, cant_mm=80.0, tangent_m=40.0,
                    transition_m=40.0, curve_m=80.0, tangent_after_m=30.0)
# walking pace on tangent track: where the IRW wheels' longitudinal creep chattered from step to
# step before the creep-damper fix of 2026-12-21 (irw_gym/physics/contact.py)
TANGENT_V8 = PAPER_TANGENT.replace(name="tangent_v8", speed_kmh=8.0)
CASES = [
    ("paper_curve", PAPER_CURVE, "coupled"), ("paper_curve", PAPER_CURVE, "single_axle"),
    ("paper_curve", PAPER_CURVE, "two_axle"),
    ("paper_tangent", PAPER_TANGENT, "coupled"), ("paper_tangent", PAPER_TANGENT, "single_axle"),
    ("paper_tangent", PAPER_TANGENT, "two_axle"),
    ("r150_v10", R150_V10, "coupled"), ("r600_v70", R600_V70, "coupled"), ("tangent_v8", TANGENT_V8, "coupled"),
]


def run(job: tuple) -> dict:
    """One case at one time step: the IRW wheelsets' indicators."""
    name, scenario, coupling, dt_s = job
    params = VehicleParams().replace(**{"simulation.timestep_s": dt_s})
    sim = Simulator.from_scenario(scenario, params=params, coupling=coupling)
    every = round(RECORD_S / dt_s)
    if abs(every * dt_s - RECORD_S) > 1e-12:
        raise ValueError(f"dt = {dt_s * 1e3:g} ms does not divide the {RECORD_S * 1e3:g} ms sampling interval")
    t0 = time.perf_counter()
    hist = sim.run(record_every=every).arrays()
    wall = time.perf_counter() - t0
    doc = summarize(hist, sim.track, scenario, sim.wheelset_names, sim.wheelset_irw, coupling, sim.k_spring)
    irw = [w for w in doc["wheelsets"] if w["irw"]]
    return {
        "case": f"{name}/{coupling}", "dt_ms": dt_s * 1e3, "diverged": bool(sim.diverged),
        "divergence": sim.divergence_reason, "wall_s": wall, "steps": int(round(sim.time / dt_s)),
        "alpha_rad": {w["name"]: w["steady_attack_angle_rad"] for w in irw},
        "wear_N": float(sum(w["wear_number_mean_N"] for w in irw)),
        "restoring_m": {w["name"]: w["restoring_distance_m"] for w in irw},
    }


def quantities(r: dict, ref: dict, tangent: bool) -> dict[str, float]:
    """The compared numbers of a run, keyed by label (selection from the reference run)."""
    out = {}
    if not tangent:
        for k, a in ref["alpha_rad"].items():
            if abs(a) > ALPHA_MIN_RAD:
                out[f"alpha {k} [mrad]"] = r["alpha_rad"][k] * 1e3
    out["IRW wear [N]"] = r["wear_N"]
    if tangent:
        for k in ref["restoring_m"]:
            v = r["restoring_m"][k]
            out[f"restoring {k} [m]"] = math.inf if v is None else v
    return out


def choose(worst: dict[float, float], ref_dt: float) -> float:
    """The largest time step [ms] whose largest |relative change| is below MAX_CHANGE and whose
    multiple makes the CONTROL_HZ control period (the reference if none does)."""
    ok = [dt for dt, w in worst.items() if dt > ref_dt and w < MAX_CHANGE and _divides_control(dt)]
    return max(ok, default=ref_dt)


def _divides_control(dt_ms: float) -> bool:
    n = 1e3 / CONTROL_HZ / dt_ms
    return abs(n - round(n)) < 1e-9


def table(results: list[dict], dts: list[float], ref_dt: float) -> tuple[str, dict]:
    """Markdown table (rows: case x quantity; columns: value at the reference dt, relative
    change at each other dt) and the largest |relative change| per dt over all rows."""
    by = {(r["case"], r["dt_ms"]): r for r in results}
    cases = list(dict.fromkeys(r["case"] for r in results))
    others = [dt for dt in dts if dt != ref_dt]
    head = (f"| case | quantity | value at {ref_dt:g} ms | " + " | ".join(f"{dt:g} ms" for dt in others)
            + " |")
    lines = [head, "|" + "---|" * (len(others) + 3)]
    worst = {dt: 0.0 for dt in others}
    for case in cases:
        ref = by[(case, ref_dt)]
        tangent = case.startswith("paper_tangent")
        qref = quantities(ref, ref, tangent)
        for label, v0 in qref.items():
            cells = []
            for dt in others:
                r = by[(case, dt)]
                if r["diverged"]:
                    cells.append("diverged")
                    worst[dt] = math.inf
                    continue
                v = quantities(r, ref, tangent)[label]
                rel = (v - v0) / abs(v0) if v0 else math.nan
                worst[dt] = max(worst[dt], abs(rel))
                cells.append(f"{100 * rel:+.2f} %")
            lines.append(f"| {case} | {label} | {v0:.4g} | " + " | ".join(cells) + " |")
    lines.append("| **all** | largest \\|change\\| | | " + " | ".join(
        "diverged" if math.isinf(worst[dt]) else f"**{100 * worst[dt]:.2f} %**" for dt in others) + " |")
    return "\n".join(lines), worst


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dt-ms", default=",".join(f"{d:g}" for d in DEFAULT_DT_MS),
                    help="comma-separated time steps [ms]")
    ap.add_argument("--ref-ms", type=float, default=0.25, help="the reference time step [ms], one of --dt-ms")
    ap.add_argument("--workers", type=int, default=1, help="processes (default 1)")
    ap.add_argument("--json", type=Path, default=None, help="also write the raw results here (refuses to overwrite)")
    args = ap.parse_args(argv)
    try:
        dts = [float(x) for x in args.dt_ms.split(",")]
    except ValueError:
        print(f"--dt-ms must be comma-separated numbers, got {args.dt_ms!r}", file=sys.stderr)
        return 2
    if not dts or any(not (0.01 <= d <= 2.0) for d in dts):
        print("--dt-ms values must be in [0.01, 2] ms (the range of simulation.timestep_s)", file=sys.stderr)
        return 2
    if args.ref_ms not in dts:
        print(f"--ref-ms {args.ref_ms:g} must be one of --dt-ms", file=sys.stderr)
        return 2
    if not (1 <= args.workers <= 64):
        print(f"--workers must be in [1, 64], got {args.workers}", file=sys.stderr)
        return 2
    if args.json is not None and args.json.exists():
        print(f"refusing to overwrite {args.json}", file=sys.stderr)
        return 2
    jobs = [(n, s, c, dt * 1e-3) for n, s, c in CASES for dt in dts]
    t0 = time.perf_counter()
    if args.workers > 1:
        with ProcessPoolExecutor(args.workers) as ex:
            results = list(ex.map(run, jobs))
    else:
        results = [run(j) for j in jobs]
    md, worst = table(results, dts, args.ref_ms)
    print(md)
    print()
    for dt in worst:
        print(f"dt {dt:g} ms: largest |change| {100 * worst[dt]:.2f} %")
    chosen = choose(worst, args.ref_ms)
    print(f"chosen: dt = {chosen:g} ms (the largest with every change below {100 * MAX_CHANGE:g} % that keeps a "
          f"{CONTROL_HZ:g} Hz control period an integer number of steps"
          + (": no larger step passes, the reference itself)" if chosen == args.ref_ms else ")"))
    print(f"({len(jobs)} runs in {time.perf_counter() - t0:.0f} s)")
    if args.json is not None:
        args.json.write_text(json.dumps({"dt_ms": dts, "results": results}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
