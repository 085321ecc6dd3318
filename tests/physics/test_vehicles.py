"""The vehicle seam: registry, layouts of three_car and five_car, a toy vehicle, counts from the layout."""

from __future__ import annotations

import re
from pathlib import Path

import mujoco
import numpy as np
import pytest

from irw_gym.physics import metrics
from irw_gym.physics.params import GRAVITY_M_S2, ParameterError, VehicleParams
from irw_gym.physics.scenario import PAPER_CURVE
from irw_gym.physics.simulator import History, Simulator
from irw_gym.physics.theory import k_psi_eq7
from irw_gym.physics.track import Track
from irw_gym.physics.vehicles import (build_vehicle, register_vehicle, resolve_vehicle, unregister_vehicle,
                                      vehicle_names)
from irw_gym.physics.vehicles.articulated import build_articulated_train

ROOT = Path(__file__).resolve().parents[2]

# The three-car model as it was before the vehicle seam (names in model order): the seam must
# not change it (same bodies, joints, actuators, in the same order; the compiled model of
# that commit and of this one were byte-identical, mj_saveModel). Since 2026-12-21 every
# wheelset has a longitudinal and a yaw creep damper too (irw_gym.physics.contact).
THREE_CAR_BODIES = (
    "world car1 car2 car3 bogieA_frame bogieA_ws1_carrier bogieA_ws1_rotor bogieA_ws2_carrier bogieA_ws2_rotor "
    "bogie1_frame bogie1_bridge bogie1_wheel_left bogie1_wheel_right bogie2_frame bogie2_bridge bogie2_wheel_left "
    "bogie2_wheel_right bogie3_frame bogie3_bridge bogie3_wheel_left bogie3_wheel_right bogie4_frame bogie4_bridge "
    "bogie4_wheel_left bogie4_wheel_right bogieB_frame bogieB_ws1_carrier bogieB_ws1_rotor bogieB_ws2_carrier "
    "bogieB_ws2_rotor").split()
THREE_CAR_ACTUATORS = (
    "couplingI_spring couplingI_actuator couplingII_spring couplingII_actuator bogieA_ws1_creep_lat "
    "bogieA_ws1_creep_lon bogieA_ws1_creep_yaw bogieA_ws1_rotor_creep_spin bogieA_ws2_creep_lat "
    "bogieA_ws2_creep_lon bogieA_ws2_creep_yaw bogieA_ws2_rotor_creep_spin bogie1_creep_lat bogie1_creep_lon "
    "bogie1_creep_yaw bogie1_wheel_left_creep_spin bogie1_wheel_right_creep_spin bogie2_creep_lat "
    "bogie2_creep_lon bogie2_creep_yaw bogie2_wheel_left_creep_spin bogie2_wheel_right_creep_spin "
    "bogie3_creep_lat bogie3_creep_lon bogie3_creep_yaw bogie3_wheel_left_creep_spin "
    "bogie3_wheel_right_creep_spin bogie4_creep_lat bogie4_creep_lon bogie4_creep_yaw "
    "bogie4_wheel_left_creep_spin bogie4_wheel_right_creep_spin bogieB_ws1_creep_lat bogieB_ws1_creep_lon "
    "bogieB_ws1_creep_yaw bogieB_ws1_rotor_creep_spin bogieB_ws2_creep_lat bogieB_ws2_creep_lon "
    "bogieB_ws2_creep_yaw bogieB_ws2_rotor_creep_spin").split()


def _names(m, obj, n):
    return [mujoco.mj_id2name(m, obj, i) for i in range(n)]


def test_registry_lists_the_shipped_vehicles_and_rejects_unknown_names():
    assert vehicle_names()[:2] == ["three_car", "five_car"]
    with pytest.raises(ValueError, match="seven_car"):
        resolve_vehicle("seven_car")
    with pytest.raises(ValueError, match="three_car"):
        Simulator(vehicle="seven_car")


