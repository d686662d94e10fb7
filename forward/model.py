"""The 11-body three-piece-bogie wagon as an Exudyn model.

Moving-irregularity formulation: the bodies do not travel in x; wheel j, at axle position x_j,
sees the rail heights at s(t) + x_j, s(t) the distance run (V t at constant speed, the run's
speed profile when it brakes), set at every step by the pre-step callback of
``forward.simulation``. A braking run also sets the speed in the creepages at every step; the
braking's longitudinal inertia (car-body pitch, load transfer between the bogies) is not
modelled: see the README's run-file section.
Every body starts at its Appendix-1 position (``wagon-data.md``), which is the static position
up to the small corrections that ``SolveStatic`` finds: each connection element carries its
static preload in its own force law (``forward.laws``), so there is no initial displacement.

Bodies use Tait-Bryan (Rxyz) nodes; connection elements are ``RigidBodySpringDamper`` items
with symbolic force-torque user functions (compiled expression trees, no Python in the
solver loop) and, for the friction wedges, bristle-model ``CoordinateSpringDamperExt`` items
(with ``ModelDetail.wedge_law = "elastoplastic"``: a term of the nests' own elements instead).
"""
from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from scenarios import suspension
from scenarios.wagon import WagonParameters

from . import laws
from .detail import ModelDetail

log = logging.getLogger(__name__)

SIDES = (("l", +1), ("r", -1))          # channel suffix, sign of y


def _exudyn():
    import exudyn as exu
    from exudyn.advancedUtilities import CreateSymbolicUserFunction
    from exudyn import itemInterface as ii
    from exudyn.rigidBodyUtilities import RigidBodyInertia

    return exu, ii, CreateSymbolicUserFunction, RigidBodyInertia


@dataclass(frozen=True)
class Connector:
    """Where a ``RigidBodySpringDamper`` acts and the law it evaluates: enough to evaluate the
    element again with numpy from the bodies' stored states (``forward.simulation``).

    ``body0``/``body1``: the body names of ``WagonModel.bodies`` or ``track_bodies`` ("ground"
    for the ground); ``local0``/``local1``: the marker points in body coordinates [m];
    ``law(u, rot, v, w, *inputs, M=...)`` returns the 6 generalised forces; ``inputs``: the
    named symbolic variables the law reads (rail inputs set by the pre-step callback)."""

    body0: str
    local0: tuple
    body1: str
    local1: tuple
    law: Callable[..., Any]
    inputs: tuple = ()


@dataclass
class WagonModel:
    """An assembled Exudyn system with the indices of its bodies, elements and sensors."""

    wagon: WagonParameters
    detail: ModelDetail
    speed: float
    SC: object = None
    mbs: object = None
    bodies: dict = field(default_factory=dict)          # name -> ObjectIndex
    nodes: dict = field(default_factory=dict)           # name -> NodeIndex
    elements: dict = field(default_factory=dict)        # name -> ObjectIndex
    connectors: dict = field(default_factory=dict)      # RBSD name -> Connector
    wedge_data_nodes: dict = field(default_factory=dict)
    wedge_coordinate_markers: dict = field(default_factory=dict)
    wedge_anchor_vars: dict = field(default_factory=dict)   # nest -> esym.Real (elastoplastic)
    wedge_on_var: object = None                             # esym.Real, 0 in the static solve
    rail_height_vars: dict = field(default_factory=dict)  # wheel -> esym.Real
    rail_lateral_vars: dict = field(default_factory=dict)  # axle index -> (y, dy/dt) esym.Real
    speed_var: object = None                            # esym.Real of a braking run's speed
    sensors: dict = field(default_factory=dict)         # name -> SensorIndex
    track_bodies: dict = field(default_factory=dict)    # "rail_w1l" ... -> ObjectIndex
    pre_step: object = None                             # the run's per-step inputs (simulation)
    _keep: list = field(default_factory=list)           # symbolic functions must stay alive

    # ------------------------------------------------------------------------------------------
    @property
    def wheels(self) -> list[tuple[str, int, int]]:
        """(position name like 'w1l', axle index 0..3, side sign)."""
        return [(f"w{j + 1}{s}", j, sg) for j in range(4) for s, sg in SIDES]

    @property
    def nests(self) -> list[tuple[str, int, int]]:
        """(position name like 'b1l', bogie index 0..1, side sign)."""
        return [(f"b{i + 1}{s}", i, sg) for i in range(2) for s, sg in SIDES]

    def close(self) -> None:
        """Free the Exudyn system: its items, sensor storage and user functions.

        Python's garbage collector cannot free a model by itself: the symbolic user functions
        hold the ``MainSystem``, and the ``MainSystem`` (in C++) holds the user functions and
        the pre-step callback, a reference cycle the collector does not see. Without this a
        process that simulates run after run keeps every model it built, sensor data included
        (``benchmarks/worker_memory.py --keep-models`` shows the growth). Idempotent; the model
        is unusable afterwards."""
        if self.SC is not None:
            self.SC.Reset()
        self._keep.clear()
        self.pre_step = None
        self.rail_height_vars.clear()
        self.rail_lateral_vars.clear()
        self.wedge_anchor_vars.clear()
        self.speed_var = self.wedge_on_var = None
        self.SC = self.mbs = None


