#!/usr/bin/env python
"""One draw of the track: how much of the envelope benchmark is the irregularity realisation?

Every curve of the suite on irregular track is run on its own irregularity realisation (the
suite's seed, draw 0) and on ``--draws`` fresh ones (new irregularity seeds, everything else
as in the suite: plant deviations, friction, speed, cant), for eq. (7), ``passive_best`` *with
the k_psi it picked on draw 0* (read from its table, irw_gym/configs/passive_best.yaml, not
searched again: the choice made with hindsight on one realisation, tried on others), and the
deployable controllers of ``--controllers``. Per draw it prints each controller's total IRW
wear over those curves against eq. (7)'s on the same draw and the curves it loses by the
benchmark's per-scenario rule (agents.evaluate.TARGET_RULES), so that one sees

* whether passive_best's gain over eq. (7) belongs to the scenario's plant and track or to
  the one realisation it was picked on (it keeps it, or not, on a fresh draw), and
* whether a controller's losses are the scenario's or the draw's (the same curves lost on
  every draw, or other curves on each).

    python scripts/realisation_study.py [--suite envelope] [--scenarios env41,...] [--draws 2] [--workers 2]
                                        [--controllers feedback,learned_torque,...]
                                        [--out FILE.json] [--figure FILE.png] [--force]
    python scripts/realisation_study.py --from FILE.json [--figure FILE.png]   # report a saved study again

Neither --out nor --figure overwrites a file without --force.
"""
from __future__ import annotations

import argparse
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

DEFAULT_CONTROLLERS = "feedback,learned_torque,learned_stiffness"
PB = "passive_best@draw0"  # passive_best's k_psi of draw 0, run on every draw
WEAR = "wear_number_total_N"


def fresh_seed(seed: int, draw: int) -> int:
    """The irregularity seed of ``draw`` (0: the suite's own) of a scenario whose seed is ``seed``:
    a hash of both over the whole seed range. Unlike the suite's, a fresh seed may fall in the
    training sampler's range (irw_gym.envs.envelope.TRAINING_SEEDS); it still makes no training
    episode, whose seed comes with a geometry and a plant drawn anew."""
    if draw == 0:
        return int(seed)
    return int(np.random.SeedSequence([int(seed), int(draw)]).generate_state(1)[0] % (2**31 - 1))


def _run(job):
    from agents.evaluate import evaluate_one

    scenario, ctrl = job
    return evaluate_one(scenario, ctrl, record=False)["totals"]


def losses(c: dict, ref: dict) -> list[str]:
    """The rules of the benchmark's per-scenario comparison (agents.evaluate.target_losses, on
    a curve) that the totals ``c`` break against eq. 7's totals ``ref``."""
    from agents.evaluate import broken_rules

    return broken_rules(c, ref, tangent=False)


def report(res: dict, curves: list[str], draws: list[int], names: list[str]) -> dict:
    """Print the table and the per-controller lines; return the summary (per controller and
    draw: total wear, its ratio to eq. 7's, the curves lost and by which rules)."""
    print("\nTotal IRW wear over the curves [N] (x eq. 7 of the same draw); curves lost by the "
          "per-scenario rule (agents.evaluate.TARGET_RULES)\n")
    print("| controller | " + " | ".join(f"draw {d}{' (the suite)' if d == 0 else ''}" for d in draws) + " |")
    print("|---|" + "---|" * len(draws))
    summary: dict = {}
    for n in names:
        cells = []
        for d in draws:
            tot = sum(res[(c, d, n)][WEAR] for c in curves)
            ref = sum(res[(c, d, "coupled_eq7")][WEAR] for c in curves)
            lost = {c: losses(res[(c, d, n)], res[(c, d, "coupled_eq7")]) for c in curves}
            lost = {k: v for k, v in lost.items() if v}
            summary.setdefault(n, {})[d] = {"wear_total_N": tot, "vs_eq7": tot / ref, "lost": lost}
            cell = f"{tot:.0f} ({tot / ref:.3f})"
            if n != "coupled_eq7":
                which = ", ".join(f"{k} ({'/'.join(v)})" for k, v in lost.items())
                cell += f", {len(lost)} lost" + (f": {which}" if lost else "")
            cells.append(cell)
        print(f"| {n} | " + " | ".join(cells) + " |")
    for n in names[1:]:
        per = [summary[n][d]["vs_eq7"] for d in draws]
        sets = [set(summary[n][d]["lost"]) for d in draws]
        every = set.intersection(*sets)
        print(f"\n{n}: x eq. 7 over the draws {np.mean(per):.3f} +- {np.std(per, ddof=1):.3f}; "
              f"curves lost on every draw: {sorted(every) or 'none'}; on some draw: {sorted(set.union(*sets)) or 'none'}")
    return summary


