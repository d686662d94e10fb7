"""Bogie Newton–Euler with measured accelerations: PS and WR forces without time integration.

Given the nest forces and the accelerations of the sideframes (at the nest) and of the axleboxes,
the sideframe and wheelset equations (1)–(4) are solved for the unknown forces instead of being
integrated:

- sideframe bounce and pitch (the axleboxes' accelerations give the pitch acceleration, since the
  primary is near rigid): F_P,front/rear = [F_S + m_sf (a_sf + g)] / 2 ± J_sf (a_f − a_r) / (4 L_w²);
- wheelset bounce and roll: Q_l + Q_r = F_Pl + F_Pr + m_w (a_w + g) and
  B (Q_l − Q_r) = J_wx φ̈ + y_p (F_Pl − F_Pr) − r0 ΣF_Cy, with φ̈ = (a_l − a_r) / (2 y_p) and the
  wheelset's lateral contact force ΣF_Cy = ΣF_Py + m_w ÿ_w from the bogie's lateral balance
  (the primary's lateral forces; none without lateral signals) and the wheelset's own lateral
  acceleration, that of a wheelset rolling on its rails (:func:`wheelset_lateral`).

No track input, no drift, no step-size limit; it needs axlebox accelerometers. The primary roll
stiffness's moment on each wheelset comes from the wheelsets' roll (the integrated axlebox
accelerations). The sideframe's pitch is its own motion on its primary pads, driven by its
axleboxes' pitch (:func:`sideframe_pitch`): it follows them below its pitch mode on the pads
(about 180 Hz) and not above it, where a rail impact rings the wheelsets on their Hertz contacts
(~250 Hz, ±150 m/s² at the axleboxes). Neglected: the longitudinal (H_wSf) term of the
sideframe pitch, the gyroscopic moment and the primary's compliance in the sideframe's bounce.
"""
from __future__ import annotations

import functools
import math

import numpy as np
from numba import njit
from scipy import signal as sps

from scenarios import channels as ch
from scenarios.wagon import WagonParameters

from .integration import output_array


def sideframe_pitch(acc_axlebox_z: np.ndarray, dt: float, wagon: WagonParameters) -> np.ndarray:
    """Each sideframe's pitch acceleration as the front-minus-rear difference it puts in its
    balance, 2 L_w θ̈_sf (n, 4) b1l … b2r [m/s²], from its axleboxes' a_f − a_r = 2 L_w θ̈_w.

    The sideframe pitches on its two primary pads (k_p, c_p each, ±L_w from its centre, where
    its nest acts and exerts no pitch moment): J_sf θ̈_sf = −k_θ (θ_sf − θ_w) − c_θ (θ̇_sf − θ̇_w),
    k_θ = 2 k_p L_w², c_θ = 2 c_p L_w²; with e = θ_sf − θ_w, θ̈_sf = −(k_θ e + c_θ ė) / J_sf, a
    second-order low-pass of θ̈_w with a zero (:func:`follower_filter`), stepped causally (the
    sideframe's motion follows its cause). Nominal pads: the pitch mode at 181 Hz, 11 %
    damped. Below it the sideframe pitches with its axleboxes (the rigid reading, as before, to
    within (f / 181 Hz)²); above it, where a rail impact rings each wheelset on its Hertz contacts
    at ~250 Hz, it does not: the rigid reading put that ring into the sideframe's pitch, whose
    moment J_sf θ̈ / L_w then shared the primary forces between the wheelsets the wrong way
    (a 5 m, 15 mm triangular dipped joint at 30 km/h: the front wheels' unloading 11.2 % of
    the truth's off by equilibrium, 1.3 % by this; the front and rear primary forces' difference
    at the impact +4.5 kN true, −9.4 kN rigid). The result depends on k_p, an *assumed* value
    (100 MN/m): a model pitch mode too high against the truth's brings the error back (the
    truth's pads at the nominal, the inverse's ×2: 10.6 %; ×0.5: 2.8 %); ``calibrate`` fits it
    from the sideframes' bounce on the same pads (its ``primary`` criterion).
    """
    k_p, c_p = float(wagon.primary_vertical_stiffness), float(wagon.primary_vertical_damping)
    arm = 2.0 * float(wagon.half_wheelbase) ** 2 / float(wagon.sideframe.iyy)
    b, a = follower_filter(k_p * arm, c_p * arm, float(dt))
    out = output_array((np.shape(acc_axlebox_z)[0], 4))
    _pitch_filter(np.ascontiguousarray(acc_axlebox_z, dtype=float), _NEST_WHEELS, b / a[0],
                  a / a[0], out)
    return out


