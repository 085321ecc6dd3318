"""``irw-eval``: a suite of scenarios x a list of controllers -> metrics table, JSON, CSV, plots.

Example::

    irw-eval --suite default --controllers single_axle,two_axle,coupled_eq7,classical,learned_torque,learned_stiffness \\
             --out results/eval --workers 2
    irw-eval --quick --out results/eval_quick
    irw-eval --scenario configs/scenarios/paper_curve.yaml --set radius-m=350 --set speed-kmh=50 --out results/r350
    irw-eval --vehicle five_car --quick --controllers coupled_eq7,single_axle,two_axle,classical --out results/five

Suites are YAML files in ``irw_gym/configs/eval/`` (``configs/eval/`` in the repository;
``--suite NAME`` or ``--suite FILE``): ``name``,
``description``, optional ``defaults`` (Scenario fields applied to every entry) and
``scenarios``: a list of entries, each either ``{scenario: <named scenario | YAML path>, ...}``
with optional field overrides, or the Scenario fields inline; ``name`` and ``note`` are
labels; ``vehicle`` (an entry field, a field of ``defaults`` or of a ``--scenario`` file) is
the train it runs with: a registered vehicle (``irw_gym.physics.vehicles.vehicle_names()``)
or a vehicle parameter YAML file, default ``three_car``; ``--vehicle NAME|FILE.yaml``
overrides it for every scenario. Controllers are names of the controller registry
(:mod:`agents.registry`), ``k_psi=<N m/rad>`` or paths to policy files. ``--set key=value``
(repeatable) overrides a field of every scenario of the run, with the names of ``irw-sim``'s
flags (``radius-m``, ``speed-kmh``, ``cant-mm``,
``tangent-m``, ``transition-m``, ``curve-m``, ``initial-offset-m``, ``irregularity``,
``seed``, ``hand``, ``track``; also ``tangent-after-m``, ``middle-tangent-m``, ``friction``).
Everything is checked before the first run and before anything is written: unknown keys,
out-of-range values, a track too short for the train, ``--seed`` / ``--workers`` out of
range, unknown vehicles and controllers, incomplete policy files, a learned policy asked to
act on another vehicle than it was trained on, and the output locations; each exits with
code 2 and one line naming the key and its allowed range.

Every (scenario, controller) pair is one deterministic episode (``reset(seed=0)``), run in
a pool of ``--workers`` processes (``--backend local``, the default) or as one Ray task each
(``--backend ray``, the ``ray`` extra: a new local Ray on this machine's cores, or the running
cluster of ``--address auto|HOST:PORT``; the same results in the same order), recorded
through the simulator's public recorder (:class:`irw_gym.physics.simulator.History`, appended
after reset and every control step).
Metrics (IRW wheelsets front to back, couplings front to back, counts from the vehicle's
layout):

* per wheelset the keys of ``irw-sim --json`` (irw_gym/physics/summary.py):
  ``steady_attack_angle_rad``, ``max_abs_attack_angle_rad``, ``steady_lateral_displacement_m``,
  ``max_abs_lateral_displacement_m``, ``restoring_distance_m``, ``wear_number_mean_N``,
  ``wear_number_integral_J``, ``max_Y_over_Q``, ``max_Y_over_Q_2m`` (the largest 2 m sliding
  mean of a wheel's Y/Q, EN 14363's (Y/Q)_2m), ``flange_contact_share``; plus
  ``steady_abs_attack_angle_rad`` and ``steady_abs_lateral_displacement_m`` (means of the
  absolute values over the same samples), per wheel ``wear_number_mean_left_N`` / ``_right_N``
  and ``wear_number_integral_left_J`` / ``_right_J``, and ``max_track_shift_force_N``: max of
  the 2 m sliding mean of the wheelset's track-shift force Sum Y = Y_left - Y_right (EN 14363);
* per coupled bogie (``actuators``, ``coupled_bogie`` I, II, ...): RMS and peak actuator
  torque [N m], energy [J] = sum |tau x relative yaw rate| dt and ``rms_step_change_Nm``, the
  RMS of the torque's change from one control step to the next [N m] (a limit cycle of the
  actuator loop shows there: docs/control.md, section 8);
* ``totals``: ``wear_number_total_N`` (sum over the IRW wheelsets of ``wear_number_mean_N``,
  i.e. over the IRW wheels), ``wear_number_integral_total_J``, ``max_Y_over_Q``,
  ``max_Y_over_Q_2m``, ``max_track_shift_force_N``, ``flange_contact_share`` (mean over the IRW wheelsets),
  ``max_abs_attack_angle_rad``, ``steady_abs_attack_angle_rad`` (mean), ``restoring_distance_m``
  (mean over the IRW wheelsets; the travelled distance where one never restores),
  ``actuator_rms_torque_Nm``, ``actuator_peak_torque_Nm``, ``actuator_energy_J``,
  ``actuator_rms_step_change_Nm`` (over every coupling and step), ``derailed``, ``diverged``,
  ``derailment_distance_m`` (distance travelled when the run derailed or diverged, else null)
  and ``score``. A derailment is a result, not an error: the metrics cover the run up to it,
  with ``null`` for what it did not reach (e.g. the curve body's mean wear), and the score
  adds the derailment penalty.

Composite score (lower is better; weights in ``SCORE_WEIGHTS``)::

    score = 1.0 x wear_number_total_N / 1000 N
          + 1.0 x flange_contact_share
          + 0.5 x max_Y_over_Q / 0.8
          + 1.0 x restoring_distance_m / 100 m      (tangent scenarios only)
          + 0.5 x actuator_rms_torque_Nm / 15 kN m
          + 10  x derailed

Outputs in ``--out DIR``: ``results.json`` (strict JSON, ``null`` for missing numbers;
``{"results": [{"scenario", "controller", "wheelsets", "totals", ...}]}``), ``results.csv``
(one row per scenario, controller and IRW wheelset, totals repeated), ``table.md``
(GitHub markdown, written with tabulate, with the notes explaining ``≥`` and ``–``),
``plots/<scenario>.png`` (angle of attack and lateral displacement against distance per IRW
wheelset and the actuator torque per coupling, all controllers) and ``plots/summary.png``.
Each result also names its ``vehicle``; the tables add it to the scenario name when it is not
``three_car``. ``--json PATH`` writes the JSON
document (also) there. Without ``--force`` an ``--out`` holding any of these files (or an
existing ``--json`` file) is refused; ``--force`` replaces exactly those files (see
``OWNED``) and leaves anything else in the folder. All outputs are written into a hidden
staging folder beside ``--out`` and moved in once complete: an interrupted or failed run
(Ctrl-C: exit 130) leaves the earlier results intact.
"""

from __future__ import annotations

import argparse
import csv
import math
import os
import sys
import time
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from irw_gym.cli.common import CONFIG_DIR