def build_model(wagon: WagonParameters, speed: float, detail: ModelDetail | None = None,
                *, element_sensors: bool = True, varying_speed: bool = False) -> WagonModel:
    """Create and assemble the Exudyn model (excitation at zero, wedges inactive).

    speed [m/s] enters the creepages; ``varying_speed``: as a variable (``speed_var``, an input
    of the wheel-rail laws set at every step by the run's speed profile), else as a constant.
    With ``element_sensors``, Exudyn sensors (storing at the solver's
    ``solution.sensors.writePeriod``) of single elements (wedge force and velocity, nest,
    primary and wheel-rail forces) and of the accelerometer points, for checks; each costs an
    evaluation per sample, so a plain simulation leaves them out: its channels come from the
    system's states, recorded by ``forward.simulation`` at every sample."""
    exu, ii, CreateSymbolicUserFunction, RigidBodyInertia = _exudyn()
    es = exu.symbolic
    detail = detail or ModelDetail()
    m = WagonModel(wagon=wagon, detail=detail, speed=speed)
    m.SC = exu.SystemContainer()
    mbs = m.mbs = m.SC.AddSystem()
    g = [0.0, 0.0, -wagon.gravity]
    M = laws.symbolic()

    ground = mbs.CreateGround()
    m.bodies["ground"] = ground

    def body(name, b, pos):
        inertia = RigidBodyInertia(mass=b.mass, inertiaTensor=np.eye(3))
        # Appendix 1's bolster (241.05, 24.3, 139 kg m²) breaks the triangle inequality
        # Iyy + Izz >= Ixx; it is used as published (the pitch inertia barely matters), without
        # Exudyn's console warning.
        inertia.inertiaTensor = np.diag([b.ixx, b.iyy, b.izz])
        if b.iyy + b.izz < b.ixx or b.ixx + b.izz < b.iyy or b.ixx + b.iyy < b.izz:
            log.debug("%s: inertia tensor %s breaks the triangle inequality", name,
                      (b.ixx, b.iyy, b.izz))
        o = mbs.CreateRigidBody(inertia=inertia, referencePosition=list(pos), gravity=g,
                                nodeType=exu.NodeType.RotationRxyz)
        m.bodies[name] = o
        m.nodes[name] = mbs.GetObject(o)["nodeNumber"]
        return o

    cb = wagon.carbody
    body("carbody", cb, (wagon.carbody_x, 0.0, cb.z))
    ysf = wagon.sideframe_y
    for i, xb in enumerate(wagon.bogie_x):
        body(f"bolster{i + 1}", wagon.bolster, (xb, 0.0, wagon.bolster.z))
        for s, sg in SIDES:
            body(f"sideframe{i + 1}{s}", wagon.sideframe, (xb, sg * ysf, wagon.sideframe.z))
    for j, xa in enumerate(wagon.axle_x):
        body(f"wheelset{j + 1}", wagon.wheelset, (xa, 0.0, wagon.wheel_radius))
        # The wheelset rolls at exactly V/r0 (as in eq. (6)): its spin perturbation is fixed.
        # Left free, it drifts without bound whenever the loads differ from side to side on a
        # displaced wheelset (the creep-free rolling radius is then not r0), which would run
        # the Tait-Bryan pitch angle into its singularity on long runs.
        m.elements[f"rolling_wheelset{j + 1}"] = mbs.CreateCoordinateConstraint(
            itemNumbers=[None, m.bodies[f"wheelset{j + 1}"]], coordinates=[None, 4])

    def rigid_marker(name, global_point):
        """A rigid marker on body ``name`` at a point given in global reference coordinates."""
        if name == "ground":
            local = list(global_point)
        else:
            local = list(np.asarray(global_point, float) - _ref_pos(mbs, m, name))
        return mbs.AddMarker(ii.MarkerBodyRigid(bodyNumber=m.bodies[name], localPosition=local))

    def local_point(name, global_point):
        if name == "ground":
            return tuple(float(x) for x in global_point)
        return tuple(float(x) for x in np.asarray(global_point, float) - _ref_pos(mbs, m, name))

    def rbsd(name, body0, body1, point0, point1, law, inputs=()):
        """RigidBodySpringDamper whose 6 forces come from ``law(u, rot, v, w, *inputs, M=M)``
        (``inputs``: symbolic variables; ``body0`` may be a rail of the flexible track)."""
        con = Connector(body0, local_point(body0, point0), body1, local_point(body1, point1),
                        law, tuple(inputs))
        mk0, mk1 = (mbs.AddMarker(ii.MarkerBodyRigid(bodyNumber=_body(m, b), localPosition=list(p)))
                    for b, p in ((con.body0, con.local0), (con.body1, con.local1)))
        o = mbs.AddObject(ii.ObjectConnectorRigidBodySpringDamper(
            name=name, markerNumbers=[mk0, mk1], stiffness=np.zeros((6, 6)),
            damping=np.zeros((6, 6))))

        def UF(mbs_, t, itemNumber, displacement, rotation, velocity, angularVelocity,
               stiffness, damping, rotJ0, rotJ1, offset):
            r = law(displacement, rotation, velocity, angularVelocity, *inputs, M=M)
            if isinstance(r, es.Vector):      # a vector expression (laws.MathNamespace.axpy)
                return r
            return [x if not isinstance(x, (int, float)) else es.Real(float(x)) for x in r]

        sf = CreateSymbolicUserFunction(mbs, UF, "springForceTorqueUserFunction", o)
        mbs.SetObjectParameter(o, "springForceTorqueUserFunction", sf)
        m._keep.append(sf)
        m.elements[name] = o
        m.connectors[name] = con
        return o

    # --- the train holds the car body longitudinally (draft gear) -----------------------------
    p = (wagon.carbody_x, 0.0, cb.z)
    mk0, mk1 = rigid_marker("ground", p), rigid_marker("carbody", p)
    m.elements["coupler"] = mbs.AddObject(ii.ObjectConnectorCartesianSpringDamper(
        name="coupler", markerNumbers=[mk0, mk1], stiffness=[detail.coupler_stiffness, 0, 0],
        damping=[detail.coupler_damping, 0, 0]))

    # --- car body / bolster: centre bowls and side bearers ------------------------------------
    zb = detail.centre_bowl_height
    bowl_compression = (cb.mass * wagon.gravity / 2.0) / wagon.centre_bowl_stiffness
    for i, xb in enumerate(wagon.bogie_x):
        p = (xb, 0.0, zb)
        bowl = laws.centre_bowl_clamped if detail.secondary == "kelvin_voigt" else \
            laws.centre_bowl
        # centre bowl and side bearers act between the same two bodies at the same point: one
        # element with the sum of the two laws (each element costs a fixed ~0.6 us per force
        # evaluation besides its law)
        rbsd(f"centre_bowl_side_bearers_b{i + 1}", f"bolster{i + 1}", "carbody", p, p,
             lambda u, r, v, w, M: M.axpy(
                 1.0, bowl(u, r, v, w, static_compression=bowl_compression, wagon=wagon,
                           detail=detail, M=M),
                 laws.side_bearers(u, r, v, w, wagon=wagon, detail=detail, M=M)))

    # --- spring nests and friction wedges -------------------------------------------------------
    nest_compression = wagon.static_nest_load / wagon.nest_vertical_stiffness
    n_ground = mbs.AddNode(ii.NodePointGround(referenceCoordinates=[0.0, 0.0, 0.0]))
    mk_ground_coord = mbs.AddMarker(ii.MarkerNodeCoordinate(nodeNumber=n_ground, coordinate=0))
    kv = detail.secondary == "kelvin_voigt"
    k_kv, c_kv = suspension.nest_stiffness(wagon), suspension.equivalent_wedge_damping(wagon)
    for pos, i, sg in m.nests:
        xb = wagon.bogie_x[i]
        p = (xb, sg * ysf, wagon.sideframe.z)
        sf_name, bo_name = f"sideframe{i + 1}{pos[-1]}", f"bolster{i + 1}"
        if kv:
            rbsd(f"spring_nest_{pos}", sf_name, bo_name, p, p,
                 lambda u, r, v, w, M: laws.kelvin_voigt_nest(
                     u, r, v, w, static_load=wagon.static_nest_load, stiffness=k_kv,
                     damping=c_kv, wagon=wagon, detail=detail, M=M))
            continue            # the paper-assumption truth: no friction wedges
        if detail.wedge_law == "elastoplastic":
            _add_elastoplastic_nest(m, pos, sf_name, bo_name, p, rbsd, nest_compression)
            continue
        rbsd(f"spring_nest_{pos}", sf_name, bo_name, p, p,
             lambda u, r, v, w, M: laws.spring_nest(
                 u, r, v, w, static_compression=nest_compression, wagon=wagon, detail=detail,
                 M=M))
        mk_rel = mbs.AddMarker(ii.MarkerBodiesRelativeTranslationCoordinate(
            bodyNumbers=[m.bodies[sf_name], m.bodies[bo_name]],
            localPosition0=list(np.asarray(p) - _ref_pos(mbs, m, sf_name)),
            localPosition1=list(np.asarray(p) - _ref_pos(mbs, m, bo_name)),
            axis0=[0.0, 0.0, 1.0]))
        n_data = mbs.AddNode(ii.NodeGenericData(initialCoordinates=[0.0, 0.0, 0.0],
                                                numberOfDataCoordinates=3))
        o = mbs.AddObject(ii.ObjectConnectorCoordinateSpringDamperExt(
            name=f"friction_wedges_{pos}", markerNumbers=[mk_ground_coord, mk_rel],
            nodeNumber=n_data, stiffness=0.0, damping=0.0,
            dynamicFrictionForce=wedge_friction_levels(wagon, detail)[0],
            staticFrictionOffsetForce=0.0,
            stickingStiffness=detail.wedge_sticking_stiffness,
            stickingDamping=detail.wedge_sticking_damping(wagon),
            frictionProportionalZone=detail.wedge_regularisation_velocity,
            activeConnector=False))
        m.elements[f"friction_wedges_{pos}"] = o
        m.wedge_data_nodes[pos] = n_data
        m.wedge_coordinate_markers[pos] = mk_rel

    # --- primary suspension ------------------------------------------------------------------
    primary_load = wagon.static_primary_load
    for pos, j, sg in m.wheels:
        xa = wagon.axle_x[j]
        bogie = 0 if j < 2 else 1
        p = (xa, sg * ysf, wagon.wheel_radius)
        rbsd(f"primary_{pos}", f"sideframe{bogie + 1}{pos[-1]}", f"wheelset{j + 1}", p, p,
             lambda u, r, v, w, M: laws.primary(u, r, v, w, static_load=primary_load,
                                                wagon=wagon, detail=detail, M=M))

    # --- wheel-rail contacts -----------------------------------------------------------------
    q_ref = wagon.with_load("loaded").static_wheel_load
    B = wagon.contact_half_distance
    speed_input = ()
    if varying_speed:
        m.speed_var = es.Real(f"speed_{id(m)}", speed)
        speed_input = (m.speed_var,)
    for j in range(4):
        m.rail_lateral_vars[j] = (es.Real(f"align_{j}_{id(m)}", 0.0),
                                  es.Real(f"align_rate_{j}_{id(m)}", 0.0))
    for pos, j, sg in m.wheels:
        xa = wagon.axle_x[j]
        zr = es.Real(f"rail_{pos}_{id(m)}", 0.0)
        m.rail_height_vars[pos] = zr
        yr, vyr = m.rail_lateral_vars[j]
        rail = "ground"
        if detail.track == "flexible":
            rail = _add_track_column(m, pos, (xa, sg * B, 0.0))
        rbsd(f"wheel_rail_{pos}", rail, f"wheelset{j + 1}", (xa, sg * B, 0.0),
             (xa, sg * B, 0.0),
             (lambda sg_: lambda u, r, v, w, zr_, yr_, vyr_, *speed_, M: laws.wheel_rail(
                 u, r, v, zr_, sg_, speed=speed_[0] if speed_ else speed, wagon=wagon,
                 detail=detail, q_ref=q_ref, rail_lateral=yr_, rail_lateral_velocity=vyr_,
                 M=M))(sg),
             inputs=(zr, yr, vyr) + speed_input)

    _add_sensors(m, element_sensors)
    mbs.Assemble()
    return m


