"""Typed, validated parameter sets of the articulated IRW train.

Every field carries its SI unit in its name or comment and an allowed range. Parameter
sets are frozen dataclasses; build them from code, from a nested ``dict`` or from a YAML
file (:func:`load_vehicle_params`). A misspelt field or an out-of-range value raises
:class:`ParameterError` naming the field path (``secondary.kx_N_per_m``) and the allowed
range.

Default values follow the project's design parameter set (a plausible three-module low-floor
light-rail vehicle; the paper gives no numbers), tabulated in docs/vehicle.md (generated from
this module by scripts/vehicle_table.py). Values the design set does not give are marked
"(project choice)" with their reason.

Layout (front to back, x forward, y left, z up; see docs/conventions.md):
car 1 on conventional bogie A (front) and single-axle IRW bogie 1 (rear); articulation 1
over coupled bogie I (= bogies 1 + 2); car 2 on bogies 2 and 3; articulation 2 over
coupled bogie II (= bogies 3 + 4); car 3 on bogie 4 and conventional bogie B.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from dataclasses import dataclass, field, fields, is_dataclass
from pathlib import Path
from typing import Any, Mapping

import numpy as np

GRAVITY_M_S2 = 9.81  # standard gravity used throughout [m/s^2]


class ParameterError(ValueError):
    """A parameter is unknown, of the wrong type, or outside its allowed range."""


def _f(default: float | None, lo: float, hi: float, doc: str = "", unit: str = "", allow_none: bool = False) -> Any:
    """A float field with an inclusive allowed range [lo, hi] kept in the field metadata
    (``unit`` for tables and CLI help; ``allow_none``: None is accepted too)."""
    return field(default=default, metadata={"range": (lo, hi), "doc": doc, "unit": unit, "allow_none": allow_none})


def _i(default: int, lo: int, hi: int, doc: str = "", unit: str = "") -> Any:
    """An integer field with an inclusive allowed range [lo, hi]."""
    return field(default=default, metadata={"range": (lo, hi), "doc": doc, "unit": unit, "integer": True})


def _choice(default: Any, choices: tuple, doc: str = "") -> Any:
    return field(default=default, metadata={"choices": choices, "doc": doc})


def _flag(default: bool, doc: str = "") -> Any:
    """A boolean field (True or False, nothing else)."""
    return field(default=default, metadata={"flag": True, "doc": doc})


@dataclass(frozen=True)
class FieldRange:
    """Allowed range of a numeric field: [lo, hi] in ``unit``, with its description."""

    lo: float
    hi: float
    unit: str
    doc: str


def field_ranges(cls_or_obj: Any) -> dict[str, FieldRange]:
    """The range of every ranged field of a dataclass made with ``_f`` / ``_i`` (name -> FieldRange),
    for validation messages, tables and generated command-line flags."""
    return {f.name: FieldRange(*f.metadata["range"], f.metadata.get("unit", ""), f.metadata.get("doc", ""))
            for f in fields(cls_or_obj) if "range" in f.metadata}


@dataclass(frozen=True)
class BodyParams:
    """Mass [kg] and principal moments of inertia [kg m^2] about the body's centre of mass."""

    mass_kg: float = _f(1000.0, 1e-3, 1e6)
    ixx_kg_m2: float = _f(100.0, 1e-6, 1e8)
    iyy_kg_m2: float = _f(100.0, 1e-6, 1e8)
    izz_kg_m2: float = _f(100.0, 1e-6, 1e8)


@dataclass(frozen=True)
class SuspensionParams:
    """One suspension stage: a spring-damper pair, one per side, at lateral semi-spacing.

    Stiffness [N/m] and damping [N s/m] are per side, in the x (longitudinal), y (lateral)
    and z (vertical) axes of the upper body. The yaw stiffness of the pair follows as
    2 kx s^2 [N m/rad] (s = ``semi_spacing_m``), the roll stiffness as 2 kz s^2.
    """

    kx_N_per_m: float = _f(120e3, 0.0, 1e9)
    ky_N_per_m: float = _f(120e3, 0.0, 1e9)
    kz_N_per_m: float = _f(250e3, 1.0, 1e9)
    cx_Ns_per_m: float = _f(10e3, 0.0, 1e8)
    cy_Ns_per_m: float = _f(15e3, 0.0, 1e8)
    cz_Ns_per_m: float = _f(10e3, 0.0, 1e8)
    semi_spacing_m: float = _f(0.85, 0.1, 2.0)
    height_m: float = _f(0.75, 0.0, 3.0, "height of the spring pair above the rail top")


