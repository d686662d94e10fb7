"""Car-body models of the nest forces: the paper's eq. (13) (:func:`eq13`) and the Newton–Euler
equations of the rigid car body with its bolsters (:func:`rigid_body`).

The rigid body gives bounce, pitch and roll of the four nest forces from the four car-body
accelerations (and the lateral ones) without any integration; only the warp (twist) combination,
which a rigid body cannot sense, comes from :mod:`inverse.warp`. All forces in N, nests ordered
b1l, b1r, b2l, b2r; lateral forces are those of the nest on the bolster (+y).
"""
from __future__ import annotations

import numpy as np

from scenarios import channels as ch
from scenarios.errors import ScenarioError
from scenarios.wagon import WagonParameters

from .warp import ELASTIC_NEST, WARP_MODELS, nest_warp, wedge_law
from .warp_tangent import WarpPath, linearised_warp, warp_path

EQ13_STATIC = ("paper", "nominal")
"""Static part of eq. (13): as printed, or the nominal static nest load."""


def eq13(acc_carbody_z: np.ndarray, wagon: WagonParameters, static: str = "paper") -> np.ndarray:
    """Nest forces of the paper's eq. (13): F_ss = 0.125 (M_c + J_cy / L_c²)(a_m + g) [N].

    Parameters
    ----------
    acc_carbody_z : array (n, 4)  Car-body vertical acceleration a_m above each nest [m/s²]
    wagon : WagonParameters
    static : str  "paper": eq. (13) as printed (its static part 0.125 (M_c + J_cy/L_c²) g is not
        the static nest load); "nominal": the static nest load (M_c/4 + m_b/2) g plus the
        dynamic part 0.125 (M_c + J_cy/L_c²) a_m
    """
    me_half = 0.5 * wagon.equivalent_mass          # = 0.125 (M_c + J_cy / L_c²)
    if static == "paper":
        return me_half * (acc_carbody_z + wagon.gravity)
    if static == "nominal":
        return wagon.static_nest_load + me_half * acc_carbody_z
    raise ScenarioError(f"eq13 static = {static!r}: must be one of {EQ13_STATIC}")