def _add_elastoplastic_nest(m: WagonModel, pos: str, sf_name: str, bo_name: str, p, rbsd,
                            static_compression: float) -> None:
    """Spring nest ``pos`` with its friction wedges in the one element
    (``laws.spring_nest_with_wedges``): the wedges' anchor and the static-solve switch are
    named symbolic variables, set by ``forward.simulation`` (static state, then every step)."""
    es = _exudyn()[0].symbolic
    wagon, detail = m.wagon, m.detail
    if m.wedge_on_var is None:
        m.wedge_on_var = es.Real(f"wedges_on_{id(m)}", 0.0)
    anchor = m.wedge_anchor_vars[pos] = es.Real(f"wedge_anchor_{pos}_{id(m)}", 0.0)
    constant = None if wagon.wedge_type == "variable" else wedge_friction_levels(wagon, detail)
    rbsd(f"spring_nest_{pos}", sf_name, bo_name, p, p,
         lambda u, r, v, w, z, on, M: laws.spring_nest_with_wedges(
             u, r, v, w, z, on, static_compression=static_compression,
             constant_levels=constant, wagon=wagon, detail=detail, M=M),
         inputs=(anchor, m.wedge_on_var))


TRACK_LAYERS = ("rail", "sleeper", "ballast")


def track_column(detail: ModelDetail) -> dict[str, tuple[float, float, float]]:
    """The lumped vertical track under one wheel: for each layer (rail, sleeper, ballast) its
    mass [kg] and the stiffness [N/m] and damping [N s/m] of the element below it (rail pad,
    ballast, subgrade). The rail seats' values are multiplied by the number of seats that carry
    the wheel (``ModelDetail.track_support_count``), the rail's mass is that of the rail over
    as many sleeper spacings."""
    n = detail.track_support_count()
    return {
        "rail": (detail.track_rail_mass_per_m * n * detail.track_sleeper_spacing,
                 n * detail.track_pad_stiffness, n * detail.track_pad_damping),
        "sleeper": (n * detail.track_sleeper_mass, n * detail.track_ballast_stiffness,
                    n * detail.track_ballast_damping),
        "ballast": (n * detail.track_ballast_mass, n * detail.track_subgrade_stiffness,
                    n * detail.track_subgrade_damping),
    }


