"""The MuJoCo stages the simulator skips (``vehicle.unused_stage_flags``) change no number:
the same run with them enabled is bit-identical; a model that has what a stage needs keeps it."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from irw_gym.physics.scenario import Scenario
from irw_gym.physics.simulator import Simulator
from irw_gym.physics.vehicle import unused_stage_flags

D = mujoco.mjtDisableBit
SKIPPED = D.mjDSBL_CONSTRAINT | D.mjDSBL_SPRING | D.mjDSBL_DAMPER | D.mjDSBL_SENSOR


def _state(sim: Simulator) -> bytes:
    d = sim.data
    return b"".join(np.ascontiguousarray(a).tobytes() for a in (d.qpos, d.qvel, d.qacc, d.act, sim.out_w, sim.out_ws))


@pytest.mark.parametrize("vehicle, model", [("three_car", "train"), ("five_car", "train"), (None, "irw_wheelset")])
def test_skipped_stages_change_no_number(vehicle, model):
    sc = Scenario(track="curve", radius_m=150.0, speed_kmh=40.0, cant_mm=40.0, tangent_m=60.0, transition_m=10.0,
                  curve_m=20.0, irregularity="fra-4", seed=2, initial_offset_m=0.003)
    kw = {"vehicle": vehicle} if vehicle else {"model": model}
    fast, full = Simulator.from_scenario(sc, coupling="coupled", **kw), Simulator.from_scenario(sc, coupling="coupled", **kw)
    assert fast.model.opt.disableflags & SKIPPED == SKIPPED
    full.model.opt.disableflags &= ~int(SKIPPED)  # every stage run
    rng = np.random.default_rng(0)
    for _ in range(30):
        u = rng.uniform(-5e3, 5e3, len(fast.coupling_names))
        fast.set_command(u), full.set_command(u)
        fast.step(40), full.step(40)
        assert _state(fast) == _state(full)


def test_a_model_with_what_a_stage_needs_keeps_it():
    spec = mujoco.MjSpec()
    body = spec.worldbody.add_body(name="b")
    body.add_joint(name="j", type=mujoco.mjtJoint.mjJNT_HINGE, limited=True, range=[-1, 1], damping=0.5)
    body.add_geom(size=[0.1, 0, 0])
    spec.add_sensor(name="s", type=mujoco.mjtSensor.mjSENS_JOINTPOS, objtype=mujoco.mjtObj.mjOBJ_JOINT, objname="j")
    m = spec.compile()
    assert unused_stage_flags(m) == 0  # contacts on, a limit, damping, a sensor
    m.opt.disableflags |= D.mjDSBL_CONTACT
    assert unused_stage_flags(m) == 0  # the limit still needs the constraint stage
