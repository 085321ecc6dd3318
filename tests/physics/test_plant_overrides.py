"""Scenario.vehicle_overrides and friction change the plant only (issue: scenarios that can
express the operating envelope)."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from irw_gym.physics import Scenario, ScenarioError, Simulator, VehicleParams, k_psi_eq7
from irw_gym.physics.scenario import load_scenario_file

SOFT = {"secondary_irw.kx_N_per_m": 96000.0}


def test_overrides_are_checked_against_the_parameter_tree():
    with pytest.raises(ScenarioError, match="unknown parameter 'secondary_irw.kx'"):
        Scenario(vehicle_overrides={"secondary_irw.kx": 1.0})
    with pytest.raises(ScenarioError, match=r"secondary_irw.kx_N_per_m = -1.0 is outside the allowed range \[0, 1e\+09\]"):
        Scenario(vehicle_overrides={"secondary_irw.kx_N_per_m": -1.0})
    with pytest.raises(ScenarioError, match="must be a number"):
        Scenario(vehicle_overrides={"secondary_irw.kx_N_per_m": "soft"})
    with pytest.raises(ScenarioError, match="must be a mapping"):
        Scenario(vehicle_overrides=[1.0])
    sc = Scenario(vehicle_overrides=SOFT)
    with pytest.raises(TypeError, match="read-only"):
        sc.vehicle_overrides["car.mass_kg"] = 1.0
    assert hash(sc) == hash(Scenario(vehicle_overrides=dict(SOFT)))


def test_pickle_round_trip():
    """Scenarios travel to worker processes (irw-eval --workers, the passive_best search)."""
    import pickle

    sc = Scenario(vehicle_overrides=SOFT, friction=0.2)
    back = pickle.loads(pickle.dumps(sc))
    assert back == sc and dict(back.vehicle_overrides) == SOFT and hash(back) == hash(sc)


def test_yaml_round_trip(tmp_path):
    p = tmp_path / "soft.yaml"
    p.write_text(yaml.safe_dump(Scenario(name="soft", friction=0.2, vehicle_overrides=SOFT).to_dict()))
    sc = load_scenario_file(p)
    assert dict(sc.vehicle_overrides) == SOFT and sc.friction == 0.2


def test_simulator_builds_the_plant_but_keeps_the_nominal_design():
    sc = Scenario(track="tangent", tangent_m=60.0, friction=0.2,
                  vehicle_overrides={**SOFT, "coupling.torque_limit_Nm": 5e3})
    sim = Simulator.from_scenario(sc, coupling="coupled", action_mode="stiffness")
    nominal = VehicleParams()
    assert sim.params.secondary_irw.kx_N_per_m == 96000.0 and sim.params.contact.friction == 0.2
    assert sim.nominal_params == nominal
    assert sim.k_spring == pytest.approx(k_psi_eq7(nominal))  # eq. 7 of the design, not of the plant
    assert sim.k_spring != pytest.approx(k_psi_eq7(sim.params))
    assert sim.command_range()[1] == pytest.approx(nominal.coupling.stiffness_max_factor * k_psi_eq7(nominal))
    # the plant's actuator has the plant's force limit
    act = sim.layout.couplings[0].command_actuator
    import mujoco

    aid = mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_ACTUATOR, act)
    assert sim.model.actuator_forcerange[aid, 1] == pytest.approx(5e3)


def test_a_softer_secondary_moves_the_eq7_bogie_off_radial():
    """eq. 7 is exact only for the vehicle it was computed from: with k_sx -20 % the same coupling
    leaves the IRW wheelsets of the paper's curve off radial (the plant deviation acts)."""
    base = Scenario(track="curve", radius_m=200.0, speed_kmh=40.0, cant_mm=60.0, tangent_m=40.0,
                    transition_m=20.0, curve_m=40.0, tangent_after_m=25.0)
    out = []
    for sc in (base, base.replace(vehicle_overrides=SOFT)):
        sim = Simulator.from_scenario(sc, coupling="coupled")
        irw = [w.irw for w in sim.layout.wheelsets]
        r0, r1 = sim.track.circular_ranges()[0]
        alpha = []
        while not sim.done:
            sim.step(40)
            s = sim.wheelset_s()
            if r0 + 10.0 <= s[irw].min() and s[irw].max() <= r1:
                alpha.append(np.abs(sim.attack_angles()[irw]).mean())
        out.append(float(np.mean(alpha)))
    assert out[0] < 1.5e-3 and out[1] > 2.0 * out[0]
