"""Building blocks of the trains' MuJoCo models (MjSpec) and the layout a vehicle returns.

A vehicle (``irw_gym.physics.vehicles``) assembles its model from these blocks and returns
a :class:`TrainLayout`: which wheelsets exist (front to back) and which are IRW, with their
frame, car body, carrier, rotors and creep-damper actuators; the couplings (the pairs of
single-axle IRW bogies linked by a yaw mechanism, with what eq. (7) needs); the car bodies
and articulation joints; the nominal position of every free body (for the placement on the
track); the spring-damper elements the force kernel evaluates. The simulator derives every
count and index from the layout.

Structure of the models (every body, joint, site and actuator named):

* Car bodies form a kinematic chain: the first car has a free joint, every further car
  hangs from the one ahead by an articulation with a yaw and a pitch hinge (yaw-free,
  pitch-free, roll-stiff: no roll joint), exact kinematic joints.
* Every bogie frame and every wheelset carrier is a free body. The carrier of a wheelset
  does not spin: for an IRW wheelset it is the cranked axle bridge with two wheels
  (``<bogie>_wheel_left``/``_right``, each on its own hinge ``..._spin``); for a solid
  wheelset it is the axle-box body carrying one rotor (``<bogie>_ws<k>_rotor``, hinge
  ``..._spin``) that holds both wheels.
* Suspensions (primary and secondary, springs and dampers in x, y, z per side) are
  spring-damper elements evaluated by the simulator's force kernel every physics step
  (irw_gym.physics.contact); they are described here as data (:class:`SpringElement`).
* Actuators: per coupling ``<coupling>_spring`` (the passive mechanism spring k_psi: force
  = -k_psi * relative yaw, a bias term) and ``<coupling>_actuator`` (the commanded input: a
  torque [N m] or a stiffness [N m/rad], first-order lag), both site actuators between the
  two frames (``site``/``refsite``), so they act only on the relative yaw and as an exact
  equal-and-opposite pair. Numerical "creep damper" actuators (``*_creep_lat``,
  ``*_creep_lon``, ``*_creep_yaw``, ``*_creep_spin``) carry the linearly-implicit part of the stiff creep
  damping (see irw_gym.physics.contact); they add no net force.

Body frames: every body's origin is at its centre of mass; car bodies, frames and carriers
have x forward, y left, z up in the nominal (straight, level) pose; the spec is built along
the world x axis, and the simulator places the train on the track at reset. MuJoCo's own
collision detection is disabled: wheel-rail contact is computed by the project
(irw_gym.physics.contact).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import mujoco
import numpy as np

from .params import GRAVITY_M_S2, BodyParams, SuspensionParams, VehicleParams
from .theory import eq7_stiffness

TAPING_LINE_M = 0.070  # taping line from the wheel's back face [m] (EN 13715)


def wheel_lateral_m(p: VehicleParams) -> float:
    """Lateral position of each wheel's taping line from the wheelset centre [m] (1360/2 + 70 mm = 0.75)."""
    return 0.5 * p.contact.flange_back_m + TAPING_LINE_M


# ------------------------------------------------------------------------------ layout ------
@dataclass(frozen=True)
class SpringElement:
    """A 3-axis spring-damper between points of two bodies, coincident in the nominal pose.

    Stiffness ``k`` [N/m] and damping ``c`` [N s/m] are diagonal in the frame of the upper
    body ``body_a``; rotational stiffness ``k_rot`` [N m/rad] and damping ``c_rot``
    [N m s/rad] act on the small relative rotation. ``preload`` [N], in ``body_a``'s frame,
    is the static force that ``body_b`` receives from the element (negative z: it carries
    the weight above), so the nominal pose is a static equilibrium.
    """

    name: str
    body_a: str
    body_b: str
    pos_a: np.ndarray
    pos_b: np.ndarray
    k: np.ndarray
    c: np.ndarray
    k_rot: np.ndarray = field(default_factory=lambda: np.zeros(3))
    c_rot: np.ndarray = field(default_factory=lambda: np.zeros(3))
    preload: np.ndarray = field(default_factory=lambda: np.zeros(3))


