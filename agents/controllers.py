"""Everything that acts on ``irw_gym/CoupledBogie-v0``, behind one interface (the SB3 policy's).

Interface (:class:`Controller`)
-------------------------------
``predict(observation, state=None, episode_start=None, deterministic=True) -> (action, state)``
exactly as ``stable_baselines3`` policies: ``action`` has the env's action shape
``(n_couplings,)`` (one entry per coupling of the vehicle's layout, front to back; a batch of
observations ``(n, obs_dim)`` gives ``(n, n_couplings)``, except for a controller with a state
per control step, which refuses a batch with ValueError: ``feedback`` with k_v != 0, a policy
with a held decision or a latched flange gate), values in [-1, 1]. Besides that:

* ``env_kwargs`` (property): the keyword arguments of ``gymnasium.make`` that the controller
  needs (``action_mode``, ``coupling``, ``observation_mode``, ...); the evaluator builds each
  controller's env with them, the scenario and the vehicle.
* ``bind(env)``: the configuration hook. The evaluator calls it after EVERY ``env.reset()``,
  before the first ``predict`` of the episode. Controllers read the env's public
  configuration there (``env.unwrapped.action_type``, ``observation_structure``,
  ``obs_table``, ``layout``, ``coupling``, ``k_passive``, ``dt``); they never reach into the
  simulator. ``predict`` of a controller that needs the binding raises RuntimeError before
  ``bind``.
* ``check_vehicle(name)``: ValueError if the controller cannot act on that vehicle (a learned
  policy on another vehicle than it was trained on); the evaluator asks before any run.

Controllers (the registry of names is :mod:`agents.registry`)
--------------------------------------------------------------
* :class:`PassiveController` -- presets ``single_axle`` (k_psi = 0), ``two_axle`` (the yaw
  lock, ``two_axle_factor`` x eq. 7), ``coupled_eq7`` (eq. 7) or any explicit k_psi
  [N m/rad]: it asks the env for that passive coupling (``coupling=...`` in its
  ``env_kwargs``, the env builds the spring at every reset) and acts with action 0 in torque
  mode (no actuator torque).
* :class:`ClassicalController` (``classical``) -- a non-learned active controller, torque
  mode on top of the eq.-(7) spring: a stiffness schedule over the cant deficiency (emulated
  by the actuator) plus curvature feed-forward and relative-yaw / lateral feedback terms
  (see its docstring for the law, the gains and the grid searches that chose them:
  :func:`agents.tuning.tune_classical`, ``CLASSICAL_SCHEDULE``). ``classical_stiffness`` is the
  same schedule commanded directly in stiffness mode without the passive spring
  (semi-active).
* :class:`LearnedPolicy` -- a self-contained policy file (an SB3 zip carrying its
  VecNormalize statistics and its resolved training config, :mod:`agents.sb3io`), loaded by
  :func:`agents.registry.load_policy`; ``learned_torque`` / ``learned_stiffness`` are the
  shipped ones in ``agents/pretrained/``.

:func:`agents.registry.make_controller` builds any of them from a name or a path.
"""

from __future__ import annotations

import copy
import dataclasses
import math
from typing import Any, Mapping

import gymnasium as gym
import numpy as np

from agents import sb3io
from agents.sb3io import PolicyLoadError, residual_action  # noqa: F401  (PolicyLoadError: part of this API)
from irw_gym.envs.config import COUPLINGS, K_PSI_MAX_N_M_PER_RAD
from irw_gym.physics.vehicles import DEFAULT_VEHICLE

#: The env kwargs a learned policy takes from its training config (the rest, e.g. the
#: training scenario ``random``, does not describe the env it acts on).
ENV_KWARG_KEYS = ("vehicle", "action_mode", "coupling", "observation_mode", "control_frequency_hz",
                  "sensor_noise_std", "sensor_delay_steps", "max_episode_time_s")
#: The env's defaults of the three arguments every controller states (irw_gym.envs.config).
DEFAULT_ENV_KWARGS = {"action_mode": "torque", "coupling": "coupled_eq7", "observation_mode": "sensors"}


class ActionOffsetWrapper(gym.ActionWrapper):
    """env action = clip(offset + scale x agent action, -1, 1).

    Lets a policy's zero action be a chosen operating point, e.g. exactly eq. (7) in
    stiffness mode without the passive spring (``coupling="single_axle"``, offset -1/3), and
    limits the authority of a residual policy (scale < 1: the policy's [-1, 1] spans
    +-scale x 15 kN m in torque mode). Used by ``irw-train`` for the config keys
    ``action_offset`` / ``action_scale`` and applied by :class:`LearnedPolicy` at evaluation.
    """

    def __init__(self, env: gym.Env, offset: float = 0.0, scale: float = 1.0):
        super().__init__(env)
        self.offset = float(offset)
        self.scale = float(scale)

    def action(self, action):
        return residual_action(action, None, self.offset, self.scale)


def observed(env, observation, block: str) -> np.ndarray:
    """The observation's block ``block`` in physical units (unscaled with the env's observation
    table), ``observation`` of shape (obs_dim,) or (..., obs_dim). ``env``: the unwrapped env."""
    sl = env.observation_structure[block]
    return np.asarray(observation, dtype=np.float64)[..., sl] * env.obs_table.scale[sl]


def curve_gate(env, observation) -> np.ndarray:
    """1.0 per coupling whose track-database curvature (the observation's ``curvature`` block,
    unscaled with the env's observation table) is at least :data:`TANGENT_CURVATURE` (the
    tangent test of the classical schedule and of the feedback PI), else 0.0; shape
    ``observation.shape[:-1] + (n_couplings,)``. ``env``: the unwrapped env."""
    return (np.abs(observed(env, observation, "curvature")) >= TANGENT_CURVATURE).astype(np.float64)


def flange_fade(env, observation, y0_m: float, y1_m: float) -> np.ndarray:
    """clip((y1 - y) / (y1 - y0), 0, 1) per coupling, y [m] the larger |lateral displacement
    sensor| of the coupling's two wheelsets (the observation's ``lateral_displacement_sensor``
    block, unscaled): 1 while both run on the tread, 0 from y1 on (flange contact begins at
    about 5-6.5 mm, the env's reward docs). ``env``: the unwrapped env."""
    y = np.abs(observed(env, observation, "lateral_displacement_sensor"))
    y_pair = np.max(y[..., np.asarray(env.layout.coupling_irw_pairs, dtype=np.int64)], axis=-1)
    return np.clip((y1_m - y_pair) / (y1_m - y0_m), 0.0, 1.0)


