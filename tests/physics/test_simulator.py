"""The simulator's controls, sign conventions, symmetry and divergence guard."""

import math

import numpy as np
import pytest

from irw_gym.physics.params import VehicleParams
from irw_gym.physics.scenario import Scenario
from irw_gym.physics.simulator import Simulator
from irw_gym.physics.theory import k_psi_eq7
from irw_gym.physics.track import Track

SHORT_CURVE = Scenario(track="curve", radius_m=200.0, speed_kmh=40.0, cant_mm=60.0, tangent_m=40.0,
                       transition_m=30.0, curve_m=50.0, tangent_after_m=5.0)


def test_passive_spring_torque_is_minus_k_times_relative_yaw():
    sim = Simulator.from_scenario(SHORT_CURVE, coupling="coupled")
    sim.step(int(8.0 / sim.dt))  # into the curve
    yaw = sim.coupling_relative_yaw()
    assert np.all(yaw > 0.003)  # left curve: the front frame is turned further (2b/R = 9 mrad)
    np.testing.assert_allclose(sim.coupling_torque(), -k_psi_eq7() * yaw, rtol=1e-9)


def test_torque_actuator_follows_a_first_order_lag_and_its_limit():
    p = VehicleParams()
    sim = Simulator(track=Track.tangent(200.0), coupling="single_axle", action_mode="torque")
    sim.set_command([1000.0, -1000.0])
    n = int(round(p.coupling.lag_s / sim.dt))
    sim.step(n)
    # after one time constant a first-order lag reaches 1 - 1/e of the step
    np.testing.assert_allclose(sim.actuator_torque(), [1000 * (1 - math.exp(-1)), -1000 * (1 - math.exp(-1))], rtol=0.02)
    sim.set_command([1e9, -1e9])  # clipped to the torque limit
    sim.step(int(0.3 / sim.dt))
    np.testing.assert_allclose(sim.actuator_torque(), [p.coupling.torque_limit_Nm, -p.coupling.torque_limit_Nm], rtol=1e-3)


def test_stiffness_mode_acts_as_a_commanded_spring():
    sim = Simulator.from_scenario(SHORT_CURVE, coupling="single_axle", action_mode="stiffness")
    k_cmd = 2.0 * k_psi_eq7()
    sim.set_command([k_cmd, k_cmd])
    sim.step(int(8.0 / sim.dt))
    np.testing.assert_allclose(sim.actuator_torque(), -k_cmd * sim.coupling_relative_yaw(), rtol=1e-3)
    lo, hi = sim.command_range()
    assert lo == 0.0 and hi == pytest.approx(3.0 * k_psi_eq7())


def test_bad_commands_raise():
    sim = Simulator(track=Track.tangent(100.0))
    with pytest.raises(ValueError, match="shape"):
        sim.set_command([1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="finite"):
        sim.set_command([float("nan"), 0.0])
    with pytest.raises(ValueError, match="speed_kmh"):
        Simulator(track=Track.tangent(100.0), speed_kmh=500.0)
    with pytest.raises(ValueError, match="too short"):
        Simulator(track=Track.tangent(20.0))


def test_divergence_ends_the_run_with_an_explicit_flag():
    sim = Simulator(track=Track.tangent(100.0))
    sim.data.qvel[0] = float("nan")
    assert sim.step(10) is False
    assert sim.diverged and sim.divergence_reason and sim.divergence_kind in ("nonfinite", "mujoco")
    with pytest.raises(Exception, match="diverged"):
        sim.step(1)
    sim = Simulator(track=Track.tangent(100.0))
    sim.data.qpos[1] += 0.5  # the whole front car far off the track: a wheelset leaves the rails
    for name in ("bogieA_ws1_carrier",):
        import mujoco

        b = mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_BODY, name)
        sim.data.qpos[sim.model.jnt_qposadr[sim.model.body_jntadr[b]] + 1] += 0.5
    assert sim.step(5) is False and "lateral" in sim.divergence_reason and sim.divergence_kind == "lateral"