SUITE_DIR = CONFIG_DIR / "eval"
DEFAULT_CONTROLLERS = "single_axle,two_axle,coupled_eq7,classical,learned_torque,learned_stiffness"
QUICK_SCENARIOS = ("paper_curve", "paper_tangent")
SCORE_WEIGHTS = {"wear": 1.0, "flange": 1.0, "y_over_q": 0.5, "restoring": 1.0, "actuator": 0.5, "derailed": 10.0}
SCORE_REFS = {"wear_N": 1000.0, "y_over_q": 0.8, "restoring_m": 100.0, "torque_Nm": 15e3}
# --set keys: irw-sim flag spelling -> Scenario field
SET_KEYS = {
    "track": "track", "radius-m": "radius_m", "hand": "hand", "speed-kmh": "speed_kmh", "cant-mm": "cant_mm",
    "tangent-m": "tangent_m", "transition-m": "transition_m", "curve-m": "curve_m",
    "initial-offset-m": "initial_offset_m", "irregularity": "irregularity", "seed": "seed",
    "tangent-after-m": "tangent_after_m", "middle-tangent-m": "middle_tangent_m", "friction": "friction",
}
ENTRY_LABEL_KEYS = ("name", "note", "scenario", "held_out", "vehicle")
BACKENDS = ("local", "ray")


class UsageError(ValueError):
    """A bad command-line value or suite file (exit code 2)."""


# ------------------------------------------------------------------------------ suites ----
def _scenario_file_entry(entry: str) -> tuple[Any, str | None]:
    """A scenario YAML file that names a ``vehicle`` becomes a mapping entry (the vehicle is not
    a Scenario field) and its stem the default name; any other string stays as it is (a named
    scenario or a plain scenario file, read by the env's resolve_scenario)."""
    import yaml

    p = Path(entry)
    if not entry.endswith((".yaml", ".yml")) or not p.is_file():
        return entry, None
    try:
        data = yaml.safe_load(p.read_text())
    except yaml.YAMLError:
        return entry, None  # resolve_scenario reports the file
    if isinstance(data, Mapping) and "vehicle" in data:
        return dict(data), p.stem
    return entry, None


def _scenario_from_entry(entry: Any, defaults: Mapping, where: str):
    """(Scenario, vehicle or None) of a suite entry; ``vehicle`` (an entry field, else one of the
    suite's ``defaults``) is a registered vehicle name or a vehicle YAML file."""
    from irw_gym.envs.scenarios import resolve_scenario
    from irw_gym.physics.scenario import Scenario, ScenarioError

    defaults = dict(defaults)
    vehicle = defaults.pop("vehicle", None)
    stem = None
    if isinstance(entry, str):
        entry, stem = _scenario_file_entry(entry)
    try:
        if isinstance(entry, str):
            base = resolve_scenario(entry)
            fields, label = {}, None
        elif isinstance(entry, Mapping):
            label = entry.get("name")
            vehicle = entry.get("vehicle", vehicle)
            fields = {k: v for k, v in entry.items() if k not in ENTRY_LABEL_KEYS}
            if "scenario" in entry:
                base = resolve_scenario(entry["scenario"])
            else:
                base = Scenario.from_dict({**defaults, **fields})
                fields = {}
        else:
            raise UsageError(f"{where}: a scenario entry must be a name, a path or a mapping, got {entry!r}")
        if isinstance(base, str):
            raise UsageError(f"{where}: 'random' is not an evaluation scenario")
        sc = base.replace(**fields) if fields else base
        if label or (stem and not sc.name):
            sc = sc.replace(name=str(label or stem))
    except ScenarioError as exc:
        raise UsageError(f"{where}: {exc}") from None
    return sc, _check_vehicle_spec(vehicle, f"{where}: vehicle")


def _check_vehicle_spec(vehicle: Any, where: str) -> str | None:
    """The vehicle spec (a registered name or a YAML path) if it resolves; UsageError otherwise."""
    from irw_gym.physics.vehicles import resolve_vehicle

    if vehicle is None:
        return None
    if not isinstance(vehicle, str):
        raise UsageError(f"{where} must be a registered vehicle name or a vehicle YAML file, got {vehicle!r}")
    try:
        resolve_vehicle(vehicle)
    except ValueError as exc:  # ParameterError too
        raise UsageError(f"{where}: {exc}") from None
    return vehicle


def load_suite(spec: str | Path) -> dict:
    """``{"name", "description", "scenarios": [Scenario, ...]}`` from a suite name or file."""
    import yaml

    from irw_gym.cli.common import packaged_file

    p, known = packaged_file(spec, SUITE_DIR)
    if p is None:
        raise UsageError(f"--suite {spec!r}: no such file and no suite of that name in {SUITE_DIR} (known: {known})")
    try:
        data = yaml.safe_load(p.read_text())
    except yaml.YAMLError as exc:
        raise UsageError(f"{p}: not valid YAML ({exc})") from None
    if not isinstance(data, Mapping) or not isinstance(data.get("scenarios"), list) or not data["scenarios"]:
        raise UsageError(f"{p}: a suite is a mapping with a non-empty list 'scenarios'")
    bad = sorted(set(data) - {"name", "description", "defaults", "scenarios"})
    if bad:
        raise UsageError(f"{p}: unknown top-level key(s) {bad}; allowed: name, description, defaults, scenarios")
    defaults = data.get("defaults") or {}
    if not isinstance(defaults, Mapping):
        raise UsageError(f"{p}: defaults must be a mapping of Scenario fields (and vehicle)")
    entries = [_scenario_from_entry(e, defaults, f"{p} scenario {i + 1}") for i, e in enumerate(data["scenarios"])]
    names = [sc.name for sc, _ in entries]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise UsageError(f"{p}: duplicate scenario names {dup}")
    return {"name": data.get("name", p.stem), "description": data.get("description", ""),
            "scenarios": [sc for sc, _ in entries], "vehicles": {sc.name: v for sc, v in entries if v is not None},
            "path": str(p)}


def parse_sets(items: list[str]) -> dict[str, Any]:
    import yaml

    out = {}
    for it in items or []:
        if "=" not in it:
            raise UsageError(f"--set {it!r}: expected key=value (keys: {sorted(SET_KEYS)})")
        k, v = it.split("=", 1)
        k = k.strip().lstrip("-")
        if k not in SET_KEYS:
            raise UsageError(f"--set: unknown key {k!r}; allowed: {sorted(SET_KEYS)}")
        try:
            val = yaml.safe_load(v)
        except yaml.YAMLError:
            val = v
        if k in ("track", "hand", "irregularity"):
            val = str(v)
        out[SET_KEYS[k]] = val
    return out


def apply_sets(scenarios, sets: Mapping[str, Any]):
    from irw_gym.physics.scenario import ScenarioError

    if not sets:
        return scenarios
    flag = {v: k for k, v in SET_KEYS.items()}
    out = []
    for sc in scenarios:
        try:
            out.append(sc.replace(**sets))
        except ScenarioError as exc:
            msg = str(exc)
            for field, fl in flag.items():
                msg = msg.replace(f"{field} =", f"{fl} =")
            raise UsageError(f"--set: {msg}") from None
    return out


# ------------------------------------------------------------------------------ running ---
def _f(x):
    return None if x is None or (isinstance(x, float) and not math.isfinite(x)) else float(x)


def _present(values) -> list[float]:
    return [float(v) for v in values if v is not None and math.isfinite(float(v))]


def _sum(values) -> float | None:
    """Sum of the available values; None when none is available (a run that ended too early)."""
    v = _present(values)
    return float(sum(v)) if v else None


def _max(values) -> float | None:
    v = _present(values)
    return float(max(v)) if v else None


def _mean(values) -> float | None:
    v = _present(values)
    return float(np.mean(v)) if v else None