#: the allowed range [m] of ``residual_flange_fade_m``'s two bounds
FLANGE_FADE_RANGE_M = (0.0, 0.02)
#: the allowed range [mrad] of ``residual_flange_lock_alpha_mrad``
LOCK_ALPHA_RANGE_MRAD = (0.0, 50.0)


class ResidualGate:
    """Where a residual policy acts, per coupling: env action = base + offset + scale x gate x
    policy action, gate in [0, 1] from the observation alone (sensor and track-database blocks).

    * ``curves_only``: times :func:`curve_gate` (0 on tangent track, where the base acts alone);
    * ``flange_fade_m = (y0, y1)`` [m]: times :func:`flange_fade`, the residual fades out as a
      wheelset of the pair nears its flange, where the base acts alone;
    * ``flange_ramp_m = (y0, y1)`` [m]: times 1 - :func:`flange_fade`, the other way round: the
      residual ramps in as a wheelset of the pair nears its flange and the base acts alone while
      both run on the tread (for a setpoint residual, whose gain is a pair held at a flange,
      docs/control.md section 6);
    * ``flange_lock``: 1 for a pair from the moment both of its wheelsets have run at the same
      flange for a second (agents.feedback.GATE_LOCK, the state machine of agents.feedback.FlangeLock:
      beyond 4.5 mm on one side for 1 s, latched until both are back within 3 mm for 1 s, shut
      for the rest of the curve if a wheelset moves 1.5 mm further out than at the lock, reset
      on tangent track), else 0. Unlike the ramp it has a state: the residual's action, which
      takes one wheelset of the pair off the flange, cannot shut it, nor can a wheelset thrown
      to its flange for a moment by an irregularity open it. The state is per episode
      (:meth:`reset` after every env reset; the gate is then called once per env step, on one
      observation);
    * ``flange_lock_alpha_mrad`` [mrad] (with ``flange_lock``): the lock also needs the pair's
      estimated attack angles (the base's :meth:`~agents.feedback.FeedbackController.attack_angles`,
      from the frames' yaw sensors) at least this large on average over the lock's second
      (FlangeLock's ``alpha_min_rad``, docs/control.md section 12): a pair at one flange with the
      attack angle that wears it, not one running on its tread next to the flange, where any
      setpoint move tips both wheelsets into a flange state that holds itself (section 11);
    * ``flange_lock_alpha_max_mrad`` [mrad] (with ``flange_lock_alpha_mrad``, above it): and that
      mean at most this large at the lock; a locked pair whose mean grows beyond it is shut for the
      rest of the curve (FlangeLock's ``alpha_max_rad``; docs/control.md section 11, "A band on
      the attack angle").

    The training-config keys ``residual_curves_only`` / ``residual_flange_fade_m`` /
    ``residual_flange_ramp_m`` / ``residual_flange_lock`` / ``residual_flange_lock_alpha_mrad`` /
    ``residual_flange_lock_alpha_max_mrad``
    (:meth:`from_config`); used by :class:`ResidualWrapper` in training and by
    :class:`LearnedPolicy` at evaluation.
    """

    def __init__(self, curves_only: bool = False, flange_fade_m=None, flange_ramp_m=None, flange_lock: bool = False,
                 flange_lock_alpha_mrad=None, flange_lock_alpha_max_mrad=None):
        for key, v in (("residual_curves_only", curves_only), ("residual_flange_lock", flange_lock)):
            if not isinstance(v, bool):
                raise ValueError(f"{key} must be true or false, got {v!r}")
        self.curves_only = curves_only
        self.flange_fade_m = self._bounds("residual_flange_fade_m", flange_fade_m)
        self.flange_ramp_m = self._bounds("residual_flange_ramp_m", flange_ramp_m)
        self.flange_lock = flange_lock
        self.flange_lock_alpha_rad = self._alpha("residual_flange_lock_alpha_mrad", flange_lock_alpha_mrad)  # [rad]
        if self.flange_lock_alpha_rad is not None and not flange_lock:
            raise ValueError("residual_flange_lock_alpha_mrad needs residual_flange_lock: true")
        self.flange_lock_alpha_max_rad = self._alpha("residual_flange_lock_alpha_max_mrad",
                                                     flange_lock_alpha_max_mrad)  # [rad]
        if self.flange_lock_alpha_max_rad is not None and not (
                self.flange_lock_alpha_rad is not None and self.flange_lock_alpha_max_rad > self.flange_lock_alpha_rad):
            raise ValueError(f"residual_flange_lock_alpha_max_mrad needs residual_flange_lock_alpha_mrad below it, got "
                             f"{flange_lock_alpha_max_mrad!r} with residual_flange_lock_alpha_mrad "
                             f"{flange_lock_alpha_mrad!r}")
        given = [k for k, on in (("residual_flange_fade_m", self.flange_fade_m is not None),
                                 ("residual_flange_ramp_m", self.flange_ramp_m is not None),
                                 ("residual_flange_lock", flange_lock)) if on]
        if len(given) > 1:
            raise ValueError(f"{' and '.join(given)} exclude each other: give one")
        # the flange lock's state of the episode, the residual's base and the env's pairs (reset)
        self._lock, self._base, self._pairs = None, None, None

    @staticmethod
    def _alpha(key: str, value):
        """An attack-angle key [mrad] as [rad] (None: not given)."""
        if value is None:
            return None
        lo, hi = LOCK_ALPHA_RANGE_MRAD
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or not (
                lo < value <= hi):
            raise ValueError(f"{key} must be null or a number in ({lo:g}, {hi:g}] mrad, got {value!r}")
        return float(value) * 1e-3

    @staticmethod
    def _bounds(key: str, value):
        if value is None:
            return None
        lo, hi = FLANGE_FADE_RANGE_M
        ok = (isinstance(value, (list, tuple)) and len(value) == 2
              and all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value))
        if not ok or not (lo < value[0] < value[1] <= hi):
            raise ValueError(f"{key} must be null or [y0, y1] in metres with {lo:g} < y0 < y1 <= {hi:g}, got {value!r}")
        return float(value[0]), float(value[1])

    @classmethod
    def from_config(cls, config: Mapping) -> "ResidualGate":
        """The gate of a training config (ValueError naming the key for a bad value, or for a
        gate without ``residual_base``)."""
        gate = cls(config.get("residual_curves_only", False), config.get("residual_flange_fade_m"),
                   config.get("residual_flange_ramp_m"), config.get("residual_flange_lock", False),
                   config.get("residual_flange_lock_alpha_mrad"), config.get("residual_flange_lock_alpha_max_mrad"))
        if gate.active and not config.get("residual_base"):
            raise ValueError("residual_curves_only / residual_flange_fade_m / residual_flange_ramp_m / "
                             "residual_flange_lock need a residual_base")
        return gate

    @property
    def active(self) -> bool:
        return (self.curves_only or self.flange_fade_m is not None or self.flange_ramp_m is not None
                or self.flange_lock)

    def reset(self, env, base=None) -> None:
        """A new episode on ``env`` (the unwrapped env): the flange lock starts RADIAL. ``base``:
        the residual's base controller, bound to the env (its attack-angle estimate, needed with
        ``flange_lock_alpha_mrad``)."""
        if self.flange_lock:
            from agents.feedback import GATE_LOCK, FlangeLockState  # agents.feedback imports this module

            lock = GATE_LOCK
            if self.flange_lock_alpha_rad is not None:
                if not hasattr(base, "attack_angles"):
                    raise ValueError(f"residual_flange_lock_alpha_mrad needs a feedback controller as residual_base "
                                     f"(its attack-angle estimate), got {getattr(base, 'name', base)!r}")
                lock = dataclasses.replace(GATE_LOCK, alpha_min_rad=self.flange_lock_alpha_rad,
                                           alpha_max_rad=self.flange_lock_alpha_max_rad or 0.0)
            self._lock = FlangeLockState(lock, env.layout.n_couplings, env.dt)
            self._base = base
            self._pairs = np.asarray(env.layout.coupling_irw_pairs, dtype=np.int64)  # (pairs, 2) IRW indices

    def __call__(self, env, observation):
        """The gate per coupling (1.0 when inactive). ``env``: the unwrapped env."""
        g = 1.0
        if self.curves_only:
            g = g * curve_gate(env, observation)
        if self.flange_fade_m is not None:
            g = g * flange_fade(env, observation, *self.flange_fade_m)
        if self.flange_ramp_m is not None:
            g = g * (1.0 - flange_fade(env, observation, *self.flange_ramp_m))
        if self.flange_lock:
            if self._lock is None:
                raise RuntimeError("residual_flange_lock: the gate has a state per episode; call reset(env) after "
                                   "every env reset")
            obs = np.asarray(observation, dtype=np.float64)
            if obs.ndim != 1:
                raise ValueError(f"residual_flange_lock: the gate takes one observation per env step, got shape "
                                 f"{obs.shape}")
            y = observed(env, obs, "lateral_displacement_sensor")[self._pairs]
            curve = curve_gate(env, obs) > 0.0
            alpha = None if self.flange_lock_alpha_rad is None else self._base.attack_angles(obs)
            g = g * self._lock.update(y, curve, float(observed(env, obs, "speed")[0]), alpha).astype(np.float64)
        return g

    def describe(self) -> dict[str, Any]:
        return {"residual_curves_only": self.curves_only,
                "residual_flange_fade_m": None if self.flange_fade_m is None else list(self.flange_fade_m),
                "residual_flange_ramp_m": None if self.flange_ramp_m is None else list(self.flange_ramp_m),
                "residual_flange_lock": self.flange_lock,
                "residual_flange_lock_alpha_mrad": (None if self.flange_lock_alpha_rad is None
                                                    else self.flange_lock_alpha_rad * 1e3),
                "residual_flange_lock_alpha_max_mrad": (None if self.flange_lock_alpha_max_rad is None
                                                        else self.flange_lock_alpha_max_rad * 1e3)}