def rigid_body(acc_carbody_z: np.ndarray, wagon: WagonParameters, dt: float, *,
               sensor_height_m: float = ch.CARBODY_SENSOR_HEIGHT_M, acc_carbody_y: np.ndarray | None = None,
               bolster_compliance: bool = True, sideframe_z: np.ndarray | None = None,
               warp_model: str = "friction", gravity_roll: bool = True,
               warp_about: WarpPath | None = None, record_warp: bool = False) -> dict:
    """Nest forces from the Newton–Euler equations of the rigid car body with its bolsters.

    With a_bs the car-body vertical acceleration above nest (b, s) and a_b = (a_bl + a_br)/2 the
    one over bogie b:

    - bounce and pitch, per bogie: the centre bowl carries P_1 = (M_c/4)(a_1 + a_2 + 2g)
      + J_cy (a_1 − a_2) / (4 L_c²) (P_2 likewise), and the two nests of bogie b carry
      S_b = P_b + m_b (a_bolster + g). The bolster rides on the stiff centre bowl (k_cb): its
      motion relative to the car body is δ = P_b / k_cb, so a_bolster = a_b + P̈_b / k_cb
      (``bolster_compliance``; it matters only above ≈ 50 Hz, where the bolster rings on the bowl
      at sqrt(k_cb / m_b) / 2π ≈ 195 Hz and a friction-wedge reversal shows up);
    - roll, summed over the bogies: y_n Σ_b (F_bl − F_br) = J_x φ̈ − (z_c − z_n) M_c ÿ_c, with
      φ̈ = Σ_b (a_bl − a_br) / (4 y_n), ÿ_c the lateral acceleration of the car body's mass
      centre (from the lateral accelerometers at ``sensor_height_m``: ÿ_c = ÿ_s − (z_c − z_s) φ̈)
      and z_n the height where the nests and gibs push the bolster sideways (the bolster's
      centre, so the bolsters' own lateral inertia has no arm about it); without lateral
      signals the lateral term is dropped. Given the sideframe heights, the gravitational
      moment −M_c g (z_c − z_n) φ of the rolled car body is added (``gravity_roll``): its mass
      centre, 1.5 m above the nests, moves sideways over them by (z_c − z_n) φ; at 10 mrad that
      is 14 kN m, 18 kN on F_l − F_r. φ comes from the rails and the warp model's nest and
      bolster roll deflections (θ_1 − ρ_1 − β_1, see :func:`inverse.warp.friction_warp`), not from an
      integration;
    - warp W = (F_1l − F_1r) − (F_2l − F_2r): a rigid body cannot sense it; given the sideframe
      heights it comes from :func:`inverse.warp.nest_warp` (the nests, with or without their
      friction wedges, in series with the bolsters' rocking on the centre bowls), else zero.

    Parameters
    ----------
    acc_carbody_z : array (n, 4)  [m/s²]
    wagon : WagonParameters
    dt : float  Sample step [s]
    sensor_height_m : float  Height of the car-body accelerometers above rail [m]
    acc_carbody_y : array (n, 2) or None  Lateral car-body accelerations over bogies 1, 2 [m/s²]
    bolster_compliance : bool  Correct for the bolster's motion on the centre bowl
    sideframe_z : array (n, 4) or None  Sideframe heights at the nests b1l … b2r [m] (from the
        rails or the axleboxes), for the warp (None: no warp)
    warp_model : str  "friction" (Coulomb wedges, :func:`inverse.warp.friction_warp`) or
        "elastic" (the wedges left out, :func:`inverse.warp.rocking_warp`)
    gravity_roll : bool  With the sideframe heights: add the car body's gravitational roll
        moment −M_c g (z_c − z_n) φ to the roll balance, φ the car body's roll from the rails
        and the nest and bolster roll deflections of the warp model (no integration)
    warp_about : WarpPath or None  The warp by the tangent of this nominal solution
        (:func:`inverse.warp_tangent.linearised_warp`: inputs near the nominal's) instead of
        solving the friction history afresh
    record_warp : bool  Record the warp's solution (``warp_path`` of the result) for
        ``warp_about``

    Returns
    -------
    dict with ``z`` (n, 4) and ``y`` (n, 4) or None: lateral force of each nest on the bolster,
    from the car body's lateral and yaw inertia shared equally by the two nests of a bogie;
    ``warp_path`` with ``record_warp`` and the sideframe heights
    """
    if warp_model not in WARP_MODELS:
        raise ScenarioError(f"warp model = {warp_model!r}: must be one of {WARP_MODELS}")
    cb, bol, g = wagon.carbody, wagon.bolster, wagon.gravity
    lc = wagon.bogie_semi_distance
    yn = wagon.sideframe_y
    zn = bol.z
    a = np.asarray(acc_carbody_z, dtype=float)
    a1 = 0.5 * (a[:, 0] + a[:, 1])
    a2 = 0.5 * (a[:, 2] + a[:, 3])
    m4 = cb.mass / 4.0
    j4 = cb.iyy / (4.0 * lc * lc)
    p1 = m4 * (a1 + a2 + 2 * g) + j4 * (a1 - a2)
    p2 = m4 * (a1 + a2 + 2 * g) + j4 * (a2 - a1)
    s_b = []
    for p, ab in ((p1, a1), (p2, a2)):
        a_bolster = ab
        if bolster_compliance:
            a_bolster = ab + np.gradient(np.gradient(p, dt), dt) / wagon.centre_bowl_stiffness
        s_b.append(p + bol.mass * (a_bolster + g))
    s1, s2 = s_b
    phi_dd = ((a[:, 0] - a[:, 1]) + (a[:, 2] - a[:, 3])) / (4.0 * yn)
    roll_moment = (cb.ixx + 2 * bol.ixx) * phi_dd
    fy = None
    if acc_carbody_y is not None:
        ay = np.asarray(acc_carbody_y, dtype=float) - (cb.z - sensor_height_m) * phi_dd[:, None]
        ay_c = 0.5 * (ay[:, 0] + ay[:, 1])
        roll_moment = roll_moment - (cb.z - zn) * cb.mass * ay_c
        # lateral and yaw inertia of the car body shared by the bogies like bounce and pitch
        jz4 = cb.izz / (4.0 * lc * lc)
        y1 = m4 * (ay[:, 0] + ay[:, 1]) + jz4 * (ay[:, 0] - ay[:, 1]) + bol.mass * ay[:, 0]
        y2 = m4 * (ay[:, 0] + ay[:, 1]) + jz4 * (ay[:, 1] - ay[:, 0]) + bol.mass * ay[:, 1]
        fy = np.column_stack([y1 / 2, y1 / 2, y2 / 2, y2 / 2])
    if sideframe_z is not None:
        friction = warp_model == "friction"
        f0 = wagon.static_nest_load
        warp = dict(
            nest_sum_1=s1 if friction else 2 * f0, nest_sum_2=s2 if friction else 2 * f0,
            bowl_load_1=s1 - bol.mass * g, bowl_load_2=s2 - bol.mass * g, wagon=wagon,
            wedges=wedge_law(wagon) if friction else ELASTIC_NEST,
            gravity_roll_stiffness=cb.mass * g * (cb.z - zn) if gravity_roll else 0.0)
        if warp_about is not None:
            w, roll_moment = linearised_warp(warp_about, sideframe_z, roll_moment, **warp)
        elif record_warp:
            path = warp_path(sideframe_z, roll_moment, **warp)
            w, roll_moment = path.warp, path.d
        else:
            w, roll_moment = nest_warp(sideframe_z, roll_moment, **warp)
    else:
        w = np.zeros_like(a1)
    sum_diff = roll_moment / yn
    d1 = 0.5 * (sum_diff + w)
    d2 = 0.5 * (sum_diff - w)
    fz = np.column_stack([0.5 * (s1 + d1), 0.5 * (s1 - d1), 0.5 * (s2 + d2), 0.5 * (s2 - d2)])
    out = {"z": fz, "y": fy}
    if record_warp and sideframe_z is not None and warp_about is None:
        out["warp_path"] = path
    return out
