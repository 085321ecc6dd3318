"""The sensor-only feedback controller, the passive_best oracle's search, and the sensor-only rule
for every deployable controller (it runs with the simulator taken away from it)."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest

import irw_gym  # noqa: F401
from agents import registry as R
from agents.evaluate import evaluate_one
from agents.feedback import FeedbackController, FeedbackLaw
from agents.passive_best import PassiveBest, fingerprint, search_best_k
from irw_gym.physics.scenario import Scenario
from irw_gym.physics.theory import k_psi_eq7
from tests.agents.conftest import load_script

# the knife edge, shortened: R 200 m, 20 mm cant, 40 km/h (cant deficiency 0.49 m/s^2)
KNIFE = Scenario(name="knife", track="curve", radius_m=200.0, speed_kmh=40.0, cant_mm=20.0, tangent_m=36.0,
                 transition_m=30.0, curve_m=60.0, tangent_after_m=25.0)
SOFT = {"secondary_irw.kx_N_per_m": 96000.0}  # k_sx 20 % below the nominal 120 kN/m


def _wear(scenario, ctrl):
    return evaluate_one(scenario, ctrl, record=False)["totals"]["wear_number_total_N"]


def test_feedback_holds_radial_steering_where_eq7_falls_off_its_knife_edge():
    plant = KNIFE.replace(vehicle_overrides=SOFT)
    eq7, fb = _wear(plant, "coupled_eq7"), _wear(plant, FeedbackController())
    assert eq7 > 2000.0  # eq. 7 of the nominal vehicle on the softer plant: flange running
    assert fb < 0.1 * eq7
    # and on the nominal vehicle it is eq. 7 (within the evaluation's 5 % + 20 N)
    assert _wear(KNIFE, FeedbackController()) <= 1.05 * _wear(KNIFE, "coupled_eq7") + 20.0


def test_feedback_law_integrates_the_radial_error_on_curves_only():
    law = FeedbackLaw(b_m=[0.9, 0.9], k7_N_m_per_rad=[4.335e5, 4.335e5], dt_s=0.02)
    kappa = np.array([1 / 200.0, 0.0])  # pair I in a curve, pair II on tangent
    dpsi = 2 * 0.9 * kappa + np.array([1e-3, 1e-3])  # 1 mrad more than radial on both
    tau1 = law.torque(dpsi, kappa, np.zeros(2), 11.0)
    tau2 = law.torque(dpsi, kappa, np.zeros(2), 11.0)
    assert tau1[0] < 0 and tau2[0] < tau1[0]  # against the error, growing with its integral
    assert tau1[1] == tau2[1] == 0.0  # no PI on tangent track: the eq.-(7) spring alone
    np.testing.assert_allclose(tau1[0], -1e5 * 1e-3 - 5e5 * 1e-3 * 0.02)


def test_feedback_setpoint_offset_shifts_the_error_on_curves_only():
    """scripts/setpoint_study.py's offset: the PI sees the relative yaw minus radial minus the
    offset in the curve's sense (so it holds radial + offset), nothing changes on tangent."""
    plain = FeedbackLaw(b_m=[0.9, 0.9], k7_N_m_per_rad=[4.335e5, 4.335e5], dt_s=0.02)
    shifted = FeedbackLaw(b_m=[0.9, 0.9], k7_N_m_per_rad=[4.335e5, 4.335e5], dt_s=0.02, offset_rad=0.5e-3)
    kappa = np.array([-1 / 200.0, 0.0])  # pair I in a right-hand curve, pair II on tangent
    dpsi = 2 * 0.9 * kappa + np.array([-0.5e-3, 1e-3])  # pair I: 0.5 mrad beyond radial in the curve's sense
    tau_plain = plain.torque(dpsi, kappa, np.zeros(2), 11.0)
    tau_shifted = shifted.torque(dpsi, kappa, np.zeros(2), 11.0)
    assert tau_plain[0] > 0  # plain: pulls pair I back to radial
    assert abs(tau_shifted[0]) < 1e-9 * tau_plain[0]  # shifted: pair I is at its setpoint (to round-off)
    assert tau_plain[1] == tau_shifted[1] == 0.0  # tangent: no PI either way
    assert FeedbackController(offset_rad=0.5e-3).describe()["offset_rad"] == 0.5e-3