@dataclass(frozen=True)
class WheelsetLayout:
    """One wheelset of the built model (the layout lists them front to back)."""

    name: str
    irw: bool
    bogie: str  # label of its bogie ("A", "1", ...; "" for a free validation wheelset)
    frame: str  # body of its bogie frame ("" for a free validation wheelset)
    car: str  # car body carrying that frame through the secondary suspension ("" if none)
    carrier: str  # the non-rotating body: IRW axle bridge or solid-wheelset axle box
    rotors: tuple[str, ...]  # IRW: (left, right) wheels; solid: (rotor,)
    creep_lat: str  # creep-damper actuators (irw_gym.physics.contact): lateral,
    creep_lon: str  # longitudinal (the carrier's translation),
    creep_yaw: str  # yaw,
    creep_spin: tuple[str, ...]  # spin of each rotor
    x_nominal_m: float  # longitudinal position in the straight train, front wheelset at 0, negative behind
    static_wheel_load_N: float


@dataclass(frozen=True)
class CouplingLayout:
    """A coupled pair of single-axle IRW bogies and its yaw mechanism (paper Fig. 1).

    ``front_wheelset``/``rear_wheelset`` index :attr:`TrainLayout.wheelsets`. Eq. (7) needs
    the longitudinal secondary stiffness of one side of a single-axle bogie k_sx [N/m], half
    the lateral spacing of those springs b_s [m], half the distance between the two supports
    of the cars l [m] and half the distance between the two bogies of the pair b [m].
    """

    name: str
    front_frame: str
    rear_frame: str
    front_wheelset: int
    rear_wheelset: int
    spring_actuator: str  # passive mechanism spring, -k_psi x relative yaw
    command_actuator: str  # the commanded torque / stiffness
    secondary_kx_N_per_m: float
    secondary_semi_spacing_m: float
    l_m: float
    b_m: float

    @property
    def k_psi_eq7_N_m_per_rad(self) -> float:
        """Eq. (7): k_psi = k_sx b_s^2 l / b [N m/rad], which makes both wheelsets radial."""
        return eq7_stiffness(self.secondary_kx_N_per_m, self.secondary_semi_spacing_m, self.l_m, self.b_m)


@dataclass(frozen=True)
class CarLayout:
    """A car body: nominal centre ``x_m`` [m] and its two supports at ``x_m +- half_chord_m``.

    At the start a car lies along the chord between the track points under its supports.
    ``joint`` is the free joint of the first car, else the yaw hinge of the articulation
    to the car ahead (its angle is the difference of the two cars' chord headings).
    """

    name: str
    x_m: float
    half_chord_m: float
    joint: str


@dataclass(frozen=True)
class TrainLayout:
    """What the simulator needs besides the compiled model (see the module docstring)."""

    name: str
    wheelsets: tuple[WheelsetLayout, ...]
    springs: tuple[SpringElement, ...]
    couplings: tuple[CouplingLayout, ...]
    cars: tuple[CarLayout, ...]  # front to back; empty for a free wheelset
    articulations: tuple[tuple[str, str], ...]  # (yaw hinge, pitch hinge) of each articulation, front to back
    frames: tuple[str, ...]  # bogie frames, front to back
    bodies_x_m: dict[str, float]  # nominal longitudinal position of each free/chain body
    bodies_z_m: dict[str, float]  # nominal height of each body origin above the rail top
    length_m: float  # wheelset span plus one conventional semi-wheelbase [m] (the track-length check)

    @property
    def car_bodies(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.cars)

    @property
    def irw_wheelsets(self) -> tuple[int, ...]:
        """Indices of the IRW wheelsets in :attr:`wheelsets` (front to back)."""
        return tuple(k for k, w in enumerate(self.wheelsets) if w.irw)

    @property
    def coupling_irw_pairs(self) -> tuple[tuple[int, int], ...]:
        """Per coupling (front to back), the positions of its front and rear wheelset among
        :attr:`irw_wheelsets`: the order of the IRW observation blocks and metrics."""
        irw = self.irw_wheelsets
        return tuple((irw.index(c.front_wheelset), irw.index(c.rear_wheelset)) for c in self.couplings)

    @property
    def n_wheelsets(self) -> int:
        return len(self.wheelsets)

    @property
    def n_irw(self) -> int:
        return len(self.irw_wheelsets)

    @property
    def n_couplings(self) -> int:
        return len(self.couplings)

    @property
    def wheelset_span_m(self) -> float:
        """Distance from the front to the rear wheelset [m]."""
        x = [w.x_nominal_m for w in self.wheelsets]
        return max(x) - min(x)

    @property
    def free_bodies(self) -> tuple[str, ...]:
        """Bodies placed on the track one by one (frames, carriers): all but the car chain."""
        cars = set(self.car_bodies)
        return tuple(b for b in self.bodies_x_m if b not in cars)