@njit(cache=True)
def _pitch_filter(ab, nest_wheels, b, a, out):
    """Each sideframe's axleboxes' a_f − a_r (``nest_wheels`` (4, 2): the columns of ``ab``)
    through the second-order filter (b, a), a[0] = 1, from rest: scipy's ``lfilter`` (direct
    form II transposed) row by row, into ``out`` (n, 4)."""
    n, k = ab.shape[0], nest_wheels.shape[0]
    z0 = np.zeros(k)
    z1 = np.zeros(k)
    for t in range(n):
        for c in range(k):
            x = ab[t, nest_wheels[c, 0]] - ab[t, nest_wheels[c, 1]]
            y = b[0] * x + z0[c]
            z0[c] = b[1] * x - a[1] * y + z1[c]
            z1[c] = b[2] * x - a[2] * y
            out[t, c] = y


def _axlebox_pitch(ab: np.ndarray) -> np.ndarray:
    """Each sideframe's axleboxes' a_f − a_r (n, 4) b1l … b2r from the axleboxes (n, 8)."""
    return np.column_stack([ab[:, f] - ab[:, r] for f, r in _NEST_WHEELS])


@functools.lru_cache(maxsize=32)
def follower_filter(omega2: float, two_zeta_omega: float,
                    dt: float) -> tuple[np.ndarray, np.ndarray]:
    """The discrete filter (b, a) from the acceleration of a base to that of a body on a spring
    and damper to it, ü = −ω² e − 2ζω ė with e the body's motion relative to the base
    (ë + 2ζω ė + ω² e = −base acceleration): ω² = k / m, 2ζω = c / m [1/s², 1/s], at the step
    ``dt``, the input held first-order (the accelerations are samples of a continuous motion:
    exact for a piecewise-linear input; to samples of a sine of frequency f it responds as the
    continuous system times sinc²(f dt), the linear interpolation's: 0.81 at 250 Hz sampled at
    1 kHz; on the dipped joint this hold gave the wheel loads closest to the truth's, the
    bilinear and the impulse-invariant ones 1.1–3.4 % against 0.8–1.3 %). The sideframe's
    pitch on its pads (:func:`sideframe_pitch`), its bounce (the calibration's ``primary``
    criterion)."""
    A = np.array([[0.0, 1.0], [-omega2, -two_zeta_omega]])
    B = np.array([[0.0], [-1.0]])
    C = np.array([[-omega2, -two_zeta_omega]])
    D = np.array([[0.0]])
    Ad, Bd, Cd, Dd, _ = sps.cont2discrete((A, B, C, D), dt, method="foh")
    b, a = sps.ss2tf(Ad, Bd, Cd, Dd)
    return np.asarray(b[0], dtype=float), np.asarray(a, dtype=float)


def wheelset_lateral(acc_wheels_z: np.ndarray, dt: float, speed_ms, wagon: WagonParameters,
                     above_primary: bool = False) -> np.ndarray:
    """Each wheelset's lateral acceleration ÿ_w (n, 4) w1 … w4 [m/s²] from its roll on its
    rails, its wheels' vertical accelerations (n, 8) w1l … w4r [m/s²] at ±y_p.

    A wheelset that rolls by φ about its centre moves its contact points, r0 below it,
    sideways by r0 φ; the rails' creep forces hold them (a slip of the contact point over
    the rail is a lateral creepage, whose force 2 f22 ε_y is hundreds of kN per m/s), so
    the wheelset rolls about its contact line instead and its centre moves by −r0 φ:
    ÿ_w = −r0 φ̈, as the creep's relaxation lets it: the slip rate's decay time
    τ = m_w V / (2 f22), f22 the lateral creep coefficient at the static wheel load (0.5 ms
    loaded at 40 km/h, 1.6 ms empty; :func:`creep_relaxation_time`). The contact force that
    moves it, m_w ÿ_w, enters the roll balance as −r0 ΣF_Cy: at a rail impact the wheelset's
    roll rings at ~250 Hz and this force swings by tens of kN within a few samples (a 12 mm
    triangular cross level at 40 km/h: −46, −21, +31 kN in the truth, −38, −10, +29 kN by
    this; the sideframe's lateral acceleration, which the balance took for the wheelset's
    before, carries none of it, and the wheel loads' left/right split was up to 28 kN off).
    The contact's own slow motion over the track (the kinematic oscillation, an aligned
    track's lateral) is left out: taking the part below 1 Hz from the sideframes' lateral
    acceleration instead changed the wheelsets' lateral forces' RMS error by under 1 % on
    Class 3 track with alignment at 60 km/h.

    ``speed_ms``: a number or one per sample [m/s]. ``above_primary``: only the part above
    the wheelset's lateral mode on its primary pads (√(2 k_py / m_w), 20 Hz nominal),
    causally high-passed (2nd-order Butterworth): for a balance without the primary's
    lateral forces (no lateral signals), which below it carry the wheelset's inertia and
    more; above it the wheelset moves alone.
    """
    ab = np.ascontiguousarray(acc_wheels_z, dtype=float)
    speed = np.asarray(speed_ms, dtype=float)
    tau = creep_relaxation_time(speed.ravel() if speed.ndim else speed.reshape(1), wagon)
    if tau.size not in (1, ab.shape[0]):
        raise ValueError(f"speed_ms: {tau.size} values for {ab.shape[0]} samples")
    out = output_array((ab.shape[0], 4))
    _relaxed_roll(ab, _WHEELSET_WHEELS, 2.0 * float(wagon.sideframe_y), float(dt),
                  np.ascontiguousarray(tau, dtype=float), -float(wagon.wheel_radius), out)
    if above_primary:
        sos = sps.butter(2, primary_lateral_hz(wagon) * 2.0 * float(dt), "highpass",
                         output="sos")
        out = sps.sosfilt(sos, out, axis=0)
    return out