def test_search_finds_a_sharp_optimum_a_grid_would_miss():
    def score(k):  # the knife edge's shape: a dip 3 % wide at 0.8 k7 on a slope toward it
        x = abs(k / 1e5 - 0.8)
        return 0.1 if x < 0.015 else 1.0 + x

    k, s, seen = search_best_k(score, 1e5, grid=(0.0, 0.5, 0.75, 0.85, 1.0, 2.0), refine_steps=8)
    assert s == 0.1 and abs(k / 1e5 - 0.8) < 0.015 and len(seen) <= 14


def test_passive_best_uses_its_table_and_without_search_refuses_what_it_lacks():
    plant = KNIFE.replace(vehicle_overrides=SOFT)
    k7 = k_psi_eq7()
    env = gym.make("irw_gym/CoupledBogie-v0", scenario=plant, **PassiveBest(table={}).env_kwargs)
    env.reset(seed=0)
    ctrl = PassiveBest(table={fingerprint(env.unwrapped.episode.scenario, "three_car"): 0.8 * k7})
    ctrl.bind(env)
    assert ctrl.source == "table" and env.unwrapped.sim.k_spring == pytest.approx(0.8 * k7)
    off = PassiveBest(table={}, search=False)
    with pytest.raises(ValueError, match="not in the stored table"):
        off.bind(env)


def test_passive_best_searches_episodes_of_the_plant_it_binds_to():
    """Without a table entry, bind runs the search on the scenario as run and its plant (a grid of
    two factors here, then two golden-section steps): on the softer k_sx it takes the knife edge's
    0.8 k7, where eq. 7 of the nominal vehicle runs at the flange; the next bind uses the result."""
    plant = KNIFE.replace(vehicle_overrides=SOFT)
    k7 = k_psi_eq7()
    ctrl = PassiveBest(table={}, grid=(0.8, 1.0), refine_steps=2)
    env = gym.make("irw_gym/CoupledBogie-v0", scenario=plant, **ctrl.env_kwargs)
    env.reset(seed=0)
    ctrl.bind(env)
    ks = [k for k, _ in ctrl.searched]
    assert ctrl.source == "search" and len(ks) == 4 and ks[:2] == pytest.approx([0.8 * k7, k7])
    scores = dict(ctrl.searched)
    assert ctrl.k_psi == pytest.approx(0.8 * k7) and scores[ctrl.k_psi] == min(scores.values())
    assert scores[ctrl.k_psi] < 0.5 * scores[ks[1]]  # eq. 7 on this plant is far off its optimum
    assert env.unwrapped.sim.k_spring == pytest.approx(ctrl.k_psi)
    assert ctrl.table == {fingerprint(env.unwrapped.episode.scenario, "three_car"): ctrl.k_psi}
    env.reset(seed=0)
    ctrl.bind(env)
    assert ctrl.source == "table" and env.unwrapped.sim.k_spring == pytest.approx(0.8 * k7)


@pytest.mark.parametrize("name", [n for n in R.controller_names() if R.controller_spec(n).kind in
                                  ("classical", "feedback", "learned")])
def test_deployable_controllers_run_without_the_simulator(name):
    """Every deployable controller binds and acts through an episode while the env's simulator is
    hidden from it (the env steps with it, the controller never sees it)."""
    ctrl = R.make_controller(name)
    env = gym.make("irw_gym/CoupledBogie-v0", scenario="paper_curve_short", **ctrl.env_kwargs)
    u = env.unwrapped
    obs, _ = env.reset(seed=0)
    for step in range(60):
        sim, u.sim = u.sim, None
        try:
            if step == 0:
                ctrl.bind(env)
            a, _ = ctrl.predict(obs)
        finally:
            u.sim = sim
        obs, _, term, trunc, _ = env.step(a)
        assert not (term or trunc)


