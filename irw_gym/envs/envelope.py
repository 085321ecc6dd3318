"""The operating envelope, defined once (``irw_gym/configs/envelope.yaml``), and the two ways
scenarios are drawn from it.

* :meth:`Envelope.sample` -- the training sampler (the env's ``scenario="random"``): a
  scenario from a point drawn uniformly from the unit cube with the env's ``np_random``, plus
  per-episode sensor imperfections when asked for;
* :meth:`Envelope.design` -- the envelope evaluation suite: a fixed-seed space-filling design
  (scipy's Latin hypercube) over the same cube plus its corners
  (``scripts/make_envelope_suite.py`` writes ``configs/eval/envelope.yaml``).

Both go through :meth:`Envelope.scenario_at`, one map from a point ``u`` of the unit cube
``[0, 1)^DIMS`` to a :class:`~irw_gym.physics.scenario.Scenario`, so the training
distribution and the evaluation suite cover the same envelope. Irregularity seeds keep the
two apart: training episodes draw them from ``[0, 2^30)``, the suite from
``[2^30, 2^31 - 1)``.

The coordinates (:data:`DIMS`, in this order): track kind, radius (log-uniform), hand of the
(first) curve, cant, speed (inside the speeds that keep the cant deficiency in range),
transition, curve length (tangent track: its length), middle tangent of an S-curve, initial
tangent, tangent after, initial offset, irregularity level, friction, and one per plant
deviation of the YAML's ``plant`` section (their order there).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from irw_gym.physics.params import GRAVITY_M_S2, VehicleParams
from irw_gym.physics.scenario import Scenario, ScenarioError
from irw_gym.physics.track import IRREGULARITY_LEVELS

ENVELOPE_FILE = Path(__file__).resolve().parents[1] / "configs" / "envelope.yaml"
TRAINING_SEEDS = (0, 2**30)  # irregularity seeds of training episodes [lo, hi)
SUITE_SEEDS = (2**30, 2**31 - 1)  # irregularity seeds of the envelope suite [lo, hi)
CANT_BASE_M = 1.5  # the cant deficiency is V^2/R - g h / CANT_BASE_M (h the cant [m])
TRACK_DIMS = ("kind", "radius", "hand", "cant", "speed", "transition", "length", "middle_tangent",
              "tangent_before", "tangent_after", "offset", "irregularity", "friction")
TRACK_KINDS = ("curve", "s-curve", "tangent")


class EnvelopeError(ValueError):
    """A malformed envelope file (the message names the key and what is allowed)."""


def _range(data: Mapping, key: str, where: str, lo_ok: float = -math.inf, hi_ok: float = math.inf,
           integer: bool = False) -> tuple[float, float]:
    if key not in data:
        raise EnvelopeError(f"{where}: missing '{key}' (a [lo, hi] range)")
    v = data[key]
    ok = isinstance(v, Sequence) and not isinstance(v, str) and len(v) == 2
    if ok:
        try:
            lo, hi = (int(x) if integer else float(x) for x in v)
        except (TypeError, ValueError):
            ok = False
    if not ok or not (lo_ok <= lo <= hi <= hi_ok):
        raise EnvelopeError(f"{where}.{key} must be [lo, hi] with {lo_ok:g} <= lo <= hi <= {hi_ok:g}, got {v!r}")
    return lo, hi


def _probabilities(data: Any, where: str, allowed: Sequence[str]) -> dict[str, float]:
    if not isinstance(data, Mapping) or not data:
        raise EnvelopeError(f"{where} must be a mapping of {list(allowed)} to probabilities")
    out = {}
    for k, p in data.items():
        if k not in allowed:
            raise EnvelopeError(f"{where}: unknown choice {k!r}; allowed: {list(allowed)}")
        if isinstance(p, bool) or not isinstance(p, (int, float)) or not p >= 0.0:
            raise EnvelopeError(f"{where}.{k} must be a probability >= 0, got {p!r}")
        out[str(k)] = float(p)
    if sum(out.values()) <= 0.0:
        raise EnvelopeError(f"{where}: the probabilities sum to 0")
    return out


@dataclass(frozen=True)
class PlantDeviation:
    """One plant deviation: ``factor`` (x nominal), ``value`` (set) or ``choice`` over ``paths``."""

    name: str
    paths: tuple[str, ...]
    mode: str  # "factor" | "value" | "choice"
    lo: float = 0.0
    hi: float = 0.0
    choices: tuple[float, ...] = ()

    def overrides(self, u: float, nominal: VehicleParams) -> dict[str, float]:
        """Dotted paths -> values at the cube coordinate ``u`` in [0, 1)."""
        if self.mode == "choice":
            v = self.choices[min(int(u * len(self.choices)), len(self.choices) - 1)]
            return {p: v for p in self.paths}
        x = self.lo + u * (self.hi - self.lo)
        if self.mode == "value":
            return {p: x for p in self.paths}
        return {p: _get(nominal, p) * x for p in self.paths}


def _get(params: VehicleParams, path: str) -> float:
    obj: Any = params
    for part in path.split("."):
        obj = getattr(obj, part)
    return float(obj)


@dataclass(frozen=True)
class SensorImperfections:
    """Per-episode sensor settings (scaled observation units; delay in control steps)."""

    noise_std: float
    bias_std: float
    delay_steps: int


@dataclass(frozen=True)
class Envelope:
    """The parsed envelope file (see ``irw_gym/configs/envelope.yaml`` for every key)."""

    kind: dict[str, float]
    radius_m: tuple[float, float]
    transition_m: tuple[float, float]
    curve_m: tuple[float, float]
    s_curve_m: tuple[float, float]
    middle_tangent_m: tuple[float, float]
    tangent_m: tuple[float, float]
    tangent_after_m: tuple[float, float]
    tangent_track_m: tuple[float, float]
    offset_tangent_m: tuple[float, float]
    offset_curve_m: tuple[float, float]
    speed_kmh: tuple[float, float]
    cant_mm: tuple[float, float]
    cant_deficiency_m_s2: tuple[float, float]
    irregularity: dict[str, float]
    irregularity_max_speed_kmh: dict[str, float]
    friction: tuple[float, float]
    plant: tuple[PlantDeviation, ...]
    sensor_noise_std: tuple[float, float]
    sensor_bias_std: tuple[float, float]
    sensor_delay_steps: tuple[int, int]
    source: str = field(default="", compare=False)

    # ------------------------------------------------------------------ loading ---------
    @classmethod
    def from_dict(cls, data: Mapping[str, Any], source: str = "envelope") -> "Envelope":
        if not isinstance(data, Mapping):
            raise EnvelopeError(f"{source}: expected a mapping, got {type(data).__name__}")
        known = {"track", "speed_kmh", "cant_mm", "cant_deficiency_m_s2", "irregularity", "friction", "plant", "sensors"}
        for k in data:
            if k not in known:
                raise EnvelopeError(f"{source}: unknown key {k!r}; allowed: {sorted(known)}")
        tr = data.get("track")
        if not isinstance(tr, Mapping):
            raise EnvelopeError(f"{source}: 'track' must be a mapping")
        w = f"{source}.track"
        hand = tr.get("hand", ["left", "right"])
        if list(hand) != ["left", "right"]:
            raise EnvelopeError(f"{w}.hand must be [left, right] (both hands), got {hand!r}")
        irr = data.get("irregularity")
        if not isinstance(irr, Mapping):
            raise EnvelopeError(f"{source}: 'irregularity' must be a mapping with 'probability'")
        probs = _probabilities(irr.get("probability"), f"{source}.irregularity.probability", IRREGULARITY_LEVELS)
        vmax = irr.get("max_speed_kmh", {}) or {}
        if not isinstance(vmax, Mapping) or any(k not in IRREGULARITY_LEVELS for k in vmax):
            raise EnvelopeError(f"{source}.irregularity.max_speed_kmh must map levels of {list(IRREGULARITY_LEVELS)} to km/h")
        plant = []
        for name, spec in (data.get("plant") or {}).items():
            where = f"{source}.plant.{name}"
            if not isinstance(spec, Mapping) or "paths" not in spec:
                raise EnvelopeError(f"{where} must be a mapping with 'paths' and one of factor/value/choice")
            paths = tuple(str(p) for p in spec["paths"])
            modes = [m for m in ("factor", "value", "choice") if m in spec]
            if len(modes) != 1:
                raise EnvelopeError(f"{where}: give exactly one of factor/value/choice, got {sorted(spec)}")
            mode = modes[0]
            if mode == "choice":
                ch = tuple(float(x) for x in spec["choice"])
                if not ch:
                    raise EnvelopeError(f"{where}.choice must list at least one value")
                dev = PlantDeviation(str(name), paths, mode, choices=ch)
            else:
                lo, hi = _range(spec, mode, where, lo_ok=0.0)
                dev = PlantDeviation(str(name), paths, mode, lo, hi)
            nominal = VehicleParams()
            for path in paths:
                try:
                    _get(nominal, path)
                except AttributeError:
                    raise EnvelopeError(f"{where}: unknown parameter {path!r} (a dotted path of VehicleParams, "
                                        "e.g. 'secondary_irw.kx_N_per_m')") from None
            for u in (0.0, 0.999999):  # both ends must give a valid vehicle
                try:
                    nominal.replace(**dev.overrides(u, nominal))
                except ValueError as exc:
                    raise EnvelopeError(f"{where}: {exc}") from None
            plant.append(dev)
        sens = data.get("sensors") or {}
        ws = f"{source}.sensors"
        return cls(
            kind=_probabilities(tr.get("kind"), f"{w}.kind", TRACK_KINDS),
            radius_m=_range(tr, "radius_m", w, 20.0, 10000.0),
            transition_m=_range(tr, "transition_m", w, 0.0, 500.0),
            curve_m=_range(tr, "curve_m", w, 0.0, 3000.0),
            s_curve_m=_range(tr, "s_curve_m", w, 0.0, 3000.0),
            middle_tangent_m=_range(tr, "middle_tangent_m", w, 0.0, 500.0),
            tangent_m=_range(tr, "tangent_m", w, 0.0, 2000.0),
            tangent_after_m=_range(tr, "tangent_after_m", w, 0.0, 2000.0),
            tangent_track_m=_range(tr, "tangent_track_m", w, 0.0, 2000.0),
            offset_tangent_m=_range(tr, "initial_offset_tangent_m", w, -0.02, 0.02),
            offset_curve_m=_range(tr, "initial_offset_curve_m", w, -0.02, 0.02),
            speed_kmh=_range(data, "speed_kmh", source, 1.0, 120.0),
            cant_mm=_range(data, "cant_mm", source, 0.0, 200.0),
            cant_deficiency_m_s2=_range(data, "cant_deficiency_m_s2", source, -5.0, 5.0),
            irregularity=probs,
            irregularity_max_speed_kmh={str(k): float(v) for k, v in vmax.items()},
            friction=_range(data, "friction", source, 0.01, 1.0),
            plant=tuple(plant),
            sensor_noise_std=_range(sens, "noise_std", ws, 0.0, 10.0) if sens else (0.0, 0.0),
            sensor_bias_std=_range(sens, "bias_std", ws, 0.0, 10.0) if sens else (0.0, 0.0),
            sensor_delay_steps=_range(sens, "delay_steps", ws, 0, 50, integer=True) if sens else (0, 0),
            source=source,
        )

    @classmethod
    def load(cls, path: str | Path = ENVELOPE_FILE) -> "Envelope":
        import yaml

        p = Path(path)
        if not p.is_file():
            raise EnvelopeError(f"envelope file not found: {p}")
        with p.open() as fh:
            return cls.from_dict(yaml.safe_load(fh), source=p.name)

    # ------------------------------------------------------------------ the map ---------
    @property
    def dims(self) -> tuple[str, ...]:
        """Names of the unit-cube coordinates, in order."""
        return TRACK_DIMS + tuple(f"plant.{d.name}" for d in self.plant)

    def speed_range_kmh(self, radius_m: float, cant_mm: float) -> tuple[float, float]:
        """Speeds [km/h] inside ``speed_kmh`` that keep the cant deficiency in range."""
        lo, hi = self.speed_kmh
        dlo, dhi = self.cant_deficiency_m_s2
        a_cant = GRAVITY_M_S2 * cant_mm / 1000.0 / CANT_BASE_M
        v_hi = math.sqrt(max(dhi + a_cant, 0.0) * radius_m) * 3.6
        v_lo = math.sqrt(max(dlo + a_cant, 0.0) * radius_m) * 3.6
        a, b = max(lo, v_lo), min(hi, v_hi)
        if a > b:  # no speed keeps this cant in range: the closest end
            a = b = lo if v_hi < lo else hi
        return a, b

    def scenario_at(self, u: Sequence[float], seed: int, name: str = "") -> Scenario:
        """The scenario at the point ``u`` of the unit cube (``len(u) == len(self.dims)``),
        with irregularity seed ``seed``."""
        u = np.asarray(u, dtype=float)
        if u.shape != (len(self.dims),) or not np.all((u >= 0.0) & (u <= 1.0)):
            raise ValueError(f"u must be {len(self.dims)} coordinates in [0, 1] ({list(self.dims)}), got {u}")
        x = dict(zip(TRACK_DIMS, u))

        def lin(r, t):
            return float(r[0] + t * (r[1] - r[0]))

        kind = _pick(self.kind, x["kind"])
        fields: dict[str, Any] = {"track": kind, "friction": lin(self.friction, x["friction"])}
        if kind == "tangent":
            speed = lin(self.speed_kmh, x["speed"])
            fields.update(tangent_m=lin(self.tangent_track_m, x["length"]), speed_kmh=speed, cant_mm=0.0,
                          initial_offset_m=lin(self.offset_tangent_m, x["offset"]))
        else:
            lr = (math.log(self.radius_m[0]), math.log(self.radius_m[1]))
            radius = math.exp(lin(lr, x["radius"]))
            cant = lin(self.cant_mm, x["cant"])
            speed = lin(self.speed_range_kmh(radius, cant), x["speed"])
            fields.update(
                radius_m=radius, hand="left" if x["hand"] < 0.5 else "right", cant_mm=cant, speed_kmh=speed,
                transition_m=lin(self.transition_m, x["transition"]),
                curve_m=lin(self.curve_m if kind == "curve" else self.s_curve_m, x["length"]),
                middle_tangent_m=lin(self.middle_tangent_m, x["middle_tangent"]),
                tangent_m=lin(self.tangent_m, x["tangent_before"]),
                tangent_after_m=lin(self.tangent_after_m, x["tangent_after"]),
                initial_offset_m=lin(self.offset_curve_m, x["offset"]),
            )
        allowed = {k: p for k, p in self.irregularity.items()
                   if speed <= self.irregularity_max_speed_kmh.get(k, math.inf) and p > 0.0}
        level = _pick(allowed, x["irregularity"]) if allowed else "none"
        fields.update(irregularity=level, seed=int(seed) if level != "none" else 0)
        nominal = VehicleParams()
        overrides: dict[str, float] = {}
        for dev, t in zip(self.plant, u[len(TRACK_DIMS):]):
            overrides.update({k: v for k, v in dev.overrides(float(t), nominal).items() if v != _get(nominal, k)})
        fields["vehicle_overrides"] = overrides or None
        fields["name"] = name
        try:
            return Scenario.from_dict(fields)
        except ScenarioError as exc:
            raise EnvelopeError(f"{self.source}: the point {u.tolist()} gives an invalid scenario: {exc}") from None

    # ------------------------------------------------------------------ drawing ---------
    def sample(self, rng: np.random.Generator, name: str = "random") -> Scenario:
        """A training scenario: a uniform point of the cube and a training irregularity seed."""
        u = rng.random(len(self.dims))
        seed = int(rng.integers(*TRAINING_SEEDS))
        sc = self.scenario_at(u, seed)
        return sc.replace(name=f"{name}_{sc.track}")

    def sample_sensors(self, rng: np.random.Generator) -> SensorImperfections:
        """Per-episode sensor imperfections (training randomisation)."""
        return SensorImperfections(
            noise_std=float(rng.uniform(*self.sensor_noise_std)),
            bias_std=float(rng.uniform(*self.sensor_bias_std)),
            delay_steps=int(rng.integers(self.sensor_delay_steps[0], self.sensor_delay_steps[1] + 1)),
        )

    def corner_points(self) -> list[np.ndarray]:
        """Corners of the envelope: curves at the smallest and largest radius x the largest
        cant excess and deficiency x the secondary kx and car load deviations at both ends (16),
        and tangent track at the lowest and highest speed x both offsets (4); every other
        coordinate at the centre, no irregularity."""
        dims = self.dims
        centre = np.full(len(dims), 0.5)
        centre[dims.index("irregularity")] = 0.0  # the first level: "none" in the shipped file
        pts = []
        kind_u = {k: _coordinate_of(self.kind, k) for k in self.kind}
        for r in (0.0, 1.0):
            for v in (0.0, 1.0):
                for kx in (0.0, 1.0):
                    for load in (0.0, 1.0):
                        p = centre.copy()
                        p[dims.index("kind")] = kind_u.get("curve", 0.0)
                        p[dims.index("radius")], p[dims.index("speed")] = r, v
                        p[dims.index("cant")] = 1.0 if v == 0.0 else 0.5  # excess at full cant
                        if "plant.secondary_kx" in dims:
                            p[dims.index("plant.secondary_kx")] = kx
                        if "plant.car_load" in dims:
                            p[dims.index("plant.car_load")] = load
                        pts.append(p)
        for v in (0.0, 1.0):
            for off in (0.0, 1.0):
                p = centre.copy()
                p[dims.index("kind")] = kind_u.get("tangent", 0.99)
                p[dims.index("speed")], p[dims.index("offset")] = v, off
                pts.append(p)
        return pts

    def design(self, n: int, seed: int, corners: bool = True, seeds: tuple[int, int] = SUITE_SEEDS,
               prefix: str = "env") -> list[Scenario]:
        """``n`` Latin-hypercube points (``scipy.stats.qmc``, ``seed``) and, with ``corners``, the
        corners, with irregularity seeds from ``seeds`` (the envelope suite: SUITE_SEEDS,
        disjoint from training's)."""
        from scipy.stats import qmc

        lhs = qmc.LatinHypercube(d=len(self.dims), seed=np.random.default_rng(seed))
        pts = list(lhs.random(n)) + (self.corner_points() if corners else [])
        rng = np.random.default_rng(seed + 1)
        out = []
        for i, p in enumerate(pts):
            label = f"{prefix}{i:02d}" if i < n else f"corner{i - n:02d}"
            out.append(self.scenario_at(np.clip(p, 0.0, 1.0), int(rng.integers(*seeds)), name=label))
        return out


def _pick(probs: Mapping[str, float], u: float) -> str:
    """The choice whose cumulative-probability interval holds ``u`` (keys in their order)."""
    keys = list(probs)
    c = np.cumsum([probs[k] for k in keys])
    i = int(np.searchsorted(c / c[-1], u, side="right"))
    return keys[min(i, len(keys) - 1)]


def _coordinate_of(probs: Mapping[str, float], key: str) -> float:
    """A cube coordinate that :func:`_pick` maps to ``key`` (the middle of its interval)."""
    keys = list(probs)
    c = np.concatenate([[0.0], np.cumsum([probs[k] for k in keys])]) / sum(probs.values())
    i = keys.index(key)
    return float(0.5 * (c[i] + c[i + 1]))


_DEFAULT: Envelope | None = None


def default_envelope() -> Envelope:
    """The shipped envelope (loaded once)."""
    global _DEFAULT
    if _DEFAULT is None:
        _DEFAULT = Envelope.load(ENVELOPE_FILE)
    return _DEFAULT
