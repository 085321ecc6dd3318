"""The paper's qualitative results (Fig. 6, Fig. 7, eq. 7) reproduced by the full model.

Runs ``irw-paper --quick`` once (the two cases for the three configurations) and asserts
the paper's claims on the numbers it wrote; the eq.-(7) sweep is checked on a subset.
"""

import json
import math

import numpy as np
import pytest

from irw_gym.cli import paper as paper_cli
from irw_gym.physics.paper import check_sweep, run, sweep_cant_mm
from irw_gym.physics.params import VehicleParams
from irw_gym.physics.scenario import PAPER_CURVE

IRW = ("bogie1", "bogie2", "bogie3", "bogie4")
pytestmark = pytest.mark.xdist_group("paper")  # one xdist worker: the module's irw-paper run is made once


@pytest.fixture(scope="module")
def paper(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    paper_cli.main(["--quick", "--out", str(out), "--workers", "2"])
    doc = json.loads((out / "paper_cases.json").read_text())
    return out, doc


def _alpha(doc, case, config, name):
    return next(w for w in doc[case][config]["wheelsets"] if w["name"] == name)["steady_attack_angle_rad"]


def test_outputs_written(paper):
    out, _ = paper
    for f in ("paper_curve_attack_angle.png", "paper_tangent_lateral.png", "paper_cases.md", "paper_cases.json"):
        assert (out / f).stat().st_size > 1000
    with pytest.raises(SystemExit) as e:  # never overwrite without --force
        paper_cli.main(["--quick", "--out", str(out)])
    assert e.value.code == 2


@pytest.mark.parametrize("front,rear", [("bogie1", "bogie2"), ("bogie3", "bogie4")])
def test_curve_signs_and_the_coupled_bogie_is_radial(paper, front, rear):
    _, doc = paper
    a = {c: (_alpha(doc, "curve", c, front), _alpha(doc, "curve", c, rear)) for c in ("two_axle", "single_axle", "coupled")}
    assert a["two_axle"][0] > 0 > a["two_axle"][1]  # rigid two-axle: front toward the outer rail
    assert a["single_axle"][0] < 0 < a["single_axle"][1]  # single-axle: front over-radial
    # the single-axle bogies follow their car bodies: close to -/+ l/R of paper Fig. 2
    l_over_r = VehicleParams().geometry.l_m / 200.0
    assert a["single_axle"][0] == pytest.approx(-l_over_r, rel=0.15)
    assert a["single_axle"][1] == pytest.approx(l_over_r, rel=0.15)
    others = min(abs(x) for c in ("two_axle", "single_axle") for x in a[c])
    assert max(abs(x) for x in a["coupled"]) < 0.5 * others


def test_coupled_bogie_wears_least_on_the_curve(paper):
    _, doc = paper
    wear = {c: sum(w["wear_number_mean_N"] for w in doc["curve"][c]["wheelsets"] if w["irw"])
            for c in ("two_axle", "single_axle", "coupled")}
    assert wear["coupled"] < 0.5 * min(wear["two_axle"], wear["single_axle"])


def test_tangent_coupled_restores_fastest(paper):
    _, doc = paper
    rd = {c: [math.inf if w["restoring_distance_m"] is None else w["restoring_distance_m"]
              for w in doc["tangent"][c]["wheelsets"] if w["irw"]] for c in ("two_axle", "single_axle", "coupled")}
    assert np.mean(rd["coupled"]) < np.mean(rd["single_axle"])
    assert np.mean(rd["coupled"]) < np.mean(rd["two_axle"])
    assert min(rd["coupled"]) < min(rd["single_axle"]) and min(rd["coupled"]) < min(rd["two_axle"])
    # no limit cycle on tangent in any configuration (vehicle.md: the yaw mode must decay)
    for c in rd:
        for w in doc["tangent"][c]["wheelsets"]:
            assert abs(w["steady_lateral_displacement_m"]) < 1e-3


def test_eq7_radial_at_the_design_speed_and_flange_where_not():
    # design speed at three radii, plus two off-design points (cant excess / deficiency)
    jobs = [(r, 40.0) for r in (100.0, 350.0, 1000.0)] + [(200.0, 10.0), (200.0, 70.0)]
    results = []
    for r, v in jobs:
        s = PAPER_CURVE.replace(name=f"R{r}V{v}", radius_m=r, speed_kmh=v, cant_mm=sweep_cant_mm(r), curve_m=60.0)
        results.append(("coupled", s, run(s, "coupled")))
    checks = check_sweep(results)
    assert checks[0].passed, checks[0].detail
    assert checks[1].passed, checks[1].detail


def test_five_car_eq7_keeps_every_pair_radial_on_the_paper_curve():
    """The five-car train (four coupled pairs, the default train's parameters) on the paper's
    curve: with eq. (7) every pair is near radial, as single-axle bogies they are not."""
    from irw_gym.physics.paper import check_pairs_radial
    from irw_gym.physics.vehicles import vehicle_layout

    layout = vehicle_layout("five_car")
    assert layout.n_couplings == 4 and layout.n_irw == 8
    docs = {c: run(PAPER_CURVE, c, vehicle="five_car") for c in ("coupled", "single_axle")}
    assert docs["coupled"]["scenario"]["tangent_m"] > PAPER_CURVE.tangent_m  # fitted: the 55 m train starts straight
    checks = check_pairs_radial(docs["coupled"], layout, PAPER_CURVE.radius_m)
    assert len(checks) == 4 and all(c.passed for c in checks), [c.detail for c in checks]
    single = check_pairs_radial(docs["single_axle"], layout, PAPER_CURVE.radius_m)
    assert not any(c.passed for c in single)  # the check can fail: k_psi = 0 leaves every pair at -/+ l/R