def test_schedule_fit_picks_the_factor_that_wins_around_each_node():
    """scripts/fit_schedule.py: on made-up runs where soft wins at cant excess, stiff at high
    deficiency and eq. 7 between, the fitted table says so at the nodes well inside each region."""
    fs = load_script("fit_schedule")
    rng = np.random.default_rng(0)
    f = np.array([0.0, 1.0, 3.0])
    x = np.column_stack([rng.uniform(1.4, 19.4, 800), rng.uniform(-1.0, 1.0, 800)])  # V [m/s], d [m/s^2]
    w = np.where(x[:, 1:] < -0.35, [100.0, 1000.0, 2000.0],
                 np.where(x[:, 1:] > 0.35, [3000.0, 1000.0, 200.0], [2000.0, 100.0, 2000.0]))  # wear [N]
    vn, dn, table = fs.fit(f, x, fs.losses(f, w), (8 / 3.6, 0.1))
    assert np.all(table[:, dn <= -0.6] == 0.0) and np.all(table[:, dn >= 0.6] == 3.0)
    assert np.all(table[:, np.abs(dn) <= 0.1] == 1.0)
    r = fs.study(f, x[:200], w[:200], fs.losses(f, w[:200]), (8 / 3.6, 0.1))
    assert r["loo"].sum() < 0.5 * w[:200, 1].sum()  # out of sample it keeps most of the gain


def test_setpoint_rule_picks_the_setpoint_that_wins_where_it_wins(tmp_path, capsys):
    """scripts/fit_schedule.py --setpoints: on made-up curves where +16 mrad wins on radii below
    600 m at cant deficiency above 0.2 m/s^2 and loses everywhere else, the rule picks +16 well
    inside that region and radial well outside it, and keeps much of the gain leave one out; rows
    without setpoint runs are refused with the option named."""
    fs = load_script("fit_schedule")
    rng = np.random.default_rng(1)
    n = 300
    v, d = rng.uniform(1.4, 19.4, n), rng.uniform(-1.0, 1.0, n)  # speed [m/s], cant deficiency [m/s^2]
    radius = np.exp(rng.uniform(np.log(80), np.log(3000), n))  # [m]
    win = (d > 0.2) & (radius < 600.0)
    w7 = np.full(n, 1000.0)  # eq. 7 [N]
    sp_w = np.column_stack([np.full(n, 3000.0), np.full(n, 900.0), np.where(win, 300.0, 3000.0)])  # -16, 0, +16
    rows = [{"name": f"c{i}", "speed_m_s": v[i], "cant_deficiency_m_s2": d[i], "radius_m": radius[i],
             "factors": [1.0], "runs": [{"wear_number_total_N": w7[i]}], "setpoints_mrad": [-16.0, 0.0, 16.0],
             "setpoint_runs": [{"wear_number_total_N": q} for q in sp_w[i]]} for i in range(n)]
    x = np.column_stack([v, d, np.log(radius)])
    L = fs.losses(np.array([1.0, -16.0, 0.0, 16.0]), np.column_stack([w7, sp_w]))[:, 1:]
    pick = fs.choose(x, x, L, (8 / 3.6, 0.15, 0.5), 1)
    inner = ((d > 0.6) & (radius < 150.0)) | (d < -0.2) | (radius > 2000.0)  # away from the region's edges
    assert np.sum(inner & win) > 10
    np.testing.assert_array_equal(pick[inner], np.where(win, 2, 1)[inner])
    path = tmp_path / "data.jsonl"
    path.write_text("".join(json.dumps(r) + "\n" for r in rows))
    assert fs.main([str(path), "--setpoints"]) == 0
    out = capsys.readouterr().out
    total = {line.split("|")[1].strip(): float(line.split("|")[2]) for line in out.splitlines()
             if line.startswith("| ") and line.split("|")[2].strip().isdigit()}
    gain = total["radial (feedback)"] - total["best per curve (hindsight)"]
    assert gain > 0.1 * total["radial (feedback)"]
    assert total["rule, leave one out"] < total["radial (feedback)"] - 0.4 * gain  # much of it out of sample
    path.write_text("".join(json.dumps({k: r[k] for k in r if k != "setpoint_runs"}) + "\n" for r in rows))
    with pytest.raises(SystemExit, match="--setpoints"):
        fs.main([str(path), "--setpoints"])


