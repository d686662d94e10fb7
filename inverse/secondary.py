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
  elsewhere: the sideframes' twist through Coulomb-wedge nests, each with its own stick/slip
  history, in series with the bolsters rolling on their centre plates (:func:`friction_warp`),
  or through elastic nests (:func:`rocking_warp`); :func:`track_warp_force` is the plain
  nest stiffness times the twist.

All forces in N, nests ordered b1l, b1r, b2l, b2r; lateral forces are those of the nest on the
bolster (+y).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from scenarios.errors import ScenarioError
# k and c of the Kelvin-Voigt nest live in scenarios/, so that the truth's paper-assumption
# variant uses the very same values
from scenarios.suspension import (WEDGE_REFERENCE_AMPLITUDE_M, equivalent_wedge_damping,  # noqa: F401
                                  nest_stiffness)
from scenarios.wagon import WagonParameters

from .integration import double_integrate

COULOMB_VELOCITY_MS = 0.002
"""Regularisation of sign(Δż) for Coulomb friction, tanh(Δż / v_ε) [m/s]."""

DAMPING_MODELS = ("viscous", "coulomb")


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
               centre_bowl_radius_m: float = CENTRE_BOWL_RADIUS_M,
               warp_model: str = "friction", gravity_roll: bool = True) -> dict:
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
      lateral signals the lateral term is dropped. Given the sideframe heights, the gravitational
      moment −M_c g (z_c − z_n) φ of the rolled car body is added (``gravity_roll``): its mass
      centre, 1.5 m above the nests, moves sideways over them by (z_c − z_n) φ; at 10 mrad that
      is 14 kN m, 18 kN on F_l − F_r. φ comes from the rails and the warp model's nest and
      bolster roll deflections (θ_1 − ρ_1 − β_1, see :func:`friction_warp`), not from an
      integration;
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
    warp_model : str  "friction" (:func:`friction_warp`, Coulomb wedges) or "elastic"
        (:func:`rocking_warp`, the wedges left out)
    gravity_roll : bool  With the sideframe heights: add the car body's gravitational roll
        moment −M_c g (z_c − z_n) φ to the roll balance, φ the car body's roll from the rails
        and the nest and bolster roll deflections of the warp model (no integration)

    Returns
    -------
    dict with ``z`` (n, 4) and ``y`` (n, 4) or None: lateral force of each nest on the bolster,
    from the car body's lateral and yaw inertia shared equally by the two nests of a bogie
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
        roll_moment = roll_moment - (cb.z - zn) * (cb.mass + 2 * bol.mass) * ay_c
        # lateral and yaw inertia of the car body shared by the bogies like bounce and pitch
        jz4 = cb.izz / (4.0 * lc * lc)
        y1 = m4 * (ay[:, 0] + ay[:, 1]) + jz4 * (ay[:, 0] - ay[:, 1]) + bol.mass * ay[:, 0]
        y2 = m4 * (ay[:, 0] + ay[:, 1]) + jz4 * (ay[:, 1] - ay[:, 0]) + bol.mass * ay[:, 1]
        fy = np.column_stack([y1 / 2, y1 / 2, y2 / 2, y2 / 2])
    if warp is not None:
        w = np.asarray(warp, dtype=float)
    elif sideframe_z is not None:
        friction = warp_model == "friction"
        f0 = wagon.static_nest_load
        k_grav = cb.mass * g * (cb.z - zn) if gravity_roll else 0.0
        w, roll_moment = _warp(sideframe_z, roll_moment, s1 if friction else 2 * f0,
                               s2 if friction else 2 * f0, s1 - bol.mass * g, s2 - bol.mass * g,
                               wagon, centre_bowl_radius_m,
                               wagon.wedge_friction_ratio if friction else 0.0,
                               WEDGE_STICK_RATIO, True, k_grav)
    else:
        w = np.zeros_like(a1)
    sum_diff = roll_moment / yn
    d1 = 0.5 * (sum_diff + w)
    d2 = 0.5 * (sum_diff - w)
    fz = np.column_stack([0.5 * (s1 + d1), 0.5 * (s1 - d1), 0.5 * (s2 + d2), 0.5 * (s2 - d2)])
    return {"z": fz, "y": fy}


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


