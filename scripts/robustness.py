#!/usr/bin/env python
"""Robustness to the secondary longitudinal stiffness k_sx: total IRW wear against its
deviation from the nominal vehicle, for eq. (7), passive_best, feedback and every shipped seed
of the learned policies (agents/pretrained/seeds/, one colour per mode), on three curves (the
plant changes; every controller keeps the nominal design).

Writes docs/figures/robustness_ksx.png and .json (refuses to overwrite without --force):

    python scripts/robustness.py [--deviations -30,-20,-10,0,10,20,30] [--controllers ...] [--workers 2] [--force]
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
BASELINES = "coupled_eq7,passive_best,feedback"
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


def _run(job):
    from agents.evaluate import evaluate_one
    from irw_gym.physics.scenario import Scenario

    curve, dev, ctrl = job
    sc = Scenario.from_dict({**CURVES[curve], "name": f"ksx{dev:+d}",
                             "vehicle_overrides": {"secondary_irw.kx_N_per_m": KSX_NOMINAL_N_PER_M * (1 + dev / 100)}})
    t = evaluate_one(sc, ctrl, record=False)["totals"]
    return curve, dev, ctrl, t["wear_number_total_N"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--deviations", default="-30,-20,-10,0,10,20,30", help="k_sx deviations [%]")
    ap.add_argument("--controllers", default=None, help="default: the baselines and every shipped seed")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--force", action="store_true")
    args = ap.parse_args(argv)
    from irw_gym.cli.outputs import OutputError, atomic_path, check_output_file, write_json

    try:
        for suffix in (".png", ".json"):
            check_output_file(OUT.with_suffix(suffix), args.force, "output")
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
    with atomic_path(OUT.with_suffix(".png")) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    write_json(OUT.with_suffix(".json"), {"deviations_percent": devs, "wear_total_N": res,
                                          "command": "python scripts/robustness.py " + " ".join(argv or sys.argv[1:])})
    print(f"wrote {OUT.with_suffix('.png')}, {OUT.with_suffix('.json')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
