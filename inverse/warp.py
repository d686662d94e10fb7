"""The warp of the nest forces, which a rigid car body cannot sense, from the sideframes' twist.

Each bogie passes a roll moment from its sideframes through its nests (Coulomb-wedge nests, each
with its own stick/slip history, or elastic ones) and its bolster, rocking on its centre plate
and side bearers, to the car body: :func:`nest_warp` (used by :func:`inverse.carbody.rigid_body`),
with the two special cases :func:`friction_warp` and :func:`rocking_warp`;
:func:`track_warp_force` is the plain nest stiffness times the twist.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from scenarios import channels as ch
from scenarios.errors import ScenarioError
from scenarios.wagon import WagonParameters

from scenarios.suspension import WEDGES_PER_NEST

from .nest import nest_stiffness

RING_TABLE_SIZE = 4000
"""Points of the centre plate's lifted-rim tables (θ0 from 1e-3 to π)."""

WARP_BRACKET_TWIST_RAD = 0.05
"""Extra twist [rad] added to the sample's own when bracketing T_1 (a safe over-estimate of
the nest and bolster roll deflections)."""


def sideframe_from_track(track_z: np.ndarray) -> np.ndarray:
    """Vertical position of each sideframe centre [m] (nests b1l … b2r) from the rail heights
    under its two wheels (w1l … w4r): their mean. The primary (100 MN/m per axlebox) and the
    Hertz contacts (≈ 1.5 GN/m) deflect by a fraction of a millimetre under the dynamic load, two
    orders below the nest's deflection, so the sideframe follows the rails."""
    r = np.asarray(track_z, dtype=float)
    return np.column_stack([0.5 * (r[:, front] + r[:, rear])
                            for front, rear in ch.NEST_WHEEL_INDEX])


WARP_MODELS = ("friction", "elastic")


def _ring_tables(n: int = RING_TABLE_SIZE):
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


@njit(cache=True, inline="always")
def _interp_monotonic(x, xs, ys, direction):
    """Linear interpolation in a monotonic table (clamped): xs increasing with direction = 1.0,
    decreasing with −1.0 (the search runs on direction × xs, which increases)."""
    n = xs.shape[0]
    sx = direction * x
    if sx <= direction * xs[0]:
        return ys[0]
    if sx >= direction * xs[n - 1]:
        return ys[n - 1]
    lo = 0
    hi = n - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if direction * xs[mid] <= sx:
            lo = mid
        else:
            hi = mid
    f = (sx - direction * xs[lo]) / (direction * xs[hi] - direction * xs[lo])
    return ys[lo] + f * (ys[hi] - ys[lo])


# The root searches on an increasing function g (T_1 of the compatibility, β of the bearing
# side bearers), written once in reverse communication: the caller evaluates g where the state
# asks (state[_RS_X]) and hands back g − target, until state[_RS_DONE]. Secant steps from a
# guess (the previous sample's root) inside a bracket, a bisection of the bracket wherever a
# step would leave it; g is piecewise linear (a nest sticks or slides) or smooth, so the secant
# lands on the root within a few evaluations.
(_RS_LO, _RS_HI, _RS_X, _RS_XP, _RS_FP, _RS_SLOPE, _RS_TOL, _RS_LEFT, _RS_DONE) = range(9)
ROOT_MAX_EVALUATIONS = 200
"""Evaluations of g per root at most (a bisection of the bracket needs about 64 to the last bit;
the secant far fewer)."""
ROOT_TOLERANCE = 4.0 * 2.0 ** -52
"""A secant step below this fraction of the root ends the search: the root to round-off (near
0, below 2^-60 of the starting bracket: what a 60-step bisection would leave)."""


@njit(cache=True, inline="always")
def _root_start(lo, hi, guess, slope):
    """A search for the root of an increasing g in [lo, hi], starting at ``guess`` (clamped);
    ``slope`` (> 0) an estimate of dg/dx for the first step."""
    x = guess if lo < guess < hi else 0.5 * (lo + hi)
    return (lo, hi, x, x, 0.0, slope, (hi - lo) * 2.0 ** -60, float(ROOT_MAX_EVALUATIONS),
            0.0 if hi > lo else 1.0)


