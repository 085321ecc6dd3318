"""The actuators' site transmissions in compiled code (contact.site_transmissions) against
MuJoCo's own: the simulator that lets MuJoCo compute every site transmission (the reference,
``compiled_transmission=False``) and the one that gives MuJoCo joint transmissions and writes
the site transmissions itself must run the same trajectories bit for bit."""

import pickle

import mujoco
import numpy as np
import pytest

from irw_gym.physics import contact as K
from irw_gym.physics.scenario import Scenario, named_scenario
from irw_gym.physics.simulator import Simulator

# a canted curve with transitions and irregular track: yawed, rolled and pitched frames,
# carriers and rotors, so that no Jacobian entry is exactly zero by symmetry
CANTED = Scenario(track="curve", radius_m=150.0, speed_kmh=35.0, cant_mm=80.0, tangent_m=30.0, transition_m=25.0,
                  curve_m=40.0, tangent_after_m=10.0, irregularity="ore-high", seed=3,
                  initial_offset_m=0.003)


def _pair(scenario, **kw):
    ref = Simulator.from_scenario(scenario, compiled_transmission=False, **kw)
    sim = Simulator.from_scenario(scenario, **kw)
    return ref, sim


def _state(sim):
    d = sim.data
    return np.concatenate([d.qpos, d.qvel, d.act, d.actuator_length, d.actuator_force, sim.out_w.ravel(),
                           sim.out_ws.ravel()])


def test_the_simulator_uses_compiled_transmissions_and_the_reference_does_not():
    ref, sim = _pair(CANTED, coupling="coupled")
    assert sim.compiled_transmission and not ref.compiled_transmission
    m = sim.model
    assert np.all(m.actuator_trntype == mujoco.mjtTrn.mjTRN_JOINT)
    assert np.all(ref.model.actuator_trntype == mujoco.mjtTrn.mjTRN_SITE)
    assert m.nJmom == ref.model.nJmom  # the capacity compiled for the site transmissions


@pytest.mark.parametrize("scenario,kw", [
    (CANTED, dict(coupling="coupled")),
    (CANTED, dict(coupling="single_axle", action_mode="stiffness")),  # gain on the coupling's length
    (named_scenario("s_curve"), dict(coupling="coupled", vehicle="five_car")),
])
def test_compiled_transmissions_give_mujocos_trajectory_bit_for_bit(scenario, kw):
    ref, sim = _pair(scenario, **kw)
    assert np.array_equal(_state(ref), _state(sim))  # after reset, incl. the coupling lengths and forces
    lo, hi = sim.command_range()
    rng = np.random.default_rng(7)
    curvature = 0.0
    for _ in range(50):  # 20 000 steps (10 s): through the transition into the curve
        u = lo + (hi - lo) * rng.uniform(0.4, 0.6, size=len(sim.coupling_act))  # around the middle of the range
        ref.set_command(u)
        sim.set_command(u)
        assert ref.step(400) and sim.step(400), ref.divergence_reason
        assert np.array_equal(_state(ref), _state(sim))
        curvature = max(curvature, float(np.abs(sim.out_ws[:, K.OS_CURV]).max()))
    assert curvature > 1.0 / 400.0
    # the rewritten actuator moments are MuJoCo's rows, entry for entry
    mujoco.mj_step1(ref.model, ref.data)
    mujoco.mj_step1(sim.model, sim.data)
    sim._forces()
    for a in range(sim.model.nu):
        ra, rb = ref.data.moment_rowadr[a], sim.data.moment_rowadr[a]
        na, nb = ref.data.moment_rownnz[a], sim.data.moment_rownnz[a]
        assert na == nb > 0
        assert np.array_equal(ref.data.moment_colind[ra:ra + na], sim.data.moment_colind[rb:rb + nb])
        assert np.array_equal(ref.data.actuator_moment[ra:ra + na], sim.data.actuator_moment[rb:rb + nb])
    np.testing.assert_allclose(sim.data.actuator_velocity, ref.data.actuator_velocity, rtol=1e-12, atol=1e-15)


def test_a_wrong_transmission_is_detected():
    """The comparison can fail: a sign error in one coupling's moment row changes the run."""
    ref, sim = _pair(CANTED, coupling="coupled")
    sim.trn_f[0, 5] = -sim.trn_f[0, 5]  # the first coupling spring's gear, as compiled
    ref.step(4000)
    sim.step(4000)
    assert not np.array_equal(_state(ref), _state(sim))


def test_pickled_simulator_keeps_its_compiled_transmissions():
    ref, sim = _pair(CANTED, coupling="coupled")
    sim.step(2000)
    ref.step(2000)
    clone = pickle.loads(pickle.dumps(sim))
    assert clone.compiled_transmission
    clone.step(2000)
    ref.step(2000)
    assert np.array_equal(_state(ref), _state(clone))


def test_an_unsupported_transmission_is_left_to_mujoco():
    """A reference-site actuator with a translational gear (not written out in compiled code):
    the whole model keeps MuJoCo's own site transmissions."""
    sim = Simulator.from_scenario(CANTED, coupling="coupled", compiled_transmission=False)
    m = sim.model
    m.actuator_gear[0] = [1.0, 0.0, 0.0, 0.0, 0.0, 1.0]  # the first coupling spring, now also translational
    sim._pack_transmission(True)
    assert not sim.compiled_transmission and len(sim.trn_i) == 0
    assert np.all(m.actuator_trntype == mujoco.mjtTrn.mjTRN_SITE)
