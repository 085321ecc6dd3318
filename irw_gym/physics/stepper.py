"""A whole control period of physics steps in one compiled call (no Python per physics step).

:func:`run_period` is a numba function (``nogil=True``, ``cache=True``) that performs, per
physics step, exactly what :meth:`irw_gym.physics.simulator.Simulator.step` did in Python:

1. the coupling command: with a torque rate limit ``ctrl += clip(command - ctrl, -r dt,
   +r dt)``, otherwise ``ctrl = command`` (set once before the loop);
2. ``mj_step1`` (positions, velocities, actuator lengths/velocities of the current state),
   then the actuators' site transmissions written into MuJoCo's actuator lengths, velocities
   and moments (:func:`irw_gym.physics.contact.site_transmissions`; MuJoCo itself computes
   cheap joint transmissions for them);
3. the force kernel (:func:`irw_gym.physics.contact.step_kernel`: springs, wheel-rail
   contact, speed controller, creep-damper parameters) into ``qfrc_applied``;
4. the kernel's status: on divergence (non-finite contact state, a wheelset off the rails)
   the loop ends BEFORE ``mj_step2`` of that step, so the state is that of the failing step;
5. ``mj_step2`` (actuation, acceleration, integration).

MuJoCo's C functions are called through function pointers: the shared library that ships
inside the ``mujoco`` package (the one its Python bindings link to) is opened with ctypes,
``mj_step1`` / ``mj_step2`` are wrapped as ``CFUNCTYPE(None, c_void_p, c_void_p)`` and
passed to the compiled function as arguments (numba types them as external function
pointers), with the addresses of the ``mjModel`` / ``mjData`` structs as int64 arguments.
Nothing address-dependent is compiled in, so the on-disk cache is valid across processes.
"""

from __future__ import annotations

import ctypes
import glob
import hashlib
import os

import mujoco
from numba import njit

from . import contact as K

_STEP_FN = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p)


def _mujoco_library_path() -> str:
    """Path of the MuJoCo shared library inside the installed ``mujoco`` package."""
    here = os.path.dirname(os.path.abspath(mujoco.__file__))
    exact = os.path.join(here, f"libmujoco.so.{mujoco.__version__}")
    if os.path.exists(exact):
        return exact
    found = sorted(glob.glob(os.path.join(here, "libmujoco.so*")) + glob.glob(os.path.join(here, "libmujoco*.dylib"))
                   + glob.glob(os.path.join(here, "mujoco*.dll")))
    if not found:
        raise RuntimeError(
            f"the MuJoCo shared library (libmujoco.so.{mujoco.__version__} or similar) was not found next to "
            f"{mujoco.__file__}; the compiled stepping loop of irw_gym.physics needs the one the mujoco package ships"
        )
    return found[0]


_LIB = None
_FUNCS = None


def step_functions():
    """(mj_step1, mj_step2) of the MuJoCo library as ctypes function pointers (loaded once)."""
    global _LIB, _FUNCS
    if _FUNCS is None:
        _LIB = ctypes.CDLL(_mujoco_library_path())
        _FUNCS = (_STEP_FN(("mj_step1", _LIB)), _STEP_FN(("mj_step2", _LIB)))
    return _FUNCS


def _kernel_source_tag() -> str:
    """SHA-256 of the source files the compiled kernel is made of. numba's on-disk cache
    checks only the time stamp of the file that defines a cached function, not of the
    functions it calls from other modules; this tag, a closure variable of the entry points
    below, is part of their cache key, so an edit of contact.py, creep.py, track.py or
    profiles.py (constants) recompiles them instead of loading stale machine code."""
    here = os.path.dirname(os.path.abspath(__file__))
    h = hashlib.sha256()
    for name in ("contact.py", "creep.py", "track.py", "profiles.py", "stepper.py"):
        with open(os.path.join(here, name), "rb") as f:
            h.update(f.read())
    return h.hexdigest()


