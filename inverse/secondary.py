"""Secondary-suspension (spring nest + friction wedge) forces from accelerations.

Three ways, one function each:

- :func:`kelvin_voigt` — the paper's step 1: double integration of the car-body and sideframe
  accelerations at the two ends of each nest, then F = F0 − k Δz − c Δż on top of the static nest
  load F0 (Δz = z_carbody − z_sideframe, so compression is +). The wedge's friction is either an
  equivalent viscous c (``damping="viscous"``, the paper's Kelvin–Voigt) or Coulomb friction
  proportional to the spring force (``damping="coulomb"``, the nominal wedge of ``wagon-data.md``).
- :func:`eq13` — the paper's simplified eq. (13): F = 0.125 (M_c + J_cy / L_c²)(a_m + g).
- :func:`rigid_body` — Newton–Euler of the rigid car body and bolsters: bounce, pitch and roll of
  the four nest forces from the four car-body accelerations (and the lateral ones), without any
  integration; only the warp (twist) combination, which a rigid body cannot sense, comes from
  elsewhere: :func:`track_warp_force`, the nests' stiffness times the sideframes' twist.

All forces in N, nests ordered b1l, b1r, b2l, b2r; lateral forces are those of the nest on the
bolster (+y).
"""
from __future__ import annotations

import math

import numpy as np

from scenarios.errors import ScenarioError
from scenarios.wagon import WagonParameters

from .integration import double_integrate

WEDGE_REFERENCE_AMPLITUDE_M = 0.010
"""Nest deflection amplitude [m] at which the equivalent viscous damping of the friction wedge
dissipates as much energy per cycle as the wedge (a 20 mm dip or a 10 mm cross level at 60 km/h
moves the loaded nests by about this much)."""

COULOMB_VELOCITY_MS = 0.002
"""Regularisation of sign(Δż) for Coulomb friction, tanh(Δż / v_ε) [m/s]."""

DAMPING_MODELS = ("viscous", "coulomb")


def nest_stiffness(wagon: WagonParameters) -> float:
    """Vertical stiffness of one spring nest with its two wedge control springs in parallel
    [N/m]."""
    return wagon.nest_vertical_stiffness + 2.0 * wagon.wedge_control_stiffness


def equivalent_wedge_damping(wagon: WagonParameters,
                             amplitude_m: float = WEDGE_REFERENCE_AMPLITUDE_M) -> float:
    """Equivalent viscous damping of one nest's friction wedges [N s/m].

    Energy balance over one cycle of amplitude X at the car-body bounce frequency ω_b: the wedge
    dissipates 4 F_f X with F_f = μ_w F0 (friction proportional to the static nest load), a
    damper π c ω_b X²; so c = 4 μ_w F0 / (π ω_b X). Nominal values only (μ_w, F0, ω_b from the
    wagon parameters), never fitted to a run.

    Parameters
    ----------
    wagon : WagonParameters
    amplitude_m : float  Reference deflection amplitude X [m]
    """
    if not amplitude_m > 0:
        raise ScenarioError(f"wedge reference amplitude = {amplitude_m!r} m: must be > 0")
    omega = 2 * math.pi * wagon.bounce_frequency
    return 4.0 * wagon.wedge_friction_ratio * wagon.static_nest_load / (math.pi * omega
                                                                       * amplitude_m)


def relative_motion(acc_top: np.ndarray, acc_bottom: np.ndarray, dt: float,
                    cutoff_hz: float | None, scheme: str = "newmark"):
    """Relative displacement and velocity top − bottom [m, m/s] of a suspension element from the
    accelerations of its two ends [m/s²]."""
    return double_integrate(np.asarray(acc_top) - np.asarray(acc_bottom), dt, cutoff_hz, scheme)