@dataclass(frozen=True)
class GeometryParams:
    """Longitudinal layout and heights [m]."""

    l_m: float = _f(4.5, 1.0, 20.0, "half the distance between the two supports of a car (paper's l)")
    b_m: float = _f(0.9, 0.3, 3.0, "half the distance between the two single-axle bogies of a coupled bogie (paper's b)")
    conventional_semi_wheelbase_m: float = _f(0.9, 0.5, 2.0)
    car_cg_height_m: float = _f(1.3, 0.3, 3.0)
    articulation_height_m: float = _f(1.0, 0.2, 3.0, "(project choice) height of the articulation joints")
    irw_frame_cg_height_m: float = _f(0.45, 0.1, 1.5, "(project choice) low-floor single-axle frame")
    conventional_frame_cg_height_m: float = _f(0.6, 0.1, 1.5, "(project choice)")
    wheel_radius_m: float = _f(0.33, 0.2, 0.6, "nominal rolling radius r0 (660 mm wheel)")


@dataclass(frozen=True)
class ContactParams:
    """Wheel-rail contact: profiles, materials, track compliance, creep law."""

    wheel_profile: str = field(default="S1002", metadata={"doc": "S1002 or a path to a two-column file [mm]"})
    rail_profile: str = field(default="UIC60", metadata={"doc": "UIC60 or a path to a two-column file [mm]"})
    gauge_m: float = _f(1.435, 1.0, 1.7)
    flange_back_m: float = _f(1.360, 0.9, 1.6)
    rail_inclination: float = _f(1.0 / 40.0, 0.0, 0.1, "rail cant toward the track centre [rad ~ slope]")
    friction: float = _f(0.3, 0.01, 1.0, "wheel-rail friction coefficient mu (0.3 dry)")
    shear_modulus_Pa: float = _f(82e9, 1e9, 2e11, "G of wheel and rail steel")
    poisson: float = _f(0.28, 0.2, 0.35, "Poisson ratio nu")
    track_stiffness_N_per_m: float = _f(
        1.2e8, 1e6, 1e11,
        "(project choice) rail support stiffness per wheel in series with Hertz: pad + sleeper + ballast "
        "for one rail seat load spread over ~3 sleepers (typical 60-150 MN/m)",
    )
    contact_damping_ratio: float = _f(
        0.2, 0.0, 2.0,
        "(project choice) damping of the normal contact relative to the critical damping of the wheel's "
        "share of unsprung mass on the linearised contact stiffness; suppresses numerical wheel hop",
    )
    creep_law: str = _choice("she", ("she", "polach"), "saturation law: Shen-Hedrick-Elkins or Polach")


@dataclass(frozen=True)
class CouplingParams:
    """The coupling mechanism of each coupled bogie (acts on the relative yaw of its two frames)."""

    torque_limit_Nm: float = _f(15e3, 0.0, 1e6, "actuator torque limit (torque mode)")
    lag_s: float = _f(0.02, 0.0, 1.0, "first-order actuator lag (bandwidth ~ 1/(2 pi lag))")
    stiffness_max_factor: float = _f(3.0, 0.0, 100.0, "stiffness mode range: 0 .. factor x k_psi(eq. 7)")
    two_axle_factor: float = _f(
        100.0, 5.0, 1e4,
        "the two_axle preset: coupling stiffness = factor x k_psi(eq. 7), a very stiff yaw lock standing in "
        "for a rigid two-axle IRW bogie, as the paper does",
    )
    rate_limit_Nm_per_s: float = _f(0.0, 0.0, 1e8, "optional torque rate limit, 0 = none")


#: The physics time step chosen by the time-step study (docs/timestep_study.md, made with
#: ``python scripts/timestep_study.py``): the largest step that keeps every compared quantity
#: within 1 % of its value at 0.25 ms and a 50 Hz control period an integer number of steps.
#: No step above the 0.25 ms reference passes (the default 0.5 ms included), see the study.
CHOSEN_TIMESTEP_S = 2.5e-4