def wheel_motion(acc_wheels_z: np.ndarray, dt: float, speed_ms, wagon: WagonParameters,
                 lateral: bool) -> dict:
    """What :func:`bogie_equilibrium` takes of the wheels' motion besides their accelerations,
    from their vertical accelerations (n, 8) w1l … w4r [m/s²]: each sideframe's ``pitch``
    (:func:`sideframe_pitch`) and each wheelset's lateral acceleration ``wheelset_y``
    (:func:`wheelset_lateral`; ``lateral``: the balance has the primary's lateral forces, so
    the whole of it, else the part above the wheelset's lateral mode on its pads)."""
    return {"pitch": sideframe_pitch(acc_wheels_z, dt, wagon),
            "wheelset_y": wheelset_lateral(acc_wheels_z, dt, speed_ms, wagon,
                                           above_primary=not lateral)}


def creep_relaxation_time(speed_ms, wagon: WagonParameters):
    """τ = m_w V / (2 f22) [s] (:func:`wheelset_lateral`) at the speed(s) ``speed_ms`` [m/s]:
    f22 is Kalker's at the loaded wagon's static wheel load, scaled by (Q / Q_loaded)^(2/3)
    to this wagon's static wheel load Q (as the truth's contact scales it)."""
    q_ref = float(wagon.with_load("loaded").static_wheel_load)
    f22 = float(wagon.creep_lateral) * (float(wagon.static_wheel_load) / q_ref) ** (2.0 / 3.0)
    return float(wagon.wheelset.mass) * np.asarray(speed_ms, dtype=float) / (2.0 * f22)


def primary_lateral_hz(wagon: WagonParameters) -> float:
    """The wheelset's lateral mode on its two primary pads, √(2 k_py / m_w) / 2π [Hz]."""
    return math.sqrt(2.0 * float(wagon.primary_lateral_stiffness)
                     / float(wagon.wheelset.mass)) / (2.0 * math.pi)


def lateral_decay_rate(wagon: WagonParameters, speed_ms: float) -> float:
    """The rate [1/s] at which :func:`wheelset_lateral` forgets at the speed ``speed_ms``
    [m/s] (the chunked inversion's overlap): the slower of the creep's relaxation and the
    high-pass's slowest poles."""
    creep = 1.0 / float(creep_relaxation_time(speed_ms, wagon))
    highpass = 2.0 * math.pi * primary_lateral_hz(wagon) * math.sin(math.pi / 4.0)
    return min(creep, highpass)


@njit(cache=True)
def _relaxed_roll(ab, wheels, two_yp, dt, tau, scale, out):
    """``scale`` times each wheelset's roll acceleration φ̈ = (a_l − a_r) / (2 y_p) (wheels
    (k, 2) the columns of ``ab``), through the first-order lag ẋ = (φ̈ − x) / τ with the
    input held first-order between samples (exact for a piecewise-linear φ̈; τ at a step: the
    mean of its ends'; ``tau`` (1,) at a constant speed, else (n,)), started at rest on the
    first sample, into ``out`` (n, k)."""
    n, k = ab.shape[0], wheels.shape[0]
    ta = tau[0]
    a = np.exp(-dt / ta)
    b = ta / dt * (1.0 - a)
    x = np.empty(k)
    for c in range(k):
        x[c] = (ab[0, wheels[c, 0]] - ab[0, wheels[c, 1]]) / two_yp
        out[0, c] = scale * x[c]
    for t in range(n - 1):
        if tau.shape[0] > 1:
            ta = 0.5 * (tau[t] + tau[t + 1])
            a = np.exp(-dt / ta)
            b = ta / dt * (1.0 - a)
        for c in range(k):
            u0 = (ab[t, wheels[c, 0]] - ab[t, wheels[c, 1]]) / two_yp
            u1 = (ab[t + 1, wheels[c, 0]] - ab[t + 1, wheels[c, 1]]) / two_yp
            x[c] = a * x[c] + (1.0 - b) * u1 + (b - a) * u0
            out[t + 1, c] = scale * x[c]