WEDGE_STICK_RATIO = 1000.0
"""Stiffness of a sticking friction wedge as a multiple of the nest stiffness (4.8 GN/m). It
regularises the ideal Coulomb stick (a stuck wedge locks its nest) so that the nest law stays
invertible; the figures converge as it grows (Case 2 WR peaks: 3.7 % at 20, 3.3 % at 100 and
3.2 % at 1000, so 1000 is the rigid-stick limit). Not fitted to a truth run."""

WARP_MODELS = ("friction", "elastic")


def _ring_tables(n: int = 4000):
    """Tables of the centre plate on a ring of compression-only springs (vertical stiffness K,
    radius r) under load P and roll moment T, once part of the rim has lifted (T > P r / 2).
    With θ0 the half-angle of the rim still in contact: g(θ0) = sin θ0 − θ0 cos θ0 =
    π P / (K r β) (β the plate's rotation) and T / (P r) = (θ0 − sin θ0 cos θ0) / (2 g(θ0)),
    which runs from ½ (θ0 = π, the rim just lifts) to 1 (θ0 → 0, the plate tips on its edge).
    Returns θ0-ordered arrays g (increasing) and T/(P r) (decreasing)."""
    th = np.linspace(1e-3, math.pi, n)
    g = np.sin(th) - th * np.cos(th)
    rho = (th - np.sin(th) * np.cos(th)) / (2.0 * g)
    return np.ascontiguousarray(g), np.ascontiguousarray(rho)


_RING_G, _RING_RHO = _ring_tables()


@njit(cache=True)
def _interp_sorted(x, xs, ys):
    """Linear interpolation in a table with increasing xs (clamped)."""
    n = xs.shape[0]
    if x <= xs[0]:
        return ys[0]
    if x >= xs[n - 1]:
        return ys[n - 1]
    lo = 0
    hi = n - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if xs[mid] <= x:
            lo = mid
        else:
            hi = mid
    f = (x - xs[lo]) / (xs[hi] - xs[lo])
    return ys[lo] + f * (ys[hi] - ys[lo])


@njit(cache=True)
def _bowl_moment(beta, load, kb, r, ring_g, ring_rho):
    """Roll moment [N m] the centre plate carries at rotation β ≥ 0 under load P (ring of
    compression-only springs, total vertical stiffness kb; kb = inf: rigid plate)."""
    if load <= 0.0:
        return 0.0
    if not math.isfinite(kb):
        return load * r if beta > 0.0 else 0.0
    if r * beta * kb <= load:                       # the whole rim in contact
        return 0.5 * kb * r * r * beta
    x = math.pi * load / (kb * r * beta)            # = g(θ0) in (0, π)
    # ring_g increases with θ0 and ring_rho decreases: T/(P r) at g = x
    return load * r * _interp_sorted(x, ring_g, ring_rho)


@njit(cache=True)
def _bolster_roll(t, load, kb, r, beta0, k_sb, ring_g, ring_rho):
    """Roll of the bolster relative to the car body [rad] under roll moment t [N m]: on the
    centre plate (``_bowl_moment``), then through the side-bearer clearance β0 against the side
    bearers (k_sb, roll stiffness of a pair). Odd in t. Closed form while the side bearers are
    open (the plate's tables inverted), bisection once they bear."""
    a = abs(t)
    if a == 0.0:
        return 0.0
    cap = max(load, 0.0) * r
    finite = math.isfinite(kb)
    if a < cap:
        if not finite:
            return 0.0
        if a <= 0.5 * cap:
            b = 2.0 * a / (kb * r * r)
        else:
            # ring_rho decreases along the table: search it backwards for T/(P r)
            rho = a / cap
            n = ring_rho.shape[0]
            lo = 0
            hi = n - 1
            if rho >= ring_rho[0]:
                g = ring_g[0]
            else:
                while hi - lo > 1:
                    mid = (lo + hi) // 2
                    if ring_rho[mid] >= rho:
                        lo = mid
                    else:
                        hi = mid
                f = (ring_rho[lo] - rho) / (ring_rho[lo] - ring_rho[hi])
                g = ring_g[lo] + f * (ring_g[hi] - ring_g[lo])
            b = math.pi * load / (kb * r * g)
        if b <= beta0:
            return b if t > 0.0 else -b
    elif not finite:
        b = beta0 + (a - cap) / k_sb
        return b if t > 0.0 else -b
    # the side bearers bear: bisection on β for plate + side bearers
    lo_b = beta0
    hi_b = beta0 + a / k_sb
    for _ in range(60):
        mid = 0.5 * (lo_b + hi_b)
        m = _bowl_moment(mid, load, kb, r, ring_g, ring_rho) + k_sb * (mid - beta0)
        if m > a:
            hi_b = mid
        else:
            lo_b = mid
    b = 0.5 * (lo_b + hi_b)
    return b if t > 0.0 else -b