def compute_metrics(h: dict, track, scenario, names, irw_flags, dt: float, derailed: bool,
                    diverged: bool = False) -> dict:
    """Per-wheelset, per-actuator and total metrics of one recorded run (module docstring);
    ``h``: :meth:`Simulator.History.arrays` of the run.

    A derailment (or divergence) is a result: the metrics of what was recorded up to it, null
    where the run ended before a quantity was defined (e.g. the curve body's mean wear of a
    run that derailed in the transition), ``derailed: true``, ``derailment_distance_m`` and the
    score's derailment penalty."""
    from irw_gym.physics import metrics
    from irw_gym.physics.summary import steady_mask, wheelset_summary

    irw = np.flatnonzero(irw_flags)
    n = h["t"].shape[0]
    wheelsets = []
    for k in irw if n else []:
        ws = wheelset_summary(h, int(k), track, names[k], True)
        s = h["s"][:, k]
        dist = s - s[0]
        mask = steady_mask(s, track)
        circ = bool(track.circular_ranges())
        alpha, lat = h["alpha"][:, k], h["lateral"][:, k]
        wear_lr = h["wear"][:, k, :]
        ws["steady_abs_attack_angle_rad"] = float(np.mean(np.abs(alpha[mask]))) if mask.any() else None
        ws["steady_abs_lateral_displacement_m"] = float(np.mean(np.abs(lat[mask]))) if mask.any() else None
        sel = wear_lr[mask] if circ else wear_lr
        for j, side in enumerate(("left", "right")):
            ws[f"wear_number_mean_{side}_N"] = float(np.mean(sel[:, j])) if sel.size else None
            ws[f"wear_number_integral_{side}_J"] = float(np.trapezoid(wear_lr[:, j], dist)) if dist.size > 1 else 0.0
        sum_y = h["Y"][:, k, 0] - h["Y"][:, k, 1]
        ws["max_track_shift_force_N"] = float(np.max(np.abs(metrics.sliding_mean(dist, sum_y, 2.0)))) if dist.size else None
        wheelsets.append({key: (_f(v) if isinstance(v, float) else v) for key, v in ws.items()})
    tau, rate = h["actuator_torque"], h["coupling_yaw_rate"]  # (samples, couplings)
    actuators = []
    for c in range(tau.shape[1]):
        actuators.append({
            "coupled_bogie": roman_label(c),
            "rms_torque_Nm": metrics.actuator_rms(tau[:, c]) if tau.size else 0.0,
            "peak_torque_Nm": float(np.max(np.abs(tau[:, c]))) if tau.size else 0.0,
            "energy_J": metrics.actuator_energy(tau[:, c], rate[:, c], dt) if tau.size else 0.0,
            "rms_step_change_Nm": metrics.actuator_rms(np.diff(tau[:, c])) if tau.shape[0] > 1 else 0.0,  # [N m]
        })
    dists = [float(h["s"][-1, k] - h["s"][0, k]) for k in irw] if n else [0.0] * len(irw)
    rds = [w["restoring_distance_m"] for w in wheelsets]
    rd_eff = [d if r is None else r for r, d in zip(rds, dists)]
    totals = {
        "wear_number_total_N": _sum(w["wear_number_mean_N"] for w in wheelsets),
        "wear_number_integral_total_J": _sum(w["wear_number_integral_J"] for w in wheelsets),
        "max_Y_over_Q": _max(w["max_Y_over_Q"] for w in wheelsets),
        "max_Y_over_Q_2m": _max(w["max_Y_over_Q_2m"] for w in wheelsets),
        "max_track_shift_force_N": _max(w["max_track_shift_force_N"] for w in wheelsets),
        "flange_contact_share": _mean(w["flange_contact_share"] for w in wheelsets),
        "max_abs_attack_angle_rad": _max(w["max_abs_attack_angle_rad"] for w in wheelsets),
        "steady_abs_attack_angle_rad": _mean(w["steady_abs_attack_angle_rad"] for w in wheelsets),
        "max_abs_lateral_displacement_m": _max(w["max_abs_lateral_displacement_m"] for w in wheelsets),
        "restoring_distance_m": _mean(rd_eff),
        "restored_all": bool(wheelsets) and all(r is not None for r in rds),
        "actuator_rms_torque_Nm": float(np.sqrt(np.mean(tau**2))) if tau.size else 0.0,
        "actuator_peak_torque_Nm": float(np.max(np.abs(tau))) if tau.size else 0.0,
        "actuator_energy_J": float(sum(a["energy_J"] for a in actuators)),
        "actuator_rms_step_change_Nm": metrics.actuator_rms(np.diff(tau, axis=0)) if tau.size and tau.shape[0] > 1 else 0.0,
        "derailed": bool(derailed),
        "diverged": bool(diverged),
        "derailment_distance_m": (max(dists) if dists else 0.0) if derailed else None,
    }
    totals["score"] = composite_score(totals, scenario.track == "tangent")
    return {"wheelsets": wheelsets, "actuators": actuators, "totals": totals}


def composite_score(t: Mapping, tangent: bool) -> float:
    """The composite score (module docstring); a term whose metric is null (the run ended before it
    was defined) counts 0, the derailment penalty counts in full."""
    w, r = SCORE_WEIGHTS, SCORE_REFS

    def v(key):
        x = t.get(key)
        return 0.0 if x is None else float(x)

    score = (w["wear"] * v("wear_number_total_N") / r["wear_N"] + w["flange"] * v("flange_contact_share")
             + w["y_over_q"] * v("max_Y_over_Q") / r["y_over_q"]
             + w["actuator"] * v("actuator_rms_torque_Nm") / r["torque_Nm"] + w["derailed"] * float(t["derailed"]))
    if tangent:
        score += w["restoring"] * v("restoring_distance_m") / r["restoring_m"]
    return float(score)


def evaluate_one(scenario, controller, seed: int = 0, record: bool = True, env_overrides: Mapping | None = None,
                 label: str | None = None, vehicle: str | None = None) -> dict:
    """Run one deterministic episode of ``controller`` (name, path or Controller) on ``scenario``
    with ``vehicle`` (a registered name or a vehicle YAML file; None: the env's default),
    recorded through the simulator's public recorder (:class:`Simulator.History`) after reset
    and every control step."""
    import gymnasium as gym

    import irw_gym  # noqa: F401
    from agents.controllers import run_episode
    from agents.registry import make_controller
    from irw_gym.envs.scenarios import resolve_scenario
    from irw_gym.physics.simulator import History

    ctrl = make_controller(controller)
    sc = resolve_scenario(scenario)
    # an evaluation episode runs to the end of the scenario's track, however slow the train
    # (a 5 km/h corner of the envelope takes 152 s, its slowest S-curve 182 s): no time limit
    # unless overridden, neither the env's own nor the registered TimeLimit of gymnasium.make
    # (6000 steps, 120 s at 50 Hz; -1 leaves the wrapper out, so an overridden
    # max_episode_time_s is the env's to end, with its own termination reason)
    kwargs = {**ctrl.env_kwargs, "max_episode_time_s": None, **dict(env_overrides or {})}
    if vehicle is not None:
        kwargs["vehicle"] = vehicle
    env = gym.make("irw_gym/CoupledBogie-v0", scenario=sc, max_episode_steps=-1, **kwargs)
    u = env.unwrapped
    ctrl.check_vehicle(u.vehicle)
    recorders: list[History] = []

    def record(env_, info) -> None:  # after reset (a new simulator) and after every step
        if not recorders:
            recorders.append(History(u.sim))
        recorders[0].append(u.sim)  # records nothing once the simulation has diverged

    t0 = time.perf_counter()
    ep = run_episode(ctrl, env, seed=seed, callback=record)
    wall = time.perf_counter() - t0
    sim, L = u.sim, u.layout
    h = recorders[0].arrays()
    # terminated = derailed or diverged (irw_gym.envs.termination)
    res = compute_metrics(h, sim.track, sc, sim.wheelset_names, sim.wheelset_irw, u.dt, ep["terminated"], sim.diverged)
    out = {"scenario": sc.name, "controller": label or ctrl.name, "vehicle": u.vehicle,
           "scenario_fields": u.episode.scenario.to_dict(), "controller_info": ctrl.describe(),
           **res, "steps": ep["steps"], "termination_reason": ep["reason"], "wall_time_s": round(wall, 2),
           "env_kwargs": kwargs}
    if record:
        irw = list(L.irw_wheelsets)
        d = h["s"][:, irw] - h["s"][:1, irw]
        out["_history"] = {"distance": d.tolist(), "alpha": h["alpha"][:, irw].tolist(),
                           "lateral": h["lateral"][:, irw].tolist(),
                           "actuator_torque": h["actuator_torque"].tolist(),
                           "names": [sim.wheelset_names[k] for k in irw],
                           "couplings": [{"label": roman_label(i), "front": f, "rear": r}
                                         for i, (f, r) in enumerate(L.coupling_irw_pairs)]}
    env.close()
    return out