def test_three_car_model_is_unchanged():
    m, layout = build_vehicle("three_car")
    assert _names(m, mujoco.mjtObj.mjOBJ_BODY, m.nbody) == THREE_CAR_BODIES
    assert _names(m, mujoco.mjtObj.mjOBJ_ACTUATOR, m.nu) == THREE_CAR_ACTUATORS
    assert (m.nq, m.nv, m.ngeom, m.nsite) == (121, 106, 29, 29)  # a site on every rotor: its spin damper
    assert (layout.n_wheelsets, layout.n_irw, layout.n_couplings) == (8, 4, 2)
    assert layout.car_bodies == ("car1", "car2", "car3")
    assert [(c.name, c.front_frame, c.rear_frame) for c in layout.couplings] == [
        ("couplingI", "bogie1_frame", "bogie2_frame"), ("couplingII", "bogie3_frame", "bogie4_frame")]
    assert [(c.front_wheelset, c.rear_wheelset) for c in layout.couplings] == [(2, 3), (4, 5)]


def test_five_car_layout():
    p = VehicleParams()
    m, layout = build_vehicle("five_car")
    irw = [layout.wheelsets[k] for k in layout.irw_wheelsets]
    assert layout.n_wheelsets == 12 and [w.name for w in irw] == [f"bogie{i}" for i in range(1, 9)]
    assert [w.name for w in layout.wheelsets if not w.irw] == ["bogieA_ws1", "bogieA_ws2", "bogieB_ws1", "bogieB_ws2"]
    assert layout.car_bodies == tuple(f"car{k}" for k in range(1, 6))
    assert [c.name for c in layout.couplings] == ["couplingI", "couplingII", "couplingIII", "couplingIV"]
    for k, c in enumerate(layout.couplings):
        front, rear = layout.wheelsets[c.front_wheelset], layout.wheelsets[c.rear_wheelset]
        assert (front.name, rear.name) == (f"bogie{2 * k + 1}", f"bogie{2 * k + 2}")
        assert (c.front_frame, c.rear_frame) == (front.frame, rear.frame)
        assert front.car == f"car{k + 1}" and rear.car == f"car{k + 2}"  # the pair sits under articulation k+1
        assert c.k_psi_eq7_N_m_per_rad == pytest.approx(k_psi_eq7(p), rel=1e-15)
    # geometry: the pair 2 b apart, the supports of every car 2 l apart
    x = {w.name: w.x_nominal_m for w in layout.wheelsets}
    g = p.geometry
    assert x["bogie1"] - x["bogie2"] == pytest.approx(2 * g.b_m) and x["bogie2"] - x["bogie3"] == pytest.approx(2 * g.l_m)
    span = 5 * 2 * g.l_m + 4 * 2 * g.b_m + 2 * g.conventional_semi_wheelbase_m
    assert x["bogieA_ws1"] - x["bogieB_ws2"] == pytest.approx(span)
    assert layout.length_m == pytest.approx(span + g.conventional_semi_wheelbase_m)
    total = (5 * p.car.mass_kg + 8 * (p.irw_frame.mass_kg + p.irw_bridge.mass_kg + 2 * p.irw_wheel.mass_kg)
             + 2 * p.conventional_frame.mass_kg + 4 * p.solid_wheelset.mass_kg)
    assert m.body_subtreemass[0] == pytest.approx(total)


def test_five_car_starts_in_static_equilibrium_and_runs_clean():
    sim = Simulator(track=Track.tangent(100.0), vehicle="five_car")
    Q = sim.wheel_quantities()["Q_N"]
    assert Q.shape == (12, 2) and Q.sum() == pytest.approx(sim.model.body_subtreemass[0] * GRAVITY_M_S2, rel=2e-3)
    assert sim.step(int(1.0 / sim.dt))
    np.testing.assert_allclose(sim.wheel_quantities()["Q_N"], Q, rtol=0.01)
    assert all(sim.data.warning[i].number == 0 for i in range(len(sim.data.warning)))
    assert sim.coupling_relative_yaw().shape == (4,) and sim.frame_yaw_rates().shape == (8,)
    assert sim.command_range()[1] > 0 and sim.set_command(np.zeros(4)) is None


def test_a_toy_vehicle_in_a_few_lines():
    """A two-car train (one coupled pair) is one builder plus one register call."""
    register_vehicle("toy_two_car", lambda p, mode: build_articulated_train(p, 2, mode, name="toy_two_car"))
    try:
        assert "toy_two_car" in vehicle_names()
        sim = Simulator.from_scenario(PAPER_CURVE, vehicle="toy_two_car")
        assert sim.layout.n_couplings == 1 and sim.wheelset_irw.sum() == 2 and len(sim.wheelset_names) == 6
        sim.set_command([100.0])
        assert sim.step(200)
        h = History(sim)
        h.append(sim)
        a = h.arrays()
        assert a["coupling_yaw"].shape == (1, 1) and a["Q"].shape == (1, 6, 2)
    finally:
        unregister_vehicle("toy_two_car")
    assert "toy_two_car" not in vehicle_names()