def _compile(source_tag: str):
    @njit(nogil=True, cache=True, error_model="numpy", _nrt=False)
    def run_period(step1, step2, m_addr, d_addr, n, ctrl, coupling_act, command, rate_dt, limit_rate,
                   trn_i, trn_f, xquat, site_xpos, site_xmat, qvel, rowadr, rownnz, colind, moment, act_len, capacity,
                   xpos, xmat, xipos, cvel, subtree_com, rootid, act_vel, gainprm, biasprm,
                   sp_i, sp_f, wh_i, wh_f, ws_i, ws_s, tr, table, tmeta, hertz_tab, kalker_t, kalker_nu, kalker_tab,
                   prm, drive_b, drive_share, speed_state, frc, out_w, out_ws, cdof, body_dof0, dof_parent, qfrc, scratch):
        """Advance up to ``n`` physics steps; returns (status, steps completed).

        ``rate_dt`` [N m per step]: the torque rate limit times the time step; ``limit_rate``:
        apply it (torque mode with a rate limit), otherwise ctrl[coupling_act] = command.
        ``trn_i`` ... ``capacity``: the compiled site transmissions
        (:func:`irw_gym.physics.contact.site_transmissions`; ``trn_i`` with no rows: MuJoCo's
        own). The remaining arguments are those of :func:`irw_gym.physics.contact.step_kernel`.
        """
        _tag = source_tag  # noqa: F841 (part of the cache key, see _kernel_source_tag)
        nc = coupling_act.shape[0]
        if not limit_rate:
            for i in range(nc):
                ctrl[coupling_act[i]] = command[i]
        for k in range(n):
            if limit_rate:
                for i in range(nc):
                    a = coupling_act[i]
                    cur = ctrl[a]
                    dlt = command[i] - cur
                    # np.clip(dlt, -rate_dt, rate_dt) = min(max(dlt, -rate_dt), rate_dt)
                    if dlt < -rate_dt:
                        dlt = -rate_dt
                    if dlt > rate_dt:
                        dlt = rate_dt
                    ctrl[a] = cur + dlt
            step1(m_addr, d_addr)
            st = K.site_transmissions(trn_i, trn_f, xquat, site_xpos, site_xmat, cdof, subtree_com, qvel, rowadr,
                                      rownnz, colind, moment, act_len, act_vel, capacity)
            if st != K.STATUS_OK:
                return st, k
            st = K.step_kernel(xpos, xmat, xipos, cvel, subtree_com, rootid, act_vel, gainprm, biasprm,
                               sp_i, sp_f, wh_i, wh_f, ws_i, ws_s, tr, table, tmeta, hertz_tab, kalker_t, kalker_nu,
                               kalker_tab, prm, drive_b, drive_share, speed_state, frc, out_w, out_ws, cdof, body_dof0,
                               dof_parent, qfrc, scratch)
            if st != K.STATUS_OK:
                return st, k
            step2(m_addr, d_addr)
        return K.STATUS_OK, n

    @njit(cache=True, error_model="numpy", _nrt=False)
    def forces(trn_i, trn_f, xquat, site_xpos, site_xmat, qvel, rowadr, rownnz, colind, moment, act_len, capacity,
               xpos, xmat, xipos, cvel, subtree_com, rootid, act_vel, gainprm, biasprm,
               sp_i, sp_f, wh_i, wh_f, ws_i, ws_s, tr, table, tmeta, hertz_tab, kalker_t, kalker_nu, kalker_tab,
               prm, drive_b, drive_share, speed_state, frc, out_w, out_ws, cdof, body_dof0, dof_parent, qfrc, scratch):
        """The compiled site transmissions and the force kernel of the current state alone
        (Simulator._forces, after mj_forward); returns the status."""
        _tag = source_tag  # noqa: F841 (part of the cache key)
        st = K.site_transmissions(trn_i, trn_f, xquat, site_xpos, site_xmat, cdof, subtree_com, qvel, rowadr, rownnz,
                                  colind, moment, act_len, act_vel, capacity)
        if st != K.STATUS_OK:
            return st
        return K.step_kernel(xpos, xmat, xipos, cvel, subtree_com, rootid, act_vel, gainprm, biasprm,
                             sp_i, sp_f, wh_i, wh_f, ws_i, ws_s, tr, table, tmeta, hertz_tab, kalker_t, kalker_nu,
                             kalker_tab, prm, drive_b, drive_share, speed_state, frc, out_w, out_ws, cdof, body_dof0,
                             dof_parent, qfrc, scratch)

    return run_period, forces


#: run_period(step1, step2, m_addr, d_addr, n, ctrl, coupling_act, command, rate_dt, limit_rate,
#: *transmission_args, *kernel_args) -> (status, steps completed);
#: forces(*transmission_args, *kernel_args) -> status
run_period, forces = _compile(_kernel_source_tag())
