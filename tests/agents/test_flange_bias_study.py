"""scripts/flange_bias_study.py: the constant torque on a pair locked at one flange, beside eq. (7)
and feedback_flange_passive. Checked: on a curve where no pair locks the bias does nothing (its
runs equal feedback_flange_passive's bit for bit), the table and JSON, its reprint (--from), the
hindsight rows (the least wear per curve), and the CLI's errors."""
from __future__ import annotations

import json

import pytest
import yaml

from tests.agents.conftest import load_script

# a wide curve near balance (cant deficiency 0.06 m/s^2): no pair runs at one flange for the
# lock's second (a wheelset touches its flange in the transition for a moment)
WIDE = {"name": "wide", "track": "curve", "radius_m": 600.0, "speed_kmh": 50.0, "cant_mm": 20.0,
        "tangent_m": 30.0, "transition_m": 30.0, "curve_m": 60.0, "tangent_after_m": 25.0}


def test_without_a_lock_the_bias_runs_are_feedback_flange_passive(tmp_path, capsys):
    fb = load_script("flange_bias_study")
    suite = tmp_path / "one.yaml"
    suite.write_text(yaml.safe_dump({"name": "one", "description": "test", "scenarios": [
        WIDE, {"name": "flat", "track": "tangent", "speed_kmh": 40.0, "tangent_m": 50.0}]}))
    out = tmp_path / "bias.json"
    assert fb.main(["--suite", str(suite), "--bias-kNm=5,-5", "--workers", "1", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    runs = json.loads(out.read_text())["runs"]
    assert len(runs) == 4  # one curve (the tangent skipped) x eq. 7, flange_passive, +5, -5 kN m
    by = {r["controller"]: r["totals"] for r in runs}
    assert set(by) == {"coupled_eq7", "feedback_flange_passive", "flange_bias+5kNm", "flange_bias-5kNm"}
    for c in ("flange_bias+5kNm", "flange_bias-5kNm"):
        assert by[c] == by["feedback_flange_passive"]
    assert by["coupled_eq7"] != by["feedback_flange_passive"]
    assert "| flange_bias+5kNm |" in text and "| coupled_eq7 |" in text
    assert fb.main(["--suite", str(suite), "--workers", "1", "--json", str(out)]) == 2  # exists, no --force
    assert "exists; use --force" in capsys.readouterr().err
    # --from prints the same table from the file, without running
    table = text[text.index("| controller |"):text.index("wrote ")]
    assert fb.main(["--from", str(out)]) == 0
    assert capsys.readouterr().out.endswith(table)


def _run(scenario, controller, wear, flange=0.5):
    return {"scenario": scenario, "controller": controller, "scenario_fields": {"track": "curve"},
            "totals": {"wear_number_total_N": wear, "flange_contact_share": flange, "max_Y_over_Q_2m": 0.3,
                       "derailed": False}}


def test_hindsight_rows_take_the_least_wear_per_curve(capsys):
    fb = load_script("flange_bias_study")
    runs = [_run("a", "coupled_eq7", 1000.0), _run("a", "feedback_flange_passive", 900.0),
            _run("a", "flange_bias+10kNm", 400.0, flange=0.9), _run("a", "flange_bias-10kNm", 1500.0),
            _run("b", "coupled_eq7", 2000.0), _run("b", "feedback_flange_passive", 1800.0),
            _run("b", "flange_bias+10kNm", 2500.0), _run("b", "flange_bias-10kNm", 1900.0)]
    hind = fb.hindsight_runs(runs, [10e3, -10e3], 0.0)
    wear = {(r["controller"], r["scenario"]): r["totals"]["wear_number_total_N"] for r in hind}
    assert wear == {(fb.HINDSIGHT_ANY, "a"): 400.0, (fb.HINDSIGHT_ANY, "b"): 1800.0,
                    (fb.HINDSIGHT_SIGN, "a"): 400.0, (fb.HINDSIGHT_SIGN, "b"): 1900.0}
    assert [r["controller"] for r in runs[:4]] == ["coupled_eq7", "feedback_flange_passive", "flange_bias+10kNm",
                                                    "flange_bias-10kNm"]  # the inputs are not renamed
    fb.report(runs, [10e3, -10e3], 0.0)
    text = capsys.readouterr().out
    # 2200 / 3000 N and 2300 / 3000 N; curve a's +10 kN m run breaks the flange-share rule (0.9 > 0.52)
    assert f"| {fb.HINDSIGHT_ANY} | 2200 | 0.733 | 1 (0 / 1 / 0 / 0 / 0) | a |" in text
    assert f"| {fb.HINDSIGHT_SIGN} | 2300 | 0.767 | 1 (0 / 1 / 0 / 0 / 0) | a |" in text
    # a run without a wear figure (it ended before any sample) or a derailed one is not the least wear
    gone = [_run("c", "coupled_eq7", 500.0), _run("c", "feedback_flange_passive", 450.0),
            _run("c", "flange_bias+10kNm", None), _run("c", "flange_bias-10kNm", 100.0)]
    gone[3]["totals"]["derailed"] = True
    assert [r["totals"]["wear_number_total_N"] for r in fb.hindsight_runs(gone, [10e3, -10e3], 0.0)] == [450.0, 100.0]
    # one bias: no "better bias" row
    fb.report([r for r in runs if r["controller"] != "flange_bias-10kNm"], [10e3], 0.0)
    assert fb.HINDSIGHT_SIGN not in capsys.readouterr().out


def test_from_refuses_a_foreign_file_and_json(tmp_path, capsys):
    fb = load_script("flange_bias_study")
    other = tmp_path / "other.json"
    other.write_text(json.dumps({"runs": []}))
    assert fb.main(["--from", str(other)]) == 2
    assert "not a saved study of this script" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        fb.main(["--from", str(other), "--json", str(tmp_path / "x.json")])
    assert "not both" in capsys.readouterr().err


@pytest.mark.parametrize("bad, msg", [("0", "not 0"), ("20", "in [-15, 15]"), ("x", "comma-separated numbers")])
def test_bad_bias_values_are_refused_by_name(bad, msg, capsys):
    fb = load_script("flange_bias_study")
    with pytest.raises(SystemExit):
        fb.main([f"--bias-kNm={bad}"])
    assert "--bias-kNm" in capsys.readouterr().err
