"""Speed of the physics core (a benchmark, not a test).

Prints, for the full train on the paper's R = 200 m / 40 km/h case on one core, medians of
one run (the machine is shared and noisy: compare numbers of the same run):
* simulator step [us] (Simulator.step: the compiled period of mj_step1 + force kernel +
  mj_step2) and its real-time factor (simulated seconds per wall second);
* bare mj_step of the same model from the same state [us]: MuJoCo alone, computing every
  transmission itself (the creep dampers as the site actuators they are; no force kernel,
  creep dampers off, no applied forces: the train falls freely), and the ratio simulator /
  bare mj_step;
* the parts: mj_step1 + mj_step2 in the simulator's state (creep dampers active, the
  kernel's last forces held: what MuJoCo costs inside the simulator, where it gets the
  actuators as cheap joint transmissions whose site transmissions the compiled code writes,
  irw_gym.physics.contact.site_transmissions), the compiled site transmissions,
  the force kernel alone and its split (springs / wheel-rail contact / speed controller +
  generalized forces), each in a compiled loop without Python in between;
* the simulator with MuJoCo's own site transmissions (``compiled_transmission=False``) and
  ``mj_transmission`` alone for both models;
* the real-time factor at the default time step and at the one chosen by the time-step
  study (docs/timestep_study.md), when they differ.

    python benchmarks/bench_physics.py [--repeats 7] [--steps 2000] [--dt-ms 0.5]

``--dt-ms`` runs the whole benchmark at another physics time step than the default.
"""

from __future__ import annotations

import argparse
import statistics
import time

import mujoco
from numba import njit

from irw_gym.physics import contact as K
from irw_gym.physics import stepper
from irw_gym.physics.params import CHOSEN_TIMESTEP_S, VehicleParams
from irw_gym.physics.scenario import PAPER_CURVE
from irw_gym.physics.simulator import Simulator


@njit(_nrt=False, error_model="numpy")
def _kernel_loop(n, part, xpos, xmat, xipos, cvel, subtree_com, rootid, act_vel, gainprm, biasprm,
                 sp_i, sp_f, wh_i, wh_f, ws_i, ws_s, tr, table, tmeta, hertz_tab, kalker_t, kalker_nu, kalker_tab,
                 prm, drive_b, drive_share, speed_state, frc, out_w, out_ws, cdof, body_dof0, dof_parent, qfrc, scratch):
    """The kernel (part 0) or one of its parts (1 springs, 2 wheel-rail, 3 speed controller and
    generalized forces) n times on the same state (ws_s and the speed integral restored)."""
    i0 = speed_state[0]
    for _ in range(n):
        speed_state[0] = i0
        if part == 0:
            K.step_kernel(xpos, xmat, xipos, cvel, subtree_com, rootid, act_vel, gainprm, biasprm,
                          sp_i, sp_f, wh_i, wh_f, ws_i, ws_s, tr, table, tmeta, hertz_tab, kalker_t, kalker_nu,
                          kalker_tab, prm, drive_b, drive_share, speed_state, frc, out_w, out_ws, cdof, body_dof0,
                          dof_parent, qfrc, scratch)
        elif part == 1:
            K.springs_kernel(xpos, xmat, xipos, cvel, subtree_com, rootid, sp_i, sp_f, frc)
        elif part == 2:
            K.wheel_rail_kernel(xpos, xmat, xipos, cvel, subtree_com, rootid, act_vel, gainprm, biasprm,
                                wh_i, wh_f, ws_i, ws_s, tr, table, tmeta, hertz_tab, kalker_t, kalker_nu, kalker_tab,
                                prm, frc, out_w, out_ws, scratch)
        else:
            K.speed_kernel(cvel, xmat, drive_b, drive_share, out_ws, prm, speed_state, frc)
            K.generalized_forces(frc, xipos, subtree_com, rootid, cdof, body_dof0, dof_parent, qfrc)


