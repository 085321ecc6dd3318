r"""``feedback``: a coupling controller from sensors only (the deployable non-learned baseline).

It reads the ``sensors`` observation (coupling relative yaw: the measured relative yaw of the
two frames of each coupled pair, speed) and the track database entries of the observation
(curvature and cant at each pair) by block name, unscaled with the env's observation table;
the geometry (b, the nominal eq.-(7) stiffness of each coupling) comes from the vehicle's
layout at bind time, the [-1, 1] <-> physical map from the env's action type. Nothing of
the simulator is read, and no plant parameter: it works on a vehicle whose springs are not
the nominal ones without being told.

The law, per coupled pair i (torque mode, over the eq.-(7) spring of the nominal vehicle):

.. math::
    e_i = \Delta\psi_i - 2 b\,\kappa_i, \qquad
    d_i = V^2 |\kappa_i| - g \sin|\phi_i|, \qquad
    \tau_i = -(f(d_i) - 1)\,k_{\psi,7}\,\Delta\psi_i
             + w_i\,(-k_p e_i - k_i \textstyle\int e_i\,dt)

* :math:`e_i` is the radial error: the measured relative yaw minus the relative yaw of a
  radial pair (the track's heading difference over the pair's 2b, from the database
  curvature at the pair's centre; exact on clothoids, where the curvature is linear).
  Radial steering of a pair needs only its differential mode; eq. (7) gets it from the
  nominal k_sx, and is exact only for that vehicle: on a curve of 0.5 m/s^2 cant deficiency
  a k_sx 20 % off the nominal one leaves a differential yaw error of ~0.8 mrad, which rolls
  one wheelset onto its flange (irw_gym.physics's knife-edge case). The PI removes it
  whatever k_sx is (docs/control.md).
* :math:`f(d)` is the stiffness schedule of ``classical`` over the cant deficiency (a soft
  coupling at cant excess, eq. (7) at deficiency), emulated by the actuator on top of the
  spring; :math:`w_i = \mathrm{clip}((f - 0.5)/0.5, 0, 1)`: the PI acts where the schedule asks
  for eq. (7) and only on curves (|kappa| >= TANGENT_CURVATURE: on tangent track the PI would
  stiffen the pair and slow the lateral restoring); its integral is reset where it does not act.

Stiffness mode (semi-active, no spring: ``coupling="single_axle"``): the same law commanded as
a stiffness, :math:`k_i = f(d_i)\,k_{\psi,7} + w_i (k_p e_i + k_i \int e_i)/(2 b \kappa_i)`
(the PI torque divided by the radial relative yaw), clipped to the actuator's range.

Gains: ``kp`` 1e5 N m/rad and ``ki`` 5e5 N m/(rad s), from the sweeps of docs/control.md
(ki >= 3e5 is needed for the integral to act within a curve's entry transition).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from agents.controllers import Controller
from irw_gym.physics.params import GRAVITY_M_S2

#: stiffness schedule over the cant deficiency d [m/s^2]: nodes (d, k_psi / k_psi(eq. 7)) (classical's)
SCHEDULE = ((-0.12, 0.0), (-0.06, 0.5), (0.02, 0.5), (0.08, 1.0))
TANGENT_CURVATURE = 1e-4  # below this |curvature| [1/m] the track counts as tangent: plain eq. 7
KP_N_M_PER_RAD = 1e5
KI_N_M_PER_RAD_S = 5e5


class FeedbackLaw:
    """The control law on physical quantities (one instance per episode: it holds the integral)."""

    def __init__(self, b_m: np.ndarray, k7_N_m_per_rad: np.ndarray, dt_s: float, kp: float = KP_N_M_PER_RAD,
                 ki: float = KI_N_M_PER_RAD_S, schedule=SCHEDULE, tangent_curvature: float = TANGENT_CURVATURE):
        self.b = np.asarray(b_m, dtype=float)
        self.k7 = np.asarray(k7_N_m_per_rad, dtype=float)
        self.dt = float(dt_s)
        self.kp, self.ki = float(kp), float(ki)
        nodes = np.asarray(schedule, dtype=float)
        if nodes.ndim != 2 or nodes.shape[1] != 2 or np.any(np.diff(nodes[:, 0]) < 0) or np.any(nodes[:, 1] < 0):
            raise ValueError(f"schedule must be (d [m/s^2], factor >= 0) nodes sorted by d, got {schedule!r}")
        self.nodes = nodes
        self.tangent_curvature = float(tangent_curvature)
        self.integral = np.zeros_like(self.b)

    def factor(self, kappa: np.ndarray, cant: np.ndarray, speed: float) -> np.ndarray:
        """Scheduled k_psi / k_psi(eq. 7) per pair (1 on tangent track)."""
        d = speed**2 * np.abs(kappa) - GRAVITY_M_S2 * np.sin(np.abs(cant))
        f = np.interp(d, self.nodes[:, 0], self.nodes[:, 1])
        return np.where(np.abs(kappa) < self.tangent_curvature, 1.0, f)

    def _pi(self, dpsi, kappa, cant, speed):
        f = self.factor(kappa, cant, speed)
        e = dpsi - 2.0 * self.b * kappa
        w = np.where(np.abs(kappa) < self.tangent_curvature, 0.0, np.clip((f - 0.5) / 0.5, 0.0, 1.0))
        self.integral = np.where(w > 0.0, self.integral + e * self.dt, 0.0)
        return f, w, -self.kp * e - self.ki * self.integral

    def torque(self, dpsi, kappa, cant, speed) -> np.ndarray:
        """Actuator torque [N m] per pair, over the eq.-(7) spring."""
        f, w, tau_pi = self._pi(dpsi, kappa, cant, speed)
        return -(f - 1.0) * self.k7 * dpsi + w * tau_pi

    def stiffness(self, dpsi, kappa, cant, speed) -> np.ndarray:
        """Commanded stiffness [N m/rad] per pair (no spring)."""
        f, w, tau_pi = self._pi(dpsi, kappa, cant, speed)
        radial = 2.0 * self.b * kappa
        safe = np.where(np.abs(radial) > 1e-6, radial, 1.0)
        return f * self.k7 + np.where(np.abs(radial) > 1e-6, -w * tau_pi / safe, 0.0)


class FeedbackController(Controller):
    """The sensor-only feedback controller (see the module docstring); ``action_mode`` torque
    (over the eq.-(7) spring) or stiffness (semi-active, no spring)."""

    needs_binding = True

    def __init__(self, action_mode: str = "torque", kp: float = KP_N_M_PER_RAD, ki: float = KI_N_M_PER_RAD_S,
                 schedule=SCHEDULE, name: str | None = None):
        super().__init__()
        if action_mode not in ("torque", "stiffness"):
            raise ValueError(f"action_mode must be 'torque' or 'stiffness', got {action_mode!r}")
        self.action_mode = action_mode
        self.gains = {"kp_N_m_per_rad": float(kp), "ki_N_m_per_rad_s": float(ki)}
        self.schedule = tuple((float(d), float(f)) for d, f in schedule)
        self.name = name or ("feedback" if action_mode == "torque" else "feedback_stiffness")
        self.law: FeedbackLaw | None = None

    @property
    def env_kwargs(self) -> dict[str, Any]:
        return {"action_mode": self.action_mode, "observation_mode": "sensors",
                "coupling": "coupled_eq7" if self.action_mode == "torque" else "single_axle"}

    def bind(self, env) -> None:
        super().bind(env)
        u = env.unwrapped
        if u.action_mode != self.action_mode:
            raise ValueError(f"{self.name}: needs action_mode={self.action_mode!r}, env has {u.action_mode!r}")
        couplings = u.layout.couplings
        self.law = FeedbackLaw([c.b_m for c in couplings], [c.k_psi_eq7_N_m_per_rad for c in couplings], u.dt,
                               self.gains["kp_N_m_per_rad"], self.gains["ki_N_m_per_rad_s"], self.schedule)
        st, scale = u.observation_structure, u.obs_table.scale
        self._read = {k: (st[k], scale[st[k]]) for k in ("coupling_relative_yaw", "curvature", "cant", "speed")}
        self._action_type = u.action_type

    def _value(self, obs: np.ndarray, key: str) -> np.ndarray:
        sl, scale = self._read[key]
        return np.asarray(obs[sl], dtype=np.float64) * scale

    def _act(self, obs, deterministic):
        if self.law is None:
            raise RuntimeError(f"controller {self.name!r} is not bound to an env: call bind(env) after env.reset()")
        dpsi = self._value(obs, "coupling_relative_yaw")
        kappa = self._value(obs, "curvature")
        cant = self._value(obs, "cant")
        speed = float(self._value(obs, "speed")[0])
        if self.action_mode == "torque":
            cmd = self.law.torque(dpsi, kappa, cant, speed)
        else:
            cmd = self.law.stiffness(dpsi, kappa, cant, speed)
        return self._action_type.from_physical(cmd)

    def describe(self):
        return {**super().describe(), "action_mode": self.action_mode, "gains": dict(self.gains),
                "schedule": self.schedule}
