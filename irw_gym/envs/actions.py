"""Action types: the map between the agent's action in [-1, 1] and the physical coupling
command, in both directions, owned here and nowhere else.

One action entry per coupling of the vehicle (front to back), so the space is
``Box(-1, 1, (n_couplings,), float32)`` from the layout. The physical range is the
simulator's (:meth:`Simulator.command_range`), read by :meth:`ActionType.bind` after every
reset (the stiffness range follows the episode's vehicle parameters):

* ``torque``: command = a x tau_max [N m] (tau_max = the actuator torque limit, 15 kN m);
* ``stiffness``: command = lo + (a + 1)/2 (hi - lo) [N m/rad], [lo, hi] = [0, 3 k_psi(eq. 7)].

Controllers use :meth:`ActionType.from_physical` to turn a physical command into an action.
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces


def _clip_unit(a: np.ndarray) -> np.ndarray:
    """a clipped to [-1, 1] (np.clip's values; np.clip costs several us on a 2-vector, once per
    agent step)."""
    return np.minimum(np.maximum(a, -1.0), 1.0)


class ActionType:
    """Base class; subclasses define :meth:`to_physical` / :meth:`from_physical`, ``mode`` and ``unit``."""

    mode = ""
    unit = ""

    def __init__(self, n_couplings: int) -> None:
        self.n = int(n_couplings)
        self.lo: float | None = None
        self.hi: float | None = None
        self.space = spaces.Box(-1.0, 1.0, (self.n,), np.float32)

    def bind(self, sim) -> None:
        """Take the physical command range [lo, hi] of the episode's simulator (call after every reset)."""
        self.lo, self.hi = sim.command_range()

    def _range(self) -> tuple[float, float]:
        if self.lo is None:
            raise RuntimeError(f"{type(self).__name__} is not bound to a simulator: call bind(sim) after reset")
        return self.lo, self.hi

    def check(self, action) -> np.ndarray:
        """The action as float64, clipped to [-1, 1]; ValueError for a wrong shape or NaN/inf."""
        shape = f"({self.n},)"
        try:
            a = np.asarray(action, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"action must be an array of shape {shape} with values in [-1, 1], got {action!r}") from None
        if a.shape != (self.n,):
            raise ValueError(f"action must have shape {shape} (one entry per coupling, front to back), got shape {a.shape}")
        if not np.isfinite(a).all():
            raise ValueError(f"action must be finite (no NaN/inf), got {a}")
        return _clip_unit(a)

    def to_physical(self, action) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def from_physical(self, command) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError


class TorqueAction(ActionType):
    """Actuator torque: command = a x tau_max [N m]."""

    mode = "torque"
    unit = "N m"

    def to_physical(self, action) -> np.ndarray:
        a = _clip_unit(np.asarray(action, dtype=np.float64))
        return a * self._range()[1]

    def from_physical(self, command) -> np.ndarray:
        """a = command / tau_max (not clipped: a command beyond the limit maps beyond +-1)."""
        return np.asarray(command, dtype=np.float64) / self._range()[1]


class StiffnessAction(ActionType):
    """Commanded stiffness: command = lo + (a + 1)/2 (hi - lo) [N m/rad]."""

    mode = "stiffness"
    unit = "N m/rad"

    def to_physical(self, action) -> np.ndarray:
        a = _clip_unit(np.asarray(action, dtype=np.float64))
        lo, hi = self._range()
        return lo + 0.5 * (a + 1.0) * (hi - lo)

    def from_physical(self, command) -> np.ndarray:
        """a = 2 (command - lo) / (hi - lo) - 1 (not clipped)."""
        lo, hi = self._range()
        return 2.0 * (np.asarray(command, dtype=np.float64) - lo) / (hi - lo) - 1.0


ACTION_TYPES: dict[str, type[ActionType]] = {"torque": TorqueAction, "stiffness": StiffnessAction}


def make_action_type(mode: str, n_couplings: int) -> ActionType:
    if mode not in ACTION_TYPES:
        raise ValueError(f"action_mode must be one of {list(ACTION_TYPES)}, got {mode!r}")
    return ACTION_TYPES[mode](n_couplings)
