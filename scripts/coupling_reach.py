#!/usr/bin/env python
"""How much of the envelope's curve wear any coupling action reaches: a hindsight search.

On one fixed scenario the simulation is deterministic, so whatever a controller does there,
closed loop or not, is one torque history of the coupling actuators over the spring: the
smallest wear over all torque histories bounds every controller of the project (feedback,
learned, passive) on that scenario from below. This script searches that space with
hindsight, per scenario, in a family of histories that contains eq. (7), passive_best and the
constant torques of ``wear_floor.py --probe``:

* a passive spring s x k_psi(eq. 7) of the nominal vehicle, s in [0, 2] (the closed-loop part:
  s = 1 with no torque is eq. (7), s = passive_best's factor is passive_best);
* per coupling j, an actuator torque sign(kappa_j) x T_j [N m] over the spring, kappa_j the
  track-database curvature at the coupling: 0 on tangent track; ``trans_j`` on the entry
  transition (the path into the curve, where the pair's flange state is decided); on the
  circular curve linear in time from ``c0_j`` to ``c1_j`` over the curve's length / speed,
  then held (exit transition); each in [-15, 15] kN m, the actuator's limit.

Seven numbers per scenario, searched by Optuna's TPE sampler (seeded, sequential: the same
command gives the same trials) after four given trials: eq. (7), passive_best, and the
constant torques of -10 and +10 kN m on the curve. The objective is irw-eval's
``wear_number_total_N``; a derailed or diverged run counts as 1e7 N.

The scenarios: from an irw-eval results JSON of the envelope suite (the main job's), the
curves of largest eq.-(7) wear until they carry ``--share`` of eq. (7)'s total. Prints per
scenario eq. (7), passive_best, the best searched history (and its parameters, flange share,
(Y/Q)2m, and whether it keeps the benchmark's per-scenario rule against eq. (7)), and the
totals; ``--json-out`` writes every trial (``--from`` reads it back instead of searching; ``--resume``
keeps its searches and runs only the chosen curves it lacks, e.g. a ``--share 1`` run after a
``--share 0.5`` one), ``--figure`` the best-so-far against the trials per scenario and the best
ratios. A search finds a history, not the minimum: the printed best is
an upper estimate of what the coupling reaches, and the curve of the best-so-far shows how
settled it is. Existing files only with ``--force``.

    python scripts/coupling_reach.py results/benchmark/envelope/results.json [--share 0.5]
        [--trials 40] [--seed 0] [--workers 2] [--json-out PATH] [--from PATH | --resume PATH]
        [--figure PNG] [--force]
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed

import numpy as np

T_MAX_NM = 15e3  # [N m] the actuator's limit (irw_gym.envs.observations.TORQUE_SCALE_NM)
SPRING_RANGE = (0.0, 2.0)  # the spring's factor on k_psi(eq. 7) [-]
FAILED_N = 1e7  # [N] the objective of a derailed or diverged run
CIRCULAR = 0.99  # a coupling is on the circular curve where |kappa| >= CIRCULAR / R


def param_names(n_couplings: int) -> list[str]:
    return ["spring"] + [f"{k}_{j}" for j in range(n_couplings) for k in ("trans", "c0", "c1")]


def phase_torque(spring_N_m_per_rad: float, torques_Nm, radius_m: float, circular_s: float):
    """The probe controller: the env's spring ``spring_N_m_per_rad`` [N m/rad] and, per coupling
    (rows of ``torques_Nm``, shape (n_couplings, 3): entry transition, circular start, circular
    end [N m]), the actuator torque sign(kappa) x T of the module docstring. ``radius_m`` [m]: the
    scenario's curve radius; ``circular_s`` [s]: the time the train takes over its circular
    curve (curve_m / V)."""
    from agents.controllers import TANGENT_CURVATURE, Controller, observed

    T = np.asarray(torques_Nm, dtype=np.float64)
    if T.ndim != 2 or T.shape[1] != 3:
        raise ValueError(f"torques_Nm must have shape (n_couplings, 3), got {T.shape}")
    if not (radius_m > 0 and circular_s > 0):
        raise ValueError(f"radius_m and circular_s must be positive, got {radius_m!r}, {circular_s!r}")

    class PhaseTorque(Controller):
        """A torque history over a passive spring, by track phase (a hindsight probe, not a controller)."""

        needs_binding = True

        def __init__(self) -> None:
            super().__init__()
            self.name = "phase_torque"
            self.env_kwargs = {"action_mode": "torque", "coupling": float(spring_N_m_per_rad),
                               "observation_mode": "sensors"}

        def bind(self, env) -> None:
            super().bind(env)
            if self.n_couplings != T.shape[0]:
                raise ValueError(f"phase_torque: {T.shape[0]} torque rows for {self.n_couplings} couplings")
            self._t = np.zeros(self.n_couplings)  # time on the circular curve [s]
            self._was_circular = np.zeros(self.n_couplings, dtype=bool)

        def _act(self, obs, deterministic):
            u = self.env
            kappa = observed(u, obs, "curvature")
            tau = np.zeros(self.n_couplings)
            for j, k in enumerate(kappa):
                if abs(k) < TANGENT_CURVATURE:  # tangent (also the middle tangent of an S-curve)
                    self._t[j], self._was_circular[j] = 0.0, False
                    continue
                if abs(k) >= CIRCULAR / radius_m:
                    frac = min(self._t[j] / circular_s, 1.0)
                    tau[j] = T[j, 1] + (T[j, 2] - T[j, 1]) * frac
                    self._t[j] += u.dt
                    self._was_circular[j] = True
                else:
                    tau[j] = T[j, 2] if self._was_circular[j] else T[j, 0]
                tau[j] *= math.copysign(1.0, k)
            return u.action_type.from_physical(tau)

    return PhaseTorque()


def _totals_of(result: dict) -> dict:
    t = result["totals"]
    keys = ("wear_number_total_N", "flange_contact_share", "max_Y_over_Q_2m", "derailed", "diverged")
    return {k: t[k] for k in keys}


def run_history(fields: dict, k7: float, params: dict, n_couplings: int) -> dict:
    """irw-eval's totals of one torque history ``params`` (:func:`param_names`) on the scenario
    ``fields`` (a Scenario dict), k7 [N m/rad] the nominal vehicle's eq.-(7) stiffness."""
    from agents.evaluate import evaluate_one
    from irw_gym.physics.scenario import Scenario

    sc = Scenario.from_dict(fields)
    T = np.array([[params[f"{k}_{j}"] for k in ("trans", "c0", "c1")] for j in range(n_couplings)])
    ctrl = phase_torque(params["spring"] * k7, T, sc.radius_m, sc.curve_m / (sc.speed_kmh / 3.6))
    return _totals_of(evaluate_one(sc, ctrl, record=False))


