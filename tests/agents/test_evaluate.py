"""irw-eval: a tiny suite in a subprocess (JSON keys, CSV, plots), errors exit 2 before any run,
--force replaces only irw-eval's files, a derailment is a result, strict JSON, readable tables."""

from __future__ import annotations

import json
import math

import pytest

from agents import evaluate
from tests.agents.conftest import REPO, run_cli

SIM_KEYS = ("name", "irw", "steady_attack_angle_rad", "max_abs_attack_angle_rad", "steady_lateral_displacement_m",
            "max_abs_lateral_displacement_m", "restoring_distance_m", "wear_number_mean_N", "max_Y_over_Q",
            "flange_contact_share")
TOTAL_KEYS = ("wear_number_total_N", "max_Y_over_Q", "flange_contact_share", "actuator_rms_torque_Nm", "score",
              "derailed", "derailment_distance_m")


def strict_json(text: str):
    def bad(token):
        raise ValueError(f"non-standard JSON constant {token}")
    return json.loads(text, parse_constant=bad)


# the tests of tiny_eval run in one xdist worker, so the module fixture's irw-eval run is made once
TINY_EVAL_GROUP = pytest.mark.xdist_group("tiny_eval")


@pytest.fixture(scope="module")
def tiny_eval(smoke_run, tmp_path_factory):
    out = tmp_path_factory.mktemp("eval") / "out"
    out.mkdir()
    (out / "notes.txt").write_text("mine")  # a user's file: irw-eval must never touch it
    js = out.parent / "doc.json"
    proc = run_cli("agents.evaluate", "--suite", str(REPO / "configs/eval/tiny.yaml"), "--controllers",
                   f"coupled_eq7,classical,{smoke_run / 'model.zip'}", "--workers", "2", "--out", str(out),
                   "--json", str(js), "--no-progress")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return out, js, proc


@TINY_EVAL_GROUP
def test_tiny_suite_outputs(tiny_eval):
    out, js, proc = tiny_eval
    doc = strict_json(js.read_text())
    assert doc == strict_json((out / "results.json").read_text())
    res = doc["results"]
    assert len(res) == 3 and {r["controller"] for r in res} == {"coupled_eq7", "classical", "model"}
    for r in res:
        assert r["scenario"] == "paper_curve_short"
        assert len(r["wheelsets"]) == 4  # the IRW wheelsets, front to back
        for ws in r["wheelsets"]:
            for k in SIM_KEYS:
                assert k in ws, k
            assert ws["irw"] is True
        for k in TOTAL_KEYS:
            assert k in r["totals"], k
        assert r["totals"]["derailed"] is False and r["totals"]["derailment_distance_m"] is None
        assert r["totals"]["wear_number_total_N"] == pytest.approx(sum(w["wear_number_mean_N"] for w in r["wheelsets"]))
    passive = next(r for r in res if r["controller"] == "coupled_eq7")
    assert passive["totals"]["actuator_rms_torque_Nm"] == 0.0
    assert (out / "results.csv").is_file() and (out / "table.md").is_file()
    assert (out / "plots" / "paper_curve_short.png").stat().st_size > 1000
    assert (out / "plots" / "summary.png").is_file()
    assert "coupled_eq7" in proc.stdout and "score" in proc.stdout
    assert (out / "notes.txt").read_text() == "mine"
    assert not [p for p in out.parent.iterdir() if ".partial" in p.name]  # no staging folder left behind


def _header_cells(md: str) -> list[list[str]]:
    """The header rows of every markdown table in ``md`` (a header row is followed by |---|)."""
    lines = md.splitlines()
    return [[c.strip() for c in lines[i].strip().strip("|").split("|")]
            for i in range(len(lines) - 1) if lines[i + 1].startswith("|-")]


