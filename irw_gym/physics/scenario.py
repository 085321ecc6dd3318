"""Physical scenarios: a track, a speed, an initial disturbance (no RL notions here).

A :class:`Scenario` is what ``irw-sim`` flags and the environment's named scenarios
describe. Field names follow the ``irw-sim`` flags (``radius_m`` <-> ``--radius-m``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from .params import FieldRange, ParameterError, VehicleParams, _choice, _f, _i, check_fields, field_ranges
from .track import IRREGULARITY_LEVELS, Irregularities, Track, synthesize_irregularities

TRACK_KINDS = ("curve", "tangent", "s-curve")
IRREGULARITY_START_M = 40.0  # irregularities start here [m] at the latest, ramped in over IRREGULARITY_RAMP_M
IRREGULARITY_RAMP_M = 20.0
# A train starts on straight, undisturbed track (the placement of simulator.reset assumes it):
# for a train whose front wheelset starts at s_f [m] (33.4 m for three_car: rear wheelset at
# 1 m, wheelsets over 32.4 m), the initial tangent of a curve reaches at least s_f + START_CLEARANCE_M
# and the irregularities start at max(IRREGULARITY_START_M, s_f + IRREGULARITY_CLEARANCE_M);
# see Scenario.fitted_to_train. Neither changes a scenario of the three-car train whose
# initial tangent is at least 34.4 m (every named and sampled scenario has 36 m or more).
START_CLEARANCE_M = 1.0
IRREGULARITY_CLEARANCE_M = 5.0


class ScenarioError(ValueError):
    """An unknown scenario key or a value outside its allowed range."""


class ParameterOverrides(dict):
    """A read-only, hashable mapping of dotted parameter paths to values (a Scenario field)."""

    def _readonly(self, *args, **kwargs):
        raise TypeError("vehicle_overrides are read-only: use Scenario.replace(vehicle_overrides=...)")

    __setitem__ = __delitem__ = clear = pop = popitem = setdefault = update = _readonly

    def __hash__(self) -> int:  # type: ignore[override]
        return hash(tuple(sorted(self.items())))

    def __reduce__(self):  # pickle (process pools) without the read-only item assignment
        return (type(self), (list(self.items()),))


def _check_overrides(overrides: Any) -> Mapping[str, float] | None:
    """``vehicle_overrides`` as a read-only mapping of dotted parameter paths to numbers, each
    path and value checked against the default vehicle's parameters (ScenarioError naming it)."""
    if overrides is None:
        return None
    if not isinstance(overrides, Mapping):
        raise ScenarioError(f"vehicle_overrides must be a mapping of dotted parameter paths "
                            f"(e.g. 'secondary_irw.kx_N_per_m') to numbers, got {type(overrides).__name__}")
    out = {}
    for key, value in overrides.items():
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ScenarioError(f"vehicle_overrides: {key!r} must be a number, got {value!r}")
        out[str(key)] = float(value)
    try:
        VehicleParams().replace(**out)
    except ParameterError as exc:
        raise ScenarioError(f"vehicle_overrides: {exc}") from None
    return ParameterOverrides(sorted(out.items()))


def scenario_ranges() -> dict[str, FieldRange]:
    """(lo, hi, unit, doc) of every numeric Scenario field, written once in the dataclass
    (for command-line flags and documentation)."""
    return field_ranges(Scenario)