#: the config keys of a residual's gate, as :meth:`ResidualGate.describe` names them: those that
#: :func:`regate` may change in a policy file (the gate acts on the residual's output only, so a
#: policy can be run under another gate than it was trained with; docs/control.md section 11)
GATE_KEYS = tuple(ResidualGate().describe())


#: the allowed range [rad] of ``residual_setpoint_rad`` (the setpoint residual's authority)
SETPOINT_RANGE_RAD = (0.0, 0.05)


def residual_setpoint(config: Mapping) -> float | None:
    """The ``residual_setpoint_rad`` of a training config (None: the residual is added to the
    base's action). ValueError naming the key for a value outside (0, 0.05] rad, for a setpoint
    without a ``residual_base``, and with ``action_offset`` / ``action_scale`` (they scale an
    action the setpoint residual does not add)."""
    sp = config.get("residual_setpoint_rad")
    if sp is None:
        return None
    lo, hi = SETPOINT_RANGE_RAD
    if isinstance(sp, bool) or not isinstance(sp, (int, float)) or not math.isfinite(sp) or not (lo < sp <= hi):
        raise ValueError(f"residual_setpoint_rad must be null or a number in ({lo:g}, {hi:g}] rad, got {sp!r}")
    if not config.get("residual_base"):
        raise ValueError("residual_setpoint_rad needs a residual_base (a feedback controller)")
    if config.get("action_offset", 0.0) or config.get("action_scale", 1.0) != 1.0:
        raise ValueError("residual_setpoint_rad takes no action_offset / action_scale (the policy's action is the "
                         "setpoint offset, residual_setpoint_rad x action)")
    return float(sp)


#: the allowed range of ``residual_hold_steps`` (env steps a residual policy's action is held)
HOLD_STEPS_RANGE = (1, 500)


def residual_hold_steps(config: Mapping) -> int:
    """The ``residual_hold_steps`` of a training config (default 1: a decision every env step).
    ValueError naming the key for a value that is no integer in [1, 500], and for a hold > 1
    without a ``residual_base``."""
    n = config.get("residual_hold_steps", 1)
    lo, hi = HOLD_STEPS_RANGE
    if isinstance(n, bool) or not isinstance(n, int) or not (lo <= n <= hi):
        raise ValueError(f"residual_hold_steps must be an integer in [{lo}, {hi}], got {n!r}")
    if n > 1 and not config.get("residual_base"):
        raise ValueError("residual_hold_steps needs a residual_base (the base acts on every env step)")
    return n


def residual_env_action(base: "Controller", observation, action, offset: float = 0.0, scale=1.0, gate=1.0,
                        setpoint_rad: float | None = None) -> np.ndarray:
    """The env action of a residual policy on ``base`` (training: :class:`ResidualWrapper`,
    evaluation: :class:`LearnedPolicy`; one formula for both).

    * ``setpoint_rad`` None: clip(base action + offset + scale x gate x action, -1, 1)
      (:func:`agents.sb3io.residual_action`): the residual is added to the base's action.
    * ``setpoint_rad`` given (``residual_setpoint_rad``; the base is a feedback controller): the
      policy's action moves the base PI's setpoint, radial + setpoint_rad x gate x clip(action,
      -1, 1) x sign(curvature) per coupled pair, and the env gets the base's action. A residual
      added to the action of a PI with an integral is cancelled by that integral within a few
      tenths of a second (k_p / k_i = 0.2 s): it can only act in transients. A setpoint the PI
      holds is a persistent, stable change of the pair's differential state.
    """
    if setpoint_rad is None:
        return residual_action(action, base.predict(observation)[0], offset, scale * gate)
    a = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
    base.set_setpoint(setpoint_rad * gate * a)
    return residual_action(np.zeros_like(a), base.predict(observation)[0])