@njit(cache=True, inline="always")
def _root_step(state, value):
    """The state after g(state[_RS_X]) − target = ``value``."""
    lo, hi, x, xp, fp, slope, tol, left, _done = state
    if value == 0.0:
        return (lo, hi, x, x, value, slope, tol, left, 1.0)
    if value > 0.0:
        hi = x
    else:
        lo = x
    if xp != x and value != fp:
        slope = (value - fp) / (x - xp)        # secant; the first step takes the estimate
    xn = x - value / slope
    if not lo < xn < hi:
        xn = 0.5 * (lo + hi)
    left -= 1.0
    tol_x = max(ROOT_TOLERANCE * max(abs(x), abs(xn)), tol)
    done = abs(xn - x) <= tol_x or hi - lo <= tol_x or left <= 0.0
    return (lo, hi, xn, x, value, slope, tol, left, 1.0 if done else 0.0)


@njit(cache=True, inline="always")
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
    return load * r * _interp_monotonic(x, ring_g, ring_rho, 1.0)


@njit(cache=True, inline="always")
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
            # ring_rho decreases along the table: g at T/(P r)
            g = _interp_monotonic(a / cap, ring_rho, ring_g, -1.0)
            b = math.pi * load / (kb * r * g)
        if b <= beta0:
            return b if t > 0.0 else -b
    elif not finite:
        b = beta0 + (a - cap) / k_sb
        return b if t > 0.0 else -b
    # the side bearers bear: bisection on β for plate + side bearers
    state = _root_start(beta0, beta0 + a / k_sb, beta0 + (a - cap) / k_sb, k_sb)
    while state[_RS_DONE] == 0.0:
        beta = state[_RS_X]
        state = _root_step(state, _bowl_moment(beta, load, kb, r, ring_g, ring_rho)
                           + k_sb * (beta - beta0) - a)
    b = state[_RS_X]
    return b if t > 0.0 else -b


ELASTIC_NEST = (0.0, 0.0, 0.0)
"""The wedge law of a nest without friction (:func:`wedge_law`'s form): elastic."""


def wedge_law(wagon: WagonParameters) -> tuple[float, float, float]:
    """The Coulomb limit of one nest's wedges from the wagon's wedge type, as (μ, F_down, F_up):
    the wedges' friction f (the nest force beyond its coils, + while the nest compresses, i.e.
    the bolster moves down) stays within −(F_up + μ F_s) ≤ f ≤ F_down + μ F_s, F_s the coil
    force [N].

    ``variable`` (load-proportional): (μ_w, 0, 0), μ_w the wagon's ``wedge_friction_ratio``.
    ``constant`` (control springs): (0, F_down, F_up), each
    wedge pressed on the column by its control spring, compressed by the loaded nest's static
    deflection (F_c = k_control F0_loaded / k_coils, whatever the load), with column friction
    μ_c and wedge angle α: the column's normal force F_c / (tan α ∓ μ_c), so
    F_down = n μ_c F_c / (tan α − μ_c) and F_up = n μ_c F_c / (tan α + μ_c), n wedges per nest
    (:data:`scenarios.suspension.WEDGES_PER_NEST`); independent of the car-body load."""
    if wagon.wedge_type == "variable":
        return float(wagon.wedge_friction_ratio), 0.0, 0.0
    loaded = wagon.with_load("loaded")
    fc = wagon.wedge_control_stiffness * loaded.static_nest_load / loaded.nest_vertical_stiffness
    ta, mu_c = math.tan(wagon.wedge_angle), wagon.wedge_column_friction
    if not mu_c < ta:
        raise ScenarioError(f"wagon.wedge_column_friction = {mu_c!r}: must be below "
                            f"tan(wedge_angle) = {ta:.4g} (the wedge would lock)")
    n = WEDGES_PER_NEST
    return 0.0, n * mu_c * fc / (ta - mu_c), n * mu_c * fc / (ta + mu_c)


@njit(cache=True, inline="always")
def _friction_limits(wedge, coil):
    """The friction limits (F_up side, F_down side) [N], both ≥ 0, of a nest with the wedge law
    ``wedge`` (:func:`wedge_law`) at coil force ``coil`` [N]: the friction f may range over
    [−first, second]."""
    mu, f_down, f_up = wedge
    s = mu * max(coil, 0.0)
    return f_up + s, f_down + s