def pitch_decay_rate(wagon: WagonParameters) -> float:
    """The rate [1/s] at which :func:`sideframe_pitch` forgets: ζω = c_p L_w² / J_sf (the
    chunked inversion's overlap)."""
    return (float(wagon.primary_vertical_damping) * float(wagon.half_wheelbase) ** 2
            / float(wagon.sideframe.iyy))


def bogie_equilibrium(fss_z: np.ndarray, acc_sideframe_z: np.ndarray, acc_axlebox_z: np.ndarray,
                      wagon: WagonParameters, fss_y: np.ndarray | None = None,
                      acc_sideframe_y: np.ndarray | None = None,
                      axlebox_z: np.ndarray | None = None,
                      pitch: np.ndarray | None = None,
                      wheelset_y: np.ndarray | None = None) -> dict:
    """PS and WR forces per wheel (w1l … w4r) from equilibrium.

    Parameters
    ----------
    fss_z : array (n, 4)  Nest forces b1l … b2r [N, compression +]
    acc_sideframe_z : array (n, 4)  [m/s²]
    acc_axlebox_z : array (n, 8)  [m/s²]
    wagon : WagonParameters
    fss_y : array (n, 4) or None  Lateral nest forces on the bolsters [N]
    acc_sideframe_y : array (n, 4) or None  [m/s²]
    axlebox_z : array (n, 8) or None  Axlebox heights [m] (double-integrated), for the roll
        moment of the primary roll stiffness: each sideframe rolls with the mean of its two
        wheelsets (as in :mod:`inverse.bogie`) and each axlebox passes k_pr (φ_sf − φ_w) to its
        wheelset; None leaves it out
    pitch : array (n, 4) or None  Each sideframe's pitch as 2 L_w θ̈_sf [m/s²]
        (:func:`sideframe_pitch`); None: its axleboxes' own a_f − a_r (a rigid primary)
    wheelset_y : array (n, 4) or None  Each wheelset's lateral acceleration [m/s²]
        (:func:`wheelset_lateral`) in its lateral balance; None: its sideframes' mean (with
        lateral signals), nothing (without)

    Returns
    -------
    dict with ``ps_z``, ``wr_z`` (n, 8) and, with lateral signals, ``ps_y``, ``wr_y`` (n, 8) [N];
    ``wr_z`` ≥ 0 (a lifted wheel carries no load)
    """
    n = fss_z.shape[0]
    lateral = fss_y is not None
    params = np.array([wagon.gravity, wagon.sideframe.mass, wagon.sideframe.iyy,
                       wagon.wheelset.mass, wagon.wheelset.ixx, wagon.half_wheelbase,
                       wagon.sideframe_y, wagon.contact_half_distance, wagon.wheel_radius,
                       wagon.primary_roll_stiffness, wagon.conicity])
    none = np.zeros((n, 0))

    def arr(x):
        return none if x is None else np.ascontiguousarray(x, dtype=float)

    ab = arr(acc_axlebox_z)
    if pitch is None:
        pitch = _axlebox_pitch(ab)
    ps, wr = output_array((8, n)), output_array((8, n))
    ps_y, wr_y = output_array((8, n if lateral else 0)), output_array((8, n if lateral else 0))
    _equilibrium(arr(fss_z), arr(acc_sideframe_z), ab, arr(fss_y), arr(acc_sideframe_y),
                 arr(axlebox_z), arr(pitch), arr(wheelset_y), lateral, _NEST_WHEELS,
                 _WHEELSET_WHEELS, params, ps, wr, ps_y, wr_y)
    # the wheel-rail contact cannot pull: where the balance asks for a negative wheel load the
    # wheel has lifted and carries none (the balance's error, not a force)
    np.maximum(wr, 0.0, out=wr)
    out = {"ps_z": ps.T, "wr_z": wr.T}
    if lateral:
        out["ps_y"] = ps_y.T
        out["wr_y"] = wr_y.T
    return out