class ResidualWrapper(gym.Wrapper):
    """env action = clip(base controller's action + offset + scale x gate x agent action, -1, 1).

    Residual RL on top of a non-learned controller (a :class:`Controller`, e.g. the registry's
    ``feedback``): the base is bound to the env after every reset (its ``bind`` hook) and
    acts on the latest observation; ``gate`` (a :class:`ResidualGate`, default: 1 everywhere)
    says where the residual acts. ``penalty`` w >= 0 subtracts w x mean((gate x agent action)^2)
    from the reward (``info["residual_penalty"]``: the subtracted amount), so that a residual is
    used only where it earns more than it costs (the actuator-effort term prices the whole
    torque, and a residual of 0.2 x 15 kN m costs it only 0.002 per step). Used by
    ``irw-train`` for the config keys ``residual_base``, ``residual_curves_only``,
    ``residual_flange_fade_m``, ``residual_penalty``; the gate is reproduced by
    :class:`LearnedPolicy` at evaluation.
    """

    def __init__(self, env: gym.Env, base: "Controller", offset: float = 0.0, scale: float = 1.0,
                 gate: ResidualGate | None = None, penalty: float = 0.0, setpoint_rad: float | None = None,
                 hold_steps: int = 1):
        super().__init__(env)
        if not isinstance(base, Controller):
            raise TypeError(f"base must be a Controller (agents.registry.make_controller(name)), got {base!r}")
        if setpoint_rad is not None and not hasattr(base, "set_setpoint"):
            raise ValueError(f"residual_setpoint_rad: the base {base.name!r} has no setpoint (a feedback controller has)")
        self.setpoint_rad = setpoint_rad
        self.hold_steps = int(hold_steps)
        self.base = base
        self.base_name = base.name
        self.offset = float(offset)
        self.scale = float(scale)
        self.gate = gate or ResidualGate()
        self.penalty = float(penalty)
        self._obs = None

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self.base.bind(self.env)
        self.gate.reset(self.env.unwrapped, self.base)
        self._obs = obs
        return obs, info

    def step(self, action):
        """``hold_steps`` env steps with the same policy action (the base acting on each), or
        fewer if the episode ends; the reward is their sum."""
        total, charged = 0.0, 0.0
        clipped = np.clip(np.asarray(action, dtype=np.float64), -1, 1)  # for the price
        for _ in range(self.hold_steps):
            gate = self.gate(self.env.unwrapped, self._obs)
            a = residual_env_action(self.base, self._obs, action, self.offset, self.scale, gate, self.setpoint_rad)
            obs, r, term, trunc, info = self.env.step(a)
            if self.penalty:
                cost = self.penalty * float(np.mean((gate * clipped) ** 2))
                r, charged = r - cost, charged + cost
            total += r
            self._obs = obs
            if term or trunc:
                break
        if self.penalty:
            info = {**info, "residual_penalty": charged}
        return obs, total, term, trunc, info


class BaselineRewardWrapper(gym.Wrapper):
    """reward = the env's reward - the reward a baseline controller earns on a twin of the episode.

    At every reset the env (with its wrappers below this one) is copied (``copy.deepcopy``: the
    same scenario, plant, irregularity draw, sensor noise stream and random generator, bit for
    bit), the baseline controller is bound to the copy, and the copy is stepped with the
    baseline's action in lockstep with the env; each step's reward is the env's minus the
    twin's (``info["baseline_reward"]``: the twin's; 0 once the twin's episode has ended).
    The twin does not see the policy's actions, so its reward is a control variate: the
    policy's objective is unchanged, but the scenario's own wear level (which differs by orders
    of magnitude across the envelope, and which the value function would otherwise have to
    guess from sensors) is taken out of the returns, leaving what the policy's actions changed.
    Training only (``irw-train``'s ``reward_baseline``); it doubles the physics per step.
    """

    def __init__(self, env: gym.Env, baseline: "Controller"):
        super().__init__(env)
        if not isinstance(baseline, Controller):
            raise TypeError(f"baseline must be a Controller (agents.registry.make_controller(name)), got {baseline!r}")
        self.baseline = baseline
        self._twin = None
        self._twin_obs = None

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self._twin = copy.deepcopy(self.env)
        self._twin_obs = obs
        self.baseline.bind(self._twin)
        return obs, info

    def step(self, action):
        obs, r, term, trunc, info = self.env.step(action)
        r_twin = 0.0
        if self._twin is not None:
            self._twin_obs, r_twin, t_term, t_trunc, _ = self._twin.step(self.baseline.predict(self._twin_obs)[0])
            if t_term or t_trunc:
                self._twin = None
        return obs, float(r) - float(r_twin), term, trunc, {**info, "baseline_reward": float(r_twin)}


# ------------------------------------------------------------------------------ base ------
class Controller:
    """Base class: SB3-style ``predict`` plus the ``env_kwargs`` / ``bind(env)`` /
    ``check_vehicle`` hooks. A subclass defines ``_act(obs, deterministic)`` for one
    observation (returning one action entry per coupling) and, if it needs another env than
    the default, ``env_kwargs``."""

    name = "controller"
    needs_binding = False

    def __init__(self) -> None:
        self._env = None

    @property
    def env_kwargs(self) -> dict[str, Any]:
        """The env's defaults unless set (the registry sets those an entry names)."""
        given = getattr(self, "_env_kwargs", None)
        return dict(DEFAULT_ENV_KWARGS if given is None else given)

    @env_kwargs.setter
    def env_kwargs(self, kwargs: Mapping[str, Any]) -> None:
        self._env_kwargs = dict(kwargs)

    def bind(self, env) -> None:
        """Called after every ``env.reset()``; stores ``env.unwrapped``."""
        self._env = env.unwrapped

    def check_vehicle(self, vehicle: str) -> None:
        """ValueError if this controller cannot act on the registered vehicle ``vehicle`` (all
        layout-driven controllers can)."""

    @property
    def env(self):
        if self._env is None:
            raise RuntimeError(f"controller {self.name!r} is not bound to an env: call bind(env) after env.reset()")
        return self._env

    @property
    def n_couplings(self) -> int:
        """Number of couplings of the bound env's vehicle (the action size)."""
        return self.env.layout.n_couplings

    def _act(self, obs: np.ndarray, deterministic: bool) -> np.ndarray:  # one observation -> (n_couplings,)
        raise NotImplementedError

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        obs = np.asarray(observation, dtype=np.float32)
        if obs.ndim == 2:
            acts = np.stack([self._act(o, deterministic) for o in obs])
        elif obs.ndim == 1:
            acts = self._act(obs, deterministic)
        else:
            raise ValueError(f"observation must have shape (obs_dim,) or (n_env, obs_dim), got {obs.shape}")
        return np.clip(np.asarray(acts, dtype=np.float32), -1.0, 1.0), state

    def describe(self) -> dict[str, Any]:
        return {"name": self.name, "type": type(self).__name__}