def _add_track_column(m: WagonModel, pos: str, point) -> int:
    """Rail, sleeper and ballast masses under wheel ``pos`` (vertical motion only, no gravity:
    the track's own weight is carried before the wagon arrives), chained by spring-dampers to
    the ground. The rail is a rigid body held in every direction but z (the contact needs a
    rigid marker that moves with it), sleeper and ballast are single coordinates. Returns the
    rail's name in ``m.track_bodies`` (the wheel-rail contact acts on its centre)."""
    exu, ii, _, RigidBodyInertia = _exudyn()
    mbs = m.mbs
    col = track_column(m.detail)
    mass = col["rail"][0]
    inertia = RigidBodyInertia(mass=mass, inertiaTensor=np.eye(3) * mass * 0.01)
    rail = mbs.CreateRigidBody(inertia=inertia, referencePosition=list(point),
                               gravity=[0.0, 0.0, 0.0], nodeType=exu.NodeType.RotationRxyz)
    m.track_bodies[f"rail_{pos}"] = rail
    rail_node = mbs.GetObject(rail)["nodeNumber"]
    for c in (0, 1, 3, 4, 5):
        mbs.CreateCoordinateConstraint(itemNumbers=[None, rail], coordinates=[None, c])
    markers = [(mbs.AddMarker(ii.MarkerNodeCoordinate(nodeNumber=rail_node, coordinate=2)),)
               + col["rail"][1:] + ("rail",)]
    for layer in ("sleeper", "ballast"):
        mass, k, c = col[layer]
        node = mbs.AddNode(ii.NodeGenericODE2(referenceCoordinates=[0.0],
                                              initialCoordinates=[0.0],
                                              initialCoordinates_t=[0.0],
                                              numberOfODE2Coordinates=1))
        m.track_bodies[f"{layer}_{pos}"] = mbs.AddObject(ii.ObjectMass1D(
            mass=mass, nodeNumber=node, referencePosition=list(point)))
        markers.append((mbs.AddMarker(ii.MarkerNodeCoordinate(nodeNumber=node, coordinate=0)),
                        k, c, layer))
    ground = mbs.AddNode(ii.NodePointGround(referenceCoordinates=[0.0, 0.0, 0.0]))
    markers.append((mbs.AddMarker(ii.MarkerNodeCoordinate(nodeNumber=ground, coordinate=0)),
                    0.0, 0.0, "ground"))
    for (mk, k, c, layer), (mk_below, _, _, _) in zip(markers[:-1], markers[1:]):
        m.elements[f"track_{layer}_{pos}"] = mbs.AddObject(
            ii.ObjectConnectorCoordinateSpringDamper(markerNumbers=[mk_below, mk],
                                                     stiffness=k, damping=c))
    m.nodes[f"rail_{pos}"] = rail_node
    return f"rail_{pos}"