_NEST_WHEELS = np.array(ch.NEST_WHEEL_INDEX, dtype=np.int64)
_WHEELSET_WHEELS = np.array(ch.WHEELSET_WHEELS, dtype=np.int64)


@njit(cache=True, error_model="numpy")
def _equilibrium(fss_z, acc_sz, acc_ab, fss_y, acc_sy, z_ab, pitch, acc_wy, lateral,
                 nest_wheels, wheelset_wheels, params, ps, wr, ps_y, wr_y):
    """:func:`bogie_equilibrium` sample by sample (arrays with 0 columns: not given; ``pitch``
    (n, 4) each sideframe's 2 L_w θ̈; ``acc_wy`` (n, 4) each wheelset's lateral acceleration);
    params
    g, m_sf, J_sf, m_w, J_wx, L_w, y_p, B, r0, k_pr, conicity [SI]. Writes ps_z, wr_z, ps_y,
    wr_y by wheel, every element, into ``ps``, ``wr``, ``ps_y``, ``wr_y`` (8, n): each wheel's
    force contiguous, as the output table holds it (the lateral ones (8, 0) without
    ``lateral``), allocated by the caller (:func:`inverse.integration.output_array`). The
    divisors are the wagon's lengths (positive, checked where the wagon is made), so the loop
    runs without zero-division checks (numba's numpy error model: the same numbers)."""
    g, msf, jsf, mw, jwx, lw, yp, bc, r0, k_pr, conicity = params
    n = fss_z.shape[0]
    roll_moment = np.zeros(4)
    phi = np.empty(4)
    has_sy = acc_sy.shape[1] > 0
    has_wy = acc_wy.shape[1] > 0
    for t in range(n):
        if z_ab.shape[1] > 0:
            # each sideframe rolls with the mean of its two wheelsets; each axlebox passes
            # k_pr (φ_sf − φ_w) to its wheelset
            for k in range(4):
                phi[k] = (z_ab[t, wheelset_wheels[k, 0]] - z_ab[t, wheelset_wheels[k, 1]]) / (
                    2 * yp)
            for i in range(2):
                phi_sf = 0.5 * (phi[2 * i] + phi[2 * i + 1])
                for j in range(2):
                    roll_moment[2 * i + j] = 2.0 * k_pr * (phi_sf - phi[2 * i + j])
        for i in range(2):
            for s in range(2):
                nest = 2 * i + s
                wf, wrr = nest_wheels[nest, 0], nest_wheels[nest, 1]
                total = fss_z[t, nest] + msf * (acc_sz[t, nest] + g)
                moment = jsf * pitch[t, nest] / (4 * lw * lw)
                ps[wf, t] = 0.5 * total + moment
                ps[wrr, t] = 0.5 * total - moment
                if lateral:
                    ay = acc_sy[t, nest] if has_sy else 0.0
                    ps_y[wf, t] = ps_y[wrr, t] = 0.5 * (fss_y[t, nest] + msf * ay)
            for j in range(2):
                k = 2 * i + j
                wl, wrt = wheelset_wheels[k, 0], wheelset_wheels[k, 1]
                al, ar = acc_ab[t, wl], acc_ab[t, wrt]
                total = ps[wl, t] + ps[wrt, t] + mw * (0.5 * (al + ar) + g)
                # the rails' lateral force on the wheelset: its own inertia (its sideframes'
                # acceleration where its own is not given) and, with lateral signals, the
                # primary's lateral forces
                if has_wy:
                    ay = acc_wy[t, k]
                elif lateral and has_sy:
                    ay = 0.5 * (acc_sy[t, 2 * i] + acc_sy[t, 2 * i + 1])
                else:
                    ay = 0.0
                creep_y = mw * ay
                if lateral:
                    creep_y += ps_y[wl, t] + ps_y[wrt, t]
                diff = (jwx * (al - ar) / (2 * yp) + yp * (ps[wl, t] - ps[wrt, t])
                        - r0 * creep_y - roll_moment[k]) / bc
                wr[wl, t] = 0.5 * (total + diff)
                wr[wrt, t] = 0.5 * (total - diff)
                if lateral:
                    # the balance's force is the rails' whole lateral force on the wheelset:
                    # the creep forces (shared equally) and the normal forces' lateral parts,
                    # which the tread's cone angle tilts inwards (−λ Q_l, +λ Q_r; see
                    # inverse.bogie): each wheel's is ½ (ΣF_Cy ∓ λ (Q_l + Q_r))
                    wr_y[wl, t] = 0.5 * (creep_y - conicity * total)
                    wr_y[wrt, t] = 0.5 * (creep_y + conicity * total)