def _check_env(ctrl: Controller, u, want: Mapping[str, Any]) -> None:
    """ValueError naming the first env argument in which the bound env differs from ``want``."""
    have = {"action_mode": u.action_mode, "coupling": u.coupling, "observation_mode": u.observation_mode}
    for k, v in want.items():
        if k in have and have[k] != v:
            raise ValueError(f"{ctrl.name}: needs {k}={v!r}, the env has {have[k]!r}")


# ------------------------------------------------------------------------------ passive ---
class PassiveController(Controller):
    """A passive coupled bogie of stiffness k_psi: the env builds the spring
    (``coupling=<preset or k_psi>`` in :attr:`env_kwargs`), the actuator stays at zero."""

    needs_binding = True

    def __init__(self, preset: str | float = "coupled_eq7", name: str | None = None):
        super().__init__()
        if isinstance(preset, str) and preset not in COUPLINGS:
            try:
                preset = float(preset)
            except ValueError:
                raise ValueError(f"passive preset must be one of {list(COUPLINGS)} or a k_psi in N m/rad, "
                                 f"got {preset!r}") from None
        if not isinstance(preset, str) and not (math.isfinite(float(preset))
                                                and 0.0 <= float(preset) <= K_PSI_MAX_N_M_PER_RAD):
            raise ValueError(f"explicit k_psi must be a finite number in [0, {K_PSI_MAX_N_M_PER_RAD:g}] N m/rad, "
                             f"got {preset!r}")
        self.preset = preset if isinstance(preset, str) else float(preset)
        self.name = name or (preset if isinstance(preset, str) else f"k_psi_{float(preset):g}")
        self.k_psi: float | None = None

    @property
    def env_kwargs(self):
        return {"action_mode": "torque", "coupling": self.preset, "observation_mode": "sensors"}

    def bind(self, env) -> None:
        super().bind(env)
        u = env.unwrapped
        _check_env(self, u, {"action_mode": "torque", "coupling": self.preset})
        self.k_psi = float(u.k_passive)

    def _act(self, obs, deterministic):
        return np.zeros(self.n_couplings)  # raises before bind (the env's spring would be unchecked)

    def describe(self):
        return {**super().describe(), "preset": self.preset, "k_psi_N_m_per_rad": self.k_psi}


# ------------------------------------------------------------------------------ classical -
CLASSICAL_DEFAULT_GAINS = {
    "k_ff": 0.0,                # with the eq.-(7) spring in place (1.0 without it)
    "k_yaw_N_m_per_rad": 0.0,
    "k_y_N_per_m": 0.0,
    "k_v_N_s": 0.0,
    "k_cm_N_per_m": 0.0,
}
# Stiffness schedule over the cant deficiency d = V^2 |kappa| - g |cant| [m/s^2]: nodes
# (d, k_psi / k_psi(eq. 7)), linear in between, constant outside; on tangent track
# (|kappa| < TANGENT_CURVATURE) the factor is TANGENT_FACTOR. From the passive stiffness grid on
# R = 350 m / 60 mm cant at 20..60 km/h (training-type curves, not in the evaluation suite):
#   d [m/s^2]     -0.30  -0.19  -0.04  +0.16  +0.40
#   best factor     0      0     0.5    1.0    1.0
#   wear, best    3457   3368   2753    909    217   [N, IRW total]
#   wear, eq. 7   6135   5582   4667    909    217
CLASSICAL_SCHEDULE = ((-0.12, 0.0), (-0.06, 0.5), (0.02, 0.5), (0.08, 1.0))
TANGENT_CURVATURE = 1e-4  # [1/m]
TANGENT_FACTOR = 1.0
"""Gains of the torque terms of ``classical``, from :func:`agents.tuning.tune_classical` (objective: composite
score summed over ``tangent_offset`` and a R 400 m / 55 km/h / 40 mm curve; eq. 7 alone
scores 1.344; no stiffness schedule in this grid):

=========================================  =========  ===========  ==========
gains (others 0)                            objective  tangent      curve
=========================================  =========  ===========  ==========
none (= passive eq. 7)                      1.344      0.534        0.809
k_v = 1e4 N s                               1.351      0.540        0.811
k_v = 3e4                                   1.468      0.636        0.832
k_y = 3e4 / 1e5 / 3e5 N/m                   1.41-1.44  0.60-0.63    0.81
k_y = 1e5, k_v = 3e4                        2.526      1.029        1.497
k_y = 3e5, k_v = 3e4                        5.845      2.300        3.545
k_y = -1e4, k_v = -5e3                      1.379      0.567        0.812
k_yaw = -2e5 / +2e5 / +1e6 N m/rad          1.370 / 1.424 / 14.72
k_ff = -0.3 / +0.3                          2.712 / 2.346 (curve 2.18 / 1.81)
k_cm = -3e5 / -1e5 / +1e5 / +3e5 N/m        3.82 / 1.63 / 1.80 / 4.01
=========================================  =========  ===========  ==========

None of these torque terms beats the passive eq.-(7) bogie: the grid's optimum is zero gains,
so they ship at zero (available as constructor arguments). What does pay is the relative-yaw
STIFFNESS, scheduled over the cant deficiency (``CLASSICAL_SCHEDULE`` below): eq. 7 is best at
cant deficiency, a soft mechanism (single-axle-like) at cant excess.
"""


#: The observation blocks the classical controllers read (by name; kinds sensor and track).
CLASSICAL_BLOCKS = ("coupling_relative_yaw", "lateral_displacement_sensor", "speed", "curvature", "cant")
CLASSICAL_COUPLINGS = ("coupled_eq7", "single_axle")  # the passive springs the law is written for