# ------------------------------------------------------------------------------ blocks ------
def set_inertia(body: mujoco.MjsBody, p: BodyParams) -> None:
    body.mass = p.mass_kg
    body.inertia = [p.ixx_kg_m2, p.iyy_kg_m2, p.izz_kg_m2]
    body.ipos = [0.0, 0.0, 0.0]
    body.explicitinertial = True


def visual_box(body: mujoco.MjsBody, name: str, half: tuple[float, float, float], rgba, pos=(0, 0, 0)) -> None:
    g = body.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_BOX, size=list(half), pos=list(pos), rgba=list(rgba))
    g.contype = 0
    g.conaffinity = 0
    g.mass = 0.0
    g.density = 0.0


def _wheel_geom(body: mujoco.MjsBody, name: str, radius: float, pos=(0, 0, 0)) -> None:
    g = body.add_geom(
        name=name,
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[radius, 0.06, 0],
        pos=list(pos),
        quat=[np.cos(np.pi / 4), np.sin(np.pi / 4), 0, 0],  # cylinder axis along the body y axis
        rgba=[0.35, 0.35, 0.38, 1],
    )
    g.contype = 0
    g.conaffinity = 0
    g.density = 0.0
    g.mass = 0.0


def suspension_pair(name: str, a: str, b: str, pa_c, pb_c, s: SuspensionParams, load_N: float) -> list[SpringElement]:
    """Left and right springs of a suspension stage; ``load_N`` is the vertical load of the stage."""
    out = []
    for side, sign in (("left", 1.0), ("right", -1.0)):
        off = np.array([0.0, sign * s.semi_spacing_m, 0.0])
        out.append(
            SpringElement(
                name=f"{name}_{side}",
                body_a=a,
                body_b=b,
                pos_a=np.asarray(pa_c, float) + off,
                pos_b=np.asarray(pb_c, float) + off,
                k=np.array([s.kx_N_per_m, s.ky_N_per_m, s.kz_N_per_m]),
                c=np.array([s.cx_Ns_per_m, s.cy_Ns_per_m, s.cz_Ns_per_m]),
                preload=np.array([0.0, 0.0, -0.5 * load_N]),
            )
        )
    return out


def pitch_restraint(name: str, a: str, b: str, pos_a, k_Nm_per_rad: float, c_Nms_per_rad: float) -> SpringElement:
    """A pure pitch spring-damper (rotation about y) of body ``b`` against body ``a`` [N m/rad, N m s/rad]."""
    return SpringElement(
        name=name, body_a=a, body_b=b, pos_a=np.asarray(pos_a, float), pos_b=np.zeros(3),
        k=np.zeros(3), c=np.zeros(3),
        k_rot=np.array([0.0, k_Nm_per_rad, 0.0]), c_rot=np.array([0.0, c_Nms_per_rad, 0.0]),
    )


def new_spec(p: VehicleParams, name: str) -> mujoco.MjSpec:
    """An empty spec with the project's options: implicitfast, gravity, MuJoCo contacts off."""
    spec = mujoco.MjSpec()
    spec.modelname = name
    spec.option.timestep = p.simulation.timestep_s
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.gravity = [0.0, 0.0, -GRAVITY_M_S2]
    spec.option.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    return spec