@dataclass(frozen=True)
class Scenario:
    """One run of the train.

    track: ``curve`` (tangent, clothoid, circular curve, clothoid, tangent), ``tangent``
    (``tangent_m`` long), or ``s-curve`` (two curves of opposite hand). Every numeric field
    has its allowed range in the field (:func:`scenario_ranges`); cant is run in linearly
    over the transitions; irregularities come from their seed; ``friction`` None keeps the
    vehicle's.
    """

    track: str = _choice("curve", TRACK_KINDS, "track kind")
    radius_m: float = _f(200.0, 20.0, 10000.0, "curve radius", "m")
    hand: str = _choice("left", ("left", "right"), "hand of the (first) curve")
    speed_kmh: float = _f(40.0, 1.0, 120.0, "running speed", "km/h")
    cant_mm: float = _f(0.0, 0.0, 200.0, "cant of the curve (height of the outer rail)", "mm")
    tangent_m: float = _f(40.0, 0.0, 2000.0, "initial tangent (tangent track: its whole length)", "m")
    transition_m: float = _f(30.0, 0.0, 500.0, "clothoid transition", "m")
    curve_m: float = _f(100.0, 0.0, 3000.0, "circular part", "m")
    tangent_after_m: float = _f(30.0, 0.0, 2000.0, "tangent after the curve", "m")
    middle_tangent_m: float = _f(20.0, 0.0, 500.0, "tangent between the two curves of an S-curve", "m")
    initial_offset_m: float = _f(0.0, -0.02, 0.02, "lateral offset of the whole train at the start (+ left)", "m")
    irregularity: str = _choice("none", tuple(IRREGULARITY_LEVELS), "track irregularity level")
    seed: int = _i(0, 0, 2**31 - 1, "irregularity seed")
    friction: float | None = _f(None, 0.01, 1.0, "wheel-rail friction (None: the vehicle's)", allow_none=True)
    vehicle_overrides: Mapping[str, float] | None = field(
        default=None, metadata={"doc": "plant-only parameter changes, dotted VehicleParams paths -> value"})
    name: str = ""

    def __post_init__(self) -> None:
        check_fields(self, ScenarioError)
        object.__setattr__(self, "vehicle_overrides", _check_overrides(self.vehicle_overrides))

    def plant_params(self, nominal: VehicleParams) -> VehicleParams:
        """The parameters of the vehicle as it runs in this scenario: ``nominal`` with the
        scenario's ``friction`` and ``vehicle_overrides`` applied. Only the plant changes:
        whatever a controller or a passive design is computed from (eq. 7 of a coupling preset,
        the stiffness range of the actuator) stays that of ``nominal``."""
        changes = dict(self.vehicle_overrides or {})
        if self.friction is not None:
            changes["contact.friction"] = self.friction
        if not changes:
            return nominal
        try:
            return nominal.replace(**changes)
        except ParameterError as exc:
            raise ScenarioError(f"vehicle_overrides: {exc}") from None

    # ---------------------------------------------------------------------------------
    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "Scenario":
        """Build from a mapping; keys may use the flag spelling (``radius-m``)."""
        if not isinstance(data, Mapping):
            raise ScenarioError(f"a scenario must be a mapping of its fields, got {type(data).__name__}")
        known = {f.name for f in fields(cls)}
        kwargs = {}
        for key, value in data.items():
            k = str(key).replace("-", "_")
            if k not in known:
                raise ScenarioError(f"unknown scenario key {key!r}; allowed: {sorted(known)}")
            f_type = {f.name: f.type for f in fields(cls)}[k]
            if "float" in str(f_type) and isinstance(value, int) and not isinstance(value, bool):
                value = float(value)
            kwargs[k] = value
        return cls(**kwargs)

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["vehicle_overrides"] = None if self.vehicle_overrides is None else dict(self.vehicle_overrides)
        return d

    def replace(self, **changes: Any) -> "Scenario":
        return self.from_dict({**self.to_dict(), **changes})

    def fitted_to_train(self, front_s_m: float) -> "Scenario":
        """This scenario for a train whose front wheelset starts at arc length ``front_s_m`` [m]:
        a curve's or S-curve's initial tangent lengthened to ``front_s_m + START_CLEARANCE_M``
        if it is shorter (so that the whole train starts on straight track); else unchanged."""
        need = float(front_s_m) + START_CLEARANCE_M
        if self.track == "tangent" or self.tangent_m >= need:
            return self
        return self.replace(tangent_m=need)

    def build_track(self, ds: float = 0.1, train_front_s_m: float | None = None) -> Track:
        """The track of this scenario, with its irregularities; they start at
        IRREGULARITY_START_M, or IRREGULARITY_CLEARANCE_M ahead of ``train_front_s_m`` [m]
        (the front wheelset at the start) if that is further."""
        cant = self.cant_mm / 1000.0
        if self.track == "tangent":
            tr = Track.tangent(max(self.tangent_m, 1.0), ds=ds)
        elif self.track == "curve":
            tr = Track.curve(self.radius_m, self.hand, cant_m=cant, tangent_m=self.tangent_m,
                             transition_m=self.transition_m, curve_m=self.curve_m,
                             tangent_after_m=self.tangent_after_m, ds=ds)
        else:
            tr = Track.s_curve(self.radius_m, cant_m=cant, tangent_m=self.tangent_m, transition_m=self.transition_m,
                               curve_m=self.curve_m, middle_tangent_m=self.middle_tangent_m,
                               tangent_after_m=self.tangent_after_m, first_hand=self.hand, ds=ds)
        if self.irregularity != "none":
            irr = synthesize_irregularities(self.irregularity, tr.total_length_m + 1.0, ds=ds, seed=self.seed)
            start = IRREGULARITY_START_M
            if train_front_s_m is not None:
                start = max(start, float(train_front_s_m) + IRREGULARITY_CLEARANCE_M)
            tr = tr.with_irregularities(_start_undisturbed(irr, start))
        return tr

    def check_fits(self, train_length_m: float, start_s_m: float = 1.0, end_margin_m: float = 1.0) -> None:
        """ScenarioError unless the track carries a train of ``train_length_m`` [m].

        The same condition as :class:`~irw_gym.physics.simulator.Simulator` (rearmost wheelset at
        ``start_s_m``, the front one ``end_margin_m`` before the end), checked before any
        simulation: the message names ``tangent_m`` and the range it must lie in.
        """
        need = float(train_length_m) + start_s_m + end_margin_m
        total = dataclasses.replace(self, irregularity="none").build_track().total_length_m
        if total >= need:
            return
        lo = self.tangent_m + (need - total)
        hi = scenario_ranges()["tangent_m"].hi
        what = "the tangent track" if self.track == "tangent" else "the track (tangent_m + transitions + curves + tangents)"
        raise ScenarioError(f"tangent_m = {self.tangent_m:g} makes {what} {total:.1f} m long, too short for the train "
                            f"({train_length_m:.1f} m, needs {need:.1f} m): tangent_m must be in [{lo:.1f}, {hi:g}] m")

    def steady_ranges(self, track: Track) -> list[tuple[float, float]]:
        """s ranges [m] of the circular parts (where "steady" means are taken)."""
        return track.circular_ranges()


