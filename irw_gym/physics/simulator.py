"""The simulator: owns MjModel/MjData of the train on a track; steps it; named quantities.

Usable without gymnasium::

    from irw_gym.physics import Simulator, Track
    sim = Simulator(track=Track.curve(200.0, "left", transition_m=30, curve_m=80), speed_kmh=40,
                    coupling="coupled")
    while not sim.done:
        sim.step(20)
    print(sim.attack_angles())

Each physics step is ``mj_step1`` -> the actuators' site transmissions (compiled,
contact.site_transmissions) -> force kernel (irw_gym.physics.contact: suspension springs,
wheel-rail contact, speed controller, implicit creep-damper parameters) -> ``mj_step2``:
forces are recomputed from the current state every step.

Wheelsets are listed front to back. For each: angle of attack [rad] (paper's sign,
docs/conventions.md), lateral displacement relative to the track centre line [m] (+ left),
and per wheel (left, right): Q, Y [N], Y/Q, wear number T_gamma [N], contact angle [rad],
flange-contact flag. Per coupling (the coupled pairs of single-axle IRW bogies, front to
back; in the default train couplingI = bogies 1+2, couplingII = bogies 3+4): relative yaw
[rad], its rate [rad/s] and torque [N m] (spring + actuator). Every count and index comes
from the vehicle's layout (irw_gym.physics.vehicles).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from . import contact as K
from . import creep as _creep
from . import profiles as _prof
from . import stepper as _stepper
from . import track as _track
from .metrics import y_over_q
from .params import VehicleParams
from .scenario import Scenario
from .theory import coupling_stiffness, k_psi_eq7
from .track import Track
from .vehicle import build_wheelset, unused_stage_flags
from .vehicles import DEFAULT_VEHICLE, build_vehicle, resolve_vehicle

MODEL_KINDS = ("train", "solid_wheelset", "irw_wheelset")
ACTION_MODES = ("torque", "stiffness")
FLANGE_CONTACT_N = 1000.0  # a flange-zone normal force above this counts as flange contact [N]
V_MIN_M_S = 0.5  # creepages are referred to max(V, V_MIN) [m/s]


_BAD_STATE_WARNINGS = (mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL, mujoco.mjtWarning.mjWARN_BADQACC)


class SimulationDiverged(RuntimeError):
    """Raised by :meth:`Simulator.step` with ``raise_on_divergence=True``."""


_TABLE_CACHE: dict = {}


def contact_table_for(params: VehicleParams):
    """The wheel-rail contact table of a parameter set (cached per profile/layout)."""
    c = params.contact
    key = (c.wheel_profile, c.rail_profile, c.gauge_m, c.flange_back_m, c.rail_inclination, params.geometry.wheel_radius_m)
    if key not in _TABLE_CACHE:
        wheel = _prof.s1002() if c.wheel_profile.upper() == "S1002" else _prof.load_profile(c.wheel_profile, kind="wheel")
        rail = _prof.uic60() if c.rail_profile.upper() in ("UIC60", "60E1") else _prof.load_profile(c.rail_profile, kind="rail")
        layout = _prof.WheelRailLayout(
            gauge_m=c.gauge_m, flange_back_m=c.flange_back_m, rail_inclination=c.rail_inclination,
            r0_m=params.geometry.wheel_radius_m,
        )
        _TABLE_CACHE[key] = _prof.contact_table(wheel, rail, layout)
    return _TABLE_CACHE[key]


# Recorded per sample by History: key -> (shape of one sample, doc); "w" = number of
# wheelsets, "c" = number of couplings (from the layout).
HISTORY_FIELDS: dict[str, tuple[tuple[str | int, ...], str]] = {
    "t": ((), "time [s]"),
    "s": (("w",), "arc length of each wheelset [m]"),
    "alpha": (("w",), "angle of attack [rad]"),
    "lateral": (("w",), "lateral displacement [m]"),
    "Q": (("w", 2), "wheel load (left, right) [N]"),
    "Y": (("w", 2), "lateral wheel force [N]"),
    "wear": (("w", 2), "wear number T_gamma [N]"),
    "angle": (("w", 2), "contact angle [rad]"),
    "flange": (("w", 2), "flange-contact flag"),
    "coupling_yaw": (("c",), "relative yaw of each coupling, front minus rear frame [rad]"),
    "coupling_yaw_rate": (("c",), "its rate [rad/s]"),
    "coupling_torque": (("c",), "spring + actuator torque [N m]"),
    "actuator_torque": (("c",), "commanded actuator's torque after lag and limit [N m]"),
    "speed": ((), "mean forward speed [m/s]"),
    "curvature": (("w",), "track curvature at each wheelset [1/m]"),
}


class History:
    """Time histories of a simulator (the fields of :data:`HISTORY_FIELDS`).

    ``History(sim)`` takes the sample shapes from the simulator's layout, so that
    :meth:`arrays` of an empty record still has the right trailing shapes. :meth:`append`
    records the current state (nothing once the simulation has diverged: its quantities are
    not trustworthy); :meth:`Simulator.run` records every ``record_every`` physics steps, an
    evaluation can call ``append`` after every control step.
    """

    def __init__(self, sim: "Simulator | None" = None) -> None:
        self.n_wheelsets = len(sim.wheelset_names) if sim is not None else 0
        self.n_couplings = len(sim.coupling_names) if sim is not None else 0
        self.rows: dict[str, list] = {k: [] for k in HISTORY_FIELDS}

    def __len__(self) -> int:
        return len(self.rows["t"])

    def append(self, sim: "Simulator") -> bool:
        """Record the current state; returns False (recording nothing) if ``sim`` has diverged."""
        if sim.diverged:
            return False
        r = self.rows
        r["t"].append(sim.time)
        r["s"].append(sim.wheelset_s().copy())
        r["alpha"].append(sim.attack_angles())
        r["lateral"].append(sim.lateral_displacements())
        w = sim.wheel_quantities()
        r["Q"].append(w["Q_N"])
        r["Y"].append(w["Y_N"])
        r["wear"].append(w["wear_number_N"])
        r["angle"].append(w["contact_angle_rad"])
        r["flange"].append(w["flange_contact"])
        r["coupling_yaw"].append(sim.coupling_relative_yaw())
        r["coupling_yaw_rate"].append(sim.coupling_relative_yaw_rate())
        r["coupling_torque"].append(sim.coupling_torque())
        r["actuator_torque"].append(sim.actuator_torque())
        r["speed"].append(sim.speed())
        r["curvature"].append(sim.out_ws[:, K.OS_CURV].copy())
        return True

    def arrays(self) -> dict[str, np.ndarray]:
        """One array per field, first axis = sample."""
        dims = {"w": self.n_wheelsets, "c": self.n_couplings}
        out = {}
        for k, (shape, _) in HISTORY_FIELDS.items():
            v = self.rows[k]
            out[k] = np.asarray(v) if v else np.zeros((0, *(dims.get(d, d) for d in shape)))
        return out


class Simulator:
    """The IRW train (or a single wheelset) on a track.

    Parameters
    ----------
    params: vehicle parameters (default: those of the vehicle, vehicle.md).
    track: the track; default a 300 m tangent.
    speed_kmh: running speed held by the longitudinal controller [km/h], 1..120.
    coupling: passive configuration of every coupled pair: ``"single_axle"``,
        ``"two_axle"``, ``"coupled"`` / ``"coupled_eq7"`` (eq. 7) or an explicit k_psi [N m/rad].
    action_mode: how :meth:`set_command` is read: ``"torque"`` [N m] or ``"stiffness"`` [N m/rad].
    initial_offset_m: lateral offset of the whole train at the start [m] (+ left).
    start_s_m: arc length of the rearmost wheelset at the start [m].
    model: ``"train"`` (the vehicle below), ``"solid_wheelset"`` or ``"irw_wheelset"``
        (a single free wheelset, for validation).
    extra_load_N: vertical load on a single wheelset's carrier [N] (model != "train").
    vehicle: a registered vehicle name (``irw_gym.physics.vehicles.vehicle_names()``;
        default ``"three_car"``) or a vehicle parameter YAML file (then not ``params``).
    scenario: instead of ``track``, a Scenario whose track is built for this train
        (:meth:`Scenario.fitted_to_train`: a longer train gets the initial tangent and the
        undisturbed start it needs); ``self.scenario`` is the scenario as run.
        Its ``friction`` and ``vehicle_overrides`` change the plant only: ``self.params`` is
        the vehicle as it runs, ``self.nominal_params`` the vehicle as designed, from which a
        coupling preset (eq. 7) and :meth:`command_range` are computed. :meth:`from_scenario`
        also takes the speed and offset from it.
    compiled_transmission: the actuators' site transmissions (creep dampers, couplings) are
        computed by the compiled code after every ``mj_step1`` and MuJoCo gets cheap joint
        transmissions in their place (contact.site_transmissions; bit-identical trajectories,
        tests/physics/test_transmission.py). ``False``: MuJoCo computes them itself (the
        reference; about a quarter slower for the three-car train, benchmarks/bench_physics.py).
    """

    def __init__(
        self,
        params: VehicleParams | None = None,
        track: Track | None = None,
        speed_kmh: float = 40.0,
        coupling: str | float = "coupled",
        action_mode: str = "torque",
        initial_offset_m: float = 0.0,
        start_s_m: float = 1.0,
        model: str = "train",
        extra_load_N: float = 0.0,
        vehicle=DEFAULT_VEHICLE,
        scenario: Scenario | None = None,
        compiled_transmission: bool = True,
    ) -> None:
        if model not in MODEL_KINDS:
            raise ValueError(f"model must be one of {list(MODEL_KINDS)}, got {model!r}")
        if action_mode not in ACTION_MODES:
            raise ValueError(f"action_mode must be one of {list(ACTION_MODES)}, got {action_mode!r}")
        if not (1.0 <= float(speed_kmh) <= 120.0):
            raise ValueError(f"speed_kmh must be in [1, 120] km/h, got {speed_kmh!r}")
        if not (abs(float(initial_offset_m)) <= 0.02):
            raise ValueError(f"initial_offset_m must be in [-0.02, 0.02] m, got {initial_offset_m!r}")
        if model == "train":
            self.vehicle, self.nominal_params = resolve_vehicle(vehicle, params)
        else:
            self.vehicle, self.nominal_params = model, params or VehicleParams()
        if track is not None and scenario is not None:
            raise ValueError("give a track or a scenario, not both")
        # the plant: the nominal vehicle with the scenario's friction and vehicle_overrides; a
        # coupling preset and the command range are those of the nominal vehicle (plant only)
        self.params = scenario.plant_params(self.nominal_params) if scenario is not None else self.nominal_params
        self.scenario = scenario
        self.speed_m_s = float(speed_kmh) / 3.6
        self.model_kind = model
        self.action_mode = action_mode
        self.k_spring = coupling_stiffness(coupling, self.nominal_params)
        self.coupling = coupling
        self.initial_offset_m = self._built_offset_m = float(initial_offset_m)
        self.start_s_m = float(start_s_m)
        if model == "train":
            self.model, self.layout = build_vehicle(self.vehicle, self.params, action_mode)
        else:
            self.model, self.layout = build_wheelset(self.params, irw=(model == "irw_wheelset"), extra_load_N=extra_load_N)
        self.model.opt.disableflags |= unused_stage_flags(self.model)  # stages with nothing to do: no number changes
        self.extra_load_N = float(extra_load_N)
        if scenario is not None:
            front_s = self.start_s_m - min(self.layout.bodies_x_m.values())
            self.scenario = scenario.fitted_to_train(front_s)
            self.track = self.scenario.build_track(train_front_s_m=front_s)
        else:
            self.track = track if track is not None else Track.tangent(300.0)
        if self.layout.length_m + self.start_s_m > self.track.total_length_m - 1.0:
            raise ValueError(
                f"track of {self.track.total_length_m:.1f} m is too short for the train ({self.layout.length_m:.1f} m)"
            )
        self.data = mujoco.MjData(self.model)
        self.table = contact_table_for(self.params)
        self._pack()
        self._pack_transmission(bool(compiled_transmission))
        self.reset()

    @classmethod
    def from_scenario(cls, scenario, params: VehicleParams | None = None, coupling: str | float = "coupled",
                      action_mode: str = "torque", **kw) -> "Simulator":
        """A simulator for an :class:`irw_gym.physics.scenario.Scenario` (track, speed, offset; the
        scenario's friction and ``vehicle_overrides`` change the plant only, see ``__init__``).

        ``kw`` may name the ``vehicle`` (a registered name or a parameter YAML file).
        """
        if kw.get("model", "train") == "train":
            kw["vehicle"], p = resolve_vehicle(kw.get("vehicle", DEFAULT_VEHICLE), params)
        else:
            p = params or VehicleParams()
        return cls(params=p, scenario=scenario, speed_kmh=scenario.speed_kmh, coupling=coupling,
                   action_mode=action_mode, initial_offset_m=scenario.initial_offset_m, **kw)

    # ------------------------------------------------------------------ construction ----
    def _bid(self, name: str) -> int:
        i = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, name)
        if i < 0:
            raise KeyError(name)
        return i

    def _aid(self, name: str) -> int:
        i = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
        if i < 0:
            raise KeyError(name)
        return i

    def _pack(self) -> None:
        m, L, p = self.model, self.layout, self.params
        self.wheelset_names = [w.name for w in L.wheelsets]
        self.wheelset_irw = np.array([w.irw for w in L.wheelsets])
        # springs
        self.sp_i = np.array([[self._bid(e.body_a), self._bid(e.body_b)] for e in L.springs], dtype=np.int64).reshape(-1, 2)
        self.sp_f = np.zeros((len(L.springs), K.SP_NF))
        for i, e in enumerate(L.springs):
            self.sp_f[i, K.SP_PA:K.SP_PA + 3] = e.pos_a
            self.sp_f[i, K.SP_PB:K.SP_PB + 3] = e.pos_b
            self.sp_f[i, K.SP_K:K.SP_K + 3] = e.k
            self.sp_f[i, K.SP_C:K.SP_C + 3] = e.c
            self.sp_f[i, K.SP_KR:K.SP_KR + 3] = e.k_rot
            self.sp_f[i, K.SP_CR:K.SP_CR + 3] = e.c_rot
            self.sp_f[i, K.SP_PRE:K.SP_PRE + 3] = e.preload
        # wheelsets and wheels
        r0 = p.geometry.wheel_radius_m
        t_layout = self.table.layout
        nws = len(L.wheelsets)
        self.ws_i = np.zeros((nws, K.SI_N), dtype=np.int64)
        self.wh_i = np.zeros((2 * nws, K.WI_N), dtype=np.int64)
        self.wh_f = np.zeros((2 * nws, K.WF_N))
        for k, ws in enumerate(L.wheelsets):
            c = self._bid(ws.carrier)
            self.ws_i[k] = [c, self._aid(ws.creep_lat), self._aid(ws.creep_yaw), self._aid(ws.creep_lon)]
            for j, side in enumerate((1.0, -1.0)):
                w = 2 * k + j
                r = j if ws.irw else 0  # IRW: one rotor per wheel; solid: one rotor for both
                self.wh_i[w] = [self._bid(ws.rotors[r]), c, k, self._aid(ws.creep_spin[r])]
                m_unsprung = (p.irw_wheel.mass_kg + 0.5 * p.irw_bridge.mass_kg) if ws.irw else 0.5 * p.solid_wheelset.mass_kg
                self.wh_f[w, K.WF_SIDE] = side
                self.wh_f[w, K.WF_REF:K.WF_REF + 3] = [0.0, side * t_layout.wheel_origin_lateral_m, 0.0]
                self.wh_f[w, K.WF_R0] = r0
                self.wh_f[w, K.WF_MEFF] = m_unsprung
        self.damper_actuators = np.array(sorted(
            self._aid(a) for ws in L.wheelsets for a in (ws.creep_lat, ws.creep_lon, ws.creep_yaw, *ws.creep_spin)
        ), dtype=np.int64)
        # couplings
        self.coupling_names = [c.name for c in L.couplings]
        self.spring_act = np.array([self._aid(c.spring_actuator) for c in L.couplings], dtype=np.int64)
        self.coupling_act = np.array([self._aid(c.command_actuator) for c in L.couplings], dtype=np.int64)
        self.coupling_frame_ids = np.array(
            [[self._bid(c.front_frame), self._bid(c.rear_frame)] for c in L.couplings], dtype=np.int64).reshape(-1, 2)
        # drive bodies for the speed controller (car bodies, shares by mass)
        drive = list(L.car_bodies) if L.car_bodies else [ws.carrier for ws in L.wheelsets]
        self.drive_b = np.array([self._bid(b) for b in drive], dtype=np.int64)
        mass = np.array([m.body_subtreemass[b] if not L.car_bodies else p.car.mass_kg for b in self.drive_b])
        self.drive_share = mass / mass.sum()
        # track
        a = self.track.arrays()
        self.tr = np.ascontiguousarray(np.stack([
            a["x"], a["y"], a["heading"], a["curvature"], a["cant"], a["alignment_m"], a["vertical_m"],
            a["cross_level_m"], a["gauge_m"],
        ]))
        # contact table
        t = self.table
        # field-last layout [zone, u, roll, field]: one look-up reads neighbouring memory
        self.tab = np.ascontiguousarray(np.transpose(t.data, (1, 2, 3, 0)))
        self.tmeta = np.array([t.u0, t.du, t.n_u, t.roll0, t.droll, t.n_roll], dtype=np.float64)
        # scalar parameters
        c = p.contact
        prm = np.zeros(K.P_N)
        prm[K.P_MU] = c.friction
        prm[K.P_G] = c.shear_modulus_Pa
        prm[K.P_NU] = c.poisson
        prm[K.P_E] = 2.0 * c.shear_modulus_Pa * (1.0 + c.poisson)  # E = 2 G (1 + nu)
        prm[K.P_KTRACK] = c.track_stiffness_N_per_m
        prm[K.P_ZETA] = c.contact_damping_ratio
        prm[K.P_LAW] = {"she": _creep.LAW_SHE, "polach": _creep.LAW_POLACH}[c.creep_law]
        prm[K.P_VMIN] = V_MIN_M_S
        prm[K.P_DS] = self.track.ds
        prm[K.P_YW] = t.layout.wheel_origin_lateral_m
        prm[K.P_DY_RAIL] = t.wheel_origin_y_m
        prm[K.P_H0] = t.wheel_origin_z_m
        prm[K.P_H0T] = t.wheel_origin_z_m - t.rail_top_m
        prm[K.P_CANT_BASE] = 1.5
        prm[K.P_VREF] = self.speed_m_s
        total_mass = float(m.body_subtreemass[0])
        prm[K.P_KSPEED] = p.simulation.speed_gain_N_per_m_s * total_mass / 45000.0
        prm[K.P_KI_SPEED] = prm[K.P_KSPEED] * 2.0
        prm[K.P_LATLIMIT] = p.simulation.divergence_lateral_m
        prm[K.P_FLANGE_N] = FLANGE_CONTACT_N
        prm[K.P_EXTRA_LOAD] = self.extra_load_N
        prm[K.P_DT] = m.opt.timestep
        self.prm = prm
        self._rootid = np.ascontiguousarray(m.body_rootid.astype(np.int64))
        # sensor indices: IRW frames, their car bodies, wheel spin dofs (front to back)
        irw = [w for w in L.wheelsets if w.irw]
        framed = [w for w in irw if w.frame]  # a free validation wheelset has no frame
        self.irw_frame_ids = np.array([self._bid(w.frame) for w in framed], dtype=np.int64)
        self.irw_car_ids = np.array([self._bid(w.car) for w in framed], dtype=np.int64)
        self.irw_spin_dofs = np.array(
            [[m.jnt_dofadr[m.body_jntadr[self._bid(r)]] for r in w.rotors] for w in irw], dtype=np.int64
        ).reshape(-1, 2)
        self.irw_frame_dofs = np.array([m.jnt_dofadr[m.body_jntadr[f]] for f in self.irw_frame_ids], dtype=np.int64)
        # initial placement (reset): free bodies one by one, the car chain by the chord rule
        def adr(body: str) -> tuple[int, int]:
            jid = m.body_jntadr[self._bid(body)]
            return int(m.jnt_qposadr[jid]), int(m.jnt_dofadr[jid])

        self._place_free = [(b, *adr(b)) for b in L.free_bodies]
        self._place_root = adr(L.cars[0].name) if L.cars else None
        self._place_hinges = [int(m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, c.joint)])
                              for c in L.cars[1:]]
        self._spin_dofs = np.array([m.jnt_dofadr[m.body_jntadr[self._bid(r)]] for ws in L.wheelsets for r in ws.rotors],
                                   dtype=np.int64)
        self.out_w = np.zeros((2 * nws, K.OW_N))
        self.out_ws = np.zeros((nws, K.OS_N))
        self.ws_s = np.zeros(nws)
        self.speed_state = np.zeros(2)  # [integral term, last tractive force] [N]
        self._pack_kernel()

    def _pack_kernel(self) -> None:
        """Per-simulator constants of the force kernel, derived from what _pack resolved.

        The track array gets the cos/sin of its grid headings and cant angles (rows TR_COSH,
        TR_SINH, TR_COSC, TR_SINC). The kernel sums its forces per body into ``body_forces``
        (nbody, 6: force and moment at the centre of mass, xfrc_applied's layout) and maps them
        to qfrc_applied along each body's dof chain (``_body_dof0``: the last dof moving the
        body, -1 none; ``_dof_parent``)."""
        base = self.tr[:K.TR_COSH]
        self.tr = np.ascontiguousarray(np.vstack([
            base, _track.grid_cos_sin(np.ascontiguousarray(base[K.TR_H])),
            _track.grid_cos_sin(np.ascontiguousarray(base[K.TR_CANT])),
        ]))
        m = self.model
        self.body_forces = np.zeros((m.nbody, 6))
        dof0 = np.full(m.nbody, -1, dtype=np.int64)
        for b in range(m.nbody):
            bb = b
            while bb > 0 and m.body_dofnum[bb] == 0:  # fixed bodies move with their parent (mj_jac)
                bb = m.body_parentid[bb]
            if bb > 0:
                dof0[b] = m.body_dofadr[bb] + m.body_dofnum[bb] - 1
        self._body_dof0 = dof0
        self._dof_parent = np.ascontiguousarray(m.dof_parentid.astype(np.int64))
        self.kernel_scratch = np.zeros((2 * len(self.wh_i), K.SCRATCH_N))  # wheel_rail_kernel's intermediates

    def _pack_transmission(self, compiled: bool) -> None:
        """The actuators' site transmissions in compiled code (contact.site_transmissions).

        ``compiled``: MuJoCo gets every actuator as a joint transmission (on its site body's own
        joint: nearly free; lengths, velocities and moment rows are overwritten after every
        mj_step1). The model keeps the ``nJmom`` it was compiled with for the site
        transmissions, so the rewritten rows fit. Otherwise, or if an actuator is not a site
        transmission of the supported kinds (no reference site; a reference site with a
        rotational gear only), MuJoCo computes the site transmissions itself: the reference
        of tests/physics/test_transmission.py and of the benchmark's bare mj_step.
        """
        m = self.model
        self._site_trnid = m.actuator_trnid.copy()  # MuJoCo's own transmissions (for _forward)

        def chain(body: int) -> set[int]:  # the dofs moving ``body`` (mj_jac's chain)
            dofs = set()
            while body > 0:
                dofs.update(range(m.body_dofadr[body], m.body_dofadr[body] + m.body_dofnum[body]))
                body = int(m.body_parentid[body])
            return dofs

        rows = []
        for a in range(m.nu):
            site, ref = int(m.actuator_trnid[a, 0]), int(m.actuator_trnid[a, 1])
            gear = m.actuator_gear[a]
            if m.actuator_trntype[a] != mujoco.mjtTrn.mjTRN_SITE or (ref >= 0 and np.any(gear[:3] != 0.0)):
                compiled = False
                break
            b = int(m.site_bodyid[site])
            if ref < 0:
                dofs = sorted(chain(b))
                rb = -1
            else:
                rb = int(m.site_bodyid[ref])
                own, other = chain(b), chain(rb)
                dofs = [j if j in own else -j - 1 for j in sorted(own ^ other)]
            rows.append((a, site, b, int(m.body_rootid[b]), ref, rb, dofs))
        self.compiled_transmission = bool(compiled) and m.nu > 0
        if not self.compiled_transmission:
            self.trn_i = np.zeros((0, K.TI_DOF0 + 1), dtype=np.int64)
            self.trn_f = np.zeros((0, K.TF_N))
            return
        width = max(len(r[-1]) for r in rows)
        self.trn_i = np.full((len(rows), K.TI_DOF0 + width), -1, dtype=np.int64)
        self.trn_f = np.zeros((len(rows), K.TF_N))
        for k, (a, site, b, root, ref, rb, dofs) in enumerate(rows):
            self.trn_i[k, :K.TI_DOF0] = [a, site, b, root, ref, rb, len(dofs)]
            self.trn_i[k, K.TI_DOF0:K.TI_DOF0 + len(dofs)] = dofs
            self.trn_f[k, K.TF_GEAR:K.TF_GEAR + 6] = m.actuator_gear[a]
            self.trn_f[k, K.TF_QUAT:K.TF_QUAT + 4] = m.site_quat[site]
            if ref >= 0:
                self.trn_f[k, K.TF_REFQUAT:K.TF_REFQUAT + 4] = m.site_quat[ref]
        self._joint_transmissions()

    def _joint_transmissions(self) -> None:
        """MuJoCo's part of the compiled transmissions: a joint transmission on each actuator's
        site body's own joint (its results are overwritten after mj_step1)."""
        m = self.model
        for a in range(m.nu):
            m.actuator_trntype[a] = int(mujoco.mjtTrn.mjTRN_JOINT)
            m.actuator_trnid[a] = [int(m.body_jntadr[m.site_bodyid[self._site_trnid[a, 0]]]), -1]

    def _forward(self) -> None:
        """mj_forward with MuJoCo's own site transmissions (the state after reset is exactly
        that of a model stepped by MuJoCo alone)."""
        m, d = self.model, self.data
        if not self.compiled_transmission:
            mujoco.mj_forward(m, d)
            return
        m.actuator_trntype[:] = int(mujoco.mjtTrn.mjTRN_SITE)
        m.actuator_trnid[:] = self._site_trnid
        try:
            mujoco.mj_forward(m, d)
        finally:
            self._joint_transmissions()

    # ------------------------------------------------------------------ state ----------
    def restart(self) -> None:
        """The state of a simulator freshly built with this one's arguments, bit for bit
        (``tests/physics/test_simulator.py``): the coupling spring of ``coupling`` and the
        initial offset it was built with, then :meth:`reset`. The env restarts its simulator
        instead of building a new one when an episode runs the scenario of the last one."""
        self.k_spring = coupling_stiffness(self.coupling, self.nominal_params)
        self.reset(self._built_offset_m)

    def reset(self, initial_offset_m: float | None = None) -> None:
        """Place the train on the track at rest in its static equilibrium, moving at speed."""
        if initial_offset_m is not None:
            if not (abs(float(initial_offset_m)) <= 0.02):
                raise ValueError(f"initial_offset_m must be in [-0.02, 0.02] m, got {initial_offset_m!r}")
            self.initial_offset_m = float(initial_offset_m)
        m, d, L, p = self.model, self.data, self.layout, self.params
        mujoco.mj_resetData(m, d)
        self.set_coupling_stiffness(self.k_spring)
        d.ctrl[self.damper_actuators] = 1.0
        m.actuator_gainprm[self.damper_actuators, 2] = 0.0
        m.actuator_biasprm[self.damper_actuators, 0] = 0.0
        self.command = np.zeros(len(self.coupling_names))
        self.speed_state[0] = 0.0
        self.diverged = False
        self.divergence_reason = ""
        self.divergence_kind = ""  # "lateral" (a wheelset left the rails), "nonfinite" or "mujoco" (numerical)
        V = self.speed_m_s
        r0 = p.geometry.wheel_radius_m
        x_rear = min(L.bodies_x_m.values())
        s_front = self.start_s_m - x_rear
        y0 = self.initial_offset_m
        # vertical placement: each carrier at its static wheel-rail overlap, the rest at that of
        # the IRW wheelsets (the springs' preloads make the nominal pose a static equilibrium)
        dz_ws = {ws.carrier: self.prm[K.P_H0T] - self._static_overlap(ws.static_wheel_load_N) for ws in L.wheelsets}
        dz0 = max(dz_ws.values())
        tr = self.track

        def place(name: str, qa: int, va: int, s: float, heading: float | None = None, x: float | None = None,
                  y: float | None = None) -> None:
            if x is None:
                x, y = tr.position(s, y0)
            h = tr.heading(s) if heading is None else heading
            kappa = tr.curvature(s)
            d.qpos[qa:qa + 3] = [x, y, L.bodies_z_m[name] + dz_ws.get(name, dz0)]
            d.qpos[qa + 3:qa + 7] = [math.cos(h / 2), 0.0, 0.0, math.sin(h / 2)]
            d.qvel[va:va + 3] = [V * math.cos(h), V * math.sin(h), 0.0]
            d.qvel[va + 3:va + 6] = [0.0, 0.0, V * kappa]

        for name, qa, va in self._place_free:
            place(name, qa, va, s_front + L.bodies_x_m[name])
        if L.cars:
            # car bodies along the chords between their supports; the first car is free, every
            # further one turned on its articulation's yaw hinge by the difference of the chords
            chord_h = []
            for car in L.cars:
                sf, sr = s_front + car.x_m + car.half_chord_m, s_front + car.x_m - car.half_chord_m
                (xf, yf), (xr, yr) = tr.position(sf, y0), tr.position(sr, y0)
                chord_h.append((math.atan2(yf - yr, xf - xr), 0.5 * (xf + xr), 0.5 * (yf + yr)))
            h1, x1, yy1 = chord_h[0]
            place(L.cars[0].name, *self._place_root, s_front + L.cars[0].x_m, heading=h1, x=x1, y=yy1)
            for k, ja in enumerate(self._place_hinges, start=1):
                d.qpos[ja] = chord_h[k][0] - chord_h[k - 1][0]
        # wheel spin: rolling without slip at the nominal radius
        d.qvel[self._spin_dofs] = V / r0
        self.ws_s[:] = [s_front + w.x_nominal_m for w in L.wheelsets]
        self._forward()
        self._forces()  # outputs of the initial state

    def _static_overlap(self, Q0: float) -> float:
        """Vertical wheel-rail overlap [m] at the static wheel load Q0 [N] (Hertz + track in series)."""
        p = self.params
        t = self.table
        look = np.empty(_prof.N_FIELDS)
        _prof.lookup(t.data, t.u0, t.du, t.n_u, t.roll0, t.droll, t.n_roll, 0, 0.0, 0.0, look)
        gam, rr = look[_prof.ANGLE], look[_prof.RADIUS]
        A = 0.5 * math.cos(gam) / rr
        B = max(0.5 * (look[_prof.CURV_WHEEL] + look[_prof.CURV_RAIL]), 1e-3)
        E = 2.0 * p.contact.shear_modulus_Pa * (1.0 + p.contact.poisson)
        KH = _creep.hertz_kh_nb(A, B, E, p.contact.poisson, _creep.HERTZ_TAB)
        Nn = Q0 / math.cos(gam)
        delta = (Nn / KH) ** (2.0 / 3.0) + Nn / p.contact.track_stiffness_N_per_m
        return delta / math.cos(gam)

    def _bind_kernel(self) -> tuple:
        """The force kernel's arguments: MjData/MjModel arrays are views into fixed memory,
        bound once (and again after unpickling, see __getstate__)."""
        d, m = self.data, self.model
        args = self._kernel_args = (
            d.xpos, d.xmat, d.xipos, d.cvel, d.subtree_com, self._rootid, d.actuator_velocity,
            m.actuator_gainprm, m.actuator_biasprm, self.sp_i, self.sp_f, self.wh_i, self.wh_f, self.ws_i,
            self.ws_s, self.tr, self.tab, self.tmeta, _creep.HERTZ_TAB, _creep.KALKER_T, _creep.KALKER_NU,
            _creep.KALKER_TAB, self.prm, self.drive_b, self.drive_share, self.speed_state, self.body_forces,
            self.out_w, self.out_ws, d.cdof, self._body_dof0, self._dof_parent, d.qfrc_applied, self.kernel_scratch,
        )
        self._trn_args = (self.trn_i, self.trn_f, d.xquat, d.site_xpos, d.site_xmat, d.qvel, d.moment_rowadr,
                          d.moment_rownnz, d.moment_colind, d.actuator_moment, d.actuator_length, int(m.nJmom))
        return args

    def _forces(self) -> int:
        """Evaluate every force of the current state into qfrc_applied (and the creep dampers);
        the per-body forces and moments at the centres of mass are kept in ``body_forces``."""
        args = self.__dict__.get("_kernel_args")
        if args is None:
            args = self._bind_kernel()
        st = _stepper.forces(*self._trn_args, *args)
        if st == K.STATUS_TRANSMISSION:
            raise RuntimeError("the compiled site transmissions exceed the model's nJmom")
        return st

    def __getstate__(self) -> dict:
        state = dict(self.__dict__)
        state.pop("_kernel_args", None)  # views into MjData/MjModel memory: rebound after unpickling
        state.pop("_trn_args", None)
        return state

    # ------------------------------------------------------------------ control ----------
    def set_coupling_stiffness(self, k_psi: float) -> None:
        """Passive mechanism spring of every coupling [N m/rad] (>= 0)."""
        if not (k_psi >= 0.0 and math.isfinite(k_psi)):
            raise ValueError(f"k_psi must be a finite stiffness >= 0 N m/rad, got {k_psi!r}")
        self.k_spring = float(k_psi)
        for a in getattr(self, "spring_act", []):
            self.model.actuator_biasprm[a, :3] = [0.0, -self.k_spring, 0.0]

    def command_range(self) -> tuple[float, float]:
        """Physical range of the coupling command: torque [N m] or stiffness [N m/rad]."""
        c = self.nominal_params.coupling
        if self.action_mode == "torque":
            return -c.torque_limit_Nm, c.torque_limit_Nm
        return 0.0, c.stiffness_max_factor * k_psi_eq7(self.nominal_params)

    def set_command(self, command, validated: bool = False) -> None:
        """Coupling actuator commands, one per coupling (front to back), in physical units.

        Values outside :meth:`command_range` are clipped; NaN/inf or a wrong shape raise.
        ``validated``: the caller guarantees a float64 array of shape (n_couplings,), finite and
        within :meth:`command_range` (the env's step, ``ActionType.check_command``): stored as is.
        """
        if validated:
            self.command = command
            return
        u = np.asarray(command, dtype=np.float64).reshape(-1)
        if u.shape != (len(self.coupling_names),):
            raise ValueError(f"command must have shape ({len(self.coupling_names)},), got {np.shape(command)}")
        if not np.isfinite(u).all():
            raise ValueError(f"command must be finite, got {u}")
        lo, hi = self.command_range()
        self.command = np.minimum(np.maximum(u, lo), hi)  # np.clip's values, without its overhead

    # ------------------------------------------------------------------ stepping ---------
    @property
    def time(self) -> float:
        return float(self.data.time)

    @property
    def dt(self) -> float:
        return float(self.model.opt.timestep)

    @property
    def done(self) -> bool:
        """The front wheelset has reached the end of the track (less a 1 m margin)."""
        return bool(self.ws_s[0] >= self.track.total_length_m - 1.0) or self.diverged

    def step(self, n: int = 1, raise_on_divergence: bool = False) -> bool:
        """Advance ``n`` physics steps. Returns False (and sets ``diverged``) on divergence."""
        if self.diverged:
            raise SimulationDiverged(f"the simulation has diverged ({self.divergence_reason}); call reset()")
        m, d = self.model, self.data
        ca = self.coupling_act
        rate = self.params.coupling.rate_limit_Nm_per_s
        limit_rate = len(ca) > 0 and rate > 0.0 and self.action_mode == "torque"
        args = self.__dict__.get("_kernel_args")
        if args is None:
            args = self._bind_kernel()
        step1, step2 = _stepper.step_functions()
        # the whole period in one compiled call (irw_gym.physics.stepper): rate limit,
        # mj_step1, force kernel, status check (break before mj_step2), mj_step2
        st, _ = _stepper.run_period(step1, step2, m._address, d._address, int(n), d.ctrl, ca, self.command,
                                    rate * m.opt.timestep, limit_rate, *self._trn_args, *args)
        if st == K.STATUS_TRANSMISSION:
            raise RuntimeError("the compiled site transmissions exceed the model's nJmom")
        if st != K.STATUS_OK:
            if st == K.STATUS_NONFINITE:
                self._diverge("non-finite contact state", "nonfinite")
            else:
                self._diverge(f"wheelset lateral displacement beyond {self.prm[K.P_LATLIMIT]:.3f} m", "lateral")
        if not self.diverged:
            for w in _BAD_STATE_WARNINGS:
                if d.warning[w].number > 0:
                    # MuJoCo has reset the state: the run cannot go on
                    self._diverge(f"MuJoCo reported an unstable state ({w.name})", "mujoco")
                    break
        if self.diverged and raise_on_divergence:
            raise SimulationDiverged(self.divergence_reason)
        return not self.diverged

    def _diverge(self, reason: str, kind: str) -> None:
        self.diverged = True
        self.divergence_reason = reason
        self.divergence_kind = kind

    def run(self, record_every: int = 20, max_time_s: float | None = None, callback=None) -> History:
        """Run to the end of the track (or ``max_time_s``), recording every ``record_every`` steps."""
        hist = History(self)
        hist.append(self)
        while not self.done and (max_time_s is None or self.time < max_time_s):
            if callback is not None:
                callback(self)
            if not self.step(record_every):
                break
            hist.append(self)
        return hist

    # ------------------------------------------------------------------ quantities -------
    def wheelset_s(self) -> np.ndarray:
        """Arc length of each wheelset (front to back) [m]."""
        return self.out_ws[:, K.OS_S]

    def attack_angles(self) -> np.ndarray:
        """Angle of attack of each wheelset [rad], paper's sign (front toward the outer rail > 0)."""
        return self.out_ws[:, K.OS_ALPHA].copy()

    def lateral_displacements(self) -> np.ndarray:
        """Lateral displacement of each wheelset relative to the track centre line [m] (+ left)."""
        return self.out_ws[:, K.OS_LAT].copy()

    def lateral_velocities(self) -> np.ndarray:
        return self.out_ws[:, K.OS_LATVEL].copy()

    def yaw_relative(self) -> np.ndarray:
        """Yaw of each wheelset relative to the local track tangent [rad] (+ counter-clockwise)."""
        return self.out_ws[:, K.OS_YAWREL].copy()

    def speed(self) -> float:
        """Mean forward speed of the wheelsets [m/s]."""
        return float(self.out_ws[:, K.OS_V].mean())

    def wheel_quantities(self) -> dict[str, np.ndarray]:
        """Per wheel, shape (n_wheelsets, 2) with columns (left, right).

        ``Y_over_Q`` is 0 on wheels carrying at most ``metrics.YQ_MIN_LOAD_N`` (1 kN).
        """
        ow = self.out_w
        nws = self.out_ws.shape[0]
        Q = ow[:, K.OW_Q].reshape(nws, 2).copy()
        Y = ow[:, K.OW_Y].reshape(nws, 2).copy()
        yq = y_over_q(Y, Q)
        return {
            "Q_N": Q,
            "Y_N": Y,
            "Y_over_Q": yq,
            "wear_number_N": ow[:, K.OW_WEAR].reshape(nws, 2).copy(),
            "contact_angle_rad": ow[:, K.OW_ANGLE].reshape(nws, 2).copy(),
            "flange_contact": ow[:, K.OW_FLANGE].reshape(nws, 2).copy(),
            "rolling_radius_m": ow[:, K.OW_RROLL].reshape(nws, 2).copy(),
            "xi_x": ow[:, K.OW_XIX].reshape(nws, 2).copy(),
            "xi_y": ow[:, K.OW_XIY].reshape(nws, 2).copy(),
        }

    def coupling_relative_yaw(self) -> np.ndarray:
        """Relative yaw front frame minus rear frame of each coupling [rad] (front to back)."""
        return self.data.actuator_length[self.spring_act].copy() if len(self.spring_act) else np.zeros(0)

    def coupling_relative_yaw_rate(self) -> np.ndarray:
        """Rate of the relative yaw of each coupling, front minus rear frame [rad/s] (two gyroscopes)."""
        w = self.data.cvel
        return w[self.coupling_frame_ids[:, 0], 2] - w[self.coupling_frame_ids[:, 1], 2]

    def coupling_torque(self) -> np.ndarray:
        """Total coupling torque (spring + actuator) on the front frame of each coupling [N m]."""
        d = self.data
        if not len(self.spring_act):
            return np.zeros(0)
        return d.actuator_force[self.spring_act] + d.actuator_force[self.coupling_act]

    def tractive_force(self) -> float:
        """Force of the longitudinal speed controller in the last step [N] (traction + braking)."""
        return float(self.speed_state[1])

    def actuator_torque(self) -> np.ndarray:
        """Torque of the commanded actuator alone [N m] (after lag and limits)."""
        return self.data.actuator_force[self.coupling_act].copy() if len(self.coupling_act) else np.zeros(0)


    # ------------------------------------------------------------------ sensors ----------
    # Quantities a real vehicle can measure (used by the environment's "sensors" observation);
    # the body and dof indices they read are resolved once in _pack.
    def frame_car_relative_yaw(self) -> np.ndarray:
        """Yaw of each single-axle (IRW) frame relative to its car body [rad], front to back."""
        out = np.empty(len(self.irw_frame_ids))
        for i, (f, c) in enumerate(zip(self.irw_frame_ids, self.irw_car_ids)):
            Rf = self.data.xmat[f].reshape(3, 3)
            Rc = self.data.xmat[c].reshape(3, 3)
            r = Rc.T @ Rf
            out[i] = math.atan2(r[1, 0], r[0, 0])
        return out

    def frame_yaw_rates(self) -> np.ndarray:
        """Yaw rate of each IRW frame about the vertical [rad/s] (a gyroscope on the frame)."""
        return self.data.cvel[self.irw_frame_ids, 2].copy()

    def frame_lateral_accelerations(self) -> np.ndarray:
        """Lateral acceleration of each IRW frame along its own y axis [m/s^2] (an accelerometer,
        gravity included as an accelerometer would sense it), from the last step's qacc."""
        m, d = self.model, self.data
        out = []
        for f, va in zip(self.irw_frame_ids, self.irw_frame_dofs):
            a = d.qacc[va:va + 3] - m.opt.gravity
            out.append(float(d.xmat[f].reshape(3, 3)[:, 1] @ a))
        return np.array(out)

    def irw_wheel_speed_difference(self) -> np.ndarray:
        """Spin rate of the left minus the right wheel of each IRW wheelset [rad/s] (tachometers)."""
        qv = self.data.qvel
        return qv[self.irw_spin_dofs[:, 0]] - qv[self.irw_spin_dofs[:, 1]]