@dataclass(frozen=True)
class SimulationParams:
    """Integration and the longitudinal speed controller."""

    timestep_s: float = _f(5e-4, 1e-5, 2e-3, "physics time step (MuJoCo implicitfast)")
    speed_gain_N_per_m_s: float = _f(2e5, 0.0, 1e8, "P gain of the longitudinal speed controller")
    bridge_pitch_stiffness_Nm_per_rad: float = _f(
        2e6, 1e3, 1e9,
        "(project choice) pitch restraint of each non-rotating axle bridge / axlebox carrier to its frame "
        "(traction rods); the design set gives none, a free pitch would be undetermined",
    )
    bridge_pitch_damping_Nms_per_rad: float = _f(5e3, 0.0, 1e8, "(project choice)")
    frame_pitch_stiffness_Nm_per_rad: float = _f(
        1e6, 1e3, 1e9,
        "(project choice) pitch restraint of each single-axle frame to its car body (longitudinal links); "
        "its springs all sit at the axle's x, so without it the frame's pitch would be free",
    )
    frame_pitch_damping_Nms_per_rad: float = _f(2e4, 0.0, 1e8, "(project choice)")
    divergence_lateral_m: float = _f(0.1, 0.01, 1.0, "divergence guard: a wheelset this far from its rails, "
                                     "or its carrier from the actual (irregular) track centre line, ends the run")


@dataclass(frozen=True)
class VehicleParams:
    """The whole train. ``VehicleParams()`` is the packaged default (docs/vehicle.md)."""

    geometry: GeometryParams = field(default_factory=GeometryParams)
    car: BodyParams = field(default_factory=lambda: BodyParams(11000.0, 13600.0, 118000.0, 117000.0))
    irw_frame: BodyParams = field(default_factory=lambda: BodyParams(1200.0, 500.0, 400.0, 600.0))
    irw_bridge: BodyParams = field(default_factory=lambda: BodyParams(400.0, 150.0, 20.0, 150.0))
    irw_wheel: BodyParams = field(default_factory=lambda: BodyParams(300.0, 10.0, 20.0, 10.0))
    conventional_frame: BodyParams = field(default_factory=lambda: BodyParams(2200.0, 1100.0, 1300.0, 1800.0))
    solid_wheelset: BodyParams = field(default_factory=lambda: BodyParams(1000.0, 450.0, 80.0, 450.0))
    secondary_irw: SuspensionParams = field(default_factory=SuspensionParams)
    secondary_conventional: SuspensionParams = field(default_factory=SuspensionParams)
    primary_irw: SuspensionParams = field(
        default_factory=lambda: SuspensionParams(8e6, 4e6, 1.5e6, 5e3, 5e3, 5e3, 0.8, 0.33)
    )
    primary_solid: SuspensionParams = field(
        default_factory=lambda: SuspensionParams(6e6, 3e6, 1.2e6, 5e3, 5e3, 5e3, 0.8, 0.33)
    )
    contact: ContactParams = field(default_factory=ContactParams)
    coupling: CouplingParams = field(default_factory=CouplingParams)
    simulation: SimulationParams = field(default_factory=SimulationParams)

    def __post_init__(self) -> None:
        validate(self)

    def replace(self, **changes: Any) -> "VehicleParams":
        """A copy with nested changes given as ``{"secondary_irw.kx_N_per_m": 1e5}`` style keys."""
        return from_dict(_merge(to_dict(self), _unflatten(changes)))

    def scaled(self, factors: Mapping[str, float]) -> "VehicleParams":
        """A copy with the named fields multiplied by factors (parameter variation for training)."""
        flat = _flatten(to_dict(self))
        for key, factor in factors.items():
            if key not in flat:
                raise ParameterError(f"unknown parameter {key!r} in scaling factors")
            flat[key] = flat[key] * float(factor)
        return from_dict(_unflatten(flat))


# Primary suspension yaw/lateral damping of the design set is given only vertically; the 5 kN s/m
# used above for cx, cy of the primary stages is a (project choice): structural damping of
# the rubber-metal elements, a few per cent of critical, so that the longitudinal bridge
# mode (no creep damping on an IRW) does not ring.


