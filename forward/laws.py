"""Force laws of the wagon's connection elements, written once for two kinds of numbers.

Each law takes a math namespace ``M``: :data:`NUMPY` evaluates it on arrays (tests, checks,
post-processing) and :func:`symbolic` builds the Exudyn symbolic expression that the solver
evaluates as a compiled user function. One source for both, so the element that is tested is
the element that is simulated.

Conventions (those of Exudyn's ``RigidBodySpringDamper``): ``u``, ``rot``, ``v``, ``w`` are the
displacement, small rotation (roll, pitch, yaw), velocity and angular velocity of marker 1
relative to marker 0, in marker 0's frame; a law returns the 6 generalised spring forces
``r``, and **body 1 receives −r, body 0 receives +r**. All SI.

Exudyn evaluates a symbolic expression as a tree: a sub-expression used twice is evaluated
twice. The laws are therefore written so that expensive pieces (Hertz penetration, creep ratio)
appear as few times as possible; a scalar that several of the 6 forces share (the creep
saturation factor, the force of one centre-bowl contact point) multiplies a whole vector once
through :attr:`MathNamespace.axpy` instead of appearing in each component.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np


@dataclass(frozen=True)
class MathNamespace:
    where: Callable[[Any, Any, Any], Any]
    pos: Callable[[Any], Any]          # max(x, 0)
    sqrt: Callable[[Any], Any]
    min: Callable[[Any, Any], Any]
    hypot: Callable[[Any, Any], Any]   # sqrt(a² + b²)
    axpy: Callable[[Any, list, Any], Any]
    """``axpy(s, a, b)``: the vector s·a + b of a scalar s and vectors a, b (lists or the result
    of another ``axpy``), with s evaluated once."""


def _axpy_numpy(s, a, b):
    return [s * x + y for x, y in zip(a, b)]


NUMPY = MathNamespace(where=np.where, pos=lambda x: np.maximum(x, 0.0), sqrt=np.sqrt,
                      min=np.minimum, hypot=np.hypot, axpy=_axpy_numpy)


FLOAT = MathNamespace(where=lambda c, a, b: a if c else b, pos=lambda x: x if x > 0.0 else 0.0,
                      sqrt=math.sqrt, min=min, hypot=math.hypot, axpy=_axpy_numpy)
"""The laws on plain Python floats: cheaper than numpy for the few scalars of a pre-step."""


def symbolic() -> MathNamespace:
    import exudyn as exu

    es = exu.symbolic

    def _r(x):
        return x if not isinstance(x, (int, float)) else es.Real(float(x))

    def _v(x):
        return x if isinstance(x, es.Vector) else es.Vector([_r(y) for y in x])

    return MathNamespace(where=lambda c, a, b: es.IfThenElse(c, _r(a), _r(b)),
                         pos=lambda x: es.max(x, 0.0), sqrt=es.sqrt, min=es.min,
                         hypot=lambda a, b: es.Vector([_r(a), _r(b)]).NormL2(),
                         axpy=lambda s, a, b: _v(a) * _r(s) + _v(b))


# --- elementary characteristics ---------------------------------------------------------------
def dead_zone(u, clearance: float, M: MathNamespace = NUMPY):
    """Penetration beyond a symmetric clearance: 0 inside [−c, c], u − c above, u + c below [m]."""
    return M.pos(u - clearance) - M.pos(-u - clearance)


def hertz_normal_force(penetration, hertz_coefficient: float, M: MathNamespace = NUMPY):
    """Equation (5): N = C_H δ^1.5 for δ > 0, exactly 0 when the wheel lifts [N]."""
    return hertz_coefficient * M.pos(penetration) ** 1.5


def one_sided_contact(closure, velocity, stiffness: float, damping: float,
                      M: MathNamespace = NUMPY):
    """Compression-only contact: k c + d ċ while the closure c > 0, never pulling [N].

    ``velocity`` is the opening velocity −ċ."""
    return M.where(closure > 0, M.pos(stiffness * closure - damping * velocity), 0.0)


# --- wheel-rail contact -------------------------------------------------------------------------
def johnson_vermeulen_factor(beta, M: MathNamespace = NUMPY):
    """Ratio of saturated to linear creep force, eqs. (7)-(9): with β = f_r / (μ N),
    f̄_r / f_r = [1 − (1 − β/3)³] / β for β ≤ 3 (the cubic of eq. (8) rewritten) and 1/β beyond,
    i.e. |F| = μ N in full slip. β appears once under ``min`` so that the compiled expression
    stays small; at β = 0 the factor is 0 but multiplies a zero force."""
    b = M.min(beta, 3.0)
    return (1.0 - (1.0 - b / 3.0) ** 3) / (beta + 1e-12)


def creep_forces(ex, ey, penetration, wagon, q_ref: float, floor: float,
                 M: MathNamespace = NUMPY):
    """Kalker linear creep (eq. (6)), coefficients scaled by (N/Q0)^(2/3), saturated by
    Johnson-Vermeulen (eqs. (7)-(9)). Returns the forces on the wheel (Fx, Fy) [N]
    = −(f11 ex, f22 ey) × :func:`creep_factor`.

    With Hertz, (N/Q0)^(2/3) = δ (C_H/Q0)^(2/3), so the scale is linear in the penetration δ.
    In full slip the force is μ N along the Kalker force (f_x, f_y): continuous at β = 3; eq.
    (10) of the paper takes the creepage direction instead, which differs by a few degrees
    because f11 ≠ f22.
    """
    factor = creep_factor(ex, ey, penetration, wagon, q_ref, floor, M)
    return -wagon.creep_longitudinal * ex * factor, -wagon.creep_lateral * ey * factor


def creep_factor(ex, ey, penetration, wagon, q_ref: float, floor: float,
                 M: MathNamespace = NUMPY):
    """The scale s of :func:`creep_forces`: (Fx, Fy) = −(f11 ex, f22 ey) s, with s = k(δ) times
    the Johnson-Vermeulen factor [1/1]."""
    p = M.pos(penetration)
    ch, mu = wagon.hertz_coefficient, wagon.friction_coefficient
    k = (ch / q_ref) ** (2.0 / 3.0) * p
    f11, f22 = wagon.creep_longitudinal, wagon.creep_lateral
    g = M.hypot(f11 * ex, f22 * ey)
    beta = k * g / (mu * ch * p ** 1.5 + floor)
    return k * johnson_vermeulen_factor(beta, M)


def wheel_rail(u, rot, v, rail_height, side: int, *, speed: float, wagon, detail,
               q_ref: float, rail_lateral=0.0, rail_lateral_velocity=0.0,
               M: MathNamespace = NUMPY):
    """One wheel on its rail: marker 0 on the ground at the nominal contact point at rail level,
    marker 1 on the wheelset at the contact point (r0 below the axle, ±B_Wlr), both at
    zero penetration in the reference configuration.

    side : +1 left wheel, −1 right wheel. rail_height [m, +up]; rail_lateral [m, +left] and its
    rate [m/s]: the track's alignment under this axle. Returns r (6 values): body 1 (the
    wheelset) receives (Fx, Fy, N) = −r[:3].
    """
    lam, r0 = wagon.conicity, wagon.wheel_radius
    delta0 = (wagon.static_wheel_load / wagon.hertz_coefficient) ** (2.0 / 3.0)
    pen = delta0 + rail_height - u[2]
    normal = hertz_normal_force(pen, wagon.hertz_coefficient, M)
    y_wheelset = u[1] - r0 * rot[0] - rail_lateral          # wheelset over the track centre
    # creepages: slip of the contact point over the rail divided by V (spin neglected);
    # the rolling-radius difference lambda*y/r0 and the yaw angle enter as in eq. (6)
    ex = v[0] / speed - side * (lam / r0) * y_wheelset
    ey = (v[1] - rail_lateral_velocity) / speed - rot[2]
    factor = creep_factor(ex, ey, pen, wagon, q_ref, detail.creep_force_floor, M)
    flange = -side * wagon.flange_stiffness * M.pos(side * y_wheelset - wagon.flange_clearance)
    # r = -(fx, fy + flange + tilt, N) with (fx, fy) = -(f11 ex, f22 ey) factor and the tilt
    # -side lam N: the factor and N each scale one vector, so each is evaluated once
    tilt = side * lam if detail.include_normal_force_tilt else 0.0
    creep = [wagon.creep_longitudinal * ex, wagon.creep_lateral * ey, 0.0, 0.0, 0.0, 0.0]
    r = M.axpy(normal, [0.0, tilt, -1.0, 0.0, 0.0, 0.0], [0.0, -flange, 0.0, 0.0, 0.0, 0.0])
    return M.axpy(factor, creep, r)


# --- secondary suspension ------------------------------------------------------------------------
def spring_nest(u, rot, v, w, *, static_compression: float, wagon, detail,
                M: MathNamespace = NUMPY):
    """Spring nest between sideframe (marker 0) and bolster (marker 1): load coils (compression
    only), coil bind 40 mm below the loaded static position, lateral coil shear and the bolster
    gibs.

    Returns r; the bolster receives −r. −r[2] is the nest's vertical force (compression +).
    """
    kz, ky = wagon.nest_vertical_stiffness, wagon.nest_lateral_stiffness
    a2 = detail.nest_half_spread ** 2
    compression = static_compression - u[2]
    loaded = wagon.with_load("loaded")
    bind_at = loaded.static_nest_load / kz + wagon.coil_bind_clearance
    # the coils sit in their seats: they push, they never pull
    fz = one_sided_contact(compression, v[2], kz, detail.nest_vertical_damping, M) \
        + wagon.coil_bind_stiffness * M.pos(compression - bind_at)
    fy = ky * u[1] + detail.nest_lateral_damping * v[1] \
        + wagon.gib_stiffness * dead_zone(u[1], wagon.gib_clearance, M) \
        + M.where(u[1] * u[1] > wagon.gib_clearance ** 2, detail.gib_damping * v[1], 0.0)
    fx = ky * u[0] + detail.nest_lateral_damping * v[0]
    k_tilt = 2.0 / 3.0 * kz * a2
    k_yaw = 4.0 / 3.0 * ky * a2
    return [fx, fy, -fz, k_tilt * rot[0], k_tilt * rot[1], k_yaw * rot[2]]


def wedge_friction(u, v, anchor, on, *, levels, stiffness: float, damping: float,
                   M: MathNamespace = NUMPY):
    """Elasto-plastic friction of the wedges of one nest on the vertical relative motion u of
    the bolster over the sideframe [m] (rate v [m/s]): the column contact deforms elastically
    by u − z (``anchor`` z [m], the position where it last slipped), so the friction is
    k (u − z) + d v, clamped to the friction levels: at most levels[0] [N] pushing the bolster
    up (while it moves down, the nest compressing) and levels[1] pushing it down. ``on``
    (0 or 1) switches the wedges off for the static solve.

    Returns the element's r_z contribution (the bolster receives its negative): positive
    while the bolster moves up. With z updated by :func:`wedge_anchor` after every step the
    law is a backward-Euler return mapping: at a stop the force leaves its level along the
    stick stiffness, it never reverses (Exudyn's bristle switch can, for one step)."""
    down, up = levels
    trial = stiffness * (u - anchor) + damping * v
    return on * M.min(M.pos(trial + down) - down, up)


def wedge_anchor(u: float, anchor: float, levels, stiffness: float) -> float:
    """The anchor z [m] of :func:`wedge_friction` after a step that ended at u [m]: kept while
    the elastic force k (u − z) lies within the levels (stick), else moved so that it equals
    the level it exceeds (slip). Plain floats: it runs once per nest and step."""
    down, up = levels
    elastic = stiffness * (u - anchor)
    if elastic > up:
        return u - up / stiffness
    if elastic < -down:
        return u + down / stiffness
    return anchor


def variable_wedge_level(u, *, static_compression: float, wagon, M: MathNamespace = NUMPY):
    """Friction level of load-proportional wedges [N], the same both ways: μ_w times the load
    coils' force (static preload included, without their small damping), 0 when the coils are
    unloaded."""
    return wagon.wedge_friction_ratio * wagon.nest_vertical_stiffness * M.pos(
        static_compression - u)


def spring_nest_with_wedges(u, rot, v, w, anchor, on, *, static_compression: float,
                            constant_levels, wagon, detail, M: MathNamespace = NUMPY):
    """:func:`spring_nest` plus the nest's friction wedges as :func:`wedge_friction` on the
    vertical (``detail.wedge_law = "elastoplastic"``); ``constant_levels``: the two levels of
    constant-friction wedges [N], or None for load-proportional ones
    (:func:`variable_wedge_level`). Markers and r as for :func:`spring_nest`."""
    r = spring_nest(u, rot, v, w, static_compression=static_compression, wagon=wagon,
                    detail=detail, M=M)
    levels = constant_levels
    if levels is None:
        level = variable_wedge_level(u[2], static_compression=static_compression, wagon=wagon,
                                     M=M)
        levels = (level, level)
    r[2] = r[2] + wedge_friction(u[2], v[2], anchor, on, levels=levels,
                                 stiffness=detail.wedge_sticking_stiffness,
                                 damping=detail.wedge_sticking_damping(wagon), M=M)
    return r


def centre_bowl(u, rot, v, w, *, static_compression: float, wagon, detail,
                M: MathNamespace = NUMPY):
    """One-sided centre bowl between bolster (marker 0) and car body (marker 1): four contact
    points on the bowl rim, each compression-only, so the body rocks on the rim and can lift;
    a stiff centre pin horizontally. Returns r; the car body receives −r."""
    k = wagon.centre_bowl_stiffness / 4.0
    d = detail.centre_bowl_damping / 4.0
    rb = detail.centre_bowl_radius
    r = _centre_pin(u, rot, v, w, detail)
    for x, y in ((rb, 0.0), (-rb, 0.0), (0.0, rb), (0.0, -rb)):
        dz = u[2] + y * rot[0] - x * rot[1]
        dvz = v[2] + y * w[0] - x * w[1]
        f = one_sided_contact(static_compression - dz, dvz, k, d, M)
        # the point's force f up on the car body: r_z -= f, r_roll -= y f, r_pitch += x f
        r = M.axpy(f, [0.0, 0.0, -1.0, -y, x, 0.0], r)
    return r


def _centre_pin(u, rot, v, w, detail) -> list:
    """The centre pin's horizontal and yaw forces of the centre bowl (the other three zero)."""
    kh = detail.centre_bowl_horizontal_stiffness
    dh = detail.centre_bowl_damping
    return [kh * u[0] + dh * v[0], kh * u[1] + dh * v[1], 0.0, 0.0, 0.0,
            detail.centre_bowl_yaw_stiffness * rot[2] + detail.centre_bowl_yaw_damping * w[2]]


def side_bearers(u, rot, v, w, *, wagon, detail, M: MathNamespace = NUMPY):
    """The two side bearers of one bolster (at ±side_bearer_y), gap ``side_bearer_clearance``
    at the static position; markers as for :func:`centre_bowl`. Returns r."""
    r = [0.0] * 6
    for y in (wagon.side_bearer_y, -wagon.side_bearer_y):
        dz = u[2] + y * rot[0]
        dvz = v[2] + y * w[0]
        f = one_sided_contact(-dz - wagon.side_bearer_clearance, dvz,
                              wagon.side_bearer_stiffness, detail.side_bearer_damping, M)
        r = M.axpy(f, [0.0, 0.0, -1.0, -y, 0.0, 0.0], r)
    return r


# --- primary suspension ------------------------------------------------------------------------
def primary(u, rot, v, w, *, static_load: float, wagon, detail, M: MathNamespace = NUMPY):
    """Adapter / pedestal of one axlebox between sideframe (marker 0) and wheelset (marker 1):
    compression-only vertical spring-damper, lateral shear inside the ±5 mm pedestal clearance then the pedestal
    stop, longitudinal stiffness. Returns r = the force on the sideframe (compression +z)."""
    kz, cz = wagon.primary_vertical_stiffness, wagon.primary_vertical_damping
    # the sideframe rests on the adapter: a lifted wheelset hangs free, it does not pull
    fz = one_sided_contact(static_load / kz + u[2], -v[2], kz, cz, M)
    fy = detail.primary_lateral_shear_stiffness * u[1] + detail.primary_lateral_damping * v[1] \
        + wagon.primary_lateral_stiffness * dead_zone(u[1], wagon.primary_lateral_clearance, M)
    fx = wagon.primary_longitudinal_stiffness * u[0] + detail.primary_lateral_damping * v[0]
    dr = detail.primary_rotational_damping
    return [fx, fy, fz, wagon.primary_roll_stiffness * rot[0] + dr * w[0],
            detail.primary_spin_stiffness * rot[1] + dr * w[1],
            detail.primary_yaw_stiffness * rot[2] + dr * w[2]]


def kelvin_voigt_nest(u, rot, v, w, *, static_load: float, stiffness: float, damping: float,
                      wagon, detail, M: MathNamespace = NUMPY):
    """The paper's secondary suspension, for the paper-assumption truth: the vertical force of
    the nest is F0 + k (compression − F0/k) + c × compression rate, linear both ways (no
    friction, no coil bind, it may pull); lateral, longitudinal and rotational behaviour as
    :func:`spring_nest`. Markers as for :func:`spring_nest`; returns r."""
    r = spring_nest(u, rot, v, w, static_compression=static_load / stiffness, wagon=wagon,
                    detail=detail, M=M)
    r[2] = -(static_load - stiffness * u[2] - damping * v[2])
    return r


def centre_bowl_clamped(u, rot, v, w, *, static_compression: float, wagon, detail,
                        M: MathNamespace = NUMPY):
    """The bolster held to the car body, for the paper-assumption truth: the paper's inverse
    puts the nests between car body and sideframes, so the car-body accelerometers must see
    the top of the nests; the bolster neither rocks on the bowl rim nor lifts. Linear: vertical
    the bowl stiffness, roll and pitch that stiffness over the side bearers' spread
    (k_cb y_sb²), horizontal and yaw as :func:`centre_bowl`. Markers as for
    :func:`centre_bowl`; returns r."""
    k, d = wagon.centre_bowl_stiffness, detail.centre_bowl_damping
    k_rot = k * wagon.side_bearer_y ** 2
    d_rot = d * wagon.side_bearer_y ** 2
    r = _centre_pin(u, rot, v, w, detail)
    r[2] = -(k * (static_compression - u[2]) - d * v[2])
    r[3] = k_rot * rot[0] + d_rot * w[0]
    r[4] = k_rot * rot[1] + d_rot * w[1]
    return r