@pytest.mark.parametrize("bad", ["-16,x", "99", "16,16"])
def test_schedule_data_refuses_bad_setpoints(bad, tmp_path, capsys):
    """scripts/schedule_data.py --setpoints-mrad: a non-number, a value beyond 50 mrad or a repeat
    is refused (exit 2, the flag named) before any run."""
    sd = load_script("schedule_data")
    with pytest.raises(SystemExit) as exc:
        sd.main(["--draws", "1", f"--setpoints-mrad={bad}", "--out", str(tmp_path / "d.jsonl")])
    assert exc.value.code == 2 and "--setpoints-mrad" in capsys.readouterr().err
    assert not (tmp_path / "d.jsonl").exists()


# --- the flange lock of `feedback` (agents/feedback.py FlangeLock, docs/control.md section 8) ---

K7 = 4.335e5
CURVE = np.array([-1 / 200.0, -1 / 200.0])  # both pairs in a right-hand curve
DPSI = 2 * 0.9 * CURVE  # radial relative yaw: the PI has nothing to do


def _law(**lock):
    from agents.feedback import FlangeLock

    return FeedbackLaw(b_m=[0.9, 0.9], k7_N_m_per_rad=[K7, K7], dt_s=0.02, lock=FlangeLock(**lock))


def _steps(law, y, n, kappa=CURVE, speed=11.0):
    """n steps with both pairs' wheelsets at y (pairs, 2) [m]; the torque of the last."""
    for _ in range(n):
        tau = law.torque(DPSI, kappa, np.zeros(2), speed, np.asarray(y, dtype=float))
    return tau


def test_flange_lock_stiffens_a_pair_at_one_flange_after_the_hold():
    """Pair I at the left flange (both wheelsets +6 mm), pair II on the tread: after hold_s (1 s =
    50 steps) pair I gets factor x eq. 7 (the torque -(f - 1) k7 dpsi over the spring, PI off),
    pair II stays radial (torque 0 at the radial yaw)."""
    from agents.feedback import LOCKED, RADIAL

    law = _law()
    y = [[0.006, 0.006], [0.001, -0.001]]
    tau = _steps(law, y, 49)
    assert np.all(tau == 0.0) and np.all(law.state == RADIAL)
    tau = _steps(law, y, 2)
    assert law.state.tolist() == [LOCKED, RADIAL]
    np.testing.assert_allclose(tau[0], -(3.0 - 1.0) * K7 * DPSI[0])
    assert tau[1] == 0.0
    # both wheelsets at the flange but on opposite sides, or above the speed limit: no lock
    law2, law3 = _law(), _law(max_speed_m_s=10.0)
    _steps(law2, [[0.006, -0.006], [0.006, -0.006]], 100)
    _steps(law3, [[0.006, 0.006], [0.006, 0.006]], 100, speed=11.0)
    assert np.all(law2.state == RADIAL) and np.all(law3.state == RADIAL)


def test_flange_lock_hard_stop_test_reverts_it_for_the_curve_and_tangent_resets_it():
    from agents.feedback import BLOCKED, LOCKED, RADIAL

    # a wheelset moving further out than at the lock (by more than out_m, 1.5 mm) was not at a
    # stop (its flange) but on its tread: the pair reverts to the radial PI for the curve
    law = _law()
    _steps(law, [[0.005, 0.005], [0.006, 0.006]], 51)
    assert np.all(law.state == LOCKED)
    tau = _steps(law, [[0.005, 0.0064], [0.0065, 0.0074]], 1)  # 1.4 / 2 mm (pair I) and 0.5 / 1.4 mm out
    assert law.state.tolist() == [LOCKED, LOCKED]
    tau = _steps(law, [[0.005, 0.0066], [0.0065, 0.0074]], 1)  # pair I's rear 1.6 mm further out
    assert law.state.tolist() == [BLOCKED, LOCKED]
    assert tau[0] == 0.0 and tau[1] == pytest.approx(-2.0 * K7 * DPSI[1])  # radial PI at the radial yaw; locked
    _steps(law, [[0.006, 0.006], [0.006, 0.006]], 200)  # blocked for the rest of the curve
    assert law.state.tolist() == [BLOCKED, LOCKED]
    _steps(law, [[0.006, 0.006], [0.006, 0.006]], 1, kappa=np.zeros(2))  # tangent track resets both
    assert np.all(law.state == RADIAL)
    # unlock: both within off_m (3 mm) for off_s (1 s), then the hold starts again
    law = _law()
    _steps(law, [[0.006, 0.006], [0.006, 0.006]], 51)
    _steps(law, [[0.002, -0.004], [0.006, -0.004]], 49)  # pair I: both off the left flange
    assert law.state.tolist() == [LOCKED, LOCKED]
    _steps(law, [[0.002, 0.001], [0.006, -0.004]], 51)
    assert law.state.tolist() == [RADIAL, LOCKED]