class ClassicalController(Controller):
    r"""Cant-deficiency stiffness schedule, curvature feed-forward and feedback on relative yaw
    and wheelset lateral displacements, acting on the ``sensors`` observation alone.

    Torque mode on top of the mechanism's eq.-(7) spring (``coupling="coupled_eq7"``). For
    coupling i (front frame f, rear frame r; actuator torque positive turning the front frame's
    front to the left, the reaction on the rear frame):

    .. math::
        \tau_i = k_{ff}\,k_{\psi,7}\,2b\,\kappa_i
               + k_{yaw}\,(2b\,\kappa_i - \Delta\psi_i)
               + k_y\,(y_r - y_f) + k_v\,(\dot y_r - \dot y_f) + k_{cm}\,(y_f + y_r)/2
               - (k_{des,i} - k_{spring})\,\Delta\psi_i

    * feed-forward: the eq.-(7) radial moment :math:`k_{\psi,7}\,2b\,\kappa` at the
      coupling's track curvature :math:`\kappa_i`. With the eq.-(7) spring in place the
      spring already supplies it when the pair is radial, so k_ff = 0 there; without the
      spring (``coupling="single_axle"``) k_ff = 1 reproduces eq. (7) at the radial position.
    * relative-yaw feedback toward the radial relative yaw :math:`2b\kappa_i` (measured
      coupling relative yaw :math:`\Delta\psi_i`, front minus rear frame);
    * lateral feedback: a wheelset displaced to one side is yawed with its front toward the
      track centre, so that its lateral creep force pushes it back and it leaves the flange
      (front: :math:`-k_y y_f` turns it to the right when it is left of centre; the rear
      frame gets the reaction, hence :math:`+k_y y_r`), with lateral-velocity damping
      :math:`k_v`;
    * the stiffness schedule (:meth:`stiffness_factor`): the desired stiffness
      :math:`k_{des,i} = f(d_i)\,k_{\psi,7}` over the cant deficiency
      :math:`d_i = V^2|\kappa_i| - g \sin|\phi_i|` (cant angle :math:`\phi_i`), emulated
      on top of the spring the env built (:math:`k_{spring}`, ``env.unwrapped.k_passive``).
      ``classical_stiffness`` commands :math:`k_{des,i}` directly (stiffness mode,
      ``coupling="single_axle"``) and has no torque terms.

    What it reads (the observation only, never the simulator): the blocks of
    :data:`CLASSICAL_BLOCKS` by name through ``env.unwrapped.observation_structure``, unscaled
    to physical units with the observation table's scales (``env.unwrapped.obs_table.scale``):
    the sensors ``coupling_relative_yaw`` [rad], ``lateral_displacement_sensor`` [m] (IRW
    wheelsets front to back) and ``speed`` [m/s] -- with the env's sensor noise
    (``sensor_noise_std``, default 1 % of each scale) and delay -- and the track-database
    blocks ``curvature`` [1/m] and ``cant`` [rad] at each coupling. The lateral velocity is
    not a sensor: it is estimated as the difference of two successive lateral-displacement
    measurements over the control period (0 at the first step after ``bind``), so with
    k_v != 0 ``predict`` takes one observation per control step, not a batch (k_v is 0 by
    default). At ``bind`` it takes from the env's configuration: which IRW wheelsets each
    coupling links (``layout.couplings[i].front_wheelset`` / ``rear_wheelset``), b and the
    eq.-(7) stiffness of the NOMINAL vehicle (the layout's coupling quantities, built from
    the env's parameters), the spring the env built (``k_passive``), the control period
    (``dt``) and the physical -> [-1, 1] map (``env.unwrapped.action_type.from_physical``;
    the action is clipped to [-1, 1], i.e. to the +-15 kN m of the actuator). Note the
    structural limit: the actuator acts only on the RELATIVE yaw of the pair, so a
    displacement or yaw common to both wheelsets of a coupled bogie (the flange running of
    both at cant excess or deficiency) is not controllable by it quasi-statically. The
    default gains come from :func:`agents.tuning.tune_classical` (see
    ``CLASSICAL_DEFAULT_GAINS``).
    """

    name = "classical"
    needs_binding = True

    def __init__(self, k_ff: float | None = None, k_yaw_N_m_per_rad: float | None = None,
                 k_y_N_per_m: float | None = None, k_v_N_s: float | None = None, k_cm_N_per_m: float | None = None,
                 coupling: str = "coupled_eq7", schedule=CLASSICAL_SCHEDULE, tangent_factor: float = TANGENT_FACTOR,
                 action_mode: str = "torque", name: str = "classical"):
        super().__init__()
        if action_mode not in ("torque", "stiffness"):
            raise ValueError(f"action_mode must be 'torque' or 'stiffness', got {action_mode!r}")
        if coupling not in CLASSICAL_COUPLINGS:
            raise ValueError(f"coupling must be one of {list(CLASSICAL_COUPLINGS)} (the spring the law is written "
                             f"for), got {coupling!r}")
        if action_mode == "stiffness" and (schedule is None or coupling != "single_axle"):
            raise ValueError("the stiffness-mode classical controller commands the scheduled stiffness itself: "
                             "it needs a schedule and coupling='single_axle' (no passive spring)")
        self.action_mode = action_mode
        self.coupling = coupling
        g = dict(CLASSICAL_DEFAULT_GAINS)
        if coupling == "single_axle":
            g["k_ff"] = 1.0
        for k, v in (("k_ff", k_ff), ("k_yaw_N_m_per_rad", k_yaw_N_m_per_rad), ("k_y_N_per_m", k_y_N_per_m),
                     ("k_v_N_s", k_v_N_s), ("k_cm_N_per_m", k_cm_N_per_m)):
            if v is not None:
                if not math.isfinite(float(v)):
                    raise ValueError(f"{k} must be finite, got {v!r}")
                g[k] = float(v)
        self.gains = g
        self.schedule = None if schedule is None else tuple((float(d), float(f)) for d, f in schedule)
        if self.schedule is not None:
            ds = [d for d, _ in self.schedule]
            if not self.schedule or ds != sorted(ds) or any(f < 0 for _, f in self.schedule):
                raise ValueError(f"schedule must be (d, factor >= 0) nodes sorted by d, got {schedule!r}")
        self.tangent_factor = float(tangent_factor)
        self.name = name

    @property
    def env_kwargs(self):
        return {"action_mode": self.action_mode, "coupling": self.coupling, "observation_mode": "sensors"}

    def bind(self, env) -> None:
        super().bind(env)
        u = env.unwrapped
        _check_env(self, u, {"action_mode": self.action_mode, "coupling": self.coupling})
        missing = [b for b in CLASSICAL_BLOCKS if b not in u.observation_structure]
        if missing:
            raise ValueError(f"{self.name}: the observation has no block(s) {missing}; it reads {list(CLASSICAL_BLOCKS)}")
        scale = u.obs_table.scale
        self._blocks = {b: (u.observation_structure[b], scale[u.observation_structure[b]]) for b in CLASSICAL_BLOCKS}
        L = u.layout
        pairs = np.array(L.coupling_irw_pairs, dtype=np.int64)  # in the order of lateral_displacement_sensor
        self._front, self._rear = pairs[:, 0], pairs[:, 1]
        self._b = np.array([c.b_m for c in L.couplings])  # half the bogie spacing of each pair [m]
        self._k7 = np.array([c.k_psi_eq7_N_m_per_rad for c in L.couplings])  # eq. (7) [N m/rad]
        self._k_spring = float(u.k_passive)  # the spring the env built [N m/rad]
        self._dt = float(u.dt)  # control period [s]
        self._action = u.action_type
        self._y_prev = None

    def measure(self, obs) -> dict[str, np.ndarray]:
        """The physical values of :data:`CLASSICAL_BLOCKS` in one observation (entry x scale)."""
        self.env  # noqa: B018 - raises before bind
        o = np.asarray(obs, dtype=np.float64)
        return {name: o[sl] * sc for name, (sl, sc) in self._blocks.items()}

    def stiffness_factor(self, kappa: np.ndarray, cant: np.ndarray, speed: float) -> np.ndarray:
        """Scheduled k_psi / k_psi(eq. 7) per coupling from curvature [1/m], cant [rad], speed [m/s]."""
        from irw_gym.physics.params import GRAVITY_M_S2

        d = speed**2 * np.abs(kappa) - GRAVITY_M_S2 * np.sin(np.abs(cant))
        nodes = np.array(self.schedule)
        f = np.interp(d, nodes[:, 0], nodes[:, 1])
        return np.where(np.abs(kappa) < TANGENT_CURVATURE, self.tangent_factor, f)

    def _lateral_velocity(self, y: np.ndarray) -> np.ndarray:
        """dy/dt of the IRW wheelsets [m/s] from successive measurements (0 at the first one)."""
        v = np.zeros_like(y) if self._y_prev is None else (y - self._y_prev) / self._dt
        self._y_prev = y
        return v

    def torque(self, obs) -> np.ndarray:
        """The control law's torques [N m] per coupling, from one observation."""
        m = self.measure(obs)
        g = self.gains
        dpsi, kappa = m["coupling_relative_yaw"], m["curvature"]
        y = m["lateral_displacement_sensor"]
        yf, yr = y[self._front], y[self._rear]
        radial = 2.0 * self._b * kappa
        tau = (g["k_ff"] * self._k7 * radial + g["k_yaw_N_m_per_rad"] * (radial - dpsi)
               + g["k_y_N_per_m"] * (yr - yf) + g["k_cm_N_per_m"] * 0.5 * (yf + yr))
        if g["k_v_N_s"]:
            v = self._lateral_velocity(y)
            tau = tau + g["k_v_N_s"] * (v[self._rear] - v[self._front])
        if self.schedule is not None:  # emulate the scheduled stiffness on top of the built spring
            k_des = self.stiffness_factor(kappa, m["cant"], float(m["speed"][0])) * self._k7
            tau = tau - (k_des - self._k_spring) * dpsi
        return tau

    def stiffness_command(self, obs) -> np.ndarray:
        """Stiffness-mode law: the scheduled k_psi [N m/rad] per coupling (no torque terms)."""
        m = self.measure(obs)
        return self.stiffness_factor(m["curvature"], m["cant"], float(m["speed"][0])) * self._k7

    def _act(self, obs, deterministic):
        law = self.stiffness_command if self.action_mode == "stiffness" else self.torque
        return self._action.from_physical(law(obs))

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        if self.gains["k_v_N_s"] and np.ndim(observation) == 2:
            raise ValueError(f"{self.name}: with k_v != 0 the lateral velocity is estimated from successive "
                             "observations: give one observation per control step, not a batch")
        return super().predict(observation, state, episode_start, deterministic)

    def describe(self):
        return {**super().describe(), "action_mode": self.action_mode, "gains": dict(self.gains),
                "coupling": self.coupling,
                "schedule": self.schedule, "tangent_factor": self.tangent_factor}


