#!/usr/bin/env python
"""Robustness to the secondary longitudinal stiffness k_sx: total IRW wear against its
deviation from the nominal vehicle, for eq. (7), passive_best, feedback, feedback_flange_passive
and every shipped seed of the learned policies (agents/pretrained/seeds/, one colour per mode), on three curves (the
plant changes; every controller keeps the nominal design).

Writes docs/figures/robustness_ksx.png and .json, or ``--out PREFIX``.png and .json (refuses to
overwrite without --force):

    python scripts/robustness.py [--deviations -30,-20,-10,0,10,20,30] [--controllers ...] [--workers 2] [--force]

``--probe=-20,20`` instead asks what any coupling action could reach at those deviations: on
each curve, constant coupling torques over the eq.-(7) spring from -15 to +15 kN m in 1 kN m
steps (the actuator's whole range) on both couplings, the best torque of each coupled pair
taken separately (the pairs sit under different car ends; the combination is run to check),
beside the 2x-nominal target of the robustness rule and the study's controllers (from its
JSON), and per IRW wheelset the steady state of `feedback` and of that combination; prints,
writes nothing:

    python scripts/robustness.py --probe=-20,20 [--workers 2]
"""
from __future__ import annotations

import argparse
import json
import re
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "figures" / "robustness_ksx"
KSX_NOMINAL_N_PER_M = 120e3  # secondary_irw.kx_N_per_m of the default vehicle
CURVES = {
    "R 200 m, 20 mm, 40 km/h (d = 0.49 m/s²)": dict(track="curve", radius_m=200.0, speed_kmh=40.0, cant_mm=20.0),
    "R 200 m, 60 mm, 40 km/h (paper)": dict(track="curve", radius_m=200.0, speed_kmh=40.0, cant_mm=60.0),
    "R 100 m, 80 mm, 30 km/h": dict(track="curve", radius_m=100.0, speed_kmh=30.0, cant_mm=80.0),
}
BASELINES = "coupled_eq7,passive_best,feedback,feedback_flange_passive"
SEEDS = ROOT / "agents" / "pretrained" / "seeds"


def default_controllers() -> str:
    """The baselines and every shipped training seed (never a pick of one)."""
    return ",".join([BASELINES] + [str(p.relative_to(ROOT)) for p in sorted(SEEDS.glob("*.zip"))])


def label(ctrl: str) -> str:
    """A controller's name in the plot and the JSON: a policy file by its stem."""
    return Path(ctrl).stem if ctrl.endswith(".zip") else ctrl


def mode(name: str) -> str:
    """The mode a seed's label belongs to (``learned_torque_s2`` -> ``learned_torque``): one colour."""
    return re.sub(r"_s\d+$", "", name)


def _scenario(curve: str, dev: int):
    """One of CURVES with the plant's k_sx ``dev`` per cent off the nominal vehicle."""
    from irw_gym.physics.scenario import Scenario

    return Scenario.from_dict({**CURVES[curve], "name": f"ksx{dev:+d}",
                               "vehicle_overrides": {"secondary_irw.kx_N_per_m": KSX_NOMINAL_N_PER_M * (1 + dev / 100)}})


def _run(job):
    from agents.evaluate import evaluate_one

    curve, dev, ctrl = job
    t = evaluate_one(_scenario(curve, dev), ctrl, record=False)["totals"]
    return curve, dev, ctrl, t["wear_number_total_N"]


PROBE_TORQUES_NM = tuple(np.arange(-15e3, 15e3 + 1.0, 1e3))


def _probe(job):
    """Per IRW wheelset (wear [N], steady attack angle [mrad], steady lateral displacement [mm])
    of one curve at one k_sx deviation, under constant torques [N m] per coupling (a tuple) or a
    registry controller (a name)."""
    from agents.evaluate import evaluate_one
    from wear_floor import constant_torque

    curve, dev, ctrl = job
    r = evaluate_one(_scenario(curve, dev), ctrl if isinstance(ctrl, str) else constant_torque(ctrl), record=False)
    return [(w["wear_number_mean_N"], 1e3 * w["steady_attack_angle_rad"], 1e3 * w["steady_lateral_displacement_m"])
            for w in r["wheelsets"]]


