#!/usr/bin/env python
"""Can a sensor-only controller free one wheelset of a pair that runs at one flange?

passive_best's largest gains are curves where one wheelset of each coupled pair leaves the
flange both run at under eq. (7) (``scripts/wear_floor.py``, docs/control.md section 8). The
:class:`agents.feedback.FlangeLock` experiment switches a pair, once both of its wheelsets have
run beyond 4.5 mm on the same side for 1 s (at <= 50 km/h), from the radial PI to a stiffness
``factor`` x eq. 7. On the curves of ``--draws`` draws from the training sampler (generator
seed ``--seed``: neither the envelope suite nor the validation scenarios) this runs eq. 7,
``feedback`` and ``feedback_stiffness`` and the lock in torque mode (the stiffness emulated
over the eq.-(7) spring; factor 1, the spring alone, is the registry's
``feedback_flange_passive``) and in stiffness mode (commanded), and the setpoint probe
(:class:`agents.feedback.SetpointProbe`: a +-16 mrad setpoint tried on a pair at one flange,
kept where it splits the pair; with and without its attack-angle tests), and prints per controller the
total IRW wear, the scenarios lost to eq. 7 by the benchmark's rule (``TARGET_RULES``) and
irw-eval's ``actuator_rms_step_change_Nm``, the RMS of the actuator torque's change from one
50 Hz step to the next (a limit cycle of the actuator loop shows there). ``--figure PNG``: the
time histories (irw-eval's scenario figure) of eq. 7, ``feedback`` and both 3x locks on the
curve where the torque-mode lock removes the most wear [N] against eq. 7; ``--probe-figure PNG``:
those of eq. 7, ``feedback`` and the probe where the probe adds the most wear against ``feedback``;
``--json PATH``: every run's totals (scenario, controller, irw-eval's ``totals``). Existing files
only with ``--force``.

    python scripts/flange_lock_study.py [--draws 64] [--seed 4242] [--workers 2] [--figure PNG]
                                        [--probe-figure PNG] [--json PATH] [--force]
"""
from __future__ import annotations

import argparse
import multiprocessing as mp
import sys
from concurrent.futures import ProcessPoolExecutor, as_completed

import numpy as np

# label: (action mode, FlangeLock factor or None, SetpointProbe fields or None); eq. 7 runs as well
CONTROLLERS = {
    "feedback": ("torque", None, None),
    "feedback+lock 3x (torque)": ("torque", 3.0, None),
    "feedback+lock 1x (torque)": ("torque", 1.0, None),
    "feedback_stiffness": ("stiffness", None, None),
    "feedback_stiffness+lock 3x": ("stiffness", 3.0, None),
    "feedback_stiffness+lock 0.5x": ("stiffness", 0.5, None),
    "feedback_stiffness+lock 0x": ("stiffness", 0.0, None),
    "feedback+probe": ("torque", None, {}),
    "feedback+probe, no alpha ratio": ("torque", None, {"alpha_ratio": 10.0}),
    "feedback+probe, no alpha test": ("torque", None, {"alpha_ratio": 10.0, "alpha_min_rad": 0.0}),
    "feedback+probe, ramp 4 s": ("torque", None, {"ramp_s": 4.0}),
    "feedback+probe, ramp 8 s": ("torque", None, {"ramp_s": 8.0}),
}


def _controller(label: str):
    from agents.feedback import FeedbackController, FlangeLock, SetpointProbe

    if label == "coupled_eq7":
        return label
    mode, factor, probe = CONTROLLERS[label]
    return FeedbackController(mode, lock=None if factor is None else FlangeLock(factor=factor),
                              probe=None if probe is None else SetpointProbe(**probe), name=label)


def _run(job):
    from agents.evaluate import evaluate_one

    scenario, label, record = job
    return evaluate_one(scenario, _controller(label), record=record)