def wedge_friction_levels(wagon: WagonParameters, detail: ModelDetail) -> tuple[float, float]:
    """Friction force of the wedges of one nest in compression and in extension [N], at the
    static position.

    ``variable`` (load-proportional): mu_w x nest spring force, the same both ways (the actual
    value follows the nest force during the run). ``constant`` (control springs): wedge on a
    control spring of static compression equal to the loaded nest deflection; column friction
    mu_c, wedge angle alpha: column normal force F_c / (tan(alpha) -/+ mu_c), so friction
    mu_c F_c / (tan(alpha) - mu_c) when the bolster moves down, mu_c F_c / (tan(alpha) + mu_c)
    when it moves up; independent of the car-body load.
    """
    if wagon.wedge_type == "variable":
        f = wagon.wedge_friction_ratio * wagon.static_nest_load
        return f, f
    loaded = wagon.with_load("loaded")
    fc = wagon.wedge_control_stiffness * loaded.static_nest_load / loaded.nest_vertical_stiffness
    ta, mu = math.tan(wagon.wedge_angle), wagon.wedge_column_friction
    n = detail.wedges_per_side
    return n * mu * fc / (ta - mu), n * mu * fc / (ta + mu)


def _body(m: WagonModel, name: str):
    """The ObjectIndex of a body of the wagon, of the ground or of a track rail."""
    return m.bodies[name] if name in m.bodies else m.track_bodies[name]


