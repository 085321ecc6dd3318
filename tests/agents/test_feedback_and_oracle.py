"""The sensor-only feedback controller, the passive_best oracle's search, and the sensor-only rule
for every deployable controller (it runs with the simulator taken away from it)."""

from __future__ import annotations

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


def test_passive_best_searches_the_plant_and_uses_its_table():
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