def unused_stage_flags(m: mujoco.MjModel) -> int:
    """MuJoCo disable bits of the pipeline stages a compiled model has nothing for (their
    results are exactly zero, so skipping them changes no number; the simulator sets them):

    * ``mjDSBL_CONSTRAINT``: no equality constraints, joint limits, friction loss, tendons or
      flexes, and MuJoCo's contacts off (the wheel-rail contact is the project's force kernel);
    * ``mjDSBL_SPRING | mjDSBL_DAMPER`` (``mj_passive``): no joint stiffness or damping, no
      tendons or flexes, no gravity compensation, no fluid forces (the suspension springs and
      dampers are the kernel's, the creep dampers actuators);
    * ``mjDSBL_SENSOR``: no MuJoCo sensors.
    """
    D = mujoco.mjtDisableBit
    flags = 0
    no_tendon_flex = m.ntendon == 0 and m.nflex == 0
    if (m.neq == 0 and not m.jnt_limited.any() and not m.dof_frictionloss.any() and no_tendon_flex
            and m.opt.disableflags & D.mjDSBL_CONTACT):
        flags |= D.mjDSBL_CONSTRAINT
    if (no_tendon_flex and not m.jnt_stiffness.any() and not m.dof_damping.any() and not m.body_gravcomp.any()
            and m.opt.density == 0.0 and m.opt.viscosity == 0.0):
        flags |= D.mjDSBL_SPRING | D.mjDSBL_DAMPER
    if m.nsensor == 0:
        flags |= D.mjDSBL_SENSOR
    return int(flags)


def add_wheelset(spec: mujoco.MjSpec, p: VehicleParams, ws_name: str, carrier_name: str, x: float,
                 irw: bool) -> tuple[mujoco.MjsBody, tuple[str, ...], float]:
    """A free, non-rotating carrier at axle height with its rotating bodies.

    IRW: the carrier is the axle bridge; two wheels ``<ws>_wheel_left/right`` on their own
    spin hinges. Solid: the carrier is the axle-box body holding a small share of the mass;
    one rotor ``<ws>_rotor`` (axisymmetric, Ixx = Izz) carries both wheels, the spin
    inertia and the rest of the mass. Returns (carrier, rotor names, wheelset mass [kg]).
    """
    r0 = p.geometry.wheel_radius_m
    carrier = spec.worldbody.add_body(name=carrier_name, pos=[x, 0, r0])
    carrier.add_freejoint(name=f"{carrier_name}_free")
    carrier.add_site(name=f"{carrier_name}_site")
    rotors = []
    if irw:
        set_inertia(carrier, p.irw_bridge)
        visual_box(carrier, f"{carrier_name}_geom", (0.09, 0.62, 0.07), (0.25, 0.3, 0.55, 1))
        for side, sign in (("left", 1.0), ("right", -1.0)):
            wheel = carrier.add_body(name=f"{ws_name}_wheel_{side}", pos=[0, sign * wheel_lateral_m(p), 0])
            wheel.add_joint(name=f"{wheel.name}_spin", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 1, 0])
            wheel.add_site(name=f"{wheel.name}_axle_site")  # the spin creep damper acts here
            set_inertia(wheel, p.irw_wheel)
            _wheel_geom(wheel, f"{wheel.name}_geom", r0)
            rotors.append(wheel.name)
        return carrier, tuple(rotors), p.irw_bridge.mass_kg + 2 * p.irw_wheel.mass_kg
    sw = p.solid_wheelset
    carrier_mass = 0.1 * sw.mass_kg
    carrier.mass = carrier_mass
    carrier.inertia = [0.1 * sw.ixx_kg_m2, 0.1 * sw.iyy_kg_m2 + 1.0, 0.1 * sw.izz_kg_m2]
    carrier.ipos = [0, 0, 0]
    carrier.explicitinertial = True
    rotor = carrier.add_body(name=f"{ws_name}_rotor", pos=[0, 0, 0])
    rotor.add_joint(name=f"{rotor.name}_spin", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 1, 0])
    rotor.add_site(name=f"{rotor.name}_axle_site")  # the spin creep damper acts here
    i_trans = 0.9 * 0.5 * (sw.ixx_kg_m2 + sw.izz_kg_m2)
    rotor.mass = sw.mass_kg - carrier_mass
    rotor.inertia = [i_trans, sw.iyy_kg_m2, i_trans]
    rotor.ipos = [0, 0, 0]
    rotor.explicitinertial = True
    for side, sign in (("left", 1.0), ("right", -1.0)):
        _wheel_geom(rotor, f"{rotor.name}_{side}_geom", r0, pos=(0, sign * wheel_lateral_m(p), 0))
    return carrier, (rotor.name,), sw.mass_kg