def test_flange_passive_leaves_a_pair_at_one_flange_to_the_eq7_spring():
    """The registry's feedback_flange_passive / feedback_stiffness_flange_passive (FlangeLock
    factor 1): the plain PI until both wheelsets of a pair have run at one flange for the hold,
    then that pair gets the eq.-(7) spring alone (torque 0 over the spring; commanded stiffness
    k7) although its radial error would drive the PI; the other pair keeps the PI."""
    from agents.feedback import LOCKED, RADIAL, FeedbackController

    for name, mode in (("feedback_flange_passive", "torque"), ("feedback_stiffness_flange_passive", "stiffness")):
        ctrl = R.make_controller(name)
        assert isinstance(ctrl, FeedbackController) and ctrl.action_mode == mode and ctrl.lock.factor == 1.0
    law, plain = _law(factor=1.0), FeedbackLaw(b_m=[0.9, 0.9], k7_N_m_per_rad=[K7, K7], dt_s=0.02)
    stiff = _law(factor=1.0)
    dpsi = DPSI + 1e-3  # 1 mrad off radial: the PI acts
    y = np.array([[0.006, 0.006], [0.001, -0.001]])
    for i in range(60):
        tau, tau_plain = law.torque(dpsi, CURVE, np.zeros(2), 11.0, y), plain.torque(dpsi, CURVE, np.zeros(2), 11.0, y)
        k = stiff.stiffness(dpsi, CURVE, np.zeros(2), 11.0, y)
        if i < 49:
            np.testing.assert_array_equal(tau, tau_plain)
    assert law.state.tolist() == [LOCKED, RADIAL] and stiff.state.tolist() == [LOCKED, RADIAL]
    assert tau[0] == 0.0 and tau_plain[0] < -100.0  # the plain PI pushes back; the locked pair does not
    assert tau[1] != 0.0 and k[0] == K7 and k[1] != K7


def test_flange_bias_adds_its_torque_toward_the_lock_side_only_while_locked():
    """FlangeLock.bias_Nm (scripts/flange_bias_study.py, docs/control.md section 13): pair I at the
    left flange, pair II at the right one, both locked after the hold: each gets bias x its lock's
    side (+1 left) over what the same lock without the bias commands; nothing before the lock,
    nothing once tangent track has reset it; torque mode only."""
    from agents.feedback import LOCKED, FlangeLock

    biased, plain = _law(factor=1.0, bias_Nm=4000.0), _law(factor=1.0)
    y = [[0.006, 0.006], [-0.006, -0.006]]
    dpsi = DPSI + 1e-3  # off radial: the PI acts before the lock
    for i in range(60):
        tb = biased.torque(dpsi, CURVE, np.zeros(2), 11.0, np.asarray(y))
        tp = plain.torque(dpsi, CURVE, np.zeros(2), 11.0, np.asarray(y))
        if i < 49:
            np.testing.assert_array_equal(tb, tp)
    assert biased.state.tolist() == [LOCKED, LOCKED]
    np.testing.assert_allclose(tb - tp, [4000.0, -4000.0])
    tb = biased.torque(dpsi, np.zeros(2), np.zeros(2), 11.0, np.asarray(y))
    tp = plain.torque(dpsi, np.zeros(2), np.zeros(2), 11.0, np.asarray(y))
    np.testing.assert_array_equal(tb, tp)
    with pytest.raises(ValueError, match=r"FlangeLock.bias_Nm must be in \[-15000, 15000\]"):
        FlangeLock(bias_Nm=2e4)
    with pytest.raises(ValueError, match="bias_Nm is a torque: torque mode only"):
        FeedbackController("stiffness", lock=FlangeLock(bias_Nm=1000.0))