def roman_label(i: int) -> str:
    """Label of coupling ``i`` (0-based, front to back): I, II, ... (the env's coupled bogies)."""
    from irw_gym.physics.vehicles.articulated import roman

    return roman(i + 1)


def _job(args):
    sc, vehicle, ctrl, seed, label = args
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    try:
        return evaluate_one(sc, ctrl, seed=seed, label=label, vehicle=vehicle)
    except Exception as exc:  # noqa: BLE001 - reported in the table, the run goes on
        return _error_row(args, exc)


def _error_row(job, exc: BaseException) -> dict:
    """The result row of a run that failed with ``exc`` (shown in the table, the others go on)."""
    sc, _, ctrl, _, label = job
    return {"scenario": sc.name, "controller": label or str(ctrl), "error": f"{type(exc).__name__}: {exc}"}


def _ray_job(job, cwd: str):
    """:func:`_job` as a Ray task, in the driver's working directory when the node has that folder
    (relative policy and vehicle paths then name the same files as in the driver)."""
    if cwd != os.getcwd() and os.path.isdir(cwd):
        os.chdir(cwd)
    return _job(job)


def _run_on_ray(jobs: list, order: list[int], done) -> None:
    """Every job as a Ray task (one CPU each), submitted in ``order``; ``done(i, result)`` as each
    completes. A task Ray could not run (its worker died, a node was lost) gives the same error row
    as a run that failed; the tasks still pending when this is interrupted are cancelled."""
    import ray

    task = ray.remote(num_cpus=1)(_ray_job)
    cwd = os.getcwd()
    refs = {task.remote(jobs[i], cwd): i for i in order}
    pending = list(refs)
    try:
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            for ref in ready:
                try:
                    res = ray.get(ref)
                except ray.exceptions.RayError as exc:  # the same row, with the first line of Ray's message
                    res = {**_error_row(jobs[refs[ref]], exc),
                           "error": f"{type(exc).__name__}: {(str(exc).strip().splitlines() or [''])[0]}"}
                done(refs[ref], res)
    finally:
        for ref in pending:
            ray.cancel(ref, force=True)


def vehicle_of(scenario, vehicles: Mapping[str, str] | str | None) -> str | None:
    """The vehicle of ``scenario`` in a run: ``vehicles`` itself if a single one, else its entry."""
    if vehicles is None or isinstance(vehicles, str):
        return vehicles
    return vehicles.get(scenario.name)


def unique_labels(names: list[str]) -> list[str]:
    """Display names made unique (``name``, ``name_2``, ...)."""
    out, seen = [], {}
    for n in names:
        seen[n] = seen.get(n, 0) + 1
        out.append(n if seen[n] == 1 else f"{n}_{seen[n]}")
    return out


def run_suite(scenarios, controllers: list[str], workers: int = 2, seed: int = 0, progress: bool = True,
              labels: list[str] | None = None, vehicles: Mapping[str, str] | str | None = None,
              backend: str = "local") -> list[dict]:
    """Every scenario x every controller, one episode each. ``vehicles``: one vehicle for all
    scenarios, or a mapping scenario name -> vehicle (missing names: the default vehicle).
    ``backend``: ``local`` (a pool of ``workers`` processes; 1: in this process) or ``ray`` (one Ray
    task per run on the connected Ray, :func:`agents.raycluster.session`; ``workers`` unused);
    the results are the same, in the same order."""
    labels = labels or [None] * len(controllers)
    jobs = [(sc, vehicle_of(sc, vehicles), c, seed, lab) for sc in scenarios for c, lab in zip(controllers, labels)]
    # longest first (slow scenarios: low speed, long track) for a better packing on the pool
    order = sorted(range(len(jobs)), key=lambda i: -jobs[i][0].build_track().total_length_m / jobs[i][0].speed_kmh)
    results: list[Any] = [None] * len(jobs)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(jobs), desc="irw-eval", unit="run", file=sys.stderr)
    if backend == "ray":
        def done(i, res):
            results[i] = res
            if bar:
                bar.update(1)

        _run_on_ray(jobs, order, done)
    elif workers <= 1:
        for i in order:
            results[i] = _job(jobs[i])
            if bar:
                bar.update(1)
    else:
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor, as_completed

        with ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn")) as ex:
            futs = {ex.submit(_job, jobs[i]): i for i in order}
            for f in as_completed(futs):
                results[futs[f]] = f.result()
                if bar:
                    bar.update(1)
    if bar:
        bar.close()
    return results


# ------------------------------------------------------------------------------ output ----
#: The files irw-eval writes in --out (relative paths): what --force replaces (nothing else there).
OWNED = ("results.json", "results.csv", "table.md", "plots/*.png")
MISSING = "–"  # shown for a metric that is not defined for the run (n/a) or that it did not reach

