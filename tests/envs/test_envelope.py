"""The operating envelope: its file, the map from the unit cube, the training sampler and the
space-filling evaluation suite drawn from the same envelope."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from irw_gym.envs.envelope import (ENVELOPE_FILE, SUITE_SEEDS, TRAINING_SEEDS, Envelope, EnvelopeError,
                                   default_envelope)
from irw_gym.physics.scenario import Scenario

SUITE = ENVELOPE_FILE.parent / "eval" / "envelope.yaml"


def _raw():
    return yaml.safe_load(ENVELOPE_FILE.read_text())


@pytest.mark.parametrize("edit,needle", [
    (lambda d: d.update(colour="red"), "unknown key 'colour'"),
    (lambda d: d.update(speed_kmh=[70.0, 5.0]), "speed_kmh must be [lo, hi]"),
    (lambda d: d["track"].update(kind={"curve": 1.0, "spiral": 1.0}), "unknown choice 'spiral'"),
    (lambda d: d["plant"]["secondary_kx"].update(factor=[0.75, 1e6]), "secondary_kx"),
    (lambda d: d["plant"]["secondary_kx"].update(paths=["secondary_irw.kx"]), "unknown parameter"),
    (lambda d: d["irregularity"].update(probability={"none": 0.0}), "sum to 0"),
])
def test_bad_envelope_files_name_the_key(edit, needle):
    d = _raw()
    edit(d)
    with pytest.raises(EnvelopeError, match=needle.replace("[", r"\[")):
        Envelope.from_dict(d)


def test_scenario_at_covers_the_ranges_at_the_cube_corners():
    e = default_envelope()
    n = len(e.dims)
    lo, hi = np.zeros(n), np.full(n, 1.0)
    a, b = e.scenario_at(lo, seed=5), e.scenario_at(hi, seed=5)
    assert a.track == "curve" and b.track == "tangent"  # first and last kind of the file
    assert a.radius_m == pytest.approx(e.radius_m[0]) and a.friction == pytest.approx(e.friction[0])
    assert b.speed_kmh == pytest.approx(e.speed_kmh[1]) and b.tangent_m == pytest.approx(e.tangent_track_m[1])
    kx = dict(a.vehicle_overrides)["secondary_irw.kx_N_per_m"]
    assert kx == pytest.approx(0.75 * 120e3)
    with pytest.raises(ValueError, match="coordinates in"):
        e.scenario_at(np.full(n, 1.5), seed=0)


def test_speed_keeps_the_cant_deficiency_inside_its_range():
    e = default_envelope()
    for r, h in ((80.0, 150.0), (80.0, 0.0), (3000.0, 150.0), (400.0, 60.0)):
        v0, v1 = e.speed_range_kmh(r, h)
        for v in (v0, v1):
            d = (v / 3.6) ** 2 / r - 9.81 * h / 1000.0 / 1.5
            assert e.cant_deficiency_m_s2[0] - 1e-9 <= d <= e.cant_deficiency_m_s2[1] + 1e-9 or v in e.speed_kmh


def test_design_is_space_filling_with_corners_and_disjoint_seeds():
    e = default_envelope()
    d1, d2 = e.design(44, 2026), e.design(44, 2026)
    assert d1 == d2 and len(d1) == 44 + len(e.corner_points()) >= 60
    design = d1[:44]
    assert {s.track for s in design} == {"curve", "s-curve", "tangent"}
    curves = [s for s in design if s.track != "tangent"]
    # Latin hypercube: every tenth of the log-radius range holds a design point of some curve
    lr = np.log(np.array([s.radius_m for s in curves]))
    bins = np.floor((lr - np.log(80.0)) / (np.log(3000.0) - np.log(80.0)) * 5).astype(int)
    assert set(bins) >= {0, 1, 2, 3, 4}
    for s in d1:
        if s.irregularity != "none":
            assert SUITE_SEEDS[0] <= s.seed < SUITE_SEEDS[1] and not TRAINING_SEEDS[0] <= s.seed < TRAINING_SEEDS[1]
    corners = d1[44:]
    assert min(s.radius_m for s in corners if s.track == "curve") == pytest.approx(80.0)
    defs = [(s.speed_kmh / 3.6) ** 2 / s.radius_m - 9.81 * s.cant_mm / 1500.0 for s in corners if s.track == "curve"]
    assert min(defs) < -0.9 and max(defs) > 0.9


def test_shipped_suite_is_the_design_of_the_shipped_envelope():
    """configs/eval/envelope.yaml is what scripts/make_envelope_suite.py writes (no hand edits):
    every entry is a valid scenario close to its design point, and there are at least 60."""
    suite = yaml.safe_load(SUITE.read_text())
    entries = suite["scenarios"]
    assert len(entries) >= 60
    design = default_envelope().design(44, 2026)
    assert [e["name"] for e in entries] == [s.name for s in design]
    for e, s in zip(entries, design):
        sc = Scenario.from_dict(e)
        assert sc.track == s.track and sc.irregularity == s.irregularity
        assert sc.speed_kmh == pytest.approx(s.speed_kmh, abs=0.06)
        if sc.track != "tangent":
            assert sc.radius_m == pytest.approx(s.radius_m, abs=0.06)


def test_a_second_draw_without_corners_is_another_suite_of_the_same_envelope(tmp_path):
    """make_envelope_suite.py --seed S --no-corners --out FILE: the design points of that seed
    only, none of them a scenario of the shipped suite, irregularity seeds in the suite range, a file irw-eval
    loads as a suite; it does not replace an existing file without --force."""
    from agents.evaluate import load_suite
    from tests.agents.conftest import load_script

    out = tmp_path / "draw.yaml"
    mk = load_script("make_envelope_suite")
    assert mk.main(["--n", "6", "--seed", "31", "--no-corners", "--out", str(out)]) == 0
    suite = load_suite(str(out))
    scenarios = suite["scenarios"]
    assert suite["name"] == "draw" and [s.name for s in scenarios] == [f"env{i:02d}" for i in range(6)]
    design = default_envelope().design(6, 31, corners=False)
    assert [(s.track, s.irregularity, s.seed) for s in scenarios] == [(s.track, s.irregularity, s.seed) for s in design]
    assert [s.speed_kmh for s in scenarios] == pytest.approx([s.speed_kmh for s in design], abs=0.06)
    shipped = [Scenario.from_dict(e).to_dict() for e in yaml.safe_load(SUITE.read_text())["scenarios"]]
    assert not any(s.to_dict() == e for s in scenarios for e in shipped)
    assert all(SUITE_SEEDS[0] <= s.seed < SUITE_SEEDS[1] for s in scenarios if s.irregularity != "none")
    assert "--no-corners" in out.read_text().splitlines()[1]
    assert mk.main(["--n", "6", "--seed", "32", "--no-corners", "--out", str(out)]) == 2


def test_the_documented_heavy_curves_of_the_second_draw_are_copied_unchanged(tmp_path):
    """docs/data/envelope_s31_heavy.yaml (docs/control.md section 13's hindsight search on the
    README's second draw) holds curves of make_envelope_suite.py --n 44 --seed 31 --no-corners as
    that writes them: a hand edit or a changed design would make its numbers another draw's."""
    from agents.evaluate import load_suite
    from tests.agents.conftest import load_script

    out = tmp_path / "s31.yaml"
    assert load_script("make_envelope_suite").main(["--n", "44", "--seed", "31", "--no-corners", "--out", str(out)]) == 0
    draw = {s.name: s.to_dict() for s in load_suite(str(out))["scenarios"]}
    heavy = load_suite(str(Path(__file__).resolve().parents[2] / "docs" / "data" / "envelope_s31_heavy.yaml"))
    assert len(heavy["scenarios"]) == 20
    for s in heavy["scenarios"]:
        assert s.track != "tangent" and s.to_dict() == draw[s.name], s.name
