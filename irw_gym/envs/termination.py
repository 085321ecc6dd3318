"""Termination of an episode: derailment (Nadal criterion, flange climbing) and divergence.

Checked at the control rate after every step (:meth:`Termination.check`):

* derailment: Y/Q of any wheel (loaded above ``metrics.YQ_MIN_LOAD_N``) above the Nadal
  limit (tan g - mu) / (1 + mu tan g) at the S1002 maximum flange angle g = 70 deg and the
  episode's friction mu, sustained over ``NADAL_DISTANCE_M`` = 2 m travelled (EN 14363's
  2 m windows); or |lateral displacement| of any wheelset beyond ``DERAIL_LATERAL_M`` =
  12 mm: flange contact starts at about 6.5 mm, the S1002 flange reaches its steepest
  70 deg point at about 7-8 mm, and beyond about 11-12 mm the contact has passed it toward
  the flange tip (contact angle below 55 deg, the wheel lifted by more than 12 mm): the
  wheel is climbing, the flange no longer guides it;
* divergence: the simulator's guard (non-finite state, MuJoCo bad acceleration, or a
  wheelset 100 mm off the track; the last one counts as a derailment too).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from irw_gym.physics import metrics

FLANGE_ANGLE_RAD = math.radians(70.0)  # maximum flange angle of S1002 (Nadal criterion)
NADAL_DISTANCE_M = 2.0  # Y/Q above the Nadal limit over this distance = derailment [m]
DERAIL_LATERAL_M = 0.012  # |wheelset lateral| beyond this = flange climbing [m]


@dataclass(frozen=True)
class Outcome:
    derailed: bool
    diverged: bool
    reason: str

    @property
    def terminated(self) -> bool:
        return self.derailed or self.diverged


class Termination:
    """State of the derailment criteria over one episode (Nadal distance run)."""

    def __init__(self, nadal_distance_m: float = NADAL_DISTANCE_M, derail_lateral_m: float = DERAIL_LATERAL_M,
                 flange_angle_rad: float = FLANGE_ANGLE_RAD) -> None:
        self.nadal_distance_m = float(nadal_distance_m)
        self.derail_lateral_m = float(derail_lateral_m)
        self.flange_angle_rad = float(flange_angle_rad)
        self.nadal_limit = float("nan")
        self.nadal_run_m = 0.0
        self._s_front = 0.0

    def reset(self, sim) -> None:
        """Start an episode on ``sim`` (the Nadal limit at its friction)."""
        self.nadal_limit = float(metrics.nadal_limit(self.flange_angle_rad, sim.params.contact.friction))
        self.nadal_run_m = 0.0
        self._s_front = float(sim.wheelset_s()[0])

    def check(self, sim, wq) -> Outcome:
        """After a step: ``wq`` = ``sim.wheel_quantities()`` of the new state."""
        if sim.diverged:
            return self.check_values(sim, 0.0, 0.0, 0.0)
        return self.check_values(sim, float(sim.wheelset_s()[0]), float(np.max(wq["Y_over_Q"])),
                                 float(np.max(np.abs(sim.lateral_displacements()))))

    def check_values(self, sim, s_front: float, yq_max: float, lat_max: float) -> Outcome:
        """:meth:`check` from the quantities it reads: arc length of the front wheelset [m], the
        largest Y/Q of all wheels and the largest |lateral displacement| of all wheelsets [m]
        (``np.max``: NaN if one is NaN); ignored after a divergence."""
        if sim.diverged:
            return Outcome(sim.divergence_kind == "lateral", True, f"diverged: {sim.divergence_reason}")
        ds = max(s_front - self._s_front, 0.0)
        self._s_front = s_front
        if yq_max > self.nadal_limit:
            self.nadal_run_m += ds
        else:
            self.nadal_run_m = 0.0
        if self.nadal_run_m >= self.nadal_distance_m:
            return Outcome(True, False, f"derailed: Y/Q above the Nadal limit {self.nadal_limit:.2f} over "
                                        f"{self.nadal_distance_m:g} m")
        if lat_max > self.derail_lateral_m:
            return Outcome(True, False, f"derailed: |lateral displacement| {lat_max * 1e3:.1f} mm > "
                                        f"{self.derail_lateral_m * 1e3:g} mm")
        return Outcome(False, False, "")