def add_creep_dampers(spec: mujoco.MjSpec, ws_name: str, carrier_name: str,
                      rotors) -> tuple[str, str, str, tuple[str, ...]]:
    """The numerical creep-damper actuators of one wheelset (see irw_gym.physics.contact).

    Returns their names: (lateral, longitudinal, yaw, spin of each rotor).
    """
    lat = spec.add_actuator(name=f"{ws_name}_creep_lat", trntype=mujoco.mjtTrn.mjTRN_SITE, target=f"{carrier_name}_site")
    lat.gear = [0, 1, 0, 0, 0, 0]
    _damper(lat)
    # the carrier's longitudinal translation: the longitudinal creep forces of both wheels act on
    # it as on the rotors' spin (irw_gym.physics.contact, "Stiff creep damping")
    lon = spec.add_actuator(name=f"{ws_name}_creep_lon", trntype=mujoco.mjtTrn.mjTRN_SITE, target=f"{carrier_name}_site")
    lon.gear = [1, 0, 0, 0, 0, 0]
    _damper(lon)
    # the carrier's yaw, IRW included: there the two wheels' longitudinal creep forces, opposed,
    # yaw the light axle bridge; left explicit, bridge yaw and wheel spins chatter at walking pace
    yaw = spec.add_actuator(name=f"{ws_name}_creep_yaw", trntype=mujoco.mjtTrn.mjTRN_SITE, target=f"{carrier_name}_site")
    yaw.gear = [0, 0, 0, 0, 0, 1]
    _damper(yaw)
    spins = []
    for rotor in rotors:
        # on the rotor's ABSOLUTE rotation about its axle (a site transmission, reaction into the
        # rails like the creep force it linearises), not on its spin hinge relative to the
        # carrier: the creep velocity depends on the absolute rotation, carrier pitch included,
        # and a damper on the hinge left the light IRW axle bridge's pitch explicit (a period-2
        # creepage chatter at 0.5 ms, docs/timestep_study.md)
        spin = spec.add_actuator(name=f"{rotor}_creep_spin", trntype=mujoco.mjtTrn.mjTRN_SITE,
                                 target=f"{rotor}_axle_site")
        spin.gear = [0, 0, 0, 0, 1, 0]
        _damper(spin)
        spins.append(spin.name)
    return lat.name, lon.name, yaw.name, tuple(spins)


def _damper(act: mujoco.MjsActuator) -> None:
    """force = (gainprm[2] * velocity) * ctrl + biasprm[0], parameters written every step."""
    act.gaintype = mujoco.mjtGain.mjGAIN_AFFINE
    act.gainprm[:3] = [0.0, 0.0, 0.0]
    act.biastype = mujoco.mjtBias.mjBIAS_AFFINE
    act.biasprm[:3] = [0.0, 0.0, 0.0]
    act.ctrllimited = False
    act.forcelimited = False


def configure_actuator_spec(act: mujoco.MjsActuator, action_mode: str) -> None:
    """How ``ctrl`` of a coupling actuator is read: torque [N m] or stiffness [N m/rad]."""
    if action_mode == "torque":
        act.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        act.gainprm[:3] = [1.0, 0.0, 0.0]
    elif action_mode == "stiffness":
        act.gaintype = mujoco.mjtGain.mjGAIN_AFFINE
        act.gainprm[:3] = [0.0, -1.0, 0.0]
    else:
        raise ValueError(f"action_mode must be 'torque' or 'stiffness', got {action_mode!r}")
    act.biastype = mujoco.mjtBias.mjBIAS_NONE