def probe(study: dict, devs, workers: int) -> int:
    """The ``--probe`` table (module docstring); ``study``: the study's ``wear_total_N``."""
    from irw_gym.physics.vehicles import vehicle_layout

    pairs = vehicle_layout().coupling_irw_pairs
    cases = [(c, d) for c in CURVES for d in devs]
    with ProcessPoolExecutor(workers) as pool:
        sweep = np.array(list(pool.map(_probe, [(c, d, (t,)) for c, d in cases for t in PROBE_TORQUES_NM])))
        sweep = sweep.reshape(len(cases), len(PROBE_TORQUES_NM), -1, 3)  # case, torque, wheelset, quantity
        # the best torque of each pair on its own, then that combination run as one; and feedback
        best = [tuple(PROBE_TORQUES_NM[int(np.argmin(sweep[i][:, list(p), 0].sum(axis=1)))] for p in pairs)
                for i in range(len(cases))]
        combo = np.array(list(pool.map(_probe, [(c, d, b) for (c, d), b in zip(cases, best)])))
        fb = np.array(list(pool.map(_probe, [(c, d, "feedback") for c, d in cases])))
    learned = sorted(k for k in study[next(iter(CURVES))] if k.startswith("learned_"))
    print(f"constant coupling torques {PROBE_TORQUES_NM[0] / 1e3:+g} ... {PROBE_TORQUES_NM[-1] / 1e3:+g} kN m "
          f"(step {(PROBE_TORQUES_NM[1] - PROBE_TORQUES_NM[0]) / 1e3:g}) over the eq.-(7) spring; total IRW wear [N]; "
          f"target: <= 2 x the controller's own nominal-vehicle wear (learned seeds' largest nominal wear shown)\n")
    print("| curve | k_sx | 2 x nominal (learned) | eq. 7 | passive_best | feedback | learned (seeds) "
          "| best common torque | best torque per pair (pair I / II) |")
    print("|---" * 9 + "|")
    for i, (c, d) in enumerate(cases):
        nominal = max(study[c][k]["0"] for k in learned)
        common = sweep[i][:, :, 0].sum(axis=1)
        k = int(np.argmin(common))
        lw = [study[c][n][str(d)] for n in learned]
        print(f"| {c} | {d:+d} % | {2 * nominal:.0f} | {study[c]['coupled_eq7'][str(d)]:.0f} "
              f"| {study[c]['passive_best'][str(d)]:.0f} | {study[c]['feedback'][str(d)]:.0f} "
              f"| {min(lw):.0f}-{max(lw):.0f} | {common[k]:.0f} ({PROBE_TORQUES_NM[k] / 1e3:+g} kN m) "
              f"| {combo[i][:, 0].sum():.0f} ({' / '.join(f'{t / 1e3:+g}' for t in best[i])} kN m) |")
    print("\nper IRW wheelset front to back, wear [N] / steady attack angle [mrad] / steady lateral displacement [mm]:")
    for i, (c, d) in enumerate(cases):
        for name, runs in (("feedback", fb[i]), ("best torque per pair", combo[i])):
            print(f"{c}, k_sx {d:+d} %, {name}: " + ", ".join(f"{w:.0f} / {a:+.1f} / {y:+.1f}" for w, a, y in runs))
    print("\nthe sweeps, total IRW wear [N] at each common torque [kN m]:")
    for i, (c, d) in enumerate(cases):
        print(f"{c}, k_sx {d:+d} %: " + ", ".join(f"{t / 1e3:+g}: {w:.0f}" for t, w in
                                                   zip(PROBE_TORQUES_NM, sweep[i][:, :, 0].sum(axis=1))))
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--deviations", default="-30,-20,-10,0,10,20,30", help="k_sx deviations [%%]")
    ap.add_argument("--controllers", default=None, help="default: the baselines and every shipped seed")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--force", action="store_true")
    ap.add_argument("--out", type=Path, default=OUT, metavar="PREFIX",
                    help="where the figure and JSON go: PREFIX.png, PREFIX.json (default: docs/figures/robustness_ksx)")
    ap.add_argument("--probe", default=None, metavar="DEVS",
                    help="k_sx deviations [%%] at which to probe constant torques instead (module docstring)")
    args = ap.parse_args(argv)
    if args.probe is not None:
        study = json.loads(args.out.with_suffix(".json").read_text())
        try:
            devs = [int(x) for x in args.probe.split(",")]
        except ValueError:
            devs = None
        if not devs or any(d not in study["deviations_percent"] for d in devs):
            print(f"robustness: error: --probe must be a comma-separated list of the study's deviations "
                  f"{study['deviations_percent']} [%], got {args.probe!r}", file=sys.stderr)
            return 2
        return probe(study["wear_total_N"], devs, args.workers)
    from irw_gym.cli.outputs import OutputError, atomic_path, check_output_file, write_json

    try:
        for suffix in (".png", ".json"):
            check_output_file(args.out.with_suffix(suffix), args.force, "output")
    except OutputError as exc:
        print(f"robustness: error: {exc}", file=sys.stderr)
        return 2
    devs = [int(x) for x in args.deviations.split(",")]
    ctrls = (args.controllers or default_controllers()).split(",")
    jobs = [(c, d, k) for c in CURVES for d in devs for k in ctrls]
    res: dict = {c: {label(k): {} for k in ctrls} for c in CURVES}
    with ProcessPoolExecutor(args.workers) as pool:
        for i, (c, d, k, w) in enumerate(pool.map(_run, jobs), 1):
            res[c][label(k)][d] = w
            print(f"[{i}/{len(jobs)}] {c} | k_sx {d:+d} % | {label(k)}: {w:.0f} N", flush=True)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(CURVES), figsize=(5 * len(CURVES), 4), sharey=False)
    groups = list(dict.fromkeys(mode(label(k)) for k in ctrls))  # a mode's seeds: one colour
    colour = {g: f"C{i}" for i, g in enumerate(groups)}
    for ax, c in zip(np.atleast_1d(axes), CURVES):
        seen = set()
        for k in map(label, ctrls):
            g = mode(k)
            ax.plot(devs, [res[c][k][d] for d in devs], marker="o", ms=3 if g != k else 5, lw=0.9 if g != k else 1.5,
                    color=colour[g], label=None if g in seen else (f"{g} (every seed)" if g != k else g))
            seen.add(g)
        ax.set_yscale("log")
        ax.set_title(c, fontsize=10)
        ax.set_xlabel("k_sx deviation from the nominal vehicle [%]")
        ax.axvspan(-20, 20, color="0.92", zorder=0)
        ax.grid(True, which="both", alpha=0.3)
    np.atleast_1d(axes)[0].set_ylabel("IRW wear number, curve total [N]")
    np.atleast_1d(axes)[0].legend(fontsize=8)
    fig.suptitle("Plant deviation no controller is told: secondary kx (grey: the +-20 % of the targets)")
    fig.tight_layout()
    with atomic_path(args.out.with_suffix(".png")) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    write_json(args.out.with_suffix(".json"), {"deviations_percent": devs, "wear_total_N": res,
                                          "command": "python scripts/robustness.py " + " ".join(argv or sys.argv[1:])})
    print(f"wrote {args.out.with_suffix('.png')}, {args.out.with_suffix('.json')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