TABLE_COLS = (
    ("wear [N]", lambda t: t["wear_number_total_N"], "{:.0f}"),
    ("wear int [kJ]", lambda t: t["wear_number_integral_total_J"] / 1e3, "{:.1f}"),
    ("max abs α [mrad]", lambda t: t["max_abs_attack_angle_rad"] * 1e3, "{:.1f}"),
    ("steady abs α [mrad]", lambda t: t["steady_abs_attack_angle_rad"] * 1e3, "{:.2f}"),
    ("max abs y [mm]", lambda t: t["max_abs_lateral_displacement_m"] * 1e3, "{:.2f}"),
    ("restore [m]", lambda t: t["restoring_distance_m"], "{:.1f}"),
    ("flange", lambda t: t["flange_contact_share"], "{:.2f}"),
    ("max Y/Q", lambda t: t["max_Y_over_Q"], "{:.2f}"),
    ("max (Y/Q)2m", lambda t: t["max_Y_over_Q_2m"], "{:.2f}"),
    ("max ΣY [kN]", lambda t: t["max_track_shift_force_N"] / 1e3, "{:.1f}"),
    ("τ rms [kN m]", lambda t: t["actuator_rms_torque_Nm"] / 1e3, "{:.2f}"),
    ("τ peak [kN m]", lambda t: t["actuator_peak_torque_Nm"] / 1e3, "{:.2f}"),
    ("E [J]", lambda t: t["actuator_energy_J"], "{:.0f}"),
    ("score", lambda t: t["score"], "{:.3f}"),
)
TABLE_NOTES = (
    "restore: mean over the IRW wheelsets of the distance until abs(y) < 1 mm for good, tangent scenarios only "
    f"({MISSING} on curves, where it means nothing); ≥: a wheelset never restored, the distance it travelled "
    "counts, so the mean is a lower bound. derailed: the run derailed (or diverged) after the distance given; "
    f"its metrics cover the run up to there ({MISSING}: not reached) and the score adds "
    f"{SCORE_WEIGHTS['derailed']:g}."
)


def _is_tangent(r: Mapping) -> bool:
    return r.get("scenario_fields", {}).get("track") == "tangent"


def _cell(fn, fmt: str, t: Mapping) -> str:
    try:
        x = fn(t)
    except TypeError:  # a None inside the formula: the metric is missing
        return MISSING
    return MISSING if x is None or not math.isfinite(x) else fmt.format(x)


def _md(rows, headers) -> str:
    from tabulate import tabulate

    return tabulate(rows, headers=headers, tablefmt="github", disable_numparse=True)


def markdown_table(results: list[dict]) -> str:
    """Per scenario and controller: the totals of TABLE_COLS (a GitHub markdown table)."""
    rows = []
    for r in results:
        if "error" in r:
            rows.append([r["scenario"], r["controller"], f"ERROR: {r['error']}"] + [""] * (len(TABLE_COLS) - 1))
            continue
        t = r["totals"]
        cells = [_cell(fn, fmt, t) for _, fn, fmt in TABLE_COLS]
        rest = [i for i, c in enumerate(TABLE_COLS) if c[0].startswith("restore")][0]
        if not _is_tangent(r):
            cells[rest] = MISSING
        elif not t["restored_all"] and cells[rest] != MISSING:
            cells[rest] = "≥ " + cells[rest]
        if t["derailed"]:
            d = t.get("derailment_distance_m")
            cells[-1] += f" (derailed{'' if d is None else f' at {d:.0f} m'})"
        rows.append([scenario_label(r), r["controller"]] + cells)
    return _md(rows, ["scenario", "controller"] + [c[0] for c in TABLE_COLS])


def scenario_label(r: Mapping) -> str:
    """A result's scenario name, with its vehicle when that is not the default one."""
    from irw_gym.physics.vehicles import DEFAULT_VEHICLE

    v = r.get("vehicle", DEFAULT_VEHICLE)
    return r["scenario"] if v == DEFAULT_VEHICLE else f"{r['scenario']} ({v})"


def summary_table(results: list[dict], controllers: list[str], reference: str = "coupled_eq7") -> str:
    """Per controller: sums over curves / means over tangents and ratios to the reference controller."""
    by = {}
    for r in results:
        if "error" not in r:
            by.setdefault(r["controller"], {})[r["scenario"]] = r
    ref = by.get(reference, {})

    def fmt(x, spec):
        return MISSING if x is None or not math.isfinite(x) else spec.format(x)

    def ratio(a, b):
        return None if a is None or not b else a / b

    rows = []
    for c in controllers:
        rs = by.get(c, {})
        if not rs:
            continue
        curves = [n for n, r in rs.items() if not _is_tangent(r)]
        tans = [n for n, r in rs.items() if _is_tangent(r)]
        wear = _sum(rs[n]["totals"]["wear_number_total_N"] for n in curves) if curves else None
        wref = _sum(ref[n]["totals"]["wear_number_total_N"] for n in curves if n in ref) if curves else None
        rd = _mean(rs[n]["totals"]["restoring_distance_m"] for n in tans) if tans else None
        rref = _mean(ref[n]["totals"]["restoring_distance_m"] for n in tans if n in ref) if tans else None
        same = set(rs) <= set(ref)  # ratios only over the same scenarios
        rows.append([c, fmt(wear, "{:.0f}"), fmt(ratio(wear, wref) if same else None, "{:.2f}"), fmt(rd, "{:.1f}"),
                     fmt(ratio(rd, rref) if same else None, "{:.2f}"),
                     fmt(_mean(r["totals"]["flange_contact_share"] for r in rs.values()), "{:.3f}"),
                     fmt(_max(r["totals"]["max_Y_over_Q"] for r in rs.values()), "{:.2f}"),
                     fmt(_max(r["totals"]["max_Y_over_Q_2m"] for r in rs.values()), "{:.2f}"),
                     str(sum(bool(r["totals"]["derailed"]) for r in rs.values())),
                     fmt(_mean(r["totals"]["score"] for r in rs.values()), "{:.3f}")])
    return _md(rows, ["controller", "wear total, curves [N]", f"vs {reference}", "mean restoring, tangents [m]",
                      f"vs {reference}", "flange share", "max Y/Q", "max (Y/Q)2m", "derailed", "mean score"])


#: The per-scenario rule of the "Learned steering" issue, against the reference controller r:
#: wear <= 1.05 r + 20 N (curves), flange share <= r + 0.02, max Y/Q <= 1.02 r + 0.01, no
#: derailment, restoring distance <= 1.05 r (tangents). Max Y/Q is EN 14363's assessment
#: quantity, the largest 2 m sliding mean (Y/Q)_2m: the largest sample of the instantaneous
#: Y/Q is set by which impact on irregular track happens to be the hardest, and moves by more
#: than the rule's margin when eq. (7)'s own spring changes by 1 % (scripts/yq_scatter.py).
def wear_allowance_N(reference_N):
    """The most total IRW wear [N] a controller may leave on a curve and still keep the wear rule
    against the reference's ``reference_N`` [N]: 5 % + 20 N over it (scalars or arrays)."""
    return 1.05 * reference_N + 20.0


TARGET_RULES = {  # rule name: (total key, holds(controller value, reference value))
    "wear": ("wear_number_total_N", lambda c, r: c <= wear_allowance_N(r)),
    "flange": ("flange_contact_share", lambda c, r: c <= r + 0.02),
    "Y/Q": ("max_Y_over_Q_2m", lambda c, r: c <= 1.02 * r + 0.01),
    "derailment": ("derailed", lambda c, r: not c),
    "restoring": ("restoring_distance_m", lambda c, r: c <= 1.05 * r),
}
TARGET_NOTE = ("a loss: wear > 1.05 x eq. 7 + 20 N on a curve, flange share > eq. 7 + 0.02, max (Y/Q)2m > 1.02 x "
               "eq. 7 + 0.01, a derailment, restoring distance > 1.05 x eq. 7 on a tangent")


def broken_rules(totals: Mapping, ref_totals: Mapping, tangent: bool) -> list[str]:
    """The rules of :data:`TARGET_RULES` (in its order) that a run's ``totals`` break against the
    reference run's ``ref_totals`` on one scenario (a rule is skipped where either value is
    missing; ``restoring`` on tangent track, ``wear`` on curves)."""
    out = []
    for k, (key, holds) in TARGET_RULES.items():
        if (k == "wear" and tangent) or (k == "restoring" and not tangent):
            continue
        if totals.get(key) is None or ref_totals.get(key) is None:
            continue
        if not holds(totals[key], ref_totals[key]):
            out.append(k)
    return out