def _check_value(path: str, f: dataclasses.Field, value: Any, error: type[Exception] = ParameterError) -> None:
    """Check one value against its field's metadata; raises ``error`` naming ``path`` and the range."""
    meta = f.metadata
    if value is None and meta.get("allow_none"):
        return
    if "range" in meta:
        lo, hi = meta["range"]
        rng = f"[{lo}, {hi}]" if meta.get("integer") else f"[{lo:g}, {hi:g}]"
        rng += f" {meta['unit']}" if meta.get("unit") else ""
        if meta.get("integer"):
            if isinstance(value, bool) or not isinstance(value, numbers.Integral):
                raise error(f"{path} must be an integer in {rng}, got {value!r}")
        elif isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise error(f"{path} must be a number in {rng}, got {value!r}")
        if not math.isfinite(value) or not (lo <= value <= hi):
            raise error(f"{path} = {value!r} is outside the allowed range {rng}")
    if meta.get("flag") and not isinstance(value, (bool, np.bool_)):
        raise error(f"{path} must be True or False, got {value!r}")
    if "choices" in meta and value not in meta["choices"]:
        raise error(f"{path} = {value!r} is not one of {list(meta['choices'])}")


def check_fields(obj: Any, error: type[Exception] = ParameterError, prefix: str = "") -> None:
    """Check every (non-nested) field of a dataclass made with ``_f``/``_i``/``_choice``/``_flag``."""
    for f in fields(obj):
        if f.init:
            _check_value(f"{prefix}{f.name}", f, getattr(obj, f.name), error)


def validate(obj: Any, prefix: str = "") -> None:
    """Check every field of a (nested) parameter dataclass against its allowed range."""
    for f in fields(obj):
        value = getattr(obj, f.name)
        path = f"{prefix}{f.name}"
        if is_dataclass(value):
            validate(value, path + ".")
        else:
            _check_value(path, f, value)


def to_dict(obj: Any) -> dict:
    """Nested plain dict of a parameter dataclass (YAML-ready)."""
    return dataclasses.asdict(obj)


def _build(cls: type, data: Mapping[str, Any], prefix: str) -> Any:
    if not isinstance(data, Mapping):
        raise ParameterError(f"{prefix.rstrip('.') or 'parameters'} must be a mapping, got {type(data).__name__}")
    known = {f.name: f for f in fields(cls)}
    unknown = sorted(set(data) - set(known))
    if unknown:
        raise ParameterError(
            f"unknown parameter '{prefix}{unknown[0]}'; allowed at this level: {sorted(known)}"
        )
    kwargs: dict[str, Any] = {}
    default = cls()
    for name, f in known.items():
        if name not in data:
            continue
        value = data[name]
        sub_default = getattr(default, name)
        if is_dataclass(sub_default):
            if not isinstance(value, Mapping):
                raise ParameterError(f"{prefix}{name} must be a mapping of its fields, got {value!r}")
            kwargs[name] = _build(type(sub_default), _merge(to_dict(sub_default), value), f"{prefix}{name}.")
        else:
            if isinstance(sub_default, float) and isinstance(value, int) and not isinstance(value, bool):
                value = float(value)
            _check_value(prefix + name, f, value)
            kwargs[name] = value
    if cls is VehicleParams:
        return cls(**kwargs)
    obj = cls(**kwargs)
    validate(obj, prefix)
    return obj


def from_dict(data: Mapping[str, Any]) -> VehicleParams:
    """Build :class:`VehicleParams` from a nested dict; missing fields take the defaults."""
    return _build(VehicleParams, data or {}, "")


def load_vehicle_params(path: str | Path) -> VehicleParams:
    """Load a vehicle parameter YAML file (nested, same names as the dataclasses)."""
    import yaml

    p = Path(path)
    if not p.is_file():
        raise ParameterError(f"vehicle parameter file not found: {p}")
    with p.open() as fh:
        data = yaml.safe_load(fh) or {}
    try:
        return from_dict(data)
    except ParameterError as exc:
        raise ParameterError(f"{p}: {exc}") from None


def _merge(base: dict, over: Mapping) -> dict:
    out = dict(base)
    for k, v in over.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), dict):
            out[k] = _merge(out[k], v)
        else:
            out[k] = v
    return out


def _flatten(d: Mapping, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        if isinstance(v, Mapping):
            out.update(_flatten(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def _unflatten(flat: Mapping[str, Any]) -> dict:
    out: dict = {}
    for key, v in flat.items():
        parts = key.split(".")
        cur = out
        for p in parts[:-1]:
            cur = cur.setdefault(p, {})
        cur[parts[-1]] = v
    return out