def plot(res: dict, curves: list[str], draws: list[int], names: list[str], path) -> None:
    """Per curve (sorted by eq. 7's wear on the suite's draw) and draw: each controller's wear
    over eq. 7's of the same draw; learned seeds of one mode in one colour."""
    import re

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from irw_gym.cli.outputs import atomic_path

    order = sorted(curves, key=lambda c: res[(c, 0, "coupled_eq7")][WEAR])
    group = {n: re.sub(r"_s\d+$", "", n) for n in names[1:]}  # a mode's seeds: one colour
    groups = list(dict.fromkeys(group.values()))
    colour = {g: f"C{i}" for i, g in enumerate(groups)}
    marker = {0: "o", 1: "s", 2: "^", 3: "v", 4: "D"}
    fig, ax = plt.subplots(figsize=(13.5, 4.8))
    x = np.arange(len(order))
    width = 0.8 / len(groups)
    for gi, g in enumerate(groups):
        members = [n for n in names[1:] if group[n] == g]
        for d in draws:
            ratios = [[res[(c, d, n)][WEAR] / max(res[(c, d, "coupled_eq7")][WEAR], 1.0) for n in members] for c in order]
            ax.scatter(np.repeat(x + (gi - (len(groups) - 1) / 2) * width, len(members)), np.ravel(ratios),
                       s=14, color=colour[g], marker=marker.get(d, "x"), alpha=0.8,
                       label=(f"{g}{' (every seed)' if len(members) > 1 else ''}" if d == 0 else None))
    for d in draws:
        ax.scatter([], [], color="0.4", marker=marker.get(d, "x"), s=14,
                   label=f"draw {d}" + (" (the suite)" if d == 0 else " (fresh)"))
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set_xticks(x, [f"{c}\n{res[(c, 0, 'coupled_eq7')][WEAR] / 1e3:.1f}" for c in order], fontsize=7)
    ax.set_ylabel("IRW wear / eq. 7's on the same draw")
    ax.set_yscale("log")
    ax.grid(True, which="both", axis="y", alpha=0.3)
    ax.set_title("The envelope suite's curves on irregular track, on their own irregularity draw and fresh ones "
                 "(below each name: eq. 7's wear on the suite's draw [kN])", fontsize=10)
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--suite", default="envelope", help="suite name or YAML file (default: envelope)")
    ap.add_argument("--scenarios", default=None,
                    help="only these curves of the suite (names, comma-separated; default: every curve on irregular track)")
    ap.add_argument("--draws", type=int, default=2, help="fresh realisations per curve, in [1, 20] (default 2)")
    ap.add_argument("--controllers", default=DEFAULT_CONTROLLERS,
                    help=f"deployable controllers beside eq. 7 and passive_best, comma-separated (default {DEFAULT_CONTROLLERS})")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default=None, help="also write the per-curve totals as JSON to this file")
    ap.add_argument("--figure", default=None, help="also plot every curve's wear ratios to this PNG file")
    ap.add_argument("--from", dest="from_json", default=None, metavar="JSON",
                    help="report (and plot) a study written with --out instead of running one")
    ap.add_argument("--force", action="store_true", help="overwrite --out and --figure")
    args = ap.parse_args(argv)
    if not (1 <= args.draws <= 20):
        ap.error(f"--draws must be in [1, 20], got {args.draws}")
    if not (1 <= args.workers <= 64):
        ap.error(f"--workers must be in [1, 64], got {args.workers}")
    if args.from_json and args.out:
        ap.error("--out with --from: the study is written already; give --figure to plot it")
    from irw_gym.cli.outputs import OutputError, check_output_file

    for flag, path in (("--out", args.out), ("--figure", args.figure)):
        if path:
            try:
                check_output_file(path, args.force, flag)
            except OutputError as exc:
                ap.error(str(exc))
    if args.from_json:
        try:
            doc = json.loads(Path(args.from_json).read_text())
            res = {tuple(int(p) if i == 1 else p for i, p in enumerate(k.split("|"))): v
                   for k, v in doc["totals"].items()}
            curves, draws, names = list(doc["seeds"]), list(doc["draws"]), list(doc["controllers"])
        except (OSError, ValueError, KeyError, TypeError) as exc:
            ap.error(f"--from {args.from_json}: not a study written by --out ({exc})")
    else:
        res, curves, draws, names, seeds = run(ap, args)
    summary = report(res, curves, draws, names)
    if args.out:
        from irw_gym.cli.outputs import write_json

        write_json(args.out, {
            "suite": args.suite, "draws": draws, "controllers": names, "seeds": seeds,
            "totals": {f"{k[0]}|{k[1]}|{k[2]}": v for k, v in res.items()},
            "summary": summary,
            "command": "python scripts/realisation_study.py " + " ".join(argv if argv is not None else sys.argv[1:]),
        })
        print(f"\nwrote {args.out}")
    if args.figure:
        plot(res, curves, draws, names, args.figure)
        print(f"wrote {args.figure}")
    return 0