@njit(cache=True)
def _nest_compression(force, c_prev, f_prev, f0, k, ks, mu):
    """Coulomb nest (load coils + wedges, compression c from the static position [m]), given its
    total force [N] and its previous state: the friction f = F − F0 − k c of its wedges stays
    within ±μ_w (F0 + k c) (friction proportional to the coil force, ``wagon-data.md``); while it
    does, the wedges stick (stiffness ks in parallel with k), else they slide. μ_w = 0 gives the
    elastic nest c = (F − F0) / k. Returns (c, f)."""
    if mu <= 0.0:
        return (force - f0) / k, 0.0
    fs_prev = f0 + k * c_prev
    c = c_prev + (force - fs_prev - f_prev) / (k + ks)
    f = force - f0 - k * c
    lim = mu * max(f0 + k * c, 0.0)
    if abs(f) <= lim:
        return c, f
    s = 1.0 if f > 0.0 else -1.0
    c = (force / (1.0 + mu * s) - f0) / k
    return c, force - f0 - k * c


@njit(cache=True)
def _warp_loop(twist, roll_moment, s1, s2, load1, load2, yn, f0, k, ks, mu, kb, r, beta0,
               k_sb, ring_g, ring_rho, theta1, k_grav):
    """Per sample: bisection on T_1 for the compatibility of ``friction_warp``, then the four
    nests' friction states are advanced. With k_grav > 0 the car body's gravitational roll
    moment −k_grav φ is added to T_1 + T_2, φ = θ_1 − ρ_1 − β_1 the car body's roll from the
    previous sample (it changes little in a millisecond). Returns T_1 and T_1 + T_2 (n,)."""
    n = twist.shape[0]
    t1_out = np.empty(n)
    d_out = np.empty(n)
    state_c = np.zeros(4)
    state_f = np.zeros(4)
    phi = 0.0
    for i in range(n):
        d = roll_moment[i] - k_grav * phi
        d_out[i] = d
        span = abs(d) + 2.0 * k * yn * yn * (abs(twist[i]) + 0.05) + 1.0
        lo = -span
        hi = span
        for _ in range(64):
            mid = 0.5 * (lo + hi)
            res = 0.0
            for b in range(2):
                tb = mid if b == 0 else d - mid
                sb = s1[i] if b == 0 else s2[i]
                load = load1[i] if b == 0 else load2[i]
                cl, _f = _nest_compression(0.5 * (sb + tb / yn), state_c[2 * b],
                                           state_f[2 * b], f0, k, ks, mu)
                cr, _f = _nest_compression(0.5 * (sb - tb / yn), state_c[2 * b + 1],
                                           state_f[2 * b + 1], f0, k, ks, mu)
                h = (cl - cr) / (2.0 * yn) + _bolster_roll(tb, load, kb, r, beta0, k_sb,
                                                           ring_g, ring_rho)
                res += h if b == 0 else -h
            if res > twist[i]:
                hi = mid
            else:
                lo = mid
        t1 = 0.5 * (lo + hi)
        t1_out[i] = t1
        for b in range(2):
            tb = t1 if b == 0 else d - t1
            sb = s1[i] if b == 0 else s2[i]
            for s in range(2):
                m = 2 * b + s
                fm = 0.5 * (sb + tb / yn) if s == 0 else 0.5 * (sb - tb / yn)
                state_c[m], state_f[m] = _nest_compression(fm, state_c[m], state_f[m], f0, k,
                                                           ks, mu)
        phi = theta1[i] - (state_c[0] - state_c[1]) / (2.0 * yn) - _bolster_roll(
            t1, load1[i], kb, r, beta0, k_sb, ring_g, ring_rho)
    return t1_out, d_out


