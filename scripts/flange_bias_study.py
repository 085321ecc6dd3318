#!/usr/bin/env python
"""A constant torque on a pair that runs at one flange: the sensor-only rule that
``coupling_reach.py``'s hindsight search points at (an experiment, not a registered controller).

``feedback_flange_passive`` (the radial PI; the eq.-(7) spring alone while both wheelsets of a
pair have run beyond 4.5 mm on one side for 1 s at <= 50 km/h, agents.feedback.FlangeLock)
plus, while the pair is so locked, an actuator torque ``bias`` x the lock's side (+1: the left
flange) over the spring (``FlangeLock(factor=1, bias_Nm=bias)``). From the lateral displacement
sensors and the speed only. On the curves of a suite (tangents skipped: the lock acts on curves
only) this runs coupled_eq7, feedback_flange_passive and one bias per ``--bias-kNm`` value and
prints per controller the total IRW wear against eq. (7) and the scenarios lost to eq. (7) by
the benchmark's rule (``TARGET_RULES``). ``--alpha-min-mrad A``: the lock also needs the pair's
mean |attack angle| estimated from the frames' yaw sensors at least A (section 12's test,
``FlangeLock.alpha_min_rad``). Two more rows choose with hindsight per curve: the better of
the biases (the rule with its sign known in advance), and the best of feedback_flange_passive
and the biases (knowing also where to apply none): what the rule reaches with a perfect sign
oracle. ``--json PATH`` writes every run's totals (existing file only with ``--force``);
``--from PATH`` prints the table of such a file again instead of running.

    python scripts/flange_bias_study.py [--suite envelope] [--bias-kNm=10,-10] [--alpha-min-mrad 0]
                                        [--workers 2] [--json PATH] [--force] | --from PATH
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

BASE = ("coupled_eq7", "feedback_flange_passive")
HINDSIGHT_ANY = "hindsight: feedback_flange_passive or a bias"  # per curve the least wear (not deployable)
HINDSIGHT_SIGN = "hindsight: the better bias"


def label(bias_Nm: float, alpha_min_rad: float = 0.0) -> str:
    return f"flange_bias{bias_Nm / 1e3:+g}kNm" + (f"_alpha{alpha_min_rad * 1e3:g}mrad" if alpha_min_rad else "")


def controller(bias_Nm: float, alpha_min_rad: float = 0.0):
    from agents.feedback import FeedbackController, FlangeLock

    return FeedbackController(lock=FlangeLock(factor=1.0, bias_Nm=bias_Nm, alpha_min_rad=alpha_min_rad),
                              name=label(bias_Nm, alpha_min_rad))


def _run(job):
    from agents.evaluate import evaluate_one
    from irw_gym.physics.scenario import Scenario

    fields, ctrl = job
    r = evaluate_one(Scenario.from_dict(fields), ctrl if isinstance(ctrl, str) else controller(*ctrl), record=False)
    return {k: r[k] for k in ("scenario", "controller", "vehicle", "scenario_fields", "totals", "steps")}


def _hindsight_key(r: dict) -> tuple[bool, float]:
    """Order of the hindsight choice: runs with a wear figure that did not derail first, then by wear."""
    t = r["totals"]
    w = t["wear_number_total_N"]
    return (w is None or bool(t.get("derailed")), float("inf") if w is None else float(w))


def hindsight_runs(runs: list[dict], biases: list[float], alpha_min_rad: float) -> list[dict]:
    """Per curve, the run of least wear among the biases (``HINDSIGHT_SIGN``, with two or more
    biases) and among feedback_flange_passive and the biases (``HINDSIGHT_ANY``), each a copy
    of the chosen run under that controller name; a run without a wear figure (it ended before
    any sample) or derailed is chosen only if every candidate is."""
    by: dict[str, dict[str, dict]] = {}
    for r in runs:
        by.setdefault(r["scenario"], {})[r["controller"]] = r
    bias_names = [label(b, alpha_min_rad) for b in biases]
    rows = [(HINDSIGHT_ANY, [BASE[1], *bias_names])] + ([(HINDSIGHT_SIGN, bias_names)] if len(biases) > 1 else [])
    out = []
    for name, among in rows:
        for rs in by.values():
            best = min((rs[c] for c in among), key=_hindsight_key)
            out.append(best | {"controller": name})
    return out


def report(runs: list[dict], biases: list[float], alpha_min_rad: float) -> None:
    """The table: per controller (and the hindsight rows), total IRW wear against eq. (7) and the
    curves lost by the benchmark's rule."""
    from agents.evaluate import TARGET_RULES, lost_scenarios, target_losses

    hind = hindsight_runs(runs, biases, alpha_min_rad)
    losses = target_losses(runs + hind)
    wear: dict[str, float] = {}
    for r in runs + hind:
        wear[r["controller"]] = wear.get(r["controller"], 0.0) + (r["totals"]["wear_number_total_N"] or 0.0)
    ref = wear["coupled_eq7"]
    print("| controller | total IRW wear [N] | x eq. 7 | curves lost (" + " / ".join(TARGET_RULES) + ") | lost |")
    print("|---|---|---|---|---|")
    print(f"| coupled_eq7 | {ref:.0f} | 1.000 | - | - |")
    for c in [BASE[1], *(label(b, alpha_min_rad) for b in biases), *dict.fromkeys(r["controller"] for r in hind)]:
        lc = losses[c]
        lost = lost_scenarios(lc)
        print(f"| {c} | {wear[c]:.0f} | {wear[c] / ref:.3f} | {len(lost)} ("
              + " / ".join(str(len(lc[k])) for k in TARGET_RULES) + f") | {', '.join(lost) or '-'} |")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--suite", default="envelope", help="an evaluation suite (name or YAML file)")
    ap.add_argument("--bias-kNm", dest="bias", default="10,-10",
                    help="comma-separated torques [kN m], each in [-15, 15] and not 0")
    ap.add_argument("--alpha-min-mrad", dest="alpha_min", type=float, default=0.0,
                    help="the lock also needs the pair's estimated mean |attack angle| >= this [mrad], [0, 50] "
                         "(0: no attack-angle test)")
    ap.add_argument("--workers", type=int, default=2, help="processes, [1, 64] (1: in this process)")
    ap.add_argument("--json", default=None, help="write every run's totals here")
    ap.add_argument("--force", action="store_true", help="overwrite an existing --json")
    ap.add_argument("--from", dest="from_json", default=None,
                    help="print the table of a --json file of this script again instead of running")
    args = ap.parse_args(argv)
    if args.from_json:
        if args.json:
            ap.error("--from reads a saved study: give --from or --json, not both")
        try:
            saved = json.loads(Path(args.from_json).read_text())
            runs, biases = saved["runs"], [float(b) for b in saved["biases_Nm"]]
            alpha = float(saved.get("alpha_min_rad", 0.0))  # files written before --alpha-min-mrad: none
        except (OSError, ValueError, KeyError, TypeError) as exc:
            print(f"flange_bias_study: error: --from {args.from_json!r} is not a saved study of this script: {exc}",
                  file=sys.stderr)
            return 2
        print(f"{len(runs)} runs of {saved.get('suite')!r} from {args.from_json}\n")
        report(runs, biases, alpha)
        return 0
    try:
        biases = [float(x) * 1e3 for x in args.bias.split(",")]
    except ValueError:
        ap.error(f"--bias-kNm must be comma-separated numbers, got {args.bias!r}")
    if not biases or any(not (-15e3 <= b <= 15e3) or b == 0.0 for b in biases):
        ap.error(f"--bias-kNm: each value in [-15, 15] kN m and not 0, got {args.bias!r}")
    if not (0.0 <= args.alpha_min <= 50.0):
        ap.error(f"--alpha-min-mrad must be in [0, 50], got {args.alpha_min}")
    alpha = args.alpha_min * 1e-3
    if not (1 <= args.workers <= 64):
        ap.error(f"--workers must be in [1, 64], got {args.workers}")
    from agents.evaluate import UsageError, load_suite
    from irw_gym.cli.outputs import OutputError, atomic_path, check_output_file

    try:
        if args.json:
            check_output_file(args.json, args.force, "--json")
        suite = load_suite(args.suite)
    except (OutputError, UsageError) as exc:
        print(f"flange_bias_study: error: {exc}", file=sys.stderr)
        return 2
    curves = [s for s in suite["scenarios"] if s.track != "tangent"]
    if not curves:
        print(f"flange_bias_study: error: no curve in the suite {args.suite!r}", file=sys.stderr)
        return 2
    ctrls = [*BASE, *((b, alpha) for b in biases)]
    jobs = [(s.to_dict() | {"name": s.name}, c) for c in ctrls for s in curves]
    print(f"{len(curves)} curves of {suite['name']} x {len(ctrls)} controllers = {len(jobs)} runs on "
          f"{args.workers} workers", flush=True)
    t0, runs = time.perf_counter(), []
    pool = ProcessPoolExecutor(args.workers) if args.workers > 1 else None
    for i, r in enumerate(pool.map(_run, jobs) if pool else map(_run, jobs), 1):
        runs.append(r)
        if i % 10 == 0 or i == len(jobs):
            print(f"  {i}/{len(jobs)} runs, {time.perf_counter() - t0:.0f} s", flush=True)
    if pool:
        pool.shutdown()
    print(f"\n{len(jobs)} runs in {time.perf_counter() - t0:.0f} s wall\n")
    report(runs, biases, alpha)
    if args.json:
        with atomic_path(args.json) as tmp:
            tmp.write_text(json.dumps({"suite": args.suite, "biases_Nm": biases, "alpha_min_rad": alpha, "runs": runs},
                                      indent=1))
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