@TINY_EVAL_GROUP
def test_table_renders(tiny_eval):
    """table.md: every row has as many cells as its header (no '|' inside a header), restoring
    distance not shown for curves, no nan when the suite has no tangent, the marks explained."""
    out, _, _ = tiny_eval
    md = (out / "table.md").read_text()
    lines = md.splitlines()
    for i in range(len(lines) - 1):
        if lines[i + 1].startswith("|-"):
            n = lines[i].count("|")
            j = i + 2
            while j < len(lines) and lines[j].startswith("|"):
                assert lines[j].count("|") == n, lines[j]
                j += 1
    headers = _header_cells(md)
    assert len(headers) == 3 and "max abs α [mrad]" in headers[0]
    assert "scenarios with a loss" in headers[2]  # the losses to coupled_eq7
    assert "nan" not in md.lower()
    restore = headers[0].index("restore [m]")
    row = next(ln for ln in lines if ln.startswith("| paper_curve_short"))
    assert [c.strip() for c in row.strip().strip("|").split("|")][restore] == evaluate.MISSING
    assert "≥" in md and "tangent scenarios only" in md  # the legend of the marks


@TINY_EVAL_GROUP
def test_out_folder_needs_force_and_force_replaces_only_its_files(tiny_eval, tmp_path, capsys):
    out, js, _ = tiny_eval
    before = (out / "results.json").read_text()
    rc = evaluate.main(["--suite", "tiny", "--controllers", "coupled_eq7", "--out", str(out), "--workers", "1"])
    assert rc == 2 and "--force" in capsys.readouterr().err
    rc = evaluate.main(["--suite", "tiny", "--controllers", "coupled_eq7", "--json", str(js), "--workers", "1"])
    assert rc == 2 and "--force" in capsys.readouterr().err
    assert (out / "results.json").read_text() == before
    # a folder with only foreign files is fine without --force, and --force leaves them alone
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("keep me")
    (other / "plots").mkdir()
    (other / "plots" / "sketch.svg").write_text("<svg/>")
    stale = other / "plots" / "old_scenario.png"
    assert evaluate.main(["--scenario", "paper_curve_short", "--controllers", "coupled_eq7", "--out", str(other),
                          "--workers", "1", "--no-progress", "--no-plots"]) == 0
    stale.write_bytes(b"png of an earlier run")
    assert evaluate.main(["--scenario", "paper_curve_short", "--controllers", "coupled_eq7", "--out", str(other),
                          "--workers", "1", "--no-progress", "--force"]) == 0
    assert (other / "notes.txt").read_text() == "keep me" and (other / "plots" / "sketch.svg").is_file()
    assert not stale.exists()  # irw-eval's own stale plot is replaced by this run's set
    assert (other / "plots" / "paper_curve_short.png").is_file()


@pytest.mark.parametrize("argv, needle", [
    (["--set", "radius-m=5"], "radius-m"),
    (["--set", "speed-kmh=500"], "speed-kmh"),
    (["--set", "wheel-size=3"], "unknown key"),
    (["--set", "radius-m"], "key=value"),
    (["--set", "tangent-m=10"], "tangent_m"),  # too short for the train
    (["--seed", "-1"], "--seed"),
    (["--workers", "0"], "--workers"),
    (["--suite", "no_such_suite"], "no_such_suite"),
    (["--scenario", "no_such_scenario"], "no_such_scenario"),
    (["--controllers", "coupled_eq7,pid_magic"], "pid_magic"),
    (["--controllers", "/nonexistent/policy.zip"], "not found"),
])
def test_usage_errors_exit_2(argv, needle, capsys, tmp_path):
    base = ["--workers", "1", "--out", str(tmp_path / "o")]
    with_quick = not any(a in argv for a in ("--suite", "--scenario"))
    try:
        rc = evaluate.main((["--quick"] if with_quick else []) + base + argv)
    except SystemExit as e:  # argparse-level errors
        rc = e.code
    assert rc == 2
    err = capsys.readouterr().err
    assert needle in err and "error" in err
    assert len(err.strip().splitlines()) == 1
    assert not (tmp_path / "o").exists()