@njit(cache=True, inline="always")
def _nest_compression(force, c_prev, f_prev, f0, k, ks, wedge):
    """Coulomb nest (load coils + wedges, compression c from the static position [m]), given its
    total force [N] and its previous state: the friction f = F − F0 − k c of its wedges stays
    within the limits of the wedge law ``wedge`` (:func:`wedge_law`: ±μ_w (F0 + k c) for
    load-proportional wedges, friction proportional to the coil force, ``wagon-data.md``;
    +F_down / −F_up for constant ones); while it does, the wedges stick, else they slide. A
    stuck wedge is not rigid: its contact with the column face yields elastically before it
    breaks away (``wagon.wedge_sticking_stiffness`` ks [N/m], in parallel with k: about 0.5 mm
    to break-out), which sets how much of a slow twist the stuck nests take against the
    bolster's roll on its centre plate. :data:`ELASTIC_NEST` gives the elastic nest
    c = (F − F0) / k. Returns (c, f)."""
    mu, f_down, f_up = wedge
    if mu <= 0.0 and f_down <= 0.0 and f_up <= 0.0:
        return (force - f0) / k, 0.0
    fs_prev = f0 + k * c_prev
    c = c_prev + (force - fs_prev - f_prev) / (k + ks)
    f = force - f0 - k * c
    lim_up, lim_down = _friction_limits(wedge, f0 + k * c)
    if -lim_up <= f <= lim_down:
        return c, f
    # sliding: F − F0 − k c = s (F_s-independent level + μ (F0 + k c))
    s, level = (1.0, f_down) if f > 0.0 else (-1.0, f_up)
    c = ((force - s * level) / (1.0 + mu * s) - f0) / k
    return c, force - f0 - k * c


@njit(cache=True, inline="always")
def _compatibility(t1, d, s1, s2, load1, load2, state_c, state_f, yn, f0, k, ks, wedge, kb, r,
                   beta0, k_sb, ring_g, ring_rho):
    """ρ_1 + β_1 − (ρ_2 + β_2) [rad] at T_1 = t1, T_2 = d − t1 (``friction_warp``), each nest's
    compression from its force and its state; increasing in t1."""
    res = 0.0
    for b in range(2):
        tb = t1 if b == 0 else d - t1
        sb = s1 if b == 0 else s2
        load = load1 if b == 0 else load2
        cl, _f = _nest_compression(0.5 * (sb + tb / yn), state_c[2 * b], state_f[2 * b], f0, k,
                                   ks, wedge)
        cr, _f = _nest_compression(0.5 * (sb - tb / yn), state_c[2 * b + 1],
                                   state_f[2 * b + 1], f0, k, ks, wedge)
        h = (cl - cr) / (2.0 * yn) + _bolster_roll(tb, load, kb, r, beta0, k_sb, ring_g,
                                                   ring_rho)
        res += h if b == 0 else -h
    return res


@njit(cache=True)
def _warp_loop(twist, roll_moment, s1, s2, load1, load2, yn, f0, k, ks, wedge, kb, r, beta0,
               k_sb, ring_g, ring_rho, theta1, k_grav, bowl_lever):
    """Per sample: bisection on T_1 for the compatibility of ``friction_warp``, then the four
    nests' friction states are advanced. With k_grav > 0 the car body's gravitational roll
    moment −k_grav φ is added to T_1 + T_2, from the previous sample (it changes little in a
    millisecond): φ = θ_1 − ρ_1 − λ β_1 the sideways shift of the car body's mass centre over
    the nests over its height above them [rad], λ = ``bowl_lever`` (:func:`nest_warp`). Returns
    T_1 and T_1 + T_2 (n,)."""
    n = twist.shape[0]
    t1_out = np.empty(n)
    d_out = np.empty(n)
    state_c = np.zeros(4)
    state_f = np.zeros(4)
    phi = 0.0
    t1_prev = 0.0
    # the compatibility's slope with elastic nests (each bogie's nests 2 k y_n² in roll), the
    # first secant step's
    slope = 1.0 / (k * yn * yn)
    for i in range(n):
        d = roll_moment[i] - k_grav * phi
        d_out[i] = d
        span = abs(d) + 2.0 * k * yn * yn * (abs(twist[i]) + WARP_BRACKET_TWIST_RAD) + 1.0
        state = _root_start(-span, span, t1_prev, slope)
        while state[_RS_DONE] == 0.0:
            state = _root_step(state, _compatibility(
                state[_RS_X], d, s1[i], s2[i], load1[i], load2[i], state_c, state_f, yn, f0, k,
                ks, wedge, kb, r, beta0, k_sb, ring_g, ring_rho) - twist[i])
        t1 = state[_RS_X]
        t1_out[i] = t1
        t1_prev = t1
        if state[_RS_SLOPE] > 0.0:
            slope = state[_RS_SLOPE]
        for b in range(2):
            tb = t1 if b == 0 else d - t1
            sb = s1[i] if b == 0 else s2[i]
            for s in range(2):
                m = 2 * b + s
                fm = 0.5 * (sb + tb / yn) if s == 0 else 0.5 * (sb - tb / yn)
                state_c[m], state_f[m] = _nest_compression(fm, state_c[m], state_f[m], f0, k,
                                                           ks, wedge)
        phi = theta1[i] - (state_c[0] - state_c[1]) / (2.0 * yn) - bowl_lever * _bolster_roll(
            t1, load1[i], kb, r, beta0, k_sb, ring_g, ring_rho)
    return t1_out, d_out