def test_vehicle_yaml_names_the_vehicle_and_its_parameters(tmp_path):
    f = tmp_path / "heavy.yaml"
    f.write_text("vehicle: five_car\ncar:\n  mass_kg: 13000.0\n")
    name, p = resolve_vehicle(str(f))
    assert name == "five_car" and p.car.mass_kg == 13000.0
    plain = tmp_path / "plain.yaml"
    plain.write_text("car:\n  mass_kg: 12000.0\n")
    assert resolve_vehicle(plain)[0] == "three_car"
    bad = tmp_path / "bad.yaml"
    bad.write_text("vehicle: nine_car\n")
    with pytest.raises(ParameterError, match="nine_car"):
        resolve_vehicle(bad)
    with pytest.raises(ValueError, match="give the parameters once"):
        resolve_vehicle(plain, VehicleParams())


def test_history_shapes_come_from_the_layout_and_rates_match_the_yaw():
    sim = Simulator.from_scenario(PAPER_CURVE.replace(curve_m=20.0, tangent_after_m=5.0), vehicle="five_car")
    empty = History(sim).arrays()
    assert empty["s"].shape == (0, 12) and empty["wear"].shape == (0, 12, 2) and empty["coupling_yaw_rate"].shape == (0, 4)
    sim.step(int(7.0 / sim.dt))  # the front pairs enter the transition
    h = History(sim)
    for _ in range(200):
        sim.step(1)
        h.append(sim)
    a = h.arrays()
    assert a["coupling_yaw"].shape == (200, 4)
    rate = np.gradient(a["coupling_yaw"], a["t"], axis=0)[5:-5]
    scale = np.abs(a["coupling_yaw_rate"]).max()
    assert scale > 1e-4  # the pairs are turning
    np.testing.assert_allclose(a["coupling_yaw_rate"][5:-5], rate, atol=0.02 * scale)


def test_history_records_nothing_after_divergence():
    sim = Simulator(track=Track.tangent(100.0))
    h = History(sim)
    assert h.append(sim) and len(h) == 1
    sim.data.qvel[0] = float("nan")
    sim.step(5)
    assert sim.diverged and not h.append(sim) and len(h) == 1


def test_y_over_q_uses_the_one_load_threshold():
    """Y/Q only on loaded wheels: Q <= 1 kN gives 0 (it was 1 N in the simulator, 1 kN elsewhere)."""
    assert metrics.YQ_MIN_LOAD_N == 1000.0
    np.testing.assert_array_equal(metrics.y_over_q([300.0, 300.0, 300.0], [500.0, 1000.0, 3000.0]), [0.0, 0.0, 0.1])
    sim = Simulator(track=Track.tangent(100.0))
    from irw_gym.physics import contact as K

    sim.out_w[0, K.OW_Q] = 600.0  # a nearly unloaded wheel
    sim.out_w[0, K.OW_Y] = 400.0
    assert sim.wheel_quantities()["Y_over_Q"][0, 0] == 0.0


def test_counts_and_indices_are_not_spelled_out():
    """The simulator, the env and the renderer take names and counts from the layout: no
    car1..car3, articulation<k>, bogie<...> name building and no 4/2 wheelset literals."""
    pattern = re.compile(r"""["'](car\d|articulation\d?|bogie\{?[\dAB]?|coupling(I|II)\b)|\{[^}]*\}_frame|rates\[\d\]""")
    for rel in ("irw_gym/physics/simulator.py", "irw_gym/envs/steering.py", "irw_gym/envs/observations.py",
                "irw_gym/envs/rewards.py", "irw_gym/envs/termination.py", "irw_gym/envs/rendering.py",
                "irw_gym/envs/actions.py"):
        code = [ln for ln in (ROOT / rel).read_text().splitlines() if not ln.lstrip().startswith("#")]
        hits = [ln for ln in code if pattern.search(ln) and '"""' not in ln]
        assert not hits, (rel, hits)
