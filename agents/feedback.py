r"""``feedback``: a coupling controller from sensors only (the deployable non-learned baseline).

It reads the ``sensors`` observation (coupling relative yaw: the measured relative yaw of the
two frames of each coupled pair, speed, the wheelsets' lateral displacement sensors) and the
track database entries of the observation (curvature and cant at each pair) by block name,
unscaled with the env's observation table; the geometry (b, the nominal eq.-(7) stiffness of
each coupling) comes from the vehicle's layout at bind time, the [-1, 1] <-> physical map
from the env's action type. Nothing of the simulator is read, and no plant parameter: it
works on a vehicle whose springs are not the nominal ones without being told.

The law, per coupled pair i (torque mode, over the eq.-(7) spring of the nominal vehicle):

.. math::
    e_i = \Delta\psi_i - 2 b\,\kappa_i, \qquad
    \tau_i = -(f_i - 1)\,k_{\psi,7}\,\Delta\psi_i + w_i\,(-k_p e_i - k_i \textstyle\int e_i\,dt)

* :math:`e_i` is the radial error: the measured relative yaw minus the relative yaw of a
  radial pair (the track's heading difference over the pair's 2b, from the database
  curvature at the pair's centre; exact on clothoids, where the curvature is linear).
  Radial steering of a pair needs only its differential mode; eq. (7) gets it from the
  nominal k_sx, and is exact only for that vehicle: on a curve of 0.5 m/s^2 cant deficiency
  a k_sx 20 % off the nominal one leaves a differential yaw error of ~0.8 mrad, which rolls
  one wheelset onto its flange (the knife-edge case of docs/control.md). The PI removes it
  whatever k_sx is; it acts on curves only (|kappa| >= TANGENT_CURVATURE: on tangent track
  it would stiffen the pair and slow the lateral restoring) and its integral is reset where
  it does not act.
* :math:`f_i` is a stiffness factor, 1 by default (eq. 7): ``schedule=CLASSICAL_SCHEDULE``
  makes it ``classical``'s schedule over the cant deficiency d = V^2 |kappa| - g sin|cant|
  (soft at cant excess) with :math:`w_i = \mathrm{clip}((f - 0.5)/0.5, 0, 1)`, and
  ``flange_gate_m`` applies that schedule only while a wheelset of the pair runs at its inner
  flange. Neither is the default: on 22 curves drawn from the training envelope
  (docs/control.md) the schedule raised the total wear to 1.053 x eq. 7 and lost to eq. 7 by
  more than 5 % + 20 N on 8 of them, the gated one gave 0.981 x with 4 such losses, the PI
  alone 0.988 x with none. When to soften is left to the learned residuals.

* ``lock`` (:class:`FlangeLock`, default none) takes a pair out of the PI while both of its
  wheelsets run at one flange. With ``factor=1`` the pair is left to the eq.-(7) spring alone
  there: the registry's ``feedback_flange_passive`` / ``feedback_stiffness_flange_passive``
  (docs/control.md section 8: at a common-mode flange the radial PI has nothing to win and
  evens the pair's two wheelsets out at the flange). It also gives back eq. (7)'s knife edge:
  where a plant's mis-tuned spring puts both wheelsets at the flange in the curve entry, it
  locks before the PI has taken them off, and the pair runs as eq. (7) for the curve.

* ``set_setpoint`` (per pair, every step) moves the PI's setpoint to radial + s_i sign(kappa):
  the action of a policy trained with ``residual_setpoint_rad`` (agents.controllers.
  residual_env_action). The PI holds it like the radial setpoint; a residual added to the
  PI's *action* instead is cancelled by the integral within about k_p / k_i = 0.2 s.

Stiffness mode (semi-active, no spring: ``coupling="single_axle"``): the same law commanded as
a stiffness, :math:`k_i = f_i\,k_{\psi,7} + w_i (k_p e_i + k_i \int e_i)/(2 b \kappa_i)`
(the PI torque divided by the radial relative yaw), clipped to the actuator's range.

Gains: ``kp`` 1e5 N m/rad and ``ki`` 5e5 N m/(rad s), from the sweeps of docs/control.md
(ki >= 3e5 is needed for the integral to act within a curve's entry transition).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from agents.controllers import TANGENT_CURVATURE, Controller  # tangent below |curvature| 1e-4 1/m
from irw_gym.physics.params import GRAVITY_M_S2

#: ``classical``'s stiffness schedule over the cant deficiency d [m/s^2]: nodes (d, k_psi / k_psi(eq. 7));
#: available as ``schedule=`` but not the default (see the module docstring)
CLASSICAL_SCHEDULE = ((-0.12, 0.0), (-0.06, 0.5), (0.02, 0.5), (0.08, 1.0))
#: the default: eq. (7) everywhere, i.e. the radial PI alone
SCHEDULE = ((0.0, 1.0),)
KP_N_M_PER_RAD = 1e5
KI_N_M_PER_RAD_S = 5e5


def _check_ranges(obj, ranges: dict[str, tuple[float, float]]) -> None:
    """ValueError naming the dataclass field of ``obj`` outside its [lo, hi]."""
    for k, (lo, hi) in ranges.items():
        v = getattr(obj, k)
        if not (lo <= float(v) <= hi):
            raise ValueError(f"{type(obj).__name__}.{k} must be in [{lo:g}, {hi:g}], got {v!r}")


@dataclass(frozen=True)
class FlangeLock:
    """Not part of ``feedback``: when both wheelsets of a coupled pair run at the same flange on
    a curve, command the coupling stiffness ``factor`` x eq. 7 instead of holding radial
    (``scripts/flange_lock_study.py``, docs/control.md section 8); ``factor=1`` (the eq.-(7)
    spring alone there) is the registry's ``feedback_flange_passive`` and
    ``feedback_stiffness_flange_passive``.

    All from the lateral displacement sensors and the speed, per pair, on curves only
    (tangent track resets it):

    * **lock**: both wheelsets beyond ``on_m`` [m] from the track centre on the same side for
      ``hold_s`` [s], at a speed <= ``max_speed_m_s`` [m/s];
    * **hard-stop test** while locked: a wheelset moving ``out_m`` [m] further out than where it
      was at the lock was not at its flange (the flange is a stop, a tread position is not; the
      hidden gauge moves the flange by +-1.5 mm, so ``on_m`` alone cannot tell them apart):
      the pair reverts to the radial PI for the rest of the curve;
    * **unlock**: both wheelsets within ``off_m`` [m] of the centre (on the lock's side) for
      ``off_s`` [s]: the pair has left its flange (back to the radial PI, may lock again).

    In torque mode the factor is emulated over the eq.-(7) spring, tau = -(factor - 1) k7 dpsi,
    and ``bias_Nm`` [N m] x the lock's side (+1: both wheelsets at the left flange) is added
    while the pair is locked (torque mode only; 0: none; docs/control.md section 13). With
    ``alpha_min_rad`` > 0 the lock also needs the pair's mean |attack angle|, estimated from the
    sensors (:meth:`FeedbackController.attack_angles`, a first-order mean over ``hold_s``), at
    least that large: at the flange with the attack angle that wears it, not on the tread near it
    (section 12's test). With ``alpha_max_rad`` > 0 that mean must also be at most that large at
    the lock, and a locked pair whose mean grows beyond it is BLOCKED (radial for the rest of the
    curve): a bound on the attack angle a lock may hold (docs/control.md section 11, "A band on
    the attack angle").
    A factor above 1 is a stiffness the actuator cannot emulate at the env's 50 Hz with its lag
    (10-35 ms): the relative-yaw loop goes unstable, oscillations of a few steps' period that
    grow toward the torque limit (section 8 measures them). In stiffness mode the factor is the
    commanded stiffness itself.
    """

    factor: float = 3.0
    on_m: float = 0.0045
    hold_s: float = 1.0
    max_speed_m_s: float = 13.9
    out_m: float = 0.0015
    off_m: float = 0.003
    off_s: float = 1.0
    bias_Nm: float = 0.0
    alpha_min_rad: float = 0.0
    alpha_max_rad: float = 0.0

    def __post_init__(self):
        _check_ranges(self, {"factor": (0.0, 3.0), "on_m": (0.001, 0.02), "hold_s": (0.0, 10.0),
                             "max_speed_m_s": (0.0, 100.0), "out_m": (0.0, 0.005), "off_m": (0.0, 0.02),
                             "off_s": (0.0, 30.0), "bias_Nm": (-15e3, 15e3),
                             "alpha_min_rad": (0.0, 0.05), "alpha_max_rad": (0.0, 0.05)})
        if 0.0 < self.alpha_max_rad <= self.alpha_min_rad:
            raise ValueError(f"FlangeLock.alpha_max_rad must be 0 (no bound) or above alpha_min_rad "
                             f"({self.alpha_min_rad!r}), got {self.alpha_max_rad!r}")


RADIAL, LOCKED, BLOCKED = 0, 1, 2  # FlangeLock states per pair


def pair_alpha_mean(mean: np.ndarray, alpha_pair, dt_s: float, tau_s: float) -> np.ndarray:
    """One step of dt_s of the first-order mean (time constant tau_s [s]) of each pair's mean
    |attack angle| [rad]; ``alpha_pair``: the estimated attack angles (pairs, 2) [rad]."""
    a = np.mean(np.abs(np.asarray(alpha_pair, dtype=float)), axis=1)
    return mean + min(1.0, dt_s / max(tau_s, dt_s)) * (a - mean)

#: The lock of the setpoint residual's gate ``residual_flange_lock`` (agents.controllers.ResidualGate):
#: FlangeLock's thresholds at every speed of the envelope (5-70 km/h; 20 m/s = 72 km/h); its
#: factor is not used (the gate only reads the state).
GATE_LOCK = FlangeLock(factor=1.0, max_speed_m_s=20.0)


class FlangeLockState:
    """A :class:`FlangeLock`'s state machine over one episode, per coupled pair: RADIAL, LOCKED
    or BLOCKED (the hard-stop test failed, or the attack-angle bound: radial for the rest of the curve). Used by
    :class:`FeedbackLaw` (the lock's spring) and by the setpoint residual's gate
    ``residual_flange_lock`` (agents.controllers.ResidualGate: the residual acts only on a
    locked pair)."""

    def __init__(self, lock: FlangeLock, n_pairs: int, dt_s: float):
        self.lock, self.dt, n = lock, float(dt_s), int(n_pairs)
        self.state = np.full(n, RADIAL)
        self.timer = np.zeros(n)  # how long both wheelsets have been beyond on_m on one side (RADIAL) [s]
        self.free_timer = np.zeros(n)  # how long both have been within off_m (LOCKED) [s]
        self.side = np.zeros(n)  # +1 / -1: the side of the lock (+ left)
        self.at_lock = np.zeros((n, 2))  # both wheelsets' displacements toward that side at the lock [m]
        self.alpha_mean = np.zeros(n)  # first-order mean over hold_s of the pair's mean |attack angle| [rad]

    def update(self, y_pair: np.ndarray, curve: np.ndarray, speed: float, alpha_pair=None) -> np.ndarray:
        """Advance every pair by one step of dt; True where a pair is locked. ``y_pair``: the
        lateral displacement sensors of each pair's two wheelsets (pairs, 2) [m], + left;
        ``curve``: True per pair on a curve (tangent track resets the pair); ``speed`` [m/s];
        ``alpha_pair``: their estimated attack angles (pairs, 2) [rad], needed with
        ``alpha_min_rad`` > 0."""
        L, dt = self.lock, self.dt
        y = np.asarray(y_pair, dtype=float)  # (pairs, 2) [m], + left
        side_now = np.sign(y[:, 0])
        same = np.all(np.abs(y) > L.on_m, axis=1) & (side_now == np.sign(y[:, 1])) & (speed <= L.max_speed_m_s)
        too_large = np.zeros(len(self.state), dtype=bool)
        if L.alpha_min_rad > 0.0 or L.alpha_max_rad > 0.0:
            if alpha_pair is None:
                raise ValueError("a FlangeLock with alpha_min_rad or alpha_max_rad > 0 needs alpha_pair, the attack "
                                 "angles (pairs, 2) [rad]")
            self.alpha_mean = pair_alpha_mean(self.alpha_mean, alpha_pair, dt, L.hold_s)
            same = same & (self.alpha_mean >= L.alpha_min_rad)
            if L.alpha_max_rad > 0.0:
                too_large = self.alpha_mean > L.alpha_max_rad
                same = same & ~too_large
        radial = self.state == RADIAL
        self.timer = np.where(radial & same, self.timer + dt, 0.0)  # the hold
        lock_now = radial & (self.timer >= L.hold_s)
        self.side = np.where(lock_now, side_now, self.side)
        self.at_lock = np.where(lock_now[:, None], side_now[:, None] * y, self.at_lock)
        self.state = np.where(lock_now, LOCKED, self.state)
        # the locked pairs (from the step after the lock on)
        s = self.side[:, None] * y
        locked = (self.state == LOCKED) & ~lock_now
        not_a_stop = np.any(s > self.at_lock + L.out_m, axis=1)
        self.state = np.where(locked & (not_a_stop | too_large), BLOCKED, self.state)
        free = np.all(s < L.off_m, axis=1)
        self.free_timer = np.where(locked & free, self.free_timer + dt, 0.0)
        left = (self.state == LOCKED) & (self.free_timer >= L.off_s)
        self.state = np.where(left, RADIAL, self.state)
        # tangent track resets every pair
        self.state = np.where(curve, self.state, RADIAL)
        self.timer = np.where(curve, self.timer, 0.0)
        return self.state == LOCKED


IDLE, TRIAL, TRIAL_OTHER, HOLD, DONE = range(5)  # SetpointProbe phases per pair


@dataclass(frozen=True)
class SetpointProbe:
    """Try a large setpoint on a pair that runs at one flange, keep it where it frees a wheelset.

    An experiment, not part of ``feedback`` nor of the registry (``scripts/flange_lock_study.py``
    runs it; docs/control.md section 12: on training-sampler curves it does not beat ``feedback``).
    Section 6 found the pair state behind most of passive_best's gain, one wheelset of a pair off
    the flange both run at, to be a differential setpoint of about +-16 mrad that the PI holds
    stably, right on a third of the curves and very wrong on another third; section 11's learned
    setpoint residuals did not learn *when*. The probe asks the plant instead, per pair, on
    curves only, from the lateral displacement sensors and the frames' yaw to their car bodies:

    * **lock** (``lock``, :class:`FlangeLockState`): both wheelsets beyond ``lock.on_m`` on one
      side for ``lock.hold_s`` [s], and their estimated attack angles (the frames' yaw to their
      car bodies minus a radial wheelset's, :meth:`FeedbackController.attack_angles`) at least
      ``alpha_min_rad`` on average over the last ``lock.hold_s`` (a first-order mean): the pair
      runs at one flange with the attack angle that wears it, not on its tread near the flange.
      The probe starts, once per curve;
    * **trial** of ``first_sign`` x ``magnitude_rad`` over the radial setpoint (ramped at
      ``magnitude_rad`` / ``ramp_s``), held ``trial_s`` [s] once reached; then a pair split for
      ``split_s`` [s] up to then, one wheelset less than ``free_m`` [m] toward the lock's side
      (it left that flange) and the other still beyond ``lock.on_m`` at it, whose mean |attack
      angle| (the first-order mean) is at most ``alpha_ratio`` x its value at the lock, keeps it
      (**hold**); else the other sign is tried the same way, else the probe gives up (**done**:
      radial for the rest of the curve);
    * **abort** (done) during a trial: a wheelset ``lock.out_m`` further out than at the lock (the
      lock's hard-stop test: it was not at its flange), or both wheelsets beyond ``lock.on_m`` at
      the other flange (the setpoint moved the pair's common mode, not one wheelset);
    * **hold lost**: both wheelsets back at the lock's flange (beyond ``lock.on_m``), or both at the
      other one, for ``trial_s``: done. Tangent track resets every pair (the setpoint drops to
      radial at once).
    """

    magnitude_rad: float = 0.016
    first_sign: float = -1.0
    trial_s: float = 3.0
    ramp_s: float = 1.0
    free_m: float = 0.003
    split_s: float = 0.5
    alpha_min_rad: float = 0.005
    alpha_ratio: float = 1.1
    lock: FlangeLock = GATE_LOCK

    def __post_init__(self):
        _check_ranges(self, {"magnitude_rad": (0.0, 0.05), "trial_s": (0.1, 30.0), "ramp_s": (0.02, 10.0),
                             "free_m": (-0.01, 0.01), "split_s": (0.0, 30.0), "alpha_min_rad": (0.0, 0.05),
                             "alpha_ratio": (0.0, 10.0)})
        if self.first_sign not in (-1.0, 1.0):
            raise ValueError(f"SetpointProbe.first_sign must be -1 or +1, got {self.first_sign!r}")
        if not isinstance(self.lock, FlangeLock):
            raise ValueError(f"SetpointProbe.lock must be a FlangeLock, got {self.lock!r}")


class SetpointProbeState:
    """A :class:`SetpointProbe` over one episode: the setpoint [rad] of each pair, per step."""

    def __init__(self, probe: SetpointProbe, n_pairs: int, dt_s: float):
        self.probe, self.dt, n = probe, float(dt_s), int(n_pairs)
        self.lock = FlangeLockState(probe.lock, n, dt_s)
        self.phase = np.full(n, IDLE)
        self.timer = np.zeros(n)  # time in the trial at its full setpoint (TRIAL, TRIAL_OTHER), or lost (HOLD) [s]
        self.split_timer = np.zeros(n)  # how long the pair has been split in the trial [s]
        self.sign = np.zeros(n)  # the trial's or hold's sign (+1 / -1)
        self.side = np.zeros(n)  # +1 / -1: the lock's side (+ left)
        self.at_lock = np.zeros((n, 2))  # both wheelsets' displacements toward that side at the lock [m]
        self.setpoint = np.zeros(n)  # [rad], over radial, x sign(curvature) in the law
        self.alpha_mean = np.zeros(n)  # first-order mean over lock.hold_s of the pair's mean |attack angle| [rad]
        self.alpha_at_lock = np.zeros(n)  # its value at the lock [rad]

    def update(self, y_pair: np.ndarray, alpha_pair: np.ndarray, curve: np.ndarray, speed: float) -> np.ndarray:
        """Advance every pair by one step; the setpoint of each pair [rad]. ``y_pair``: the lateral
        displacement sensors of each pair's two wheelsets (pairs, 2) [m], + left; ``alpha_pair``:
        their estimated attack angles (pairs, 2) [rad]; ``curve``: True per pair on a curve;
        ``speed`` [m/s]."""
        P, dt = self.probe, self.dt
        y = np.asarray(y_pair, dtype=float)
        self.alpha_mean = pair_alpha_mean(self.alpha_mean, alpha_pair, dt, P.lock.hold_s)
        locked = self.lock.update(y, curve, speed)
        start = (self.phase == IDLE) & locked & (self.alpha_mean >= P.alpha_min_rad)
        self.side = np.where(start, self.lock.side, self.side)
        self.at_lock = np.where(start[:, None], self.lock.side[:, None] * y, self.at_lock)
        self.sign = np.where(start, P.first_sign, self.sign)
        self.alpha_at_lock = np.where(start, self.alpha_mean, self.alpha_at_lock)
        self.timer = np.where(start, 0.0, self.timer)
        self.phase = np.where(start, TRIAL, self.phase)
        s = self.side[:, None] * y  # toward the lock's side [m]
        trial = (self.phase == TRIAL) | (self.phase == TRIAL_OTHER)
        at_target = np.abs(self.setpoint - self.sign * P.magnitude_rad) < 1e-12  # the ramp is over
        self.timer = np.where(trial & at_target, self.timer + dt, self.timer)
        split = (np.min(s, axis=1) < P.free_m) & (np.max(s, axis=1) > P.lock.on_m)
        at_lock_flange, at_other_flange = np.all(s > P.lock.on_m, axis=1), np.all(s < -P.lock.on_m, axis=1)
        self.split_timer = np.where(start, 0.0, np.where(trial & split, self.split_timer + dt, 0.0))
        abort = trial & (np.any(s > self.at_lock + P.lock.out_m, axis=1) | at_other_flange)
        judged = trial & ~abort & (self.timer >= P.trial_s)
        freed = split & (self.split_timer >= P.split_s) & (self.alpha_mean <= P.alpha_ratio * self.alpha_at_lock)
        flip = judged & ~freed & (self.phase == TRIAL)
        self.phase = np.select([abort | (judged & ~freed & ~flip), judged & freed, flip],
                               [DONE, HOLD, TRIAL_OTHER], self.phase)
        self.sign = np.where(flip, -self.sign, self.sign)
        self.timer = np.where(flip | (judged & freed), 0.0, self.timer)
        self.split_timer = np.where(flip, 0.0, self.split_timer)
        hold = self.phase == HOLD
        self.timer = np.where(hold, np.where(at_lock_flange | at_other_flange, self.timer + dt, 0.0), self.timer)
        self.phase = np.where(hold & (self.timer >= P.trial_s), DONE, self.phase)
        active = (self.phase == TRIAL) | (self.phase == TRIAL_OTHER) | (self.phase == HOLD)
        target = np.where(active, self.sign * P.magnitude_rad, 0.0)
        step = P.magnitude_rad / P.ramp_s * dt
        self.setpoint = self.setpoint + np.clip(target - self.setpoint, -step, step)
        # tangent track resets every pair
        self.phase = np.where(curve, self.phase, IDLE)
        self.setpoint = np.where(curve, self.setpoint, 0.0)
        return self.setpoint


class FeedbackLaw:
    """The control law on physical quantities (one instance per episode: it holds the integral)."""

    def __init__(self, b_m: np.ndarray, k7_N_m_per_rad: np.ndarray, dt_s: float, kp: float = KP_N_M_PER_RAD,
                 ki: float = KI_N_M_PER_RAD_S, schedule=SCHEDULE, tangent_curvature: float = TANGENT_CURVATURE,
                 flange_gate_m: float | None = None, gate_on_s: float = 0.5, gate_off_s: float = 2.0,
                 offset_rad: float = 0.0, lock: FlangeLock | None = None, probe: SetpointProbe | None = None):
        self.b = np.asarray(b_m, dtype=float)
        self.k7 = np.asarray(k7_N_m_per_rad, dtype=float)
        self.dt = float(dt_s)
        self.kp, self.ki = float(kp), float(ki)
        nodes = np.asarray(schedule, dtype=float)
        if nodes.ndim != 2 or nodes.shape[1] != 2 or len(nodes) < 1 or np.any(np.diff(nodes[:, 0]) < 0) \
                or np.any(nodes[:, 1] < 0):
            raise ValueError(f"schedule must be (d [m/s^2], factor >= 0) nodes sorted by d, got {schedule!r}")
        self.nodes = nodes
        self.tangent_curvature = float(tangent_curvature)
        self.integral = np.zeros_like(self.b)
        self.flange_gate = None if flange_gate_m is None else float(flange_gate_m)
        self.gate_on_s, self.gate_off_s = float(gate_on_s), float(gate_off_s)
        self.soft = np.zeros_like(self.b)
        # setpoint offset [rad]: the PI holds the relative yaw at radial + offset x sign(kappa)
        # (0: radial; scripts/setpoint_study.py tries others)
        self.offset = float(offset_rad)
        # the setpoint residual [rad] per pair, set every step by a policy trained with
        # ``residual_setpoint_rad`` (FeedbackController.set_setpoint); held like the offset
        self.setpoint = np.zeros_like(self.b)
        self.lock = lock
        self.lock_state = None if lock is None else FlangeLockState(lock, len(self.b), self.dt)
        self.probe_state = None if probe is None else SetpointProbeState(probe, len(self.b), self.dt)

    @property
    def state(self) -> np.ndarray:
        """The FlangeLock state per pair (RADIAL everywhere without a lock)."""
        return np.full(len(self.b), RADIAL) if self.lock_state is None else self.lock_state.state

    def factor(self, kappa: np.ndarray, cant: np.ndarray, speed: float) -> np.ndarray:
        """Scheduled k_psi / k_psi(eq. 7) per pair (1 on tangent track)."""
        d = speed**2 * np.abs(kappa) - GRAVITY_M_S2 * np.sin(np.abs(cant))
        f = np.interp(d, self.nodes[:, 0], self.nodes[:, 1])
        return np.where(np.abs(kappa) < self.tangent_curvature, 1.0, f)

    def _pi(self, dpsi, kappa, cant, speed, y_pair=None, alpha_pair=None):
        if y_pair is None and (self.lock is not None or self.probe_state is not None):
            raise ValueError("a FeedbackLaw with a FlangeLock or a SetpointProbe needs y_pair, the lateral displacements "
                             "(pairs, 2) [m]")
        f = self.factor(kappa, cant, speed)
        if self.flange_gate is not None and y_pair is not None:
            # soften only while the pair runs on (or at) its inner flange: a state s per pair
            # rises over gate_on_s while a wheelset's inward displacement exceeds the gate and
            # falls over gate_off_s otherwise; the schedule acts in proportion to s
            y_inner = np.max(np.asarray(y_pair) * np.sign(kappa)[:, None], axis=1)  # + toward the inner rail
            on = y_inner > self.flange_gate
            step = np.where(on, self.dt / self.gate_on_s, -self.dt / self.gate_off_s)
            self.soft = np.clip(self.soft + step, 0.0, 1.0)
            f = 1.0 - self.soft * (1.0 - f)
        e = dpsi - 2.0 * self.b * kappa
        curve = np.abs(kappa) >= self.tangent_curvature
        off = self.offset + self.setpoint
        if self.probe_state is not None:
            if alpha_pair is None:
                raise ValueError("a FeedbackLaw with a SetpointProbe needs alpha_pair, the attack angles (pairs, 2) [rad]")
            off = off + self.probe_state.update(y_pair, alpha_pair, curve, speed)
        if np.any(off != 0.0):
            e = e - off * np.sign(kappa)
        w = np.where(curve, np.clip((f - 0.5) / 0.5, 0.0, 1.0), 0.0)
        if self.lock is not None:
            locked = self.lock_state.update(y_pair, curve, speed, alpha_pair)
            f = np.where(locked, self.lock.factor, f)
            w = np.where(locked, 0.0, w)  # locked: the factor's spring alone, the PI off (and reset)
        self.integral = np.where(w > 0.0, self.integral + e * self.dt, 0.0)
        return f, w, -self.kp * e - self.ki * self.integral

    def torque(self, dpsi, kappa, cant, speed, y_pair=None, alpha_pair=None) -> np.ndarray:
        """Actuator torque [N m] per pair, over the eq.-(7) spring; ``y_pair``: the lateral
        displacement sensors of each pair's two wheelsets (pairs, 2) [m], + left; ``alpha_pair``:
        their estimated attack angles (pairs, 2) [rad] (needed by a probe, or a lock with
        ``alpha_min_rad`` > 0)."""
        f, w, tau_pi = self._pi(dpsi, kappa, cant, speed, y_pair, alpha_pair)
        tau = -(f - 1.0) * self.k7 * dpsi + w * tau_pi
        if self.lock is not None and self.lock.bias_Nm != 0.0:
            tau = tau + np.where(self.lock_state.state == LOCKED, self.lock.bias_Nm * self.lock_state.side, 0.0)
        return tau

    def stiffness(self, dpsi, kappa, cant, speed, y_pair=None, alpha_pair=None) -> np.ndarray:
        """Commanded stiffness [N m/rad] per pair (no spring)."""
        f, w, tau_pi = self._pi(dpsi, kappa, cant, speed, y_pair, alpha_pair)
        radial = 2.0 * self.b * kappa
        safe = np.where(np.abs(radial) > 1e-6, radial, 1.0)
        return f * self.k7 + np.where(np.abs(radial) > 1e-6, -w * tau_pi / safe, 0.0)


class FeedbackController(Controller):
    """The sensor-only feedback controller (see the module docstring); ``action_mode`` torque
    (over the eq.-(7) spring) or stiffness (semi-active, no spring)."""

    needs_binding = True

    def __init__(self, action_mode: str = "torque", kp: float = KP_N_M_PER_RAD, ki: float = KI_N_M_PER_RAD_S,
                 schedule=SCHEDULE, flange_gate_m: float | None = None, name: str | None = None,
                 offset_rad: float = 0.0, lock: FlangeLock | None = None, probe: SetpointProbe | None = None):
        super().__init__()
        if action_mode not in ("torque", "stiffness"):
            raise ValueError(f"action_mode must be 'torque' or 'stiffness', got {action_mode!r}")
        self.action_mode = action_mode
        self.gains = {"kp_N_m_per_rad": float(kp), "ki_N_m_per_rad_s": float(ki)}
        self.schedule = tuple((float(d), float(f)) for d, f in schedule)
        self.flange_gate_m = flange_gate_m
        self.offset_rad = float(offset_rad)
        if lock is not None and not isinstance(lock, FlangeLock):
            raise ValueError(f"lock must be a FlangeLock or None, got {lock!r}")
        if probe is not None and not isinstance(probe, SetpointProbe):
            raise ValueError(f"probe must be a SetpointProbe or None, got {probe!r}")
        if lock is not None and lock.bias_Nm != 0.0 and action_mode != "torque":
            raise ValueError(f"FlangeLock.bias_Nm is a torque: torque mode only, got action_mode={action_mode!r}")
        if lock is not None and probe is not None:
            raise ValueError("give lock or probe, not both (the lock turns the PI off where the probe moves its setpoint)")
        self.lock, self.probe = lock, probe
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
                               self.gains["kp_N_m_per_rad"], self.gains["ki_N_m_per_rad_s"], self.schedule,
                               flange_gate_m=self.flange_gate_m, offset_rad=self.offset_rad, lock=self.lock,
                               probe=self.probe)
        st, scale = u.observation_structure, u.obs_table.scale
        self._read = {k: (st[k], scale[st[k]]) for k in ("coupling_relative_yaw", "curvature", "cant", "speed",
                                                           "lateral_displacement_sensor", "frame_car_relative_yaw")}
        L = u.layout
        self._pairs = np.array(L.coupling_irw_pairs, dtype=np.int64)
        # each IRW wheelset's nominal position ahead of its car body's centre [m] (pairs, 2): a radial
        # wheelset there yaws by kappa x that to the car body, which lies along its supports' chord
        cars = {c.name: c.x_m for c in L.cars}  # (a wheelset without a car body: no estimate, NaN)
        ahead = np.array([L.wheelsets[k].x_nominal_m - cars.get(L.wheelsets[k].car, np.nan) for k in L.irw_wheelsets])
        self._ahead = ahead[self._pairs]
        self._action_type = u.action_type

    def set_setpoint(self, setpoint_rad) -> None:
        """Hold each pair's relative yaw at radial + ``setpoint_rad[i]`` x sign(curvature) [rad]
        from the next action on (the setpoint residual of a policy trained with
        ``residual_setpoint_rad``, agents.controllers.residual_env_action); on tangent track the
        PI is off and the setpoint has no effect."""
        if self.law is None:
            raise RuntimeError(f"controller {self.name!r} is not bound to an env: call bind(env) after env.reset()")
        sp = np.asarray(setpoint_rad, dtype=np.float64)
        if sp.shape != self.law.b.shape or not np.all(np.isfinite(sp)):
            raise ValueError(f"{self.name}: setpoint_rad must be {self.law.b.shape[0]} finite values [rad] (one per "
                             f"coupling), got {setpoint_rad!r}")
        self.law.setpoint = sp

    def _value(self, obs: np.ndarray, key: str) -> np.ndarray:
        sl, scale = self._read[key]
        return np.asarray(obs[sl], dtype=np.float64) * scale

    def attack_angles(self, obs: np.ndarray) -> np.ndarray:
        """Each IRW wheelset's attack angle estimated from the sensors (pairs, 2) [rad], + counter-
        clockwise: its frame's yaw to its car body (``frame_car_relative_yaw``; the frame carries
        the wheelset) minus a radial wheelset's there, kappa x its position ahead of the car body's
        centre (the car lies along the chord of its supports; database curvature at the pair).
        On the circular part of an R 150 m curve its error's median is below 1 mrad, its 90th
        percentile below 2.5 mrad (the test; docs/control.md section 12): the car body's own
        lateral offsets at its supports and the frame-wheelset yaw are left out."""
        if self.law is None:
            raise RuntimeError(f"controller {self.name!r} is not bound to an env: call bind(env) after env.reset()")
        fcy = self._value(obs, "frame_car_relative_yaw")[self._pairs]
        return fcy - self._value(obs, "curvature")[:, None] * self._ahead

    def _act(self, obs, deterministic):
        if self.law is None:
            raise RuntimeError(f"controller {self.name!r} is not bound to an env: call bind(env) after env.reset()")
        dpsi = self._value(obs, "coupling_relative_yaw")
        kappa = self._value(obs, "curvature")
        cant = self._value(obs, "cant")
        speed = float(self._value(obs, "speed")[0])
        y = self._value(obs, "lateral_displacement_sensor")[self._pairs]  # (pairs, 2) [m], + left
        needs_alpha = self.probe is not None or (self.lock is not None and self.lock.alpha_min_rad > 0.0)
        alpha = self.attack_angles(obs) if needs_alpha else None
        if self.action_mode == "torque":
            cmd = self.law.torque(dpsi, kappa, cant, speed, y, alpha)
        else:
            cmd = self.law.stiffness(dpsi, kappa, cant, speed, y, alpha)
        return self._action_type.from_physical(cmd)

    def describe(self):
        return {**super().describe(), "action_mode": self.action_mode, "gains": dict(self.gains),
                "schedule": self.schedule, "offset_rad": self.offset_rad,
                "flange_lock": None if self.lock is None else asdict(self.lock),
                "setpoint_probe": None if self.probe is None else asdict(self.probe)}