def run(ap, args):
    """Run the study: (totals per (curve, draw, controller), curve names, draws, controller
    names, irregularity seeds per curve and draw)."""
    from agents.evaluate import load_suite
    from agents.passive_best import fingerprint, load_table
    from agents.registry import make_controller
    from irw_gym.physics.theory import k_psi_eq7

    ctrls = [c for c in args.controllers.split(",") if c]
    label = {}  # each controller by the name irw-eval gives it (a policy file: its stem)
    for c in ctrls:
        try:
            label[c] = make_controller(c).name
        except (ValueError, OSError) as exc:
            ap.error(f"--controllers: {exc}")
    suite = load_suite(args.suite)["scenarios"]
    curves = [s for s in suite if s.track != "tangent" and s.irregularity != "none"]
    if not curves:
        ap.error(f"--suite {args.suite!r} has no curve on irregular track")
    if args.scenarios:
        want = [n for n in args.scenarios.split(",") if n]
        unknown = sorted(set(want) - {s.name for s in curves})
        if unknown or not want:
            ap.error(f"--scenarios: not curves on irregular track of suite {args.suite!r}: {unknown}; "
                     f"allowed: {', '.join(s.name for s in curves)}")
        curves = [s for s in curves if s.name in want]
    table = load_table()
    missing = [s.name for s in curves if fingerprint(s) not in table]
    if missing:
        ap.error(f"passive_best has no stored k_psi for {missing} of suite {args.suite!r}: "
                 f"run python scripts/passive_best.py --suite {args.suite} first")
    names = ["coupled_eq7", PB] + [label[c] for c in ctrls]
    draws = list(range(args.draws + 1))
    jobs, keys = [], []
    for s in curves:
        spec = {"coupled_eq7": k_psi_eq7(), PB: table[fingerprint(s)], **{label[c]: c for c in ctrls}}
        for d in draws:
            sd = s.replace(seed=fresh_seed(s.seed, d))
            for n in names:
                jobs.append((sd, spec[n]))
                keys.append((s.name, d, n))
    print(f"{len(curves)} curves on irregular track x {len(draws)} draws x {len(names)} controllers "
          f"= {len(jobs)} runs on {args.workers} workers", flush=True)
    res: dict = {}
    pool = ProcessPoolExecutor(args.workers) if args.workers > 1 else None  # 1 worker: in this process
    try:
        for i, (key, totals) in enumerate(zip(keys, (pool.map if pool else map)(_run, jobs)), 1):
            res[key] = totals
            if i % max(1, len(jobs) // 20) == 0 or i == len(jobs):
                print(f"  {i}/{len(jobs)} runs", flush=True)
    finally:
        if pool:
            pool.shutdown(cancel_futures=True)
    seeds = {s.name: [fresh_seed(s.seed, d) for d in draws] for s in curves}
    return res, [s.name for s in curves], draws, names, seeds


if __name__ == "__main__":
    sys.exit(main())