def add_coupling_actuators(spec: mujoco.MjSpec, p: VehicleParams, name: str, front_frame: str, rear_frame: str,
                           action_mode: str) -> tuple[str, str]:
    """The passive spring and the commanded actuator of one coupling, between the two frames'
    sites (exact equal-and-opposite yaw moments). Returns (spring name, actuator name)."""
    spring = spec.add_actuator(name=f"{name}_spring", trntype=mujoco.mjtTrn.mjTRN_SITE,
                               target=f"{front_frame}_site", refsite=f"{rear_frame}_site")
    spring.gear = [0, 0, 0, 0, 0, 1]
    spring.gaintype = mujoco.mjtGain.mjGAIN_FIXED
    spring.gainprm[0] = 0.0
    spring.biastype = mujoco.mjtBias.mjBIAS_AFFINE
    spring.biasprm[:3] = [0.0, 0.0, 0.0]  # set by the simulator: [0, -k_psi, 0]
    act = spec.add_actuator(name=f"{name}_actuator", trntype=mujoco.mjtTrn.mjTRN_SITE,
                            target=f"{front_frame}_site", refsite=f"{rear_frame}_site")
    act.gear = [0, 0, 0, 0, 0, 1]
    act.dyntype = mujoco.mjtDyn.mjDYN_FILTEREXACT if p.coupling.lag_s > 0 else mujoco.mjtDyn.mjDYN_NONE
    act.dynprm[0] = max(p.coupling.lag_s, 1e-6)
    act.forcelimited = True
    act.forcerange = [-p.coupling.torque_limit_Nm, p.coupling.torque_limit_Nm]
    act.ctrllimited = False
    configure_actuator_spec(act, action_mode)
    return spring.name, act.name


@dataclass(frozen=True)
class BogieStation:
    """A bogie to build: label, longitudinal centre ``x_m`` [m], the car body above it and
    that car's centre ``car_x_m`` [m], and whether it is a single-axle IRW bogie."""

    label: str
    x_m: float
    car: str
    car_x_m: float
    irw: bool


def add_bogie(spec: mujoco.MjSpec, p: VehicleParams, st: BogieStation, springs: list[SpringElement],
              bodies_x: dict[str, float], bodies_z: dict[str, float]) -> tuple[str, list[WheelsetLayout]]:
    """A bogie frame under a car with its secondary stage and its wheelset(s).

    IRW: a single-axle frame with one IRW wheelset (``bogie<label>``) below its centre and a
    pitch link to the car body; conventional: a two-axle frame with solid wheelsets
    ``bogie<label>_ws1`` / ``_ws2`` at +- the semi-wheelbase. Appends the spring elements
    and the bodies' nominal positions; returns (frame name, wheelsets front to back).
    """
    g = p.geometry
    r0 = g.wheel_radius_m
    W = GRAVITY_M_S2
    z_car = g.car_cg_height_m
    irw = st.irw
    fp = p.irw_frame if irw else p.conventional_frame
    z_frame = g.irw_frame_cg_height_m if irw else g.conventional_frame_cg_height_m
    frame = spec.worldbody.add_body(name=f"bogie{st.label}_frame", pos=[st.x_m, 0, z_frame])
    frame.add_freejoint(name=f"bogie{st.label}_frame_free")
    set_inertia(frame, fp)
    visual_box(frame, f"bogie{st.label}_frame_geom", (0.5 if irw else 1.3, 0.95, 0.12), (0.2, 0.2, 0.22, 1))
    frame.add_site(name=f"bogie{st.label}_frame_site")
    bodies_x[frame.name] = st.x_m
    bodies_z[frame.name] = z_frame
    car_load_per_support = 0.5 * p.car.mass_kg * W
    sec = p.secondary_irw if irw else p.secondary_conventional
    springs.extend(
        suspension_pair(
            f"bogie{st.label}_secondary", st.car, frame.name,
            (st.x_m - st.car_x_m, 0.0, sec.height_m - z_car), (0.0, 0.0, sec.height_m - z_frame),
            sec, car_load_per_support,
        )
    )
    frame_load = car_load_per_support + fp.mass_kg * W
    if irw:
        # A single-axle frame has no pitch stiffness from its springs (all at x = 0): its
        # pitch is held to the car body by the longitudinal links of the running gear.
        springs.append(pitch_restraint(
            f"bogie{st.label}_pitch_link", st.car, frame.name, (st.x_m - st.car_x_m, 0.0, z_frame - z_car),
            p.simulation.frame_pitch_stiffness_Nm_per_rad, p.simulation.frame_pitch_damping_Nms_per_rad))
        axles = ((f"bogie{st.label}", st.x_m),)
    else:
        a_conv = g.conventional_semi_wheelbase_m
        axles = tuple((f"bogie{st.label}_ws{k}", st.x_m + dx) for k, dx in ((1, a_conv), (2, -a_conv)))
    n_ws_in_frame = len(axles)
    prim = p.primary_irw if irw else p.primary_solid
    wheelsets = []
    for ws_name, x_ws in axles:
        carrier, rotors, ws_mass = add_wheelset(
            spec, p, ws_name, f"{ws_name}_bridge" if irw else f"{ws_name}_carrier", x_ws, irw)
        bodies_x[carrier.name] = x_ws
        bodies_z[carrier.name] = r0
        springs.extend(
            suspension_pair(
                f"{ws_name}_primary", frame.name, carrier.name,
                (x_ws - st.x_m, 0.0, prim.height_m - z_frame), (0.0, 0.0, prim.height_m - r0),
                prim, frame_load / n_ws_in_frame,
            )
        )
        # Pitch restraint of the non-rotating carrier (traction rods); no yaw/roll terms: the
        # spring pair gives those.
        springs.append(pitch_restraint(
            f"{ws_name}_pitch_restraint", frame.name, carrier.name, (x_ws - st.x_m, 0.0, r0 - z_frame),
            p.simulation.bridge_pitch_stiffness_Nm_per_rad, p.simulation.bridge_pitch_damping_Nms_per_rad))
        wheel_load = 0.5 * (frame_load / n_ws_in_frame + ws_mass * W)
        wheelsets.append(WheelsetLayout(
            name=ws_name, irw=irw, bogie=st.label, frame=frame.name, car=st.car, carrier=carrier.name,
            rotors=tuple(rotors), creep_lat="", creep_lon="", creep_yaw="", creep_spin=(), x_nominal_m=x_ws,
            static_wheel_load_N=wheel_load,
        ))
    return frame.name, wheelsets