def _ref_pos(mbs, m: WagonModel, name: str) -> np.ndarray:
    node = m.nodes[name]
    return np.asarray(mbs.GetNode(node)["referenceCoordinates"][:3], float)


def accelerometers(m: WagonModel) -> dict[str, tuple[str, tuple]]:
    """The accelerometer points of the output channels: name -> (body, point in body
    coordinates [m]). Car body vertical above each nest at centre-bowl height, sideframe at the
    nest seat, car body lateral over each bogie centre, axle box on the wheelset."""
    wagon, zb = m.wagon, m.detail.centre_bowl_height
    points = {}

    def at(name, body, global_point):
        points[name] = (body, tuple(float(x) for x in np.asarray(global_point, float)
                                    - _ref_pos(m.mbs, m, body)))

    for pos, i, sg in m.nests:
        xb = wagon.bogie_x[i]
        at(f"acc_carbody_{pos}", "carbody", (xb, sg * wagon.sideframe_y, zb))
        at(f"acc_sideframe_{pos}", f"sideframe{i + 1}{pos[-1]}",
           (xb, sg * wagon.sideframe_y, wagon.sideframe.z))
    for i, xb in enumerate(wagon.bogie_x):
        at(f"acc_carbody_b{i + 1}", "carbody", (xb, 0.0, zb))
    for pos, j, sg in m.wheels:
        at(f"acc_axlebox_{pos}", f"wheelset{j + 1}",
           (wagon.axle_x[j], sg * wagon.sideframe_y, wagon.wheel_radius))
    return points