def search(job) -> dict:
    """The seeded TPE search of one scenario (a worker's job)."""
    import optuna

    name, fields, k7, pb_factor, n_couplings, trials, seed = job
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    names = param_names(n_couplings)
    given = [{"spring": 1.0}, {"spring": pb_factor}, {"spring": 1.0, "const": -10e3}, {"spring": 1.0, "const": 10e3}]
    study = optuna.create_study(direction="minimize",
                                sampler=optuna.samplers.TPESampler(seed=seed, multivariate=True, n_startup_trials=10))
    for g in given[:trials]:
        c = g.get("const", 0.0)
        study.enqueue_trial({"spring": g["spring"], **{n: c for n in names[1:]}})
    rows, t0 = [], time.perf_counter()

    def objective(trial):
        p = {"spring": trial.suggest_float("spring", *SPRING_RANGE)}
        p.update({n: trial.suggest_float(n, -T_MAX_NM, T_MAX_NM) for n in names[1:]})
        tot = run_history(fields, k7, p, n_couplings)
        rows.append({"params": p, **tot})
        value = _objective(tot)
        best = min(_objective(r) for r in rows)
        print(f"  {name}: trial {len(rows)}/{trials}: {value:.0f} N (best {best:.0f} N, "
              f"{time.perf_counter() - t0:.0f} s)", flush=True)
        return value

    study.optimize(objective, n_trials=trials)
    return {"scenario": name, "trials": rows}


def run_searches(jobs, workers: int, chosen: list[str], by: dict) -> list[dict]:
    """Every scenario's search (the longest runs first), in ``chosen``'s order."""
    t0, out = time.perf_counter(), {}
    jobs = sorted(jobs, key=lambda j: -by[j[0]]["coupled_eq7"]["steps"])
    if workers == 1:
        done = map(search, jobs)
    else:
        pool = ProcessPoolExecutor(workers)
        done = (f.result() for f in as_completed([pool.submit(search, j) for j in jobs]))
    for s in done:
        out[s["scenario"]] = s
        print(f"done {s['scenario']} ({len(out)}/{len(chosen)}, {time.perf_counter() - t0:.0f} s)", flush=True)
    if workers > 1:
        pool.shutdown()
    print(f"\n{sum(len(s['trials']) for s in out.values())} runs in {time.perf_counter() - t0:.0f} s wall")
    return [out[n] for n in chosen]


