"""scripts/flange_bias_study.py: the constant torque on a pair locked at one flange, beside eq. (7)
and feedback_flange_passive. Checked: on a curve where no pair locks the bias does nothing (its
runs equal feedback_flange_passive's bit for bit), the table and JSON, and the CLI's errors."""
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


@pytest.mark.parametrize("bad, msg", [("0", "not 0"), ("20", "in [-15, 15]"), ("x", "comma-separated numbers")])
def test_bad_bias_values_are_refused_by_name(bad, msg, capsys):
    fb = load_script("flange_bias_study")
    with pytest.raises(SystemExit):
        fb.main([f"--bias-kNm={bad}"])
    assert "--bias-kNm" in capsys.readouterr().err