def test_flange_lock_with_an_attack_angle_test_locks_only_a_pair_that_wears_its_flange():
    """FlangeLock.alpha_min_rad: both pairs at the left flange for the hold, pair I with estimated
    attack angles of 8 mrad, pair II of 1 mrad (on its tread near the flange): only pair I locks,
    once the first-order mean over hold_s has risen past 5 mrad."""
    from agents.feedback import LOCKED, RADIAL

    law = _law(factor=1.0, bias_Nm=4000.0, alpha_min_rad=0.005)
    y = np.full((2, 2), 0.006)
    alpha = np.array([[0.008, -0.008], [0.001, 0.001]])
    for _ in range(200):
        law.torque(DPSI, CURVE, np.zeros(2), 11.0, y, alpha)
    assert law.state.tolist() == [LOCKED, RADIAL]
    with pytest.raises(ValueError, match="alpha_min_rad or alpha_max_rad > 0 needs alpha_pair"):
        _law(alpha_min_rad=0.005).torque(DPSI, CURVE, np.zeros(2), 11.0, y)


def test_flange_lock_rejects_values_out_of_range_and_needs_the_displacements():
    from agents.feedback import FlangeLock

    with pytest.raises(ValueError, match=r"FlangeLock.factor must be in \[0, 3\]"):
        FlangeLock(factor=4.0)
    with pytest.raises(ValueError, match="FlangeLock.on_m"):
        FlangeLock(on_m=0.0)
    with pytest.raises(ValueError, match="needs y_pair"):
        _law().torque(DPSI, CURVE, np.zeros(2), 11.0)
    with pytest.raises(ValueError, match="lock must be a FlangeLock or None"):
        FeedbackController(lock={"factor": 3.0})


def test_release_count_of_wear_floor():
    """scripts/wear_floor.py counts a pair as freed where one wheelset keeps at most a third of the
    smaller eq.-(7) wear of both (both above 500 N)."""
    wf = load_script("wear_floor")
    eq7 = [3000.0, 2700.0, 3000.0, 400.0]
    assert wf.released_pairs(eq7, [90.0, 2800.0, 2900.0, 50.0], [(0, 1), (2, 3)]) == 1  # pair II: eq. 7 below 500 N
    assert wf.released_pairs(eq7, [901.0, 2800.0, 1000.0, 1000.0], [(0, 1), (2, 3)]) == 0  # 901 > 2700 / 3
    assert wf.released_pairs(eq7, [3000.0, 899.0, 3000.0, 50.0], [(0, 1), (2, 3)]) == 1  # the rear one, 899 < 900


# --- the setpoint probe (agents/feedback.py SetpointProbe, docs/control.md section 12) ---


def _probe_law(**probe):
    from agents.feedback import SetpointProbe

    return FeedbackLaw(b_m=[0.9, 0.9], k7_N_m_per_rad=[K7, K7], dt_s=0.02, probe=SetpointProbe(**probe))


def _probe_steps(law, y, n, alpha=0.01, kappa=CURVE):
    """n steps with both pairs' wheelsets at y (pairs, 2) [m] and attack angles alpha [rad] (a
    number or (pairs, 2)); the torque of the last."""
    a = np.broadcast_to(np.asarray(alpha, dtype=float), (2, 2))
    for _ in range(n):
        tau = law.torque(DPSI, kappa, np.zeros(2), 11.0, np.asarray(y, dtype=float), a)
    return tau


TREAD = [[0.002, 0.002], [0.002, 0.002]]  # both pairs on the tread (no lock)
AT = [[0.006, 0.006], [0.006, 0.006]]  # both pairs at the left flange
SPLIT = [[-0.002, 0.006], [0.006, 0.006]]  # pair I: its front wheelset off the flange, the rear one at it


def _locked_probe():
    """A probe whose two pairs have just locked: 2 s at 10 mrad of attack (the first-order mean
    of |alpha| is 9.5 mrad at the lock), the last 1 s of it at the left flange."""
    from agents.feedback import IDLE, TRIAL

    law = _probe_law()
    _probe_steps(law, TREAD, 100)
    _probe_steps(law, AT, 49)
    assert np.all(law.probe_state.phase == IDLE) and np.all(law.probe_state.setpoint == 0.0)
    _probe_steps(law, AT, 1)  # the lock, and the ramp's first step (0.016 / 50 per 0.02 s step)
    assert law.probe_state.phase.tolist() == [TRIAL, TRIAL]
    np.testing.assert_allclose(law.probe_state.alpha_at_lock, 0.01 * (1 - 0.98**150), rtol=1e-9)
    return law