def _failed(r) -> bool:
    return r["wear_number_total_N"] is None or r["derailed"] or r["diverged"]


def _objective(r) -> float:
    return FAILED_N if _failed(r) else float(r["wear_number_total_N"])


def figure(path, out: list[dict], eq7: dict, pb: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if len(out) <= 20:
        fig, (a, b) = plt.subplots(1, 2, figsize=(13, 4.8), gridspec_kw={"width_ratios": [1, 1.4]})
    else:  # one curve's bars need about 0.25 in: the bars below the search, over the full width
        fig, (a, b) = plt.subplots(2, 1, figsize=(max(13.0, 1.5 + 0.25 * len(out)), 9.0),
                                   gridspec_kw={"height_ratios": [1, 1.2]})
    for s in out:
        n = s["scenario"]
        w = [_objective(r) for r in s["trials"]]
        a.plot(np.arange(1, len(w) + 1), np.minimum.accumulate(w) / eq7[n], lw=1.2)
    a.axhline(0.5, color="k", ls=":", lw=1)
    a.set_xlabel("trial")
    a.set_ylabel("best so far / eq. 7")
    a.set_title("hindsight search per scenario (one line each)")
    a.set_ylim(0, 1.1)
    names = [s["scenario"] for s in out]
    x = np.arange(len(names))
    best = [min(r["wear_number_total_N"] for r in s["trials"] if not _failed(r)) / eq7[s["scenario"]] for s in out]
    b.bar(x - 0.2, [pb[n] / eq7[n] for n in names], 0.4, label="passive_best")
    b.bar(x + 0.2, best, 0.4, label="best searched torque history")
    b.axhline(1.0, color="k", lw=1, label="eq. 7")
    b.axhline(0.5, color="k", ls=":", lw=1, label="0.5 x eq. 7")
    b.set_xticks(x, names, rotation=60, ha="right")
    b.set_ylabel("total IRW wear / eq. 7")
    b.set_title("curves in order of eq.-(7) wear")
    b.set_ylim(0, 1.45)
    b.legend(fontsize=8, loc="upper center", ncol=4)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("json", help="irw-eval results JSON with coupled_eq7 and passive_best (the main job's envelope run)")
    ap.add_argument("--share", type=float, default=0.5, help="share of eq. (7)'s wear the searched curves carry, (0, 1]")
    ap.add_argument("--trials", type=int, default=40, help="trials per scenario, [1, 1000]")
    ap.add_argument("--seed", type=int, default=0, help="the sampler's seed")
    ap.add_argument("--workers", type=int, default=2,
                    help="processes, [1, 64], one scenario each at a time (1: in this process)")
    ap.add_argument("--json-out", dest="json_out", default=None, help="write every trial here")
    ap.add_argument("--figure", default=None, help="PNG of the search")
    ap.add_argument("--from", dest="from_json", default=None,
                    help="a --json-out of an earlier run: print its table (and --figure) without running")
    ap.add_argument("--resume", default=None,
                    help="a --json-out of an earlier run with the same --trials and --seed: keep its searches, "
                         "search only the chosen curves it lacks (the same seeded searches a rerun would make)")
    ap.add_argument("--force", action="store_true", help="overwrite an existing --json-out or --figure")
    args = ap.parse_args(argv)
    if not (0.0 < args.share <= 1.0):
        ap.error(f"--share must be in (0, 1], got {args.share}")
    if not (1 <= args.trials <= 1000):
        ap.error(f"--trials must be in [1, 1000], got {args.trials}")
    if not (1 <= args.workers <= 64):
        ap.error(f"--workers must be in [1, 64], got {args.workers}")
    if args.from_json and args.json_out:
        ap.error("--from reads the trials that --json-out would write: give one of them")
    if args.from_json and args.resume:
        ap.error("--from prints a saved search, --resume continues one: give one of them")
    try:
        import optuna  # noqa: F401
    except ImportError:
        print("coupling_reach: error: needs optuna (pip install -e '.[ray]', scripts/setup.sh installs it)",
              file=sys.stderr)
        return 2
    from agents.evaluate import _is_tangent, broken_rules
    from irw_gym.cli.outputs import OutputError, atomic_path, check_output_file

    for path, flag in ((args.json_out, "--json-out"), (args.figure, "--figure")):
        try:
            if path:
                check_output_file(path, args.force, flag)
        except OutputError as exc:
            print(f"coupling_reach: error: {exc}", file=sys.stderr)
            return 2
    try:
        results = json.loads(open(args.json).read())["results"]
    except (OSError, ValueError, KeyError) as exc:
        print(f"coupling_reach: error: cannot read an irw-eval results JSON from {args.json}: {exc}", file=sys.stderr)
        return 2
    by = {}
    for r in results:
        if "error" not in r and not _is_tangent(r):
            by.setdefault(r["scenario"], {})[r["controller"]] = r
    names = [n for n in by if {"coupled_eq7", "passive_best"} <= set(by[n])
             and by[n]["coupled_eq7"]["totals"]["wear_number_total_N"] is not None]
    if not names:
        print("coupling_reach: error: no curve scenario with coupled_eq7 and passive_best in the file", file=sys.stderr)
        return 2
    eq7 = {n: by[n]["coupled_eq7"]["totals"]["wear_number_total_N"] for n in names}
    pb = {n: by[n]["passive_best"]["totals"]["wear_number_total_N"] for n in names}
    total = sum(eq7.values())
    chosen, acc = [], 0.0
    for n in sorted(names, key=lambda n: -eq7[n]):
        if acc >= args.share * total - 1e-9:
            break
        chosen.append(n)
        acc += eq7[n]
    from irw_gym.physics.vehicles import vehicle_layout

    r0 = by[chosen[0]]["coupled_eq7"]
    n_couplings = vehicle_layout(r0["vehicle"]).n_couplings
    k7 = r0["controller_info"]["k_psi_N_m_per_rad"]
    jobs = [(n, by[n]["coupled_eq7"]["scenario_fields"] | {"name": n}, k7,
             by[n]["passive_best"]["controller_info"]["k_psi_N_m_per_rad"] / k7, n_couplings, args.trials, args.seed)
            for n in chosen]
    print(f"{len(chosen)} curves carrying {acc:.0f} N = {acc / total:.1%} of eq. 7's {total:.0f} N on "
          f"{len(names)} curves", flush=True)
    path = args.from_json or args.resume  # a saved search (--from and --resume exclude each other)
    flag = "--from" if args.from_json else "--resume"
    saved, done = {}, {}
    if path:
        try:
            saved = json.loads(open(path).read())
            done = {s["scenario"]: s for s in saved["searches"]}
        except (OSError, ValueError, KeyError, TypeError) as exc:
            print(f"coupling_reach: error: {flag}: cannot read a --json-out of this script from {path}: {exc}",
                  file=sys.stderr)
            return 2
        extra = sorted(set(done) - set(chosen))
        if extra:
            print(f"coupling_reach: error: {flag}: {path} searched {extra}, which this --share does not choose "
                  f"({chosen})", file=sys.stderr)
            return 2
    if args.from_json:
        if set(done) != set(chosen):
            print(f"coupling_reach: error: --from: {path} searched {sorted(done)}, "
                  f"this --share chooses {chosen}", file=sys.stderr)
            return 2
        out = [done[n] for n in chosen]
        print(f"the searches of {path}: {saved['trials']} trials each, seed {saved['seed']}")
    else:
        if args.resume:
            if (saved.get("trials"), saved.get("seed")) != (args.trials, args.seed):
                print(f"coupling_reach: error: --resume: {path} has --trials {saved.get('trials')} --seed "
                      f"{saved.get('seed')}, this run --trials {args.trials} --seed {args.seed}", file=sys.stderr)
                return 2
            print(f"the searches of {path} on {len(done)} of the curves", flush=True)
        todo = [j for j in jobs if j[0] not in done]
        print(f"{args.trials} trials each = {len(todo) * args.trials} runs on {args.workers} workers", flush=True)
        new = {s["scenario"]: s for s in run_searches(todo, args.workers, [j[0] for j in todo], by)} if todo else {}
        out = [done.get(n) or new[n] for n in chosen]
    print()
    print("| scenario | eq. 7 [N] | passive_best [N] | best searched [N] | x eq. 7 | spring / eq. 7 | "
          "trans / c0 / c1 [kN m], per coupling | flange share (eq. 7) | (Y/Q)2m (eq. 7) | keeps the rule | "
          "best keeping the rule [N] |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    def breaks(n: str, r: dict) -> bool:
        """A trial breaks the benchmark's per-scenario rule against eq. (7)'s run of curve n."""
        e = by[n]["coupled_eq7"]["totals"]
        return bool(broken_rules({**e, **r}, e, tangent=False))

    tot_best = tot_kept = 0.0
    for s in out:
        n = s["scenario"]
        ok = [r for r in s["trials"] if not _failed(r)]
        b = min(ok, key=lambda r: r["wear_number_total_N"])
        tot_best += b["wear_number_total_N"]
        p = b["params"]
        tq = "; ".join(" / ".join(f"{p[f'{k}_{j}'] / 1e3:+.1f}" for k in ("trans", "c0", "c1"))
                       for j in range(n_couplings))
        e = by[n]["coupled_eq7"]["totals"]
        lost = breaks(n, b)
        # the best trial that keeps the benchmark's per-scenario rule against eq. (7) (eq. 7's own does)
        kept = min((r["wear_number_total_N"] for r in ok if not breaks(n, r)), default=eq7[n])
        tot_kept += kept
        print(f"| {n} | {eq7[n]:.0f} | {pb[n]:.0f} | {b['wear_number_total_N']:.0f} | "
              f"{b['wear_number_total_N'] / eq7[n]:.3f} | {p['spring']:.2f} | {tq} | "
              f"{b['flange_contact_share']:.2f} ({e['flange_contact_share']:.2f}) | "
              f"{b['max_Y_over_Q_2m']:.3f} ({e['max_Y_over_Q_2m']:.3f}) | {'no' if lost else 'yes'} | {kept:.0f} |")
    sum_pb = sum(pb[n] for n in chosen)
    print(f"\non these {len(chosen)} curves: eq. 7 {acc:.0f} N, passive_best {sum_pb:.0f} N = {sum_pb / acc:.3f} x, "
          f"best searched {tot_best:.0f} N = {tot_best / acc:.3f} x eq. 7, keeping the rule {tot_kept:.0f} N = "
          f"{tot_kept / acc:.3f} x")
    const = {}  # the given constant-torque trials: eq. 7's spring and T [N m] on every coupling's curve
    for s in out:
        for r in s["trials"]:
            T = {r["params"][k] for k in param_names(n_couplings)[1:]}
            if r["params"]["spring"] == 1.0 and len(T) == 1 and T != {0.0}:
                const.setdefault(T.pop(), {})[s["scenario"]] = r
    if len(const) == 2 and all(len(v) == len(out) for v in const.values()):
        lo, hi = sorted(const)
        w = {T: {n: _objective(r) for n, r in rs.items()} for T, rs in const.items()}
        n_lost = {T: sum(breaks(n, r) for n, r in rs.items()) for T, rs in const.items()}
        better = sum(min(w[lo][n], w[hi][n]) for n in w[lo])
        print(f"the given constant torques on each of these curves: {lo / 1e3:+g} kN m {sum(w[lo].values()) / acc:.3f} x "
              f"({n_lost[lo]} lost), {hi / 1e3:+g} kN m {sum(w[hi].values()) / acc:.3f} x ({n_lost[hi]} lost), "
              f"the better sign per curve {better / acc:.3f} x eq. 7")
    pb_rest = sum(pb[n] for n in names if n not in chosen)
    if len(chosen) < len(names):
        print(f"with the other {len(names) - len(chosen)} curves at passive_best ({pb_rest:.0f} N) "
              f"or at zero wear: {(tot_best + pb_rest) / total:.3f} / "
              f"{tot_best / total:.3f} x eq. 7's total (those curves carry {total - acc:.0f} N)")
    if args.json_out:
        with atomic_path(args.json_out) as tmp:
            tmp.write_text(json.dumps({"source": args.json, "share": args.share, "trials": args.trials,
                                       "seed": args.seed, "k_psi_eq7_N_m_per_rad": k7,
                                       "eq7_N": {n: eq7[n] for n in chosen}, "passive_best_N": {n: pb[n] for n in chosen},
                                       "searches": out}, indent=1))
        print(f"wrote {args.json_out}")
    if args.figure:
        with atomic_path(args.figure) as tmp:
            figure(tmp, out, eq7, pb)
        print(f"wrote {args.figure}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