# ------------------------------------------------------------------------------ learned ---
def policy_env_kwargs(config: Mapping) -> dict[str, Any]:
    """The env kwargs of :data:`ENV_KWARG_KEYS` in a (translated, :func:`agents.sb3io.upgrade_config`)
    training config: the env a learned policy acts in."""
    ek = dict(config.get("env_kwargs") or {})
    return {**DEFAULT_ENV_KWARGS, **{k: ek[k] for k in ENV_KWARG_KEYS if k in ek}}


class LearnedPolicy(Controller):
    """An SB3 policy with its VecNormalize observation statistics and training config.

    The env it needs (``env_kwargs``) is the one it was trained on (``vehicle`` if the config
    names one, ``action_mode``, ``coupling``, observation mode, control frequency, sensor
    noise/delay from the training config; see :func:`policy_env_kwargs`). The config's
    ``action_offset`` / ``action_scale`` map the policy's action to the env's; with
    ``residual_base`` the policy is a residual on that controller (``base``, built by
    :func:`agents.registry.load_policy` from the registry), which is then bound in ``bind``
    like the env it runs on: env action = :func:`agents.sb3io.residual_action` (clip(base +
    offset + scale x policy action, -1, 1)). It acts on the observation alone; ``bind``
    checks the env's action mode, coupling, observation mode and vehicle, and
    :meth:`check_vehicle` refuses any other vehicle than the trained one (its observation and
    action have that vehicle's layout). ``normalization``: the statistics of
    :func:`agents.sb3io.prepared_normalization` (None: trained without observation
    normalisation).
    """

    def __init__(self, model, normalization: Mapping | None = None, config: Mapping | None = None,
                 name: str = "learned", path: str | None = None, sources: Mapping | None = None,
                 base: Controller | None = None):
        super().__init__()
        self.model = model
        self.normalization = normalization
        self.sources = dict(sources or {})
        self.config = dict(config or {})
        self.action_offset = float(self.config.get("action_offset", 0.0) or 0.0)
        self.action_scale = float(self.config.get("action_scale", 1.0) or 1.0)
        try:
            self.gate = ResidualGate.from_config(self.config)
            self.setpoint_rad = residual_setpoint(self.config)
            self.hold_steps = residual_hold_steps(self.config)
        except ValueError as exc:
            raise ValueError(f"{name}: {exc}") from None
        if self.config.get("residual_base") and base is None:
            raise ValueError(f"{name}: the policy is a residual on {self.config['residual_base']!r}: give its base "
                             "controller (agents.registry.load_policy does)")
        self.base = base
        self.name = name
        self.path = path
        self._held, self._since = None, self.hold_steps  # the held policy action; the first predict asks the model

    @property
    def env_kwargs(self):
        return policy_env_kwargs(self.config)

    @property
    def trained_vehicle(self) -> str:
        """The registered name of the vehicle the policy was trained on."""
        from irw_gym.physics.vehicles import resolve_vehicle

        spec = self.env_kwargs.get("vehicle", DEFAULT_VEHICLE)
        try:
            return resolve_vehicle(spec)[0]
        except ValueError:  # a vehicle file that is not there any more: its name as written
            return str(spec)

    def check_vehicle(self, vehicle: str) -> None:
        if vehicle != self.trained_vehicle:
            raise ValueError(f"the learned policy {self.name} ({self.path}) was trained on vehicle "
                             f"{self.trained_vehicle!r} and cannot act on {vehicle!r} (its observation and action "
                             "have the trained vehicle's layout)")

    def bind(self, env) -> None:
        super().bind(env)
        self._held, self._since = None, self.hold_steps  # a new episode: the next predict asks the model
        u = env.unwrapped
        self.check_vehicle(u.vehicle)
        if self.base is not None:
            self.base.bind(env)
        self.gate.reset(u, self.base)
        _check_env(self, u, self.env_kwargs)

    def normalize(self, obs: np.ndarray) -> np.ndarray:
        return sb3io.normalize_observation(obs, self.normalization)

    @property
    def stepwise(self) -> bool:
        """True if the policy has a state per env step (a decision held for ``residual_hold_steps``
        > 1, or a latched flange gate): it acts on one observation per env step, not a batch."""
        return self.hold_steps > 1 or bool(self.gate.flange_lock)

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        obs = np.asarray(observation, dtype=np.float32)
        exp = self.model.observation_space.shape
        if obs.shape[-1:] != exp:
            raise ValueError(f"{self.name}: observation of shape {obs.shape}, the policy expects {exp}")
        if self.stepwise and obs.ndim != 1:
            raise ValueError(f"{self.name}: a policy with residual_hold_steps > 1 or residual_flange_lock has a state "
                             f"per env step: give one observation per env step, not a batch of shape {obs.shape}")
        if self._since >= self.hold_steps:
            act, state = self.model.predict(self.normalize(obs), state=state, episode_start=episode_start,
                                            deterministic=deterministic)
            self._held, self._since = act, 0
        act = self._held  # held for residual_hold_steps env steps, as in training
        self._since += 1
        gate = self.gate(self.env, obs)  # 1.0 when inactive
        if self.base is None:
            a = residual_action(act, None, self.action_offset, self.action_scale * gate)
        else:  # a residual policy
            a = residual_env_action(self.base, obs, act, self.action_offset, self.action_scale, gate, self.setpoint_rad)
        return a.astype(np.float32), state

    def describe(self):
        return {**super().describe(), "path": self.path, "algo": self.config.get("algo"),
                "env_kwargs": self.env_kwargs, "action_offset": self.action_offset, "action_scale": self.action_scale,
                "residual_base": self.config.get("residual_base"), **self.gate.describe(),
                "residual_setpoint_rad": self.setpoint_rad, "residual_hold_steps": self.hold_steps,
                "parts": self.sources}