def _add_sensors(m: WagonModel, element_sensors: bool = True) -> None:
    """With ``element_sensors``, Exudyn sensors of single elements (wedge force and velocity,
    nest, primary and wheel-rail forces) and of the accelerometer points, for checks: each
    costs its evaluation at every sample. The output channels need none of them: they come
    from the system's states, which ``forward.simulation`` records at every sample."""
    if not element_sensors:
        return
    exu, ii, _, _ = _exudyn()
    mbs = m.mbs
    OV = exu.OutputVariableType

    def obj(name, o, ov):
        m.sensors[name] = mbs.AddSensor(ii.SensorObject(
            objectNumber=o, storeInternal=True, writeToFile=False, outputVariableType=ov))

    for name, (body, local) in accelerometers(m).items():
        m.sensors[name] = mbs.AddSensor(ii.SensorBody(
            bodyNumber=m.bodies[body], localPosition=list(local), storeInternal=True,
            writeToFile=False, outputVariableType=OV.Acceleration))
    for pos, i, sg in m.nests:
        obj(f"nest_{pos}", m.elements[f"spring_nest_{pos}"], OV.ForceLocal)
        if f"friction_wedges_{pos}" in m.elements:
            obj(f"wedge_{pos}", m.elements[f"friction_wedges_{pos}"], OV.Force)
            obj(f"wedge_velocity_{pos}", m.elements[f"friction_wedges_{pos}"], OV.Velocity)
    for pos, j, sg in m.wheels:
        obj(f"primary_{pos}", m.elements[f"primary_{pos}"], OV.ForceLocal)
        obj(f"wheel_rail_{pos}", m.elements[f"wheel_rail_{pos}"], OV.ForceLocal)