def _start_undisturbed(irr: Irregularities, start_m: float) -> Irregularities:
    """Irregularities zero before ``start_m`` and ramped in by (1 - cos) over IRREGULARITY_RAMP_M,
    so that the train is placed on undisturbed rails at the start."""
    s = np.arange(irr.n) * irr.ds
    x = np.clip((s - start_m) / IRREGULARITY_RAMP_M, 0.0, 1.0)
    w = 0.5 * (1.0 - np.cos(np.pi * x))
    return Irregularities(irr.ds, irr.alignment_m * w, irr.vertical_m * w, irr.cross_level_m * w, irr.gauge_m * w,
                          irr.level, irr.seed, dict(irr.meta, start_m=start_m))


#: The named scenarios: one YAML file of Scenario fields each, ``<name>.yaml`` (package data;
#: ``configs/scenarios/`` at the top of the repository is a link to this folder). The env's
#: ``scenario=<name>`` and irw-eval's suites read them through :func:`named_scenario`.
SCENARIO_DIR = Path(__file__).resolve().parents[1] / "configs" / "scenarios"


def named_scenario_names() -> list[str]:
    """Names of the shipped named scenarios (the YAML files of SCENARIO_DIR)."""
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.yaml"))


def load_scenario_file(path: str | Path) -> Scenario:
    """A Scenario from a YAML file holding a mapping of its fields (``yaml.safe_load``; a
    top-level ``scenario:`` mapping is accepted too); unnamed ones take the file's stem."""
    import yaml

    p = Path(path)
    if not p.is_file():
        raise ScenarioError(f"scenario file not found: {p}")
    with p.open() as fh:
        try:
            data = yaml.safe_load(fh)
        except yaml.YAMLError as exc:
            raise ScenarioError(f"{p}: not valid YAML ({exc})") from None
    if isinstance(data, Mapping) and "scenario" in data and isinstance(data["scenario"], Mapping):
        data = data["scenario"]
    try:
        sc = Scenario.from_dict(data or {})
    except ScenarioError as exc:
        raise ScenarioError(f"{p}: {exc}") from None
    return sc if sc.name else sc.replace(name=p.stem)


def named_scenario(name: str) -> Scenario:
    """The shipped scenario ``name`` (ScenarioError listing the names if there is none)."""
    path = SCENARIO_DIR / f"{name}.yaml"
    if not path.is_file():
        raise ScenarioError(f"no named scenario {name!r}; named scenarios: {named_scenario_names()}")
    return load_scenario_file(path)


PAPER_CURVE = named_scenario("paper_curve")
"""The paper's case 1: R = 200 m at 40 km/h, with clothoid transitions. Cant is not given in
the paper; 60 mm (project choice) leaves a cant deficiency of 0.23 m/s^2 at 40 km/h."""

PAPER_TANGENT = named_scenario("paper_tangent")
"""The paper's case 2: tangent track, the same initial lateral offset (5 mm, project choice:
the paper gives none) for every configuration."""