def _warp(sideframe_z, roll_moment, nest_sum_1, nest_sum_2, bowl_load_1, bowl_load_2, wagon,
          centre_bowl_radius_m, mu, stick_ratio, bowl_compliance, gravity_roll=0.0):
    """(warp W [N], T_1 + T_2 [N m] used) for :func:`friction_warp` and :func:`rocking_warp`;
    ``gravity_roll`` [N m/rad] is the car body's gravitational roll stiffness (see
    :func:`rigid_body`)."""
    yn = wagon.sideframe_y
    k = nest_stiffness(wagon)
    z = np.asarray(sideframe_z, dtype=float)
    twist = (z[:, 0] - z[:, 1] - z[:, 2] + z[:, 3]) / (2.0 * yn)
    roll_moment = np.ascontiguousarray(roll_moment, dtype=float)
    n = twist.shape[0]

    def col(x):
        return np.ascontiguousarray(np.broadcast_to(np.asarray(x, dtype=float), (n,)))

    kb = wagon.centre_bowl_stiffness if bowl_compliance else math.inf
    theta1 = np.ascontiguousarray((z[:, 0] - z[:, 1]) / (2.0 * yn))
    t1, d = _warp_loop(np.ascontiguousarray(twist), col(roll_moment), col(nest_sum_1),
                       col(nest_sum_2), col(bowl_load_1), col(bowl_load_2), yn,
                       wagon.static_nest_load, k, stick_ratio * k, mu, kb, centre_bowl_radius_m,
                       wagon.side_bearer_clearance / wagon.side_bearer_y,
                       wagon.side_bearer_stiffness * wagon.side_bearer_y ** 2, _RING_G, _RING_RHO,
                       theta1, float(gravity_roll))
    return (2.0 * t1 - d) / yn, d


def track_warp_force(track_z: np.ndarray, wagon: WagonParameters) -> np.ndarray:
    """Warp of the nest forces [N] imposed by the track's twist: for a rigid car body the nests'
    warp deflection is minus the sideframes' warp, and the sideframes follow the rails
    (:func:`sideframe_from_track`), so W = k_nest × [(z_1l − z_1r) − (z_2l − z_2r)]_sideframes.
    Wedge friction and the bolsters' rocking on the centre bowls are left out."""
    z = sideframe_from_track(track_z)
    return nest_stiffness(wagon) * ((z[:, 0] - z[:, 1]) - (z[:, 2] - z[:, 3]))


def bowl_roll_stiffness(wagon: WagonParameters,
                        centre_bowl_radius_m: float = CENTRE_BOWL_RADIUS_M) -> float:
    """Roll stiffness of the bolster on its centre plate while the whole rim bears [N m/rad]: the
    nominal vertical stiffness k_cb spread round the rim of radius r, k_cb r² / 2 (1.6e7 N m/rad
    for 1 GN/m and 0.178 m, against 6.4e6 N m/rad for the two nests of a bogie in roll: in series
    with them it is not negligible). Beyond T = P r / 2 the rim lifts on one side and the plate
    softens until it tips at T = P r (:func:`_bowl_moment`)."""
    return 0.5 * wagon.centre_bowl_stiffness * centre_bowl_radius_m ** 2