def run_episode(controller: Controller, env, seed: int = 0, scenario=None, callback=None) -> dict:
    """Run one episode of ``controller`` on ``env`` (bind after reset); returns a small summary.

    ``callback(env, info)`` is called after reset and after every step (the evaluator records
    the simulator's :class:`~irw_gym.physics.simulator.History` there).
    """
    options = {"scenario": scenario} if scenario is not None else None
    obs, info = env.reset(seed=seed, options=options)
    controller.bind(env)
    if callback is not None:
        callback(env, info)
    state, start, total, n = None, True, 0.0, 0
    while True:
        action, state = controller.predict(obs, state=state, episode_start=np.array([start]), deterministic=True)
        start = False
        obs, r, term, trunc, info = env.step(action)
        total += float(r)
        n += 1
        if callback is not None:
            callback(env, info)
        if term or trunc:
            break
    return {"return": total, "steps": n, "terminated": bool(term), "reason": info.get("termination_reason", "")}


def regate(src, dst, changes: Mapping[str, Any]) -> "sb3io.PolicyFile":
    """Write a copy of the policy file ``src`` to ``dst`` (which must not exist) with the gate keys
    ``changes`` (of :data:`GATE_KEYS`) set in its embedded config; every other member is copied
    byte for byte. ValueError naming the key for a key outside :data:`GATE_KEYS` or a gate
    :class:`ResidualGate` refuses; FileExistsError if ``dst`` exists."""
    from pathlib import Path

    from irw_gym.cli.outputs import atomic_path

    unknown = sorted(set(changes) - set(GATE_KEYS))
    if unknown:
        raise ValueError(f"only the gate keys {list(GATE_KEYS)} can be changed, got {unknown}")
    pf = sb3io.read_policy_file(src)
    config = {**pf.config, **changes}
    ResidualGate.from_config(config)
    dst = Path(dst)
    if dst.exists():
        raise FileExistsError(f"{dst} exists: give a new file name (a policy file is never overwritten)")
    with atomic_path(dst) as tmp:
        tmp.write_bytes(pf.path.read_bytes())
        sb3io.embed(tmp, config, pf.normalization)
    return sb3io.read_policy_file(dst)


def main(argv=None) -> int:
    """``python -m agents.controllers gate MODEL.zip NEW.zip --set KEY=VALUE [...]``: a copy of a
    residual policy under another gate (:func:`regate`; VALUE is YAML: 6.0, true, null, [0.004, 0.006])."""
    import argparse
    import sys

    import yaml

    ap = argparse.ArgumentParser(prog="python -m agents.controllers", description=main.__doc__)
    ap.add_argument("command", choices=["gate"])
    ap.add_argument("model", help="the policy file")
    ap.add_argument("new", help="the copy to write (must not exist)")
    ap.add_argument("--set", action="append", required=True, metavar="KEY=VALUE",
                    help=f"a gate key to change, one of {', '.join(GATE_KEYS)}")
    args = ap.parse_args(argv)
    changes = {}
    for item in args.set:
        key, eq, value = item.partition("=")
        if not eq:
            ap.error(f"--set takes KEY=VALUE, got {item!r}")
        try:
            changes[key] = yaml.safe_load(value)
        except yaml.YAMLError as exc:
            ap.error(f"--set {key}: not a YAML value ({exc})")
    try:
        pf = regate(args.model, args.new, changes)
    except (PolicyLoadError, ValueError, FileExistsError) as exc:
        print(f"controllers: error: {exc}", file=sys.stderr)
        return 2
    print(f"controllers: wrote {pf.path} (" + ", ".join(f"{k}: {pf.config[k]!r}" for k in changes) + ")")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