def nest_warp(sideframe_z: np.ndarray, roll_moment: np.ndarray, *, nest_sum_1, nest_sum_2,
              bowl_load_1, bowl_load_2, wagon: WagonParameters,
              wedges: tuple[float, float, float], bowl_compliance: bool = True,
              gravity_roll_stiffness: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Warp of the nest forces [N] and the roll moment T_1 + T_2 [N m] it used.

    The compatibility of :func:`friction_warp` (``wedges`` the nests' wedge law,
    :func:`wedge_law`: Coulomb wedges) or :func:`rocking_warp` (:data:`ELASTIC_NEST`: elastic
    nests), solved per sample.

    Parameters
    ----------
    sideframe_z : array (n, 4)  Sideframe heights at the nests b1l … b2r [m]
    roll_moment : array (n,)  T_1 + T_2 from Newton–Euler [N m]
    nest_sum_1, nest_sum_2 : arrays (n,) or floats  Vertical force of each bogie's two nests [N]
    bowl_load_1, bowl_load_2 : arrays (n,) or floats  Vertical centre-bowl loads [N]
    wagon : WagonParameters  (nest stiffness and static load, stuck wedges' stiffness, centre
        bowl stiffness and radius, side bearers)
    wedges : (μ, F_down, F_up)  the wedges' Coulomb limit (:func:`wedge_law`; ELASTIC_NEST:
        none)
    bowl_compliance : bool  The centre plate's own roll compliance (else rigid until it tips)
    gravity_roll_stiffness : float  The car body's gravitational roll stiffness M_c g (z_c − z_n)
        [N m/rad] (see :func:`inverse.carbody.rigid_body`); its moment −k φ is added to T_1 + T_2.
        φ is the mass centre's sideways shift over the nests divided by z_c − z_n: the bolster
        and the car body roll together by θ_1 − ρ_1 about the nests (z_n the bolster's centre),
        but the car body rocks on the bolster by β_1 about the centre plate, z_cb
        (``wagon.centre_bowl_height``) above them, which moves the mass centre only by
        (z_c − z_cb) β_1: φ = θ_1 − ρ_1 − λ β_1, λ = (z_c − z_cb) / (z_c − z_n) (:func:`bowl_lever`)
    """
    args = warp_arguments(sideframe_z, roll_moment, nest_sum_1=nest_sum_1,
                          nest_sum_2=nest_sum_2, bowl_load_1=bowl_load_1,
                          bowl_load_2=bowl_load_2, wagon=wagon, wedges=wedges,
                          bowl_compliance=bowl_compliance,
                          gravity_roll_stiffness=gravity_roll_stiffness)
    t1, d = _warp_loop(*args)
    return (2.0 * t1 - d) / args[6], d


def warp_arguments(sideframe_z: np.ndarray, roll_moment: np.ndarray, *, nest_sum_1,
                   nest_sum_2, bowl_load_1, bowl_load_2, wagon: WagonParameters,
                   wedges: tuple[float, float, float], bowl_compliance: bool = True,
                   gravity_roll_stiffness: float = 0.0) -> tuple:
    """The arguments of the warp loop for :func:`nest_warp`'s (same parameters): twist, T_1 + T_2,
    nest sums, bowl loads (n,) each, then y_n, F0, k, k_s, the wedge law, k_cb, r_cb, β0,
    k_sb y_sb², the rim tables, θ_1 (n,) and the gravitational roll stiffness (SI)."""
    if tuple(wedges) != ELASTIC_NEST and not wagon.wedge_sticking_stiffness > 0:
        raise ScenarioError(f"wagon.wedge_sticking_stiffness = {wagon.wedge_sticking_stiffness!r}"
                            ": must be > 0 for friction wedges")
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
    return (np.ascontiguousarray(twist), col(roll_moment), col(nest_sum_1), col(nest_sum_2),
            col(bowl_load_1), col(bowl_load_2), yn, wagon.static_nest_load, k,
            wagon.wedge_sticking_stiffness, tuple(float(x) for x in wedges), kb,
            wagon.centre_bowl_radius, wagon.side_bearer_clearance / wagon.side_bearer_y,
            wagon.side_bearer_stiffness * wagon.side_bearer_y ** 2, _RING_G, _RING_RHO,
            theta1, float(gravity_roll_stiffness), bowl_lever(wagon))


def bowl_lever(wagon: WagonParameters) -> float:
    """λ = (z_c − z_cb) / (z_c − z_n): the share of the car body's rocking on its centre plate
    (at z_cb, ``wagon.centre_bowl_height``) that moves its mass centre (z_c) sideways, against a
    roll of car body and bolster together about the nests at z_n (the bolster's centre). 0.83
    loaded (1.98, 0.70, 0.44 m), 0.54 empty (1.00 m)."""
    zc, zcb, zn = wagon.carbody.z, wagon.centre_bowl_height, wagon.bolster.z
    if not zn <= zcb < zc:
        raise ScenarioError(f"wagon.centre_bowl_height = {zcb!r}: must lie between the "
                            f"bolster's centre ({zn:g} m) and the car body's mass centre "
                            f"({zc:g} m)")
    return (zc - zcb) / (zc - zn)


def track_warp_force(track_z: np.ndarray, wagon: WagonParameters) -> np.ndarray:
    """Warp of the nest forces [N] imposed by the track's twist: for a rigid car body the nests'
    warp deflection is minus the sideframes' warp, and the sideframes follow the rails
    (:func:`sideframe_from_track`), so W = k_nest × [(z_1l − z_1r) − (z_2l − z_2r)]_sideframes.
    Wedge friction and the bolsters' rocking on the centre bowls are left out."""
    z = sideframe_from_track(track_z)
    return nest_stiffness(wagon) * ((z[:, 0] - z[:, 1]) - (z[:, 2] - z[:, 3]))


def bowl_roll_stiffness(wagon: WagonParameters) -> float:
    """Roll stiffness of the bolster on its centre plate while the whole rim bears [N m/rad]: the
    nominal vertical stiffness k_cb spread round the rim of radius r, k_cb r² / 2 (1.6e7 N m/rad
    for 1 GN/m and 0.178 m, against 6.4e6 N m/rad for the two nests of a bogie in roll: in series
    with them it is not negligible). Beyond T = P r / 2 the rim lifts on one side and the plate
    softens until it tips at T = P r (:func:`_bowl_moment`)."""
    return 0.5 * wagon.centre_bowl_stiffness * wagon.centre_bowl_radius ** 2


def rocking_warp(sideframe_z: np.ndarray, roll_moment: np.ndarray, bowl_load_1: np.ndarray,
                 bowl_load_2: np.ndarray, wagon: WagonParameters,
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
    wagon : WagonParameters  (its ``centre_bowl_radius`` is r_cb)
    bowl_compliance : bool  The centre plate's own roll compliance (else rigid until it tips)
    """
    f0 = wagon.static_nest_load
    return nest_warp(sideframe_z, roll_moment, nest_sum_1=2 * f0, nest_sum_2=2 * f0,
                     bowl_load_1=bowl_load_1, bowl_load_2=bowl_load_2, wagon=wagon,
                     wedges=ELASTIC_NEST, bowl_compliance=bowl_compliance)[0]


def friction_warp(sideframe_z: np.ndarray, roll_moment: np.ndarray, nest_sum_1: np.ndarray,
                  nest_sum_2: np.ndarray, bowl_load_1: np.ndarray, bowl_load_2: np.ndarray,
                  wagon: WagonParameters, bowl_compliance: bool = True) -> np.ndarray:
    """Warp of the nest forces [N] from the track's twist, with Coulomb friction wedges in each
    nest and the bolsters rocking on their centre plates (:func:`rocking_warp` with friction).

    The same compatibility as :func:`rocking_warp`, ρ_1 + β_1 − (ρ_2 + β_2) = θ_1 − θ_2 (nest roll
    deflection ρ_b = (c_bl − c_br) / (2 y_n), bolster roll β_b(T_b), sideframe roll θ_b), but
    each nest's compression c follows from its force through its own friction history
    (:func:`_nest_compression`): the wedges stick until their friction reaches the wagon's
    wedge law (:func:`wedge_law`: μ_w × the coil force, or the constant wedges' level each
    way), then slide. Each nest's force is known once the bogie's roll moment T_b is chosen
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
    wagon : WagonParameters  (nest stiffness, static nest load, wedge type and friction, stuck
        wedges' stiffness, centre bowl, side bearers)
    bowl_compliance : bool  The centre plate's own roll compliance (else rigid until it tips)
    """
    return nest_warp(sideframe_z, roll_moment, nest_sum_1=nest_sum_1, nest_sum_2=nest_sum_2,
                     bowl_load_1=bowl_load_1, bowl_load_2=bowl_load_2, wagon=wagon,
                     wedges=wedge_law(wagon), bowl_compliance=bowl_compliance)[0]