def kelvin_voigt(acc_carbody_z: np.ndarray, acc_sideframe_z: np.ndarray, dt: float,
                 wagon: WagonParameters, cutoff_hz: float | None, damping: str = "viscous",
                 c_eq: float | None = None, scheme: str = "newmark",
                 acc_carbody_y: np.ndarray | None = None,
                 acc_sideframe_y: np.ndarray | None = None) -> dict:
    """Nest forces from the double integration of the nest-end accelerations (paper step 1).

    Parameters
    ----------
    acc_carbody_z, acc_sideframe_z : arrays (n, 4)  Vertical accelerations at the car-body and
        sideframe ends of the nests b1l, b1r, b2l, b2r [m/s²]
    dt : float  Sample step [s]
    wagon : WagonParameters  Nominal wagon (F0, k, μ_w)
    cutoff_hz : float or None  Drift-control high-pass [Hz] (None: integrate from rest)
    damping : str  "viscous" (c_eq Δż) or "coulomb" (μ_w |F_spring| tanh(Δż / v_ε))
    c_eq : float or None  Viscous damping [N s/m]; default :func:`equivalent_wedge_damping`
    scheme : str  "newmark" or "zhai" (the paper's)
    acc_carbody_y : array (n, 2) or None  Lateral car-body accelerations over bogies 1, 2 [m/s²]
    acc_sideframe_y : array (n, 4) or None  Lateral sideframe accelerations [m/s²]

    Returns
    -------
    dict with ``z`` (n, 4), ``y`` (n, 4) or None, ``dz`` (n, 4) relative displacement [m],
    ``c_eq`` [N s/m], ``k`` [N/m]
    """
    if damping not in DAMPING_MODELS:
        raise ScenarioError(f"ss damping = {damping!r}: must be one of {DAMPING_MODELS}")
    k = nest_stiffness(wagon)
    f0 = wagon.static_nest_load
    c = equivalent_wedge_damping(wagon) if c_eq is None else float(c_eq)
    n = acc_carbody_z.shape[0]
    fz = np.empty((n, 4))
    dz_all = np.empty((n, 4))
    for m in range(4):
        dz, dv = relative_motion(acc_carbody_z[:, m], acc_sideframe_z[:, m], dt, cutoff_hz,
                                 scheme)
        spring = f0 - k * dz
        if damping == "viscous":
            fz[:, m] = spring - c * dv
        else:
            fz[:, m] = spring - wagon.wedge_friction_ratio * np.abs(spring) * np.tanh(
                dv / COULOMB_VELOCITY_MS)
        dz_all[:, m] = dz
    fy = None
    if acc_carbody_y is not None and acc_sideframe_y is not None:
        ky = wagon.nest_lateral_stiffness
        fy = np.empty((n, 4))
        for m in range(4):
            dy, _ = relative_motion(acc_sideframe_y[:, m], acc_carbody_y[:, m // 2], dt,
                                    cutoff_hz, scheme)
            fy[:, m] = ky * dy        # force of the nest on the bolster, +y
    return {"z": fz, "y": fy, "dz": dz_all, "c_eq": c, "k": k}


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
    raise ScenarioError(f"eq13 static = {static!r}: must be 'paper' or 'nominal'")


CARBODY_SENSOR_HEIGHT_M = 0.70
"""Height above rail [m] of the car-body accelerometers (at the nests and over the bogie centres):
centre-bowl level, where the truth model (``forward``) and a typical installation put them. Only
the lateral channels need it (the roll of the car body moves a point below the mass centre
sideways); give the real height with the ``sensor_height_m`` option."""


CENTRE_BOWL_RADIUS_M = 0.178
"""Radius of the centre bowl (centre plate) [m]: a 14-inch (356 mm) plate, usual on freight
bogies (assumed; the nominal parameter set has none). The bolster can carry a roll moment up to
its load times this radius before it tips on the bowl's edge."""


def rigid_body(acc_carbody_z: np.ndarray, wagon: WagonParameters, dt: float,
               warp: np.ndarray | None = None, acc_carbody_y: np.ndarray | None = None,
               sensor_height_m: float = CARBODY_SENSOR_HEIGHT_M,
               bolster_compliance: bool = True, sideframe_z: np.ndarray | None = None,
               centre_bowl_radius_m: float = CENTRE_BOWL_RADIUS_M) -> dict:
    """Nest forces from the Newton–Euler equations of the rigid car body with its bolsters.

    With a_bs the car-body vertical acceleration above nest (b, s) and a_b = (a_bl + a_br)/2 the
    one over bogie b:

    - bounce and pitch, per bogie: the centre bowl carries P_1 = (M_c/4)(a_1 + a_2 + 2g)
      + J_cy (a_1 − a_2) / (4 L_c²) (P_2 likewise), and the two nests of bogie b carry
      S_b = P_b + m_b (a_bolster + g). The bolster rides on the stiff centre bowl (k_cb): its
      motion relative to the car body is δ = P_b / k_cb, so a_bolster = a_b + P̈_b / k_cb
      (``bolster_compliance``; it matters only above ≈ 50 Hz, where the bolster rings on the bowl
      at sqrt(k_cb / m_b) / 2π ≈ 195 Hz and a friction-wedge reversal shows up);
    - roll, summed over the bogies: y_n Σ_b (F_bl − F_br) = J_x φ̈ − (z_c − z_n) M ÿ_c, with
      φ̈ = Σ_b (a_bl − a_br) / (4 y_n), ÿ_c the lateral acceleration of the mass centre (from the
      lateral accelerometers at ``sensor_height_m``: ÿ_c = ÿ_s − (z_c − z_s) φ̈) and z_n the
      height where the nests and gibs push the bolster sideways (the bolster's centre); without
      lateral signals the lateral term is dropped;
    - warp W = (F_1l − F_1r) − (F_2l − F_2r): a rigid body cannot sense it; taken from ``warp``,
      or, given the sideframe heights, from :func:`rocking_warp` (the nests' stiffness in series
      with the bolsters' rocking on the centre bowls), or zero.

    Parameters
    ----------
    acc_carbody_z : array (n, 4)  [m/s²]
    wagon : WagonParameters
    dt : float  Sample step [s]
    warp : array (n,) or None  Warp combination of the nest forces [N]
    acc_carbody_y : array (n, 2) or None  Lateral car-body accelerations over bogies 1, 2 [m/s²]
    sensor_height_m : float  Height of the car-body accelerometers above rail [m]
    bolster_compliance : bool  Correct for the bolster's motion on the centre bowl
    sideframe_z : array (n, 4) or None  Sideframe heights at the nests b1l … b2r [m] (from the
        rails or the axleboxes), for the warp when ``warp`` is not given
    centre_bowl_radius_m : float  [m], for :func:`rocking_warp`

    Returns
    -------
    dict with ``z`` (n, 4) and ``y`` (n, 4) or None: lateral force of each nest on the bolster,
    from the car body's lateral and yaw inertia shared equally by the two nests of a bogie
    """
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
        roll_moment = roll_moment - (cb.z - zn) * (cb.mass + 2 * bol.mass) * ay_c
        # lateral and yaw inertia of the car body shared by the bogies like bounce and pitch
        jz4 = cb.izz / (4.0 * lc * lc)
        y1 = m4 * (ay[:, 0] + ay[:, 1]) + jz4 * (ay[:, 0] - ay[:, 1]) + bol.mass * ay[:, 0]
        y2 = m4 * (ay[:, 0] + ay[:, 1]) + jz4 * (ay[:, 1] - ay[:, 0]) + bol.mass * ay[:, 1]
        fy = np.column_stack([y1 / 2, y1 / 2, y2 / 2, y2 / 2])
    sum_diff = roll_moment / yn
    if warp is not None:
        w = np.asarray(warp, dtype=float)
    elif sideframe_z is not None:
        w = rocking_warp(sideframe_z, roll_moment, s1 - bol.mass * g, s2 - bol.mass * g, wagon,
                         centre_bowl_radius_m)
    else:
        w = np.zeros_like(a1)
    d1 = 0.5 * (sum_diff + w)
    d2 = 0.5 * (sum_diff - w)
    fz = np.column_stack([0.5 * (s1 + d1), 0.5 * (s1 - d1), 0.5 * (s2 + d2), 0.5 * (s2 - d2)])
    return {"z": fz, "y": fy}


def track_warp_force(track_z: np.ndarray, wagon: WagonParameters) -> np.ndarray:
    """Warp of the nest forces [N] imposed by the track's twist: for a rigid car body the nests'
    warp deflection is minus the sideframes' warp, and the sideframes follow the rails
    (:func:`sideframe_from_track`), so W = k_nest × [(z_1l − z_1r) − (z_2l − z_2r)]_sideframes.
    Wedge friction and the bolsters' rocking on the centre bowls are left out."""
    z = sideframe_from_track(track_z)
    return nest_stiffness(wagon) * ((z[:, 0] - z[:, 1]) - (z[:, 2] - z[:, 3]))


def rocking_warp(sideframe_z: np.ndarray, roll_moment: np.ndarray, bowl_load_1: np.ndarray,
                 bowl_load_2: np.ndarray, wagon: WagonParameters,
                 centre_bowl_radius_m: float = CENTRE_BOWL_RADIUS_M) -> np.ndarray:
    """Warp of the nest forces [N] from the track's twist, with the bolsters free to rock.

    Each bogie passes a roll moment T_b = y_n (F_bl − F_br) from its sideframes through its
    nests (roll stiffness k_r = 2 k_nest y_n²) and its bolster to the car body. The bolster sits
    on the centre bowl: it does not rock while |T_b| ≤ P_b r_cb (P_b the bowl load, r_cb its
    radius); beyond, it tips on the bowl's edge and rolls freely through the side-bearer
    clearance β0 = c_sb / y_sb, then against the side bearer (k_sb y_sb²). With the car body
    rigid, the roll compliances of the two bogies meet the twist:
    h(T_1) − h(T_2) = θ_1 − θ_2, h(T) = T / k_r + β(T), θ_b = (z_bl − z_br) / (2 y_n) the
    sideframes' roll, and T_1 + T_2 = the car body's roll moment (Newton–Euler). h is monotonic,
    so each sample is solved by bisection. Wedge friction is left out. With r_cb → ∞ this is
    :func:`track_warp_force`.

    Parameters
    ----------
    sideframe_z : array (n, 4)  [m]
    roll_moment : array (n,)  T_1 + T_2 [N m]
    bowl_load_1, bowl_load_2 : arrays (n,)  Vertical centre-bowl loads [N]
    wagon : WagonParameters
    centre_bowl_radius_m : float  [m]
    """
    yn = wagon.sideframe_y
    k_roll = 2.0 * nest_stiffness(wagon) * yn * yn
    k_sb = wagon.side_bearer_stiffness * wagon.side_bearer_y ** 2
    beta0 = wagon.side_bearer_clearance / wagon.side_bearer_y
    z = np.asarray(sideframe_z, dtype=float)
    twist = (z[:, 0] - z[:, 1] - z[:, 2] + z[:, 3]) / (2.0 * yn)
    cap1 = np.maximum(bowl_load_1, 0.0) * centre_bowl_radius_m
    cap2 = np.maximum(bowl_load_2, 0.0) * centre_bowl_radius_m

    def h(t, cap):
        a = np.abs(t)
        return t / k_roll + np.sign(t) * np.where(a <= cap, 0.0, beta0 + (a - cap) / k_sb)

    span = np.abs(roll_moment) + k_roll * np.abs(twist) + 1.0
    lo, hi = -span, span
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        high = h(mid, cap1) - h(roll_moment - mid, cap2) > twist
        hi = np.where(high, mid, hi)
        lo = np.where(high, lo, mid)
    t1 = 0.5 * (lo + hi)
    return (2.0 * t1 - roll_moment) / yn


def warp_of(fz: np.ndarray) -> np.ndarray:
    """Warp combination (F_1l − F_1r) − (F_2l − F_2r) of four nest forces [N]."""
    return (fz[:, 0] - fz[:, 1]) - (fz[:, 2] - fz[:, 3])


def sideframe_from_track(track_z: np.ndarray) -> np.ndarray:
    """Vertical position of each sideframe centre [m] (nests b1l … b2r) from the rail heights
    under its two wheels (w1l … w4r): their mean. The primary (100 MN/m per axlebox) and the
    Hertz contacts (≈ 1.5 GN/m) deflect by a fraction of a millimetre under the dynamic load, two
    orders below the nest's deflection, so the sideframe follows the rails."""
    r = np.asarray(track_z, dtype=float)
    out = np.empty((r.shape[0], 4))
    for i in range(2):
        for s in range(2):
            out[:, 2 * i + s] = 0.5 * (r[:, 2 * (2 * i) + s] + r[:, 2 * (2 * i + 1) + s])
    return out
