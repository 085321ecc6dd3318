"""scripts/realisation_study.py: fresh irregularity draws of the suite's curves, passive_best run
with the k_psi of its table (not searched again), losses by the benchmark's rule. The physics is
replaced by made-up totals; what is checked is which runs the study asks for and how it counts."""
from __future__ import annotations

import json

import pytest
import yaml

from tests.agents.conftest import REPO, load_script

WEAR = "wear_number_total_N"


def _totals(wear: float, flange: float = 0.3, yq2m: float = 0.4) -> dict:
    return {WEAR: wear, "flange_contact_share": flange, "max_Y_over_Q_2m": yq2m, "derailed": False}


def test_fresh_seeds_are_the_suites_at_draw_0_and_new_ones_after():
    rs = load_script("realisation_study")
    assert rs.fresh_seed(1752554278, 0) == 1752554278
    seeds = [rs.fresh_seed(1752554278, d) for d in range(1, 6)]
    assert len(set(seeds)) == 5 and 1752554278 not in seeds
    assert all(0 <= s < 2**31 - 1 for s in seeds)
    assert seeds == [rs.fresh_seed(1752554278, d) for d in range(1, 6)]  # deterministic
    assert rs.fresh_seed(1752554279, 1) != seeds[0]


def test_losses_are_the_benchmarks_rule_on_a_curve():
    rs = load_script("realisation_study")
    ref = _totals(1000.0)
    assert rs.losses(_totals(1070.0), ref) == []  # 1.05 x 1000 + 20 = 1070 holds
    assert rs.losses(_totals(1071.0), ref) == ["wear"]
    assert rs.losses(_totals(500.0, flange=0.33), ref) == ["flange"]
    assert rs.losses(_totals(500.0, yq2m=0.419), ref) == ["Y/Q"]  # limit 1.02 x 0.4 + 0.01 = 0.418
    assert rs.losses({**_totals(500.0), "derailed": True}, ref) == ["derailment"]
    assert rs.losses({**_totals(500.0), "restoring_distance_m": 99.0}, {**ref, "restoring_distance_m": 1.0}) == []


def test_the_study_runs_the_stored_passive_best_on_fresh_draws(tmp_path, monkeypatch, capsys):
    """Two irregular curves and a tangent and an ideal-track curve of the envelope suite: only the
    two irregular curves run, each on its own seed and one fresh seed; passive_best gets its
    stored k_psi; the counts follow the made-up totals."""
    from agents.passive_best import fingerprint, load_table
    from irw_gym.physics.theory import k_psi_eq7

    rs = load_script("realisation_study")
    full = yaml.safe_load((REPO / "irw_gym" / "configs" / "eval" / "envelope.yaml").read_text())
    pick = {"env06", "env43", "corner00"}
    rows = [s for s in full["scenarios"] if s["name"] in pick]
    rows.append(next(s for s in full["scenarios"] if s["track"] == "tangent"))
    suite = tmp_path / "mini.yaml"
    suite.write_text(yaml.safe_dump({"name": "mini", "description": "test", "scenarios": rows}))
    seed_of = {s["name"]: s.get("seed", 0) for s in rows}
    table = load_table()
    from agents.evaluate import load_suite

    k_pb = {s.name: table[fingerprint(s)] for s in load_suite(str(suite))["scenarios"] if s.name in ("env06", "env43")}
    calls = []

    def fake_run(job):
        scenario, ctrl = job
        calls.append((scenario.seed, ctrl))
        if ctrl == "feedback":  # loses on wear on env43's fresh draw only
            fresh = scenario.name == "env43" and scenario.seed != seed_of["env43"]
            return _totals(2000.0 if fresh else 90.0)
        return _totals(100.0 if ctrl == pytest.approx(k_psi_eq7()) else 80.0)

    monkeypatch.setattr(rs, "_run", fake_run)
    out = tmp_path / "study.json"
    assert rs.main(["--suite", str(suite), "--draws", "1", "--controllers", "feedback", "--workers", "1",
                    "--out", str(out)]) == 0
    assert len(calls) == 2 * 2 * 3  # 2 irregular curves x 2 draws x (eq. 7, passive_best, feedback)
    seeds = {seed for seed, _ in calls}
    assert seed_of["env06"] in seeds and seed_of["env43"] in seeds and len(seeds) == 4
    assert sorted({c for _, c in calls if c != "feedback"}) == pytest.approx(sorted([k_psi_eq7(), *k_pb.values()]))
    doc = json.loads(out.read_text())
    s = doc["summary"]
    assert s["feedback"]["0"]["lost"] == {} and s["feedback"]["1"]["lost"] == {"env43": ["wear"]}
    assert s["passive_best@draw0"]["1"]["vs_eq7"] == pytest.approx(0.8)
    first = capsys.readouterr().out
    assert "curves lost on every draw: none; on some draw: ['env43']" in first
    # --from reports the saved study again (same table, no runs) and plots it
    calls.clear()
    png = tmp_path / "study.png"
    assert rs.main(["--from", str(out), "--figure", str(png)]) == 0
    again = capsys.readouterr().out
    assert not calls and png.stat().st_size > 10_000
    table = first[first.index("Total IRW"):first.index("wrote")].rstrip()
    assert table == again[again.index("Total IRW"):again.index("wrote")].rstrip()
    # the written file is not overwritten without --force
    with pytest.raises(SystemExit):
        rs.main(["--suite", str(suite), "--draws", "1", "--workers", "1", "--out", str(out)])
    assert "exists; use --force" in capsys.readouterr().err


@pytest.mark.parametrize("args, message", [
    (["--draws", "0"], "--draws must be in [1, 20]"),
    (["--workers", "0"], "--workers must be in [1, 64]"),
    (["--controllers", "no_such_controller"], "--controllers: unknown controller"),
    (["--from", "no_such_study.json"], "--from no_such_study.json: not a study written by --out"),
    (["--from", "a.json", "--out", "b.json"], "--out with --from: the study is written already"),
    (["--scenarios", "corner00"], "--scenarios: not curves on irregular track of suite 'envelope': ['corner00']"),
])
def test_bad_arguments_name_the_flag_and_range(args, message, capsys):
    rs = load_script("realisation_study")
    with pytest.raises(SystemExit):
        rs.main(args)
    assert message in capsys.readouterr().err