def test_the_divergence_guard_measures_from_the_irregular_track_not_the_design_line():
    # FRA class 1's alignment (wavelengths 1-80 m) reaches several centimetres, 0.1 m at its peaks
    # (a held-out envelope draw's R 119 m curve at 10 km/h ended as "diverged" at 0.1 m with every
    # wheelset within 5.5 mm of its rails). With the guard tightened to 20 mm, a train that follows
    # its rails on such a track runs on; thrown off them it still stops (the test above).
    p = VehicleParams().replace(**{"simulation.divergence_lateral_m": 0.02})
    sc = Scenario(track="tangent", tangent_m=140.0, speed_kmh=60.0, irregularity="fra-1", seed=3)
    sim = Simulator.from_scenario(sc, params=p, coupling="coupled")
    irr = sim.track.irregularities
    run = (irr.s > 40.0) & (irr.s < 100.0)
    assert np.abs(irr.alignment_m[run]).max() > 0.04  # the design line is far from the rails
    worst = 0.0
    while sim.wheelset_s()[0] < 100.0:
        assert sim.step(200), sim.divergence_reason
        worst = max(worst, float(np.abs(sim.lateral_displacements()).max()))
    assert worst < 0.01  # on its rails all the way


def test_mirror_symmetry_left_and_right_curves():
    res = {}
    for hand in ("left", "right"):
        sim = Simulator.from_scenario(SHORT_CURVE.replace(hand=hand), coupling="single_axle")
        sim.step(int(8.5 / sim.dt))
        res[hand] = (sim.attack_angles(), sim.lateral_displacements(), sim.coupling_relative_yaw())
    # the paper's angle of attack is hand-independent; lateral and relative yaw change sign
    np.testing.assert_allclose(res["left"][0], res["right"][0], atol=2e-5)
    np.testing.assert_allclose(res["left"][1], -res["right"][1], atol=2e-5)
    np.testing.assert_allclose(res["left"][2], -res["right"][2], atol=2e-5)


def test_initial_offset_places_every_wheelset():
    sim = Simulator(track=Track.tangent(100.0), initial_offset_m=0.004)
    np.testing.assert_allclose(sim.lateral_displacements(), 0.004, atol=1e-6)
    with pytest.raises(ValueError, match="initial_offset_m"):
        sim.reset(initial_offset_m=0.05)


@pytest.mark.parametrize("level", ["ore-high", "fra-4"])
def test_irregular_track_starts_undisturbed_and_runs(level):
    sc = SHORT_CURVE.replace(irregularity=level, seed=7)
    track = sc.build_track()
    irr = track.irregularities
    start = track.s < 40.0
    assert np.all(irr.alignment_m[start] == 0.0) and np.all(irr.gauge_m[start] == 0.0)
    assert np.std(irr.alignment_m[~start]) > 1e-4  # disturbed beyond the start
    sim = Simulator.from_scenario(sc, coupling="coupled")
    assert sim.step(int(6.0 / sim.dt)), sim.divergence_reason
    # the same seed gives the same track, another seed another one
    np.testing.assert_array_equal(sc.build_track().irregularities.vertical_m, irr.vertical_m)
    assert not np.array_equal(sc.replace(seed=8).build_track().irregularities.vertical_m, irr.vertical_m)


@pytest.mark.parametrize("coupling", ["single_axle", "two_axle", "coupled"])
def test_yaw_disturbance_decays_on_tangent(coupling):
    """vehicle.md: without enough longitudinal secondary damping the single-axle bogie's yaw
    mode (~2 Hz) grows into a flange-to-flange limit cycle; with cx = 10 kN s/m it decays."""
    import mujoco

    sim = Simulator(track=Track.tangent(250.0), speed_kmh=40.0, coupling=coupling)
    m, d = sim.model, sim.data
    for name in ("bogie1_frame", "bogie1_bridge"):
        b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)
        d.qvel[m.jnt_dofadr[m.body_jntadr[b]] + 5] += 0.05  # yaw rate kick [rad/s]
    peak = 0.0
    for _ in range(40):  # 8 s
        assert sim.step(400)
        peak = max(peak, abs(sim.attack_angles()[2]))
    assert peak > 1e-4  # the kick did disturb the wheelset
    tail = []
    for _ in range(10):  # 2 more seconds
        sim.step(400)
        tail.append(np.abs(sim.attack_angles()[2:6]).max())
    assert max(tail) < 0.2 * peak and max(tail) < 2e-4
    assert np.abs(sim.lateral_displacements()[2:6]).max() < 1e-3


def test_runs_are_bit_identical_and_survive_pickling():
    import pickle

    a = Simulator.from_scenario(SHORT_CURVE.replace(irregularity="ore-low", seed=3), coupling="coupled")
    b = Simulator.from_scenario(SHORT_CURVE.replace(irregularity="ore-low", seed=3), coupling="coupled")
    a.step(300)
    b.step(300)
    c = pickle.loads(pickle.dumps(a))
    for sim in (a, b, c):
        sim.set_command([500.0, -500.0])
        sim.step(3000)
    for other in (b, c):
        np.testing.assert_array_equal(a.data.qpos, other.data.qpos)
        np.testing.assert_array_equal(a.wheel_quantities()["Y_N"], other.wheel_quantities()["Y_N"])