def _figure(path: str, sc, shown: list[str], workers: int) -> None:
    """irw-eval's scenario figure (time histories) of the controllers ``shown`` on ``sc``."""
    import matplotlib

    matplotlib.use("Agg")
    from agents.evaluate import scenario_figure
    from irw_gym.cli.outputs import atomic_path

    with ProcessPoolExecutor(workers, mp_context=mp.get_context("spawn")) as pool:
        rs = list(pool.map(_run, [(sc, c, True) for c in shown]))
    colors = dict(zip(shown, ("tab:blue", "tab:green", "tab:red", "tab:purple")))
    fig = scenario_figure(f"{sc.name} (R {sc.radius_m:.0f} m, {sc.speed_kmh:.1f} km/h, cant {sc.cant_mm:.0f} mm)",
                          rs, colors)
    with atomic_path(path) as tmp:  # no half-written figure if the run is stopped
        fig.savefig(tmp, dpi=110, format="png")
    print(f"\nfigure: {path} ({sc.name}; " + ", ".join(
        f"{r['controller']} {r['totals']['wear_number_total_N']:.0f} N" for r in rs) + ")")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--draws", type=int, default=64, help="draws from the training sampler (tangents skipped)")
    ap.add_argument("--seed", type=int, default=4242, help="generator seed of the draws")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--figure", default=None, help="PNG of the time histories on the curve where the torque lock removes the most wear")
    ap.add_argument("--probe-figure", default=None,
                    help="PNG of the time histories on the curve where the setpoint probe adds the most wear")
    ap.add_argument("--json", default=None, help="write every run's totals here")
    ap.add_argument("--force", action="store_true", help="overwrite an existing --figure, --probe-figure or --json")
    args = ap.parse_args(argv)
    if not (1 <= args.draws <= 10000):
        ap.error(f"--draws must be in [1, 10000], got {args.draws}")
    if not (1 <= args.workers <= 64):
        ap.error(f"--workers must be in [1, 64], got {args.workers}")
    from agents.evaluate import TARGET_RULES, lost_scenarios, target_losses
    from irw_gym.cli.outputs import OutputError, atomic_path, check_output_file
    from irw_gym.envs.envelope import default_envelope

    for path, flag in ((args.figure, "--figure"), (args.probe_figure, "--probe-figure"), (args.json, "--json")):
        try:
            if path:
                check_output_file(path, args.force, flag)  # before any run
        except OutputError as exc:
            print(f"flange_lock_study: error: {exc}", file=sys.stderr)
            return 2

    rng = np.random.default_rng(args.seed)
    env = default_envelope()
    curves = [s for s in (env.sample(rng).replace(name=f"lock{args.seed}_{i:03d}") for i in range(args.draws))
              if s.track != "tangent"]
    if not curves:
        print(f"flange_lock_study: error: no curve among the {args.draws} draws; give more --draws", file=sys.stderr)
        return 2
    labels = ["coupled_eq7", *CONTROLLERS]
    jobs = [(sc, c, False) for c in labels for sc in curves]
    print(f"{len(curves)} curves of {args.draws} draws (seed {args.seed}) x {len(labels)} controllers = "
          f"{len(jobs)} runs on {args.workers} workers", flush=True)
    results = []
    with ProcessPoolExecutor(args.workers, mp_context=mp.get_context("spawn")) as pool:
        futures = [pool.submit(_run, job) for job in jobs]
        for k, fut in enumerate(as_completed(futures), start=1):
            results.append(fut.result())
            if k % max(1, len(jobs) // 20) == 0 or k == len(jobs):
                print(f"  {k}/{len(jobs)} runs", flush=True)
    if args.json:
        import json

        with atomic_path(args.json) as tmp:
            with open(tmp, "w") as fh:
                json.dump([{"scenario": r["scenario"], "controller": r["controller"], "totals": r["totals"],
                            "scenario_fields": r["scenario_fields"]}
                           for r in sorted(results, key=lambda r: (r["controller"], r["scenario"]))], fh, indent=1)
    losses = target_losses(results)
    by = {c: {r["scenario"]: r for r in results if r["controller"] == c} for c in labels}
    eq7 = sum(r["totals"]["wear_number_total_N"] for r in by["coupled_eq7"].values())
    print(f"\n{len(curves)} curves; eq. 7 total IRW wear {eq7:.0f} N; a loss: {', '.join(TARGET_RULES)} against eq. 7\n")
    print("| controller | total IRW wear [N] | x eq. 7 | curves lost (wear / flange / (Y/Q)2m / derailment) | "
          "actuator: RMS step change [N m], median / max over the curves |")
    print("|---|---|---|---|---|")
    for c in labels:
        rs = by[c].values()
        w = sum(r["totals"]["wear_number_total_N"] for r in rs)
        if c == "coupled_eq7":
            print(f"| {c} | {w:.0f} | 1.000 | - | - |")
            continue
        lc = losses.get(c, {})
        anyl = lost_scenarios(lc)
        per = " / ".join(str(len(lc.get(k, []))) for k in ("wear", "flange", "Y/Q", "derailment"))
        step = np.array([r["totals"]["actuator_rms_step_change_Nm"] for r in rs])
        print(f"| {c} | {w:.0f} | {w / eq7:.3f} | {len(anyl)} ({per}) | {np.median(step):.0f} / {step.max():.0f} |")
    wear = {c: {n: r["totals"]["wear_number_total_N"] for n, r in by[c].items()} for c in labels}
    lock, probe = "feedback+lock 3x (torque)", "feedback+probe"
    for path, name, shown in (
            # the curve where the torque lock removes the most wear against eq. 7
            (args.figure, max(wear[lock], key=lambda n: wear["coupled_eq7"][n] - wear[lock][n]),
             ["coupled_eq7", "feedback", lock, "feedback_stiffness+lock 3x"]),
            # the curve where the probe adds the most wear against feedback
            (args.probe_figure, max(wear[probe], key=lambda n: wear[probe][n] - wear["feedback"][n]),
             ["coupled_eq7", "feedback", probe])):
        if path:
            _figure(path, next(s for s in curves if s.name == name), shown, args.workers)
    return 0


if __name__ == "__main__":
    sys.exit(main())