def target_losses(results: list[dict], reference: str = "coupled_eq7") -> dict[str, dict[str, list[str]]]:
    """Per controller and rule of :data:`TARGET_RULES`: the scenarios where the controller
    breaks the rule against ``reference`` (a rule is skipped where either value is missing;
    ``restoring`` on tangent track, ``wear`` on curves)."""
    by: dict[str, dict[str, Mapping]] = {}
    for r in results:
        if "error" not in r:
            by.setdefault(r["controller"], {})[scenario_label(r)] = r
    ref = by.get(reference, {})
    out: dict[str, dict[str, list[str]]] = {}
    for c, rs in by.items():
        if c == reference:
            continue
        losses = {k: [] for k in TARGET_RULES}
        for name, r in rs.items():
            if name not in ref:
                continue
            for k in broken_rules(r["totals"], ref[name]["totals"], _is_tangent(r)):
                losses[k].append(name)
        out[c] = losses
    return out


def lost_scenarios(losses: Mapping[str, list[str]]) -> list[str]:
    """The scenarios (sorted) that break any rule, from one controller's entry of :func:`target_losses`."""
    return sorted(set().union(*losses.values()))


def target_table(results: list[dict], controllers: list[str], reference: str = "coupled_eq7") -> str:
    """Markdown: per controller, the count of scenarios breaking each rule of :data:`TARGET_RULES`."""
    losses = target_losses(results, reference)
    rows = []
    for c in controllers:
        if c not in losses:
            continue
        lc = losses[c]
        anyl = lost_scenarios(lc)
        rows.append([c] + [str(len(lc[k])) for k in TARGET_RULES] + [str(len(anyl)), ", ".join(anyl[:6])
                                                                       + (" ..." if len(anyl) > 6 else "")])
    heads = ["controller"] + [f"{k} losses" for k in TARGET_RULES] + ["scenarios with a loss", "first of them"]
    return _md(rows, heads)


CSV_TOTAL_KEYS = ("wear_number_total_N", "wear_number_integral_total_J", "max_Y_over_Q", "max_Y_over_Q_2m",
                  "max_track_shift_force_N",
                  "flange_contact_share", "restoring_distance_m", "actuator_rms_torque_Nm", "actuator_peak_torque_Nm",
                  "actuator_energy_J", "actuator_rms_step_change_Nm", "derailed", "derailment_distance_m", "score")


def write_csv(path: Path, results: list[dict]) -> None:
    """One row per scenario, controller and IRW wheelset (totals repeated); empty cells for missing values."""
    ws_keys = None
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        for r in results:
            if "error" in r:
                continue
            for ws in r["wheelsets"]:
                if ws_keys is None:
                    ws_keys = [k for k in ws if k != "irw"]
                    w.writerow(["scenario", "controller"] + [f"wheelset_{k}" for k in ws_keys]
                               + [f"total_{k}" for k in CSV_TOTAL_KEYS])
                w.writerow([r["scenario"], r["controller"]] + [ws.get(k) for k in ws_keys]
                           + [r["totals"].get(k) for k in CSV_TOTAL_KEYS])


def scenario_figure(sname: str, rs: list[dict], colors: Mapping):
    """The figure of one scenario: angle of attack and lateral displacement of every IRW
    wheelset (columns, front to back) and, below each coupling's two wheelsets, its actuator
    torque; all controllers of ``rs`` (results with ``_history``) as lines. Counts from the
    recorded layout (``_history``: ``names``, ``couplings``)."""
    import matplotlib.pyplot as plt

    h0 = rs[0]["_history"]
    nws, couplings = len(h0["names"]), h0["couplings"]
    fig = plt.figure(figsize=(3.6 * nws, 8.4))
    grid = fig.add_gridspec(3, nws)
    top = [fig.add_subplot(grid[0, 0])]
    top += [fig.add_subplot(grid[0, k], sharex=top[0]) for k in range(1, nws)]
    mid = [fig.add_subplot(grid[1, k], sharex=top[0]) for k in range(nws)]
    bottom = [fig.add_subplot(grid[2, min(c["front"], c["rear"]):max(c["front"], c["rear"]) + 1], sharex=top[0])
              for c in couplings]
    for r in rs:
        h = r["_history"]
        d, a, y = np.asarray(h["distance"]), np.asarray(h["alpha"]), np.asarray(h["lateral"])
        tau = np.asarray(h["actuator_torque"])
        if d.size == 0:
            continue
        c = colors.get(r["controller"], "k")
        for k in range(nws):
            top[k].plot(d[:, k], a[:, k] * 1e3, color=c, lw=1.0, label=r["controller"])
            mid[k].plot(d[:, k], y[:, k] * 1e3, color=c, lw=1.0, label=r["controller"])
        for i, cp in enumerate(couplings):
            bottom[i].plot(d[:, cp["front"]], tau[:, i] / 1e3, color=c, lw=1.0, label=r["controller"])
    for k in range(nws):
        top[k].set_title(f"IRW wheelset {k + 1} ({h0['names'][k]})", fontsize=9)
        mid[k].set_xlabel("distance travelled [m]")
    for i, cp in enumerate(couplings):
        bottom[i].set_title(f"coupling {cp['label']} (IRW wheelsets {cp['front'] + 1} + {cp['rear'] + 1})", fontsize=9)
        bottom[i].set_xlabel("distance travelled by its front wheelset [m]")
    for ax in top + mid + bottom:
        ax.grid(alpha=0.3)
    top[0].set_ylabel("angle of attack [mrad]")
    mid[0].set_ylabel("lateral displacement [mm]")
    if bottom:
        bottom[0].set_ylabel("actuator torque [kN m]")
    top[-1].legend(fontsize=7, loc="best")
    vehicle = rs[0].get("vehicle")
    fig.suptitle(f"{sname}{f' ({vehicle})' if vehicle else ''}: {nws} IRW wheelsets front to back, "
                 f"{len(couplings)} couplings", fontsize=10)
    fig.tight_layout()
    return fig


MAX_BAR_SCENARIOS = 16  # a larger suite gets the ratio map instead of the bar chart