@njit(_nrt=False, error_model="numpy")
def _transmission_loop(n, trn_i, trn_f, xquat, site_xpos, site_xmat, qvel, rowadr, rownnz, colind, moment, act_len,
                       capacity, cdof, subtree_com, act_vel):
    for _ in range(n):
        K.site_transmissions(trn_i, trn_f, xquat, site_xpos, site_xmat, cdof, subtree_com, qvel, rowadr, rownnz, colind,
                             moment, act_len, act_vel, capacity)


@njit(_nrt=False)
def _mujoco_loop(step1, step2, m_addr, d_addr, n):
    for _ in range(n):
        step1(m_addr, d_addr)
        step2(m_addr, d_addr)


def _per_step(f, n: int) -> float:
    t0 = time.perf_counter()
    f(n)
    return (time.perf_counter() - t0) / n


def measure(sim: Simulator, ref: Simulator, steps: int, repeats: int) -> dict[str, float]:
    """Medians [s per step] of the simulator, bare mj_step (of ``ref``: the same simulator with
    MuJoCo's own transmissions) and the parts, interleaved."""
    m, d = sim.model, sim.data
    args = sim._bind_kernel()
    trn = sim._trn_args
    step1, step2 = stepper.step_functions()
    for part in range(4):  # compile
        _kernel_loop(1, part, *args)
    _transmission_loop(1, *trn, d.cdof, d.subtree_com, d.actuator_velocity)
    res: dict[str, list[float]] = {k: [] for k in ("sim", "sim_mujoco_trn", "bare", "mujoco", "transmission",
                                                   "trn_site", "trn_joint", "kernel", "springs", "wheel_rail",
                                                   "rest")}
    mr = ref.model
    gain, bias = mr.actuator_gainprm.copy(), mr.actuator_biasprm.copy()
    for _ in range(repeats):
        sim.reset()
        sim.step(4000)  # into the transition / curve
        res["sim"].append(_per_step(sim.step, steps))
        ref.reset()  # the same simulator with MuJoCo's own site transmissions (the same trajectory)
        ref.step(4000)
        res["sim_mujoco_trn"].append(_per_step(ref.step, steps))
        # the parts on this state (kernel alone: no integration in between)
        ws, ss = sim.ws_s.copy(), sim.speed_state.copy()
        for key, part in (("kernel", 0), ("springs", 1), ("wheel_rail", 2), ("rest", 3)):
            res[key].append(_per_step(lambda n, p=part: _kernel_loop(n, p, *args), steps))
            sim.ws_s[:], sim.speed_state[:] = ws, ss
        sim._forces()  # leave the outputs of this state
        res["transmission"].append(_per_step(
            lambda n: _transmission_loop(n, *trn, d.cdof, d.subtree_com, d.actuator_velocity), steps))
        # MuJoCo inside the simulator: the same state, dampers active, the kernel's forces held
        d2 = mujoco.MjData(m)
        d2.qpos[:], d2.qvel[:], d2.act[:], d2.ctrl[:] = d.qpos, d.qvel, d.act, d.ctrl
        d2.qfrc_applied[:] = d.qfrc_applied
        res["mujoco"].append(_per_step(lambda n: _mujoco_loop(step1, step2, m._address, d2._address, n), steps))
        # bare mj_step of the same model from the same state, every transmission MuJoCo's own
        # (creep dampers off: without the kernel's bias terms they would act as real dampers;
        # no applied forces)
        mr.actuator_gainprm[ref.damper_actuators] = 0.0
        mr.actuator_biasprm[ref.damper_actuators] = 0.0
        d3 = mujoco.MjData(mr)
        d3.qpos[:], d3.qvel[:] = d.qpos, d.qvel
        res["bare"].append(_per_step(lambda n: mujoco.mj_step(mr, d3, nstep=n), steps))
        # mj_transmission alone (a Python call each): MuJoCo's site transmissions of the
        # reference model, and the joint transmissions it computes inside the simulator
        res["trn_site"].append(_per_step(lambda n: [mujoco.mj_transmission(mr, d3) for _ in range(n)], steps))
        res["trn_joint"].append(_per_step(lambda n: [mujoco.mj_transmission(m, d2) for _ in range(n)], steps))
        mr.actuator_gainprm[:] = gain
        mr.actuator_biasprm[:] = bias
    return {k: statistics.median(v) for k, v in res.items()}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--dt-ms", type=float, default=None, help="physics time step [ms] (default: the parameters')")
    args = ap.parse_args()
    params = None
    if args.dt_ms is not None:
        params = VehicleParams().replace(**{"simulation.timestep_s": args.dt_ms * 1e-3})  # range-checked
    sim = Simulator.from_scenario(PAPER_CURVE, params=params, coupling="coupled")
    ref = Simulator.from_scenario(PAPER_CURVE, params=params, coupling="coupled", compiled_transmission=False)
    sim.step(200)  # warm-up (loads or compiles the stepping loop)
    m = sim.model
    r = measure(sim, ref, args.steps, args.repeats)
    dt = m.opt.timestep
    us = {k: v * 1e6 for k, v in r.items()}
    print(f"model: nbody={m.nbody} nv={m.nv} nu={m.nu}, dt = {dt * 1e3:.2f} ms, one core")
    print(f"simulator step      : {us['sim']:8.1f} us  -> real-time factor {dt / r['sim']:6.1f}x")
    print(f"bare mj_step        : {us['bare']:8.1f} us  -> real-time factor {dt / r['bare']:6.1f}x "
          "(MuJoCo alone: every transmission its own)")
    print(f"  mj_step1+mj_step2 in the simulator's state (actuators as joint transmissions, creep dampers, applied "
          f"forces): {us['mujoco']:6.1f} us")
    print(f"  site transmissions of the {m.nu} actuators, compiled: {us['transmission']:6.1f} us "
          f"(mj_transmission: MuJoCo's site transmissions {us['trn_site']:.1f} us, the joint transmissions it "
          f"computes inside the simulator {us['trn_joint']:.1f} us)")
    print(f"  force kernel alone: {us['kernel']:6.1f} us (springs {us['springs']:.1f}, wheel-rail contact "
          f"{us['wheel_rail']:.1f}, speed controller + generalized forces {us['rest']:.1f})")
    print(f"simulator with MuJoCo's own site transmissions (compiled_transmission=False, the same trajectory): "
          f"{us['sim_mujoco_trn']:.1f} us -> the compiled transmissions save "
          f"{100 * (1 - r['sim'] / r['sim_mujoco_trn']):.0f} %")
    print(f"ratio simulator / bare mj_step: {r['sim'] / r['bare']:5.2f}")
    print(f"ratio simulator / MuJoCo's part in the simulator: {r['sim'] / r['mujoco']:5.2f}")
    if abs(CHOSEN_TIMESTEP_S - dt) > 1e-12:
        p = VehicleParams().replace(**{"simulation.timestep_s": CHOSEN_TIMESTEP_S})
        sim2 = Simulator.from_scenario(PAPER_CURVE, params=p, coupling="coupled")
        t = []
        for _ in range(args.repeats):
            sim2.reset()
            sim2.step(int(round(2.0 / CHOSEN_TIMESTEP_S)))
            t.append(_per_step(sim2.step, args.steps))
        f2 = statistics.median(t)
        print(f"at the chosen dt = {CHOSEN_TIMESTEP_S * 1e3:.2f} ms (docs/timestep_study.md): simulator step "
              f"{f2 * 1e6:.1f} us -> real-time factor {CHOSEN_TIMESTEP_S / f2:6.1f}x")
    else:
        print("this dt is the one chosen by the time-step study (docs/timestep_study.md)")
    print(f"(medians of {args.repeats} runs of {args.steps} steps)")


if __name__ == "__main__":
    main()