def test_setpoint_probe_keeps_the_sign_that_takes_a_wheelset_off_the_flange():
    """After the lock each pair ramps to -16 mrad (over 1 s) and holds it 3 s. Pair I splits with
    smaller attack angles: it holds -16 mrad. Pair II frees nothing: it tries +16 mrad the same
    way, then gives up (radial for the curve)."""
    from agents.feedback import DONE, HOLD, IDLE, TRIAL, TRIAL_OTHER

    law = _locked_probe()
    st = law.probe_state
    np.testing.assert_allclose(st.setpoint, [-0.00032, -0.00032], rtol=1e-9)
    _probe_steps(law, AT, 24)
    np.testing.assert_allclose(st.setpoint, [-0.008, -0.008], rtol=1e-9)
    _probe_steps(law, AT, 25)  # the ramp is over; the trial's 3 s start
    np.testing.assert_allclose(st.setpoint, [-0.016, -0.016], rtol=1e-9)
    assert np.all(st.timer == 0.0)
    alpha = [[0.006, 0.006], [0.01, 0.01]]
    _probe_steps(law, SPLIT, 140, alpha)  # 2.8 s of the trial
    assert st.phase.tolist() == [TRIAL, TRIAL]
    _probe_steps(law, SPLIT, 20, alpha)
    assert st.phase.tolist() == [HOLD, TRIAL_OTHER]
    tau = _probe_steps(law, SPLIT, 320, alpha)  # pair II: 2 s of ramp to +16 mrad, 3 s unfreed, 1 s back
    assert st.phase.tolist() == [HOLD, DONE]
    np.testing.assert_allclose(st.setpoint, [-0.016, 0.0], atol=1e-12)
    # at the radial yaw e = -setpoint x sign(kappa) = -16 mrad (sign(kappa) = -1): the PI's torque
    # -kp e - ki int(e) pushes pair I's relative yaw toward radial + 16 mrad
    assert tau[0] > law.kp * 0.016
    # the hold is lost when both wheelsets are back at the lock's flange for trial_s (3 s)
    _probe_steps(law, AT, 140)
    assert st.phase[0] == HOLD
    _probe_steps(law, AT, 20)
    assert st.phase[0] == DONE
    _probe_steps(law, AT, 1, kappa=np.zeros(2))  # tangent track resets both pairs
    assert np.all(st.phase == IDLE) and np.all(st.setpoint == 0.0)


def test_setpoint_probe_keeps_no_split_that_is_brief_or_raises_the_attack_angles():
    """Pair I splits only for the last 0.2 s of its trial (split_s is 0.5 s); pair II splits for
    the whole trial but its attack angles rise to 15 mrad (more than 1.1 x the 9.5 mrad at the
    lock): both try the other sign. At the flange with small attack angles (a tread position
    near it) the probe does not start."""
    from agents.feedback import IDLE, TRIAL_OTHER

    law = _locked_probe()
    _probe_steps(law, [[0.006, 0.006], [-0.002, 0.006]], 189, [[0.01, 0.01], [0.015, 0.015]])
    _probe_steps(law, [[-0.002, 0.006], [-0.002, 0.006]], 20, [[0.01, 0.01], [0.015, 0.015]])
    assert law.probe_state.phase.tolist() == [TRIAL_OTHER, TRIAL_OTHER]
    law = _probe_law()
    _probe_steps(law, AT, 300, alpha=0.003)
    assert np.all(law.probe_state.phase == IDLE) and np.all(law.probe_state.setpoint == 0.0)