# a canted irregular curve with an initial offset: every kind of state the run leaves behind
_RESTART = Scenario(track="curve", radius_m=150.0, speed_kmh=35.0, cant_mm=80.0, tangent_m=30.0, transition_m=25.0,
                    curve_m=40.0, tangent_after_m=10.0, irregularity="ore-high", seed=3, initial_offset_m=0.003)


def _every_state(sim) -> np.ndarray:
    d, m = sim.data, sim.model
    return np.concatenate([d.qpos, d.qvel, d.act, d.ctrl, d.actuator_length, d.actuator_force, d.qfrc_applied,
                           sim.out_w.ravel(), sim.out_ws.ravel(), sim.ws_s, sim.speed_state, sim.command,
                           m.actuator_gainprm.ravel(), m.actuator_biasprm.ravel(), [d.time]])


@pytest.mark.parametrize("kw", [dict(coupling="coupled"), dict(coupling="single_axle", action_mode="stiffness")])
def test_restart_is_a_freshly_built_simulator_bit_for_bit(kw):
    """After a run with other commands, a changed spring, another initial offset and a
    divergence, restart() gives a fresh simulator's state and then its trajectory, byte for byte."""
    fresh, used = Simulator.from_scenario(_RESTART, **kw), Simulator.from_scenario(_RESTART, **kw)
    lo, hi = used.command_range()
    rng = np.random.default_rng(1)
    for _ in range(20):
        used.set_command(lo + (hi - lo) * rng.uniform(0.0, 1.0, len(used.coupling_act)))
        used.step(400)
    used.set_coupling_stiffness(12345.0)
    used.reset(initial_offset_m=-0.01)
    used.data.qvel[:] = 1e6  # thrown off the rails
    assert not used.step(10) and used.diverged
    used.restart()
    assert not used.diverged and used.k_spring == fresh.k_spring
    assert _every_state(used).tobytes() == _every_state(fresh).tobytes()
    rng = np.random.default_rng(2)
    for _ in range(25):
        u = lo + (hi - lo) * rng.uniform(0.3, 0.7, len(used.coupling_act))
        fresh.set_command(u)
        used.set_command(u)
        assert fresh.step(400) and used.step(400)
        assert _every_state(used).tobytes() == _every_state(fresh).tobytes()


@pytest.mark.parametrize("speed_kmh, offset_m", [(5.0, 0.0), (8.0, 0.005), (15.0, 0.0)])
def test_an_irw_wheelset_rolls_freely_at_walking_pace(speed_kmh, offset_m):
    """A wheel on a free bearing carries no longitudinal creep force in steady rolling on
    tangent track (nothing drives or brakes it; no bearing friction in the model), at any
    speed. At walking pace one 0.5 ms step of a saturated contact spans the whole linear creep
    range; with the tangent creep coefficient alone in the implicit creep dampers, and no
    damper on the IRW bridge's yaw and surge, the wheels chattered between +-mu N (11.3 kN) from
    step to step, with |xi_x| = 0.02 m/s / V and up to 1.3 kN of IRW wear number on centred
    tangent track (irw_gym.physics.contact, "Stiff creep damping"). After 4 s (the 5 mm
    initial offset has mostly decayed) every IRW wheel's longitudinal creepage and force are
    those of free rolling, at every physics step."""
    from irw_gym.physics import contact as K

    sc = Scenario(track="tangent", speed_kmh=speed_kmh, tangent_m=60.0, initial_offset_m=offset_m)
    sim = Simulator.from_scenario(sc, coupling="coupled")
    sim.step(int(4.0 / sim.dt))
    irw = np.flatnonzero(sim.wheelset_irw)
    wheels = np.concatenate([2 * irw, 2 * irw + 1])
    n_static = sim.out_w[wheels, K.OW_Q]
    assert np.all(n_static > 2e4)  # every IRW wheel on its rail
    for k in range(40):  # over 40 consecutive physics steps (a chatter has period 2)
        sim.step(1)
        assert np.all(np.abs(sim.out_w[wheels, K.OW_XIX]) < 2e-4), sim.out_w[wheels, K.OW_XIX]
        assert np.all(np.abs(sim.out_w[wheels, K.OW_FX]) < 0.01 * 0.3 * n_static), sim.out_w[wheels, K.OW_FX]