def test_suite_entry_too_short_exits_2_before_any_run(tmp_path, capsys):
    suite = tmp_path / "s.yaml"
    suite.write_text("scenarios:\n  - {track: tangent, tangent_m: 10}\n  - {scenario: paper_curve_short}\n")
    out = tmp_path / "o"
    assert evaluate.main(["--suite", str(suite), "--workers", "1", "--controllers", "coupled_eq7",
                          "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "tangent_m" in err and "[35.3, 2000]" in err and "ERROR" not in err
    assert not out.exists()


def test_unwritable_out_exits_2_before_any_run(tmp_path, capsys):
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    assert evaluate.main(["--quick", "--controllers", "coupled_eq7", "--workers", "1",
                          "--out", str(blocker / "results")]) == 2
    assert "not a folder" in capsys.readouterr().err
    assert evaluate.main(["--quick", "--controllers", "coupled_eq7", "--workers", "1", "--out", str(blocker)]) == 2


def test_unknown_scenario_key_in_suite(tmp_path, capsys):
    suite = tmp_path / "s.yaml"
    suite.write_text("scenarios:\n  - {track: curve, radius_m: 300, wheel_size: 3}\n")
    assert evaluate.main(["--suite", str(suite), "--workers", "1"]) == 2
    assert "wheel_size" in capsys.readouterr().err


def test_corrupted_policy_exit_2(tmp_path, capsys):
    bad = tmp_path / "broken.zip"
    bad.write_bytes(b"PK\x03\x04 definitely not a model")
    assert evaluate.main(["--quick", "--controllers", str(bad), "--workers", "1"]) == 2
    assert "broken.zip" in capsys.readouterr().err


def test_derailment_is_a_result(tmp_path):
    """The shipped derail_test scenario derails: exit 0, totals carry it, the score counts it."""
    js = tmp_path / "d.json"
    proc = run_cli("agents.evaluate", "--scenario", "derail_test", "--controllers", "coupled_eq7", "--workers", "1",
                   "--json", str(js), "--no-progress")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    t = strict_json(js.read_text())["results"][0]["totals"]
    assert t["derailed"] is True
    assert 0.0 < t["derailment_distance_m"] < 81.0  # on the track (36 + 5 + 30 + 5 + 10 m, minus the train)
    assert t["score"] >= evaluate.SCORE_WEIGHTS["derailed"]
    assert math.isfinite(t["score"])
    assert "derailed at" in proc.stdout


def test_composite_score_counts_missing_terms_as_zero_and_the_derailment_in_full():
    t = {"wear_number_total_N": None, "flange_contact_share": 0.5, "max_Y_over_Q": None,
         "actuator_rms_torque_Nm": 0.0, "derailed": True, "restoring_distance_m": None}
    assert evaluate.composite_score(t, tangent=True) == pytest.approx(10.5)
    assert evaluate.composite_score({**t, "derailed": False}, tangent=False) == pytest.approx(0.5)


def test_default_suite_and_sets_resolve():
    suite = evaluate.load_suite("default")
    names = [s.name for s in suite["scenarios"]]
    assert {"paper_curve", "paper_tangent", "s_curve"} <= set(names)
    radii = [s.radius_m for s in suite["scenarios"] if s.track == "curve"]
    speeds = [s.speed_kmh for s in suite["scenarios"]]
    assert min(radii) <= 100 and max(radii) >= 1000 and min(speeds) <= 10 and max(speeds) >= 70
    sets = evaluate.parse_sets(["radius-m=350", "speed-kmh=50", "irregularity=ore-low"])
    scs = evaluate.apply_sets(suite["scenarios"][:1], sets)
    assert scs[0].radius_m == 350.0 and scs[0].speed_kmh == 50.0 and scs[0].irregularity == "ore-low"


def test_version(capsys):
    with pytest.raises(SystemExit) as e:
        evaluate.main(["--version"])
    assert e.value.code == 0 and capsys.readouterr().out.startswith("irw-eval 0.")


def test_the_evaluation_records_what_irw_sim_records():
    """irw-eval records through Simulator.History after reset and every control step: its
    per-wheelset metrics of the passive eq.-(7) bogie equal, to the last digit, irw-sim's
    summary of the same run recorded every 40 physics steps (the control period)."""
    from irw_gym.envs.scenarios import NAMED_SCENARIOS
    from irw_gym.physics.summary import run_scenario

    res = evaluate.evaluate_one("paper_curve_short", "coupled_eq7", record=False)
    _, hist, doc = run_scenario(NAMED_SCENARIOS["paper_curve_short"], "coupled", record_every=40)
    sim_ws = [w for w in doc["wheelsets"] if w["irw"]]
    assert len(res["wheelsets"]) == len(sim_ws) == 4
    for ours, theirs in zip(res["wheelsets"], sim_ws):
        for k in SIM_KEYS:
            assert ours[k] == theirs[k], k
    assert res["steps"] + 1 == hist["t"].shape[0]  # the reset sample and one per control step
    assert [a["coupled_bogie"] for a in res["actuators"]] == ["I", "II"]


def test_a_slow_scenario_runs_to_the_end_of_its_track_past_the_registered_time_limit():
    """An evaluation episode runs to the end of the track however slow the train: a 180 m
    tangent at 4 km/h takes about 6 600 control steps at 50 Hz (the vehicle starts on the track),
    beyond the 6000 steps (120 s) registered with gymnasium.make, whose TimeLimit cut every such
    run short at 6000 steps without a termination reason before 2026-12-25 (the envelope suite's
    runs at 5 km/h among them)."""
    from irw_gym import MAX_EPISODE_STEPS

    sc = {"name": "slow_tangent", "track": "tangent", "tangent_m": 180.0, "speed_kmh": 4.0}
    res = evaluate.evaluate_one(sc, "coupled_eq7", record=False)
    assert res["termination_reason"] == "end of track"
    assert res["steps"] > MAX_EPISODE_STEPS + 300


def test_five_car_runs_the_passive_and_classical_controllers(tmp_path):
    """--vehicle five_car: 8 IRW wheelsets and 4 couplings in the results and in the plots."""
    import matplotlib

    matplotlib.use("Agg")
    js = tmp_path / "five.json"
    out = tmp_path / "out"
    assert evaluate.main(["--scenario", "paper_curve_short", "--vehicle", "five_car", "--controllers",
                          "coupled_eq7,classical", "--workers", "1", "--no-progress", "--json", str(js),
                          "--out", str(out)]) == 0
    doc = strict_json(js.read_text())
    for r in doc["results"]:
        assert r["vehicle"] == "five_car" and len(r["wheelsets"]) == 8 and len(r["actuators"]) == 4
        assert [a["coupled_bogie"] for a in r["actuators"]] == ["I", "II", "III", "IV"]
        assert r["totals"]["derailed"] is False
        assert r["scenario_fields"]["tangent_m"] == pytest.approx(56.0)  # as run: fitted to the longer train
    classical = next(r for r in doc["results"] if r["controller"] == "classical")
    assert classical["totals"]["actuator_peak_torque_Nm"] > 0.0
    assert (out / "plots" / "paper_curve_short.png").stat().st_size > 1000
    rs = [evaluate.evaluate_one("paper_curve_short", "coupled_eq7", vehicle="five_car")]
    fig = evaluate.scenario_figure("paper_curve_short", rs, {})
    titles = [ax.get_title() for ax in fig.axes]
    assert len(fig.axes) == 8 + 8 + 4  # angle of attack and lateral per IRW wheelset, torque per coupling
    assert [t for t in titles if t.startswith("IRW wheelset")] == [
        f"IRW wheelset {k + 1} ({n})" for k, n in enumerate(rs[0]["_history"]["names"])]
    assert [t for t in titles if t.startswith("coupling")] == [
        "coupling I (IRW wheelsets 1 + 2)", "coupling II (IRW wheelsets 3 + 4)",
        "coupling III (IRW wheelsets 5 + 6)", "coupling IV (IRW wheelsets 7 + 8)"]
    assert "8 IRW wheelsets" in fig._suptitle.get_text() and "4 couplings" in fig._suptitle.get_text()


def test_learned_policy_on_another_vehicle_exits_2_before_any_run(tmp_path, capsys):
    out = tmp_path / "o"
    assert evaluate.main(["--quick", "--vehicle", "five_car", "--controllers", "coupled_eq7,learned_stiffness",
                          "--workers", "1", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1
    assert "learned_stiffness" in err and "'five_car'" in err and "'three_car'" in err
    assert not out.exists()


def test_vehicle_of_a_suite_entry(tmp_path, capsys):
    """A suite entry's vehicle field (or the suite's defaults) chooses the vehicle; --vehicle
    overrides it; the track is checked against that vehicle's length before any run."""
    suite = tmp_path / "s.yaml"
    suite.write_text("defaults: {vehicle: five_car}\n"
                     "scenarios:\n  - {name: short, track: tangent, tangent_m: 50}\n"
                     "  - {scenario: paper_curve_short, vehicle: three_car}\n")
    s = evaluate.load_suite(suite)
    assert s["vehicles"] == {"short": "five_car", "paper_curve_short": "three_car"}
    assert evaluate.main(["--suite", str(suite), "--controllers", "coupled_eq7", "--workers", "1"]) == 2
    err = capsys.readouterr().err
    assert "'short' with vehicle 'five_car'" in err and "tangent_m" in err and "54.9 m" in err
    # the same suite on the three-car train fits (its checks pass, the run starts): checked only
    evaluate.check_scenarios(s["scenarios"], "three_car")
    for bad in (["--vehicle", "six_car"], ["--vehicle", "missing/train.yaml"]):
        assert evaluate.main(["--quick", "--controllers", "coupled_eq7", "--workers", "1", *bad]) == 2
        err = capsys.readouterr().err
        assert "--vehicle" in err and len(err.strip().splitlines()) == 1
    entry = tmp_path / "five.yaml"
    entry.write_text("vehicle: five_car\ntrack: tangent\ntangent_m: 50\n")
    assert evaluate.main(["--scenario", str(entry), "--controllers", "coupled_eq7", "--workers", "1"]) == 2
    assert "'five' with vehicle 'five_car'" in capsys.readouterr().err


def test_actuator_step_change_shows_an_actuator_that_alternates_and_not_a_smooth_one():
    """actuator_rms_step_change_Nm (per actuator and total): an actuator commanded to +-5 kN m
    alternately at every control step changes by nearly 10 kN m a step (less by the actuator's
    lag), the PI of `feedback` by tens of N m, eq. (7)'s spring (no actuator) by 0; the total is
    the RMS over both couplings."""
    import numpy as np

    from agents.controllers import Controller

    class Alternating(Controller):
        def __init__(self):
            super().__init__()
            self.name, self.k = "alternating", 0
            self.env_kwargs = {"action_mode": "torque", "coupling": "coupled_eq7", "observation_mode": "sensors"}

        def _act(self, obs, deterministic):
            self.k += 1
            return np.full(2, 5e3 / 15e3 * (1.0 if self.k % 2 else -1.0))

    runs = {c if isinstance(c, str) else c.name: evaluate.evaluate_one("paper_curve_short", c, record=False)
            for c in ("coupled_eq7", "feedback", Alternating())}
    step = {k: r["totals"]["actuator_rms_step_change_Nm"] for k, r in runs.items()}
    assert step["coupled_eq7"] == 0.0
    assert step["feedback"] < 200.0
    assert 3e3 < step["alternating"] <= 10e3 + 1e-6
    per = [a["rms_step_change_Nm"] for a in runs["alternating"]["actuators"]]
    assert step["alternating"] == pytest.approx(math.sqrt((per[0] ** 2 + per[1] ** 2) / 2))