def rocking_warp(sideframe_z: np.ndarray, roll_moment: np.ndarray, bowl_load_1: np.ndarray,
                 bowl_load_2: np.ndarray, wagon: WagonParameters,
                 centre_bowl_radius_m: float = CENTRE_BOWL_RADIUS_M,
                 bowl_compliance: bool = True) -> np.ndarray:
    """Warp of the nest forces [N] from the track's twist, elastic nests, the bolsters free to
    rock.

    Each bogie passes a roll moment T_b = y_n (F_bl − F_br) from its sideframes through its
    nests (roll stiffness k_r = 2 k_nest y_n²) and its bolster to the car body. The bolster sits
    on the centre plate, a ring of radius r_cb with the nominal vertical stiffness k_cb
    (``bowl_compliance``; else rigid): it rolls by 2 T / (k_cb r²) while the whole rim bears,
    softens once the rim lifts on one side (T > P_b r_cb / 2) and tips on its edge at
    T = P_b r_cb (P_b the bowl load); it then rolls freely through the side-bearer clearance
    β0 = c_sb / y_sb and against the side bearers (k_sb y_sb²). With the car body rigid, the
    roll compliances of the two bogies meet the twist:
    h(T_1) − h(T_2) = θ_1 − θ_2, h(T) = T / k_r + β(T), θ_b = (z_bl − z_br) / (2 y_n) the
    sideframes' roll, and T_1 + T_2 = the car body's roll moment (Newton–Euler). h is monotonic,
    so each sample is solved by bisection. Wedge friction is left out (see
    :func:`friction_warp`). With a rigid plate and r_cb → ∞ this is :func:`track_warp_force`.

    Parameters
    ----------
    sideframe_z : array (n, 4)  [m]
    roll_moment : array (n,)  T_1 + T_2 [N m]
    bowl_load_1, bowl_load_2 : arrays (n,)  Vertical centre-bowl loads [N]
    wagon : WagonParameters
    centre_bowl_radius_m : float  [m]
    bowl_compliance : bool  The centre plate's own roll compliance (else rigid until it tips)
    """
    f0 = wagon.static_nest_load
    return _warp(sideframe_z, roll_moment, 2 * f0, 2 * f0, bowl_load_1, bowl_load_2, wagon,
                 centre_bowl_radius_m, 0.0, WEDGE_STICK_RATIO, bowl_compliance)[0]


def friction_warp(sideframe_z: np.ndarray, roll_moment: np.ndarray, nest_sum_1: np.ndarray,
                  nest_sum_2: np.ndarray, bowl_load_1: np.ndarray, bowl_load_2: np.ndarray,
                  wagon: WagonParameters,
                  centre_bowl_radius_m: float = CENTRE_BOWL_RADIUS_M,
                  stick_ratio: float = WEDGE_STICK_RATIO,
                  bowl_compliance: bool = True) -> np.ndarray:
    """Warp of the nest forces [N] from the track's twist, with Coulomb friction wedges in each
    nest and the bolsters rocking on their centre plates (:func:`rocking_warp` with friction).

    The same compatibility as :func:`rocking_warp`, ρ_1 + β_1 − (ρ_2 + β_2) = θ_1 − θ_2 (nest roll
    deflection ρ_b = (c_bl − c_br) / (2 y_n), bolster roll β_b(T_b), sideframe roll θ_b), but
    each nest's compression c follows from its force through its own friction history
    (:func:`_nest_compression`): the wedges stick until their friction reaches μ_w × the coil
    force, then slide. Each nest's force is known once the bogie's roll moment T_b is chosen
    (F_bl,r = (S_b ± T_b / y_n) / 2, with the nest sums S_b and T_1 + T_2 from Newton–Euler), so
    no car-body displacement is integrated: the compressions come from the forces, and the
    bounce and roll of the car body, which set each wedge's sliding direction, enter through
    S_b and T_b. T_1 is found by bisection per sample (the compatibility is monotonic in T_1),
    then the four nests' states are advanced. A twist that the wedges lock stays locked after
    the bogie has passed it, as in a real three-piece bogie.

    Parameters
    ----------
    sideframe_z : array (n, 4)  [m]
    roll_moment : array (n,)  T_1 + T_2 [N m]
    nest_sum_1, nest_sum_2 : arrays (n,)  Vertical force of the two nests of each bogie [N]
    bowl_load_1, bowl_load_2 : arrays (n,)  Vertical centre-bowl loads [N]
    wagon : WagonParameters  (nest stiffness, static nest load, μ_w, centre bowl, side bearers)
    centre_bowl_radius_m : float  [m]
    stick_ratio : float  Stiffness of a sticking wedge / nest stiffness (regularisation)
    bowl_compliance : bool  The centre plate's own roll compliance (else rigid until it tips)
    """
    if not stick_ratio > 0:
        raise ScenarioError(f"wedge stick ratio = {stick_ratio!r}: must be > 0")
    return _warp(sideframe_z, roll_moment, nest_sum_1, nest_sum_2, bowl_load_1, bowl_load_2,
                 wagon, centre_bowl_radius_m, wagon.wedge_friction_ratio, stick_ratio,
                 bowl_compliance)[0]