def _ratio_map(path: Path, ok: list[dict], scen: list[str], controllers: list[str], tangent: Mapping) -> Path:
    """The summary of a large suite: per scenario and controller the IRW wear (curves) or the
    restoring distance (tangents) as a ratio to the reference (coupled_eq7, else the first
    controller), on a log colour scale; right, the totals of summary_table as ratios."""
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm

    ref = "coupled_eq7" if "coupled_eq7" in controllers else controllers[0]
    val = {(r["scenario"], r["controller"]): r["totals"] for r in ok}

    def metric(s, c):
        t, tr = val.get((s, c)), val.get((s, ref))
        key = "restoring_distance_m" if tangent.get(s) else "wear_number_total_N"
        if t is None or tr is None or t.get(key) is None or not tr.get(key):
            return np.nan
        return max(t[key], 1e-9) / tr[key]

    order = sorted(scen, key=lambda s: (bool(tangent.get(s)), s))
    m = np.array([[metric(s, c) for s in order] for c in controllers])
    fig, (ax, axb) = plt.subplots(1, 2, figsize=(min(4 + 0.22 * len(order), 30), 1.2 + 0.38 * len(controllers)),
                                  gridspec_kw={"width_ratios": [max(len(order) / 6, 3), 1]})
    im = ax.imshow(np.clip(m, 0.25, 4.0), aspect="auto", cmap="RdBu_r", norm=LogNorm(0.25, 4.0))
    ax.set_yticks(range(len(controllers)))
    ax.set_yticklabels(controllers, fontsize=7)
    ax.set_xticks(range(len(order)))
    ax.set_xticklabels(order, rotation=90, fontsize=6)
    nc = sum(not tangent.get(s) for s in order)
    ax.axvline(nc - 0.5, color="k", lw=1.0)
    ax.set_title(f"vs {ref}: IRW wear on curves (left of the line), restoring distance on tangents (right)",
                 fontsize=8)
    cb = fig.colorbar(im, ax=ax, fraction=0.02, pad=0.01)
    cb.ax.minorticks_off()
    cb.set_ticks([0.25, 0.5, 1, 2, 4])
    cb.set_ticklabels(["≤ 0.25", "0.5", "1", "2", "≥ 4"], fontsize=7)
    curves = [s for s in order if not tangent.get(s)]
    tot = {c: sum(val[(s, c)]["wear_number_total_N"] or 0.0 for s in curves if (s, c) in val) for c in controllers}
    ratio = [tot[c] / tot[ref] if tot[ref] else np.nan for c in controllers]
    axb.barh(range(len(controllers)), ratio, color="0.5")
    axb.axvline(1.0, color="k", lw=0.8)
    axb.set_yticks(range(len(controllers)))
    axb.set_yticklabels([])
    axb.set_ylim(len(controllers) - 0.5, -0.5)
    axb.set_xlabel("total curve wear / reference", fontsize=8)
    axb.grid(axis="x", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def plot_results(out: Path, results: list[dict], controllers: list[str]) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    files = []
    scen = []
    for r in results:
        if r["scenario"] not in scen:
            scen.append(r["scenario"])
    cmap = plt.cm.tab10 if len(controllers) <= 10 else plt.cm.tab20  # one colour per controller up to 20
    colors = {c: cmap(i % cmap.N) for i, c in enumerate(controllers)}
    for sname in scen:
        rs = [r for r in results if r["scenario"] == sname and "error" not in r and r.get("_history")]
        if not rs or not rs[0]["_history"]["names"]:
            continue
        fig = scenario_figure(sname, rs, colors)
        f = out / f"{sname}.png"
        fig.savefig(f, dpi=90)
        plt.close(fig)
        files.append(f)
    # summary bar chart (restoring distance: tangent scenarios only; it means nothing on curves)
    ok = [r for r in results if "error" not in r]
    if ok:
        tangent = {r["scenario"]: _is_tangent(r) for r in ok}
        metrics_ = (("wear_number_total_N", "wear number, IRW total [N]", None),
                    ("flange_contact_share", "flange-contact share", None),
                    ("restoring_distance_m", "restoring distance,\ntangents only [m]", "tangent"),
                    ("score", "composite score", None))
        if len(scen) > MAX_BAR_SCENARIOS:
            files.append(_ratio_map(out / "summary.png", ok, scen, controllers, tangent))
            return files
        fig, axes = plt.subplots(len(metrics_), 1, figsize=(max(8, 0.9 * len(scen) * len(controllers) / 3), 11), squeeze=False)
        width = 0.8 / max(len(controllers), 1)
        x = np.arange(len(scen))
        for m, (key, label, only) in enumerate(metrics_):
            ax = axes[m, 0]
            for i, c in enumerate(controllers):
                vals = []
                for s in scen:
                    rr = [r for r in ok if r["scenario"] == s and r["controller"] == c]
                    v = rr[0]["totals"][key] if rr else None
                    vals.append(np.nan if v is None or (only == "tangent" and not tangent.get(s)) else v)
                ax.bar(x + (i - (len(controllers) - 1) / 2) * width, vals, width, color=colors.get(c), label=c)
            ax.set_ylabel(label, fontsize=8)
            ax.set_xlim(-0.5, len(scen) - 0.5)  # the same groups in every panel (NaN bars do not autoscale)
            ax.set_xticks(x)
            ax.set_xticklabels(scen if m == len(metrics_) - 1 else [], rotation=30, ha="right", fontsize=7)
            ax.grid(axis="y", alpha=0.3)
        axes[0, 0].legend(fontsize=7, ncol=min(len(controllers), 6))
        fig.tight_layout()
        f = out / "summary.png"
        fig.savefig(f, dpi=90)
        plt.close(fig)
        files.append(f)
    return files


# ------------------------------------------------------------------------------ CLI -------
def build_parser() -> argparse.ArgumentParser:
    from agents.registry import controller_names
    from irw_gym.cli.common import ArgumentParser, ranged_int
    from irw_gym.physics.vehicles import vehicle_names

    p = ArgumentParser(prog="irw-eval", description=__doc__.split("\n\n")[0],
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    g = p.add_mutually_exclusive_group()
    g.add_argument("--suite", default=None, help="suite name (irw_gym/configs/eval/) or a suite YAML file (default: default)")
    g.add_argument("--scenario", default=None, help="one scenario: a named env scenario or a scenario YAML file")
    g.add_argument("--quick", action="store_true", help="the paper's two cases only (paper_curve, paper_tangent)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario field of every scenario, irw-sim flag names (e.g. radius-m=350)")
    p.add_argument("--controllers", default=DEFAULT_CONTROLLERS,
                   help="comma-separated names of the controller registry (agents/registry.py: "
                        + ", ".join(controller_names()) + "), k_psi=<N m/rad>, or paths to policy zips")
    p.add_argument("--vehicle", default=None, metavar="NAME|FILE.yaml",
                   help="the vehicle of every scenario: a registered name (irw_gym.physics.vehicles: "
                        + ", ".join(vehicle_names()) + ") or a vehicle parameter YAML file (default: each suite "
                        "entry's 'vehicle', else three_car)"),
    p.add_argument("--workers", type=ranged_int(1, 64), default=2,
                   help="parallel processes of the local backend (1: in this process)")
    p.add_argument("--backend", choices=BACKENDS, default="local",
                   help="local: a pool of --workers processes on this machine; ray: every run a Ray task "
                        "(the 'ray' extra), on a new local Ray or the cluster of --address")
    p.add_argument("--address", default=None, metavar="auto|HOST:PORT",
                   help="with --backend ray: the running Ray cluster to use (auto: the one started on this "
                        "machine with 'ray start --head'; default: a new local Ray on this machine's cores)")
    p.add_argument("--seed", type=ranged_int(0, 2**31 - 1), default=0, help="reset seed of every episode (sensor noise)")
    p.add_argument("--out", type=Path, default=None, help="output folder (JSON, CSV, table, plots)")
    p.add_argument("--json", type=Path, default=None, help="also write the JSON document here")
    p.add_argument("--no-plots", action="store_true")
    p.add_argument("--no-progress", action="store_true")
    p.add_argument("--force", action="store_true",
                   help="replace irw-eval's own files in --out (results.json, results.csv, table.md, plots/*.png) "
                        "and the --json file")
    return p


def _fail(msg: str) -> int:
    print(f"irw-eval: error: {msg}", file=sys.stderr)
    return 2


def check_scenarios(scenarios, vehicles: Mapping[str, str] | str | None = None) -> None:
    """UsageError naming the scenario, its vehicle and the field when a track cannot carry the
    train (before any run); ``vehicles`` as in :func:`run_suite`."""
    from irw_gym.cli.common import train_length_m
    from irw_gym.physics.scenario import ScenarioError
    from irw_gym.physics.vehicles import DEFAULT_VEHICLE

    for sc in scenarios:
        vehicle = vehicle_of(sc, vehicles) or DEFAULT_VEHICLE
        try:
            sc.check_fits(train_length_m(None, vehicle))
        except ScenarioError as exc:
            on = "" if vehicle == DEFAULT_VEHICLE else f" with vehicle {vehicle!r}"
            raise UsageError(f"scenario {sc.name or sc.track!r}{on}: {exc}") from None


def check_controllers(controllers: list[str], vehicle_names: set[str]) -> list[str]:
    """Build every controller once (names, policy files) and ask it about every vehicle of the
    run; returns their display names; UsageError (one line) for the first that fails."""
    from agents.registry import make_controller
    from agents.sb3io import MissingExtraError, PolicyLoadError

    names = []
    for c in controllers:
        try:
            ctrl = make_controller(c)
        except (MissingExtraError, PolicyLoadError) as exc:
            raise UsageError(f"--controllers {c}: {exc}") from None
        except ValueError as exc:
            raise UsageError(f"--controllers: {exc}") from None
        for v in sorted(vehicle_names):
            try:
                ctrl.check_vehicle(v)
            except ValueError as exc:
                raise UsageError(f"--controllers {c}: {exc}") from None
        names.append(ctrl.name)
    return names


def check_backend(args) -> None:
    """``--backend`` / ``--address`` (UsageError; MissingExtraError without the 'ray' extra), before any run."""
    if args.backend != "ray":
        if args.address is not None:
            raise UsageError("--address needs --backend ray")
        return
    from agents.raycluster import check_address, require_ray

    require_ray("irw-eval --backend ray")
    try:
        check_address(args.address)
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def _backend_session(args):
    """The Ray session of ``--backend ray`` (a no-op for the local backend)."""
    import contextlib

    if args.backend != "ray":
        return contextlib.nullcontext()
    from agents.raycluster import session

    return session(args.address)


def main(argv: list[str] | None = None) -> int:
    from agents.raycluster import RayConnectError
    from agents.sb3io import MissingExtraError
    from irw_gym.cli.outputs import OutputError, check_output_dir, check_output_file
    from irw_gym.physics.vehicles import DEFAULT_VEHICLE, resolve_vehicle

    args = build_parser().parse_args(argv)
    try:
        if args.quick:
            from irw_gym.envs.scenarios import NAMED_SCENARIOS

            suite = {"name": "quick", "scenarios": [NAMED_SCENARIOS[n] for n in QUICK_SCENARIOS], "vehicles": {}}
        elif args.scenario:
            sc, vehicle = _scenario_from_entry(args.scenario, {}, "--scenario")
            suite = {"name": "scenario", "scenarios": [sc], "vehicles": {sc.name: vehicle} if vehicle else {}}
        else:
            suite = load_suite(args.suite or "default")
        scenarios = apply_sets(suite["scenarios"], parse_sets(args.set))
        # --vehicle overrides the vehicle of every scenario (as --set overrides their fields)
        vehicles = _check_vehicle_spec(args.vehicle, "--vehicle") if args.vehicle else suite["vehicles"]
        controllers = [c.strip() for c in args.controllers.split(",") if c.strip()]
        if not controllers:
            raise UsageError("--controllers: give at least one controller")
        check_scenarios(scenarios, vehicles)
        used = {resolve_vehicle(vehicle_of(sc, vehicles) or DEFAULT_VEHICLE)[0] for sc in scenarios}
        names = check_controllers(controllers, used)  # names, policy files, vehicles: before any run
        if args.out is not None:
            check_output_dir(args.out, OWNED, args.force, "--out")
        if args.json is not None:
            check_output_file(args.json, args.force, "--json")
        if not args.no_progress:
            import tqdm  # noqa: F401  (a core dependency; fail here, not after the runs)
        check_backend(args)
    except (UsageError, OutputError, MissingExtraError) as exc:
        return _fail(str(exc))
    try:
        with _backend_session(args):
            return _run(args, argv, suite, scenarios, vehicles, controllers, unique_labels(names))
    except RayConnectError as exc:  # raised while connecting, before any run
        return _fail(str(exc))
    except KeyboardInterrupt:
        print("irw-eval: interrupted; nothing written (earlier results are intact)", file=sys.stderr)
        return 130


def _run(args, argv, suite, scenarios, vehicles, controllers, names) -> int:
    from irw_gym.cli.outputs import staged_output_dir, write_json

    t0 = time.perf_counter()
    results = run_suite(scenarios, controllers, workers=args.workers, seed=args.seed, progress=not args.no_progress,
                        labels=names, vehicles=vehicles, backend=args.backend)
    wall = time.perf_counter() - t0
    if args.backend == "ray":
        from agents.raycluster import cluster_cpus

        workers = cluster_cpus()
        where, table_where = f"on Ray ({workers} CPUs)", f", Ray ({workers} CPUs)"
    else:
        workers = args.workers
        where, table_where = f"with {workers} worker(s)", f", {workers} workers"
    table = markdown_table(results)
    summ = summary_table(results, names)
    targets = target_table(results, names) if "coupled_eq7" in names else ""
    print(table)
    print()
    print(summ)
    if targets:
        print(f"\nScenarios where a controller loses to coupled_eq7 ({TARGET_NOTE}):\n\n{targets}")
    print(f"\n{TABLE_NOTES}")
    print(f"\nirw-eval: {len(results)} runs ({len(scenarios)} scenarios x {len(controllers)} controllers) "
          f"in {wall:.0f} s wall {where}")
    doc = {"suite": suite.get("name"), "controllers": names, "wall_time_s": round(wall, 1), "workers": workers,
           "backend": args.backend,
           "command": "irw-eval " + " ".join(sys.argv[1:] if argv is None else argv),
           "score_weights": SCORE_WEIGHTS, "score_references": SCORE_REFS,
           "target_losses": target_losses(results) if "coupled_eq7" in names else None,
           "results": [{k: v for k, v in r.items() if k != "_history"} for r in results]}
    if args.out is not None:
        with staged_output_dir(args.out, OWNED) as stage:
            write_json(stage / "results.json", doc)
            write_csv(stage / "results.csv", results)
            (stage / "table.md").write_text(f"{table}\n\n{summ}\n\n"
                                            + (f"Losses to coupled_eq7 ({TARGET_NOTE}):\n\n{targets}\n\n" if targets else "")
                                            + f"{TABLE_NOTES}\n\n"
                                            f"wall time {wall:.0f} s{table_where}\n")
            if not args.no_plots:
                plot_results(stage / "plots", results, names)
        print(f"irw-eval: wrote {args.out}/results.json, results.csv, table.md" + ("" if args.no_plots else ", plots/"))
    if args.json is not None:
        write_json(args.json, doc)
    return 1 if any("error" in r for r in results) else 0


if __name__ == "__main__":
    sys.exit(main())