def with_creep_dampers(spec: mujoco.MjSpec, wheelsets) -> list[WheelsetLayout]:
    """Add the creep dampers of every wheelset (after all other actuators) and record their names."""
    out = []
    for ws in wheelsets:
        lat, lon, yaw, spin = add_creep_dampers(spec, ws.name, ws.carrier, ws.rotors)
        out.append(replace(ws, creep_lat=lat, creep_lon=lon, creep_yaw=yaw, creep_spin=spin))
    return out


# ------------------------------------------------------------------------ free wheelset -----
def build_wheelset(
    params: VehicleParams | None = None, irw: bool = False, extra_load_N: float = 0.0
) -> tuple[mujoco.MjModel, TrainLayout]:
    """A single free wheelset (solid or IRW) on its own, for validation.

    ``extra_load_N`` is a constant vertical load on the carrier (standing in for the weight of
    the vehicle above), applied by the simulator; it raises the wheel loads without adding mass.
    No suspension: the wheelset is held only by the rails.
    """
    p = params or VehicleParams()
    r0 = p.geometry.wheel_radius_m
    spec = new_spec(p, "irw_wheelset" if irw else "solid_wheelset")
    name = "ws"
    carrier, rotors, mass = add_wheelset(spec, p, name, f"{name}_carrier", 0.0, irw)
    lat, lon, yaw, spin = add_creep_dampers(spec, name, carrier.name, rotors)
    model = spec.compile()
    # Free wheelset: nothing holds the non-rotating carrier's pitch, so restrain it to the
    # world (rotation about y only; valid on tangent track, the validation case).
    springs = (pitch_restraint(f"{name}_pitch_restraint", "world", carrier.name, np.zeros(3),
                               p.simulation.bridge_pitch_stiffness_Nm_per_rad,
                               p.simulation.bridge_pitch_damping_Nms_per_rad),)
    info = WheelsetLayout(
        name=name, irw=irw, bogie="", frame="", car="", carrier=carrier.name, rotors=rotors, creep_lat=lat,
        creep_lon=lon, creep_yaw=yaw, creep_spin=spin, x_nominal_m=0.0, static_wheel_load_N=0.5 * (mass * GRAVITY_M_S2 + extra_load_N),
    )
    layout = TrainLayout(
        name=spec.modelname, wheelsets=(info,), springs=springs, couplings=(), cars=(), articulations=(), frames=(),
        bodies_x_m={carrier.name: 0.0}, bodies_z_m={carrier.name: r0}, length_m=0.0,
    )
    return model, layout