def test_setpoint_probe_aborts_and_rejects_bad_values():
    from agents.feedback import DONE, TRIAL, SetpointProbe

    law = _probe_law(first_sign=1.0)
    _probe_steps(law, [[0.005, 0.005], [0.005, 0.005]], 50)
    _probe_steps(law, [[0.005, 0.0064], [0.005, 0.0066]], 1)  # pair II's rear 1.6 mm further out: not a stop
    assert law.probe_state.phase.tolist() == [TRIAL, DONE]
    _probe_steps(law, [[-0.005, -0.0046], [0.005, 0.005]], 1)  # pair I's common mode moved to the other flange
    assert law.probe_state.phase.tolist() == [DONE, DONE]
    for kw, match in (({"magnitude_rad": 0.1}, r"SetpointProbe.magnitude_rad must be in \[0, 0.05\]"),
                      ({"first_sign": 0.5}, "first_sign must be -1 or"), ({"trial_s": 0.0}, "trial_s"),
                      ({"alpha_min_rad": -0.001}, "alpha_min_rad")):
        with pytest.raises(ValueError, match=match):
            SetpointProbe(**kw)
    with pytest.raises(ValueError, match="needs y_pair"):
        law.torque(DPSI, CURVE, np.zeros(2), 11.0)
    with pytest.raises(ValueError, match="needs alpha_pair"):
        law.torque(DPSI, CURVE, np.zeros(2), 11.0, np.zeros((2, 2)))
    with pytest.raises(ValueError, match="not both"):
        FeedbackController(lock=R.make_controller("feedback_flange_passive").lock, probe=SetpointProbe())
    assert FeedbackController(probe=SetpointProbe()).describe()["setpoint_probe"]["magnitude_rad"] == 0.016


def test_attack_angle_estimate_from_the_sensors_follows_the_simulator_on_a_curve():
    """FeedbackController.attack_angles (the frames' yaw to their car bodies minus a radial
    wheelset's) against the simulator's yaw to the track tangent on the circular part of a tight
    curve, where the radial term kappa x (position ahead of the car's centre) is 10-40 mrad. The
    pairs are locked (two_axle coupling, actuator at zero): the wheelsets are far from radial."""
    sc = Scenario(name="tight", track="curve", radius_m=150.0, speed_kmh=30.0, cant_mm=0.0, tangent_m=30.0,
                  transition_m=20.0, curve_m=50.0, tangent_after_m=10.0)
    ctrl = FeedbackController("torque")
    env = gym.make("irw_gym/CoupledBogie-v0", scenario=sc, **{**ctrl.env_kwargs, "coupling": "two_axle"})
    u = env.unwrapped
    obs, _ = env.reset(seed=0)
    ctrl.bind(env)
    pairs, irw = np.array(u.layout.coupling_irw_pairs), list(u.layout.irw_wheelsets)
    sl = u.observation_structure["curvature"]
    errors, truth = [], []
    for _ in range(600):
        obs, _, term, trunc, _ = env.step(np.zeros(u.action_space.shape, dtype=np.float32))
        assert not term
        if np.all(np.abs(np.abs(obs[sl] * u.obs_table.scale[sl]) - 1 / 150.0) < 1e-6):  # both pairs on the circle
            true = u.sim.yaw_relative()[irw][pairs]
            errors.append(ctrl.attack_angles(obs) - true)
            truth.append(true)
        if trunc:
            break
    errors, truth = np.abs(errors), np.abs(truth)
    assert len(errors) > 100
    assert np.median(truth) > 4e-3  # the test means something: attack angles well above the error
    assert np.median(errors) < 1e-3 and np.percentile(errors, 90) < 2.5e-3


def test_flange_lock_study_builds_its_controllers_and_keeps_an_existing_file(tmp_path, capsys):
    """scripts/flange_lock_study.py: every row builds its controller (the probe rows with their
    SetpointProbe fields), and an existing --json or --figure is refused before any run."""
    from agents.feedback import SetpointProbe

    fls = load_script("flange_lock_study")
    for label, (mode, factor, probe) in fls.CONTROLLERS.items():
        ctrl = fls._controller(label)
        assert ctrl.name == label and ctrl.action_mode == mode
        assert (ctrl.lock is None) == (factor is None) and ctrl.probe == (None if probe is None else SetpointProbe(**probe))
    saved = tmp_path / "study.json"
    saved.write_text("a user's file")
    assert fls.main(["--json", str(saved), "--draws", "1"]) == 2
    assert saved.read_text() == "a user's file" and "--json" in capsys.readouterr().err
