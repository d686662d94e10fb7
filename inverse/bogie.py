"""The paper's 28-DoF sideframe and wheelset model (equations (1)–(11)), driven by the spring-nest
(SS) forces and the rail heights, solved with Zhai's explicit method, implicit Newmark-β or the
classical Runge–Kutta method.

Degrees of freedom, from static equilibrium, SI, axes x forward, y left, z up (``wagon-data.md``):

- 4 sideframes (bogie i = 1, 2; side l = +y, r = −y): lateral v, vertical w, pitch θ (about y;
  a point x ahead of the centre moves by −x θ),
- 4 wheelsets (i, j = front, rear): lateral v, vertical w, roll φ (about x; the left side rises by
  y φ), yaw ψ (about z).

Elements:

- primary suspension per axlebox (at x = ±L_w, y = ±y_sf): Kelvin–Voigt vertically
  (k_pz, c_pz; linear both ways as in the paper, or, ``unilateral=True``, compression-only as
  the adapter pad is, so that a lifted axlebox hangs free), springs laterally (k_py) and
  longitudinally (k_px, at the height H = r0 − z_sf of the axle above the sideframe centre,
  which gives the H_wSf term of eq. (1));
- primary roll stiffness k_pr per axlebox (``WagonParameters.primary_roll_stiffness``; not in
  eqs. (1)–(4), ``primary_roll=False`` drops it): each sideframe rolls against its two axle
  bearings; its roll inertia (79 kg m²) is small against 2 k_pr, so its roll is quasi-static, the
  mean of its two wheelsets' rolls, and each axlebox passes k_pr (φ_sf − φ_w) to its wheelset
  (the two wheelsets of a bogie, rolled differently by a cross level, load each other's wheels);
- Hertz contact, eq. (5): Q = C_H δ^{3/2}, δ = δ0 + μ(x) − (w ± B φ), zero when the wheel lifts;
  δ0 is the static compression at the nominal wheel load, μ the rail height under the wheel;
- Kalker linear creep, eq. (6), coefficients scaled by (Q/Q0)^{2/3} (``wagon-data.md``), with the
  Johnson–Vermeulen saturation, eqs. (7)–(10);
- wheelset gyroscopic moments ± J_spin (V/r0) (φ̇, ψ̇) of eq. (4) (the paper writes J_Wx; the spin
  inertia of a wheelset is about its axle, the y axis: J_Wy = 98.5 kg m², Appendix 1);
- the SS forces act on each sideframe centre: vertical (compression +, so they push the sideframe
  down; ``unilateral=True``: a negative one, a slack nest, is taken as 0), lateral (the force of the nest on the bolster, so −F on the sideframe); gravity on every
  body.

Recorded per wheel (w1l, w1r, …, w4r): the primary vertical force (compression +), the primary
lateral force on the sideframe (+y), the wheel load Q and the lateral force of the rail on the
wheel (+y): creep force plus the lateral part of the normal force, which the tread's cone angle
(tan γ = λ) tilts inwards (−λ Q on the left wheel, +λ Q on the right: it cancels on a wheelset
with equal loads and gives the gravitational stiffness otherwise).

Limits: sideframe roll only quasi-static (above; its own roll mode on 2 k_pr is at ≈ 25 Hz, the
nest's roll stiffness against the bolster is left out), no sideframe yaw, no lateral clearances,
no gravitational (contact-angle) stiffness, spin creep ignored (as in the paper); the primary
lateral and longitudinal springs are linear.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from scenarios.errors import ScenarioError
from scenarios.wagon import WagonParameters

from .checks import DIVERGED_ADVICE
from .integration import (RK4_REACH, ZHAI_PHI, ZHAI_PSI, interp_rows, newmark_step,
                          rk4_substeps, substeps, zhai_substeps)

NDOF = 28
N_IN = 16      # inputs: F_ss,z (4 nests), F_ss,y (4 nests), rail heights (8 wheels)
N_REC = 32     # records: PS z (8), PS y (8), WR z (8), WR y (8)

# Newton refresh rules of the implicit Newmark integrator (solve_newmark)
JACOBIAN_PERTURBATION_M = 1e-9
"""Displacement perturbation [m] of the finite-difference Jacobian columns."""
NEWTON_SLOW_ITERATIONS = 3
"""An iteration count beyond which the (modified Newton) Jacobian is rebuilt."""
JACOBIAN_MAX_AGE_STEPS = 200
"""Steps after which the Jacobian is rebuilt even while Newton converges fast."""

# named blocks of the input (n, N_IN) and record (n, N_REC) arrays
IN_SS_Z, IN_SS_Y, IN_TRACK_Z = slice(0, 4), slice(4, 8), slice(8, 16)
REC_PS_Z, REC_PS_Y, REC_WR_Z, REC_WR_Y = slice(0, 8), slice(8, 16), slice(16, 24), slice(24, 32)

# parameter vector layout
(P_MSF, P_JSF, P_MW, P_JWX, P_JWSPIN, P_JWZ, P_LW, P_YP, P_B, P_R0, P_H, P_KPZ, P_CPZ, P_KPY,
 P_KPX, P_FP0, P_CH, P_DELTA0, P_FX, P_FY, P_MU, P_LAMBDA, P_V, P_G, P_CREEP,
 P_KPR, P_UNILATERAL) = range(27)
N_PAR = 27


def parameters(wagon: WagonParameters, speed_ms: float, creep: bool = True,
               primary_roll: bool = True, unilateral: bool = False) -> np.ndarray:
    """The model's parameter vector from the nominal wagon (``scenarios.wagon``).

    Parameters
    ----------
    wagon : WagonParameters  Nominal parameter set
    speed_ms : float  Wagon speed V [m/s]
    creep : bool  Include creep forces (False: vertical-only checks)
    primary_roll : bool  Include the primary roll stiffness (sideframe roll against the axle
        bearings); False gives the paper's eqs. (1)–(4) exactly
    unilateral : bool  Compression-only primary pads and nest inputs (:func:`accelerations`);
        False: the paper's linear primary, which pulls an axlebox that lifts
    """
    p = np.zeros(N_PAR)
    p[P_MSF] = wagon.sideframe.mass
    p[P_JSF] = wagon.sideframe.iyy
    p[P_MW] = wagon.wheelset.mass
    p[P_JWX] = wagon.wheelset.ixx
    p[P_JWSPIN] = wagon.wheelset.iyy
    p[P_JWZ] = wagon.wheelset.izz
    p[P_LW] = wagon.half_wheelbase
    p[P_YP] = wagon.sideframe_y
    p[P_B] = wagon.contact_half_distance
    p[P_R0] = wagon.wheel_radius
    p[P_H] = wagon.wheel_radius - wagon.sideframe.z
    p[P_KPZ] = wagon.primary_vertical_stiffness
    p[P_CPZ] = wagon.primary_vertical_damping
    p[P_KPY] = wagon.primary_lateral_stiffness
    p[P_KPX] = wagon.primary_longitudinal_stiffness
    p[P_FP0] = wagon.static_primary_load
    p[P_CH] = wagon.hertz_coefficient
    p[P_DELTA0] = wagon.hertz_static_compression
    p[P_FX] = wagon.creep_longitudinal
    p[P_FY] = wagon.creep_lateral
    p[P_MU] = wagon.friction_coefficient
    p[P_LAMBDA] = wagon.conicity
    p[P_V] = speed_ms
    p[P_G] = wagon.gravity
    p[P_CREEP] = 1.0 if creep else 0.0
    p[P_KPR] = wagon.primary_roll_stiffness if primary_roll else 0.0
    p[P_UNILATERAL] = 1.0 if unilateral else 0.0
    return p


def highest_frequency(wagon: WagonParameters) -> float:
    """Estimate of ω_max [rad/s]: wheelset roll on the Hertz contacts and primary springs."""
    kh = wagon.hertz_static_stiffness
    b, yp = wagon.contact_half_distance, wagon.sideframe_y
    kp = wagon.primary_vertical_stiffness
    w_roll = math.sqrt((2 * kh * b * b + 2 * kp * yp * yp) / wagon.wheelset.ixx)
    w_bounce = math.sqrt((2 * kh + 2 * kp) / wagon.wheelset.mass)
    w_pitch = math.sqrt(2 * kp * wagon.half_wheelbase ** 2 / wagon.sideframe.iyy)
    return max(w_roll, w_bounce, w_pitch)


def creep_rate(wagon: WagonParameters, speed_ms: float) -> float:
    """Decay rate σ [1/s] of the fastest creep-damped motion at the nominal wheel load: the
    wheelset yaw on its longitudinal creep, 2 f11 B² / (V J_Wz), or its lateral motion on the
    lateral creep, 2 f22 / (V m_W). Real and inversely proportional to the speed: the largest
    eigenvalue of the model below ≈ 70 km/h (2611 1/s at 60 km/h, against ω_max ≈ 2190 rad/s)."""
    b = wagon.contact_half_distance
    yaw = 2.0 * wagon.creep_longitudinal * b * b / (speed_ms * wagon.wheelset.izz)
    lateral = 2.0 * wagon.creep_lateral / (speed_ms * wagon.wheelset.mass)
    return max(yaw, lateral)


RK4_LOAD_MARGIN = 2.0
"""Wheel load, in static loads Q0, up to which :func:`rk4_stable_step` keeps the Runge–Kutta
method stable: the creep coefficients grow as (Q/Q0)^(2/3), the Hertz stiffness as
(Q/Q0)^(1/3) (FRA Class 3 at 60 km/h reaches ≈ 1.7 Q0)."""


def rk4_stable_step(wagon: WagonParameters, speed_ms: float) -> float:
    """Largest step [s] of the classical Runge–Kutta method on this model: h ρ ≤ 2.6
    (``integration.RK4_REACH``) for the fastest eigenvalue ρ = max(ω_max (2)^(1/6),
    σ_creep (2)^(2/3)) at wheel loads up to :data:`RK4_LOAD_MARGIN` Q0: 6.3e-4 s at 60 km/h,
    1.0e-4 s at 10 km/h."""
    rho = max(highest_frequency(wagon) * RK4_LOAD_MARGIN ** (1.0 / 6.0),
              creep_rate(wagon, speed_ms) * RK4_LOAD_MARGIN ** (2.0 / 3.0))
    return RK4_REACH / rho


@njit(cache=True, inline="always", error_model="numpy")
def _saturate(fx, fy, ex, ey, mun):
    """Johnson–Vermeulen saturation of the linear creep forces, eqs. (7)–(10): the resultant
    |f| = μN r scaled to μN (r − r²/3 + r³/27) for r = |f|/(μN) ≤ 3, each component by the same
    factor (1 − r/3 + r²/27); beyond, complete slip against the creepage."""
    if mun <= 0.0:
        return 0.0, 0.0
    r = math.sqrt(fx * fx + fy * fy) / mun
    if r <= 3.0:
        gain = 1.0 - r * (1.0 / 3.0 - r * (1.0 / 27.0))
        return fx * gain, fy * gain
    e = math.sqrt(ex * ex + ey * ey)
    if e <= 0.0:
        return 0.0, 0.0
    # complete slip: the force opposes the creepage, magnitude mu_k N (eq. (10))
    return -ex / e * mun, -ey / e * mun


@njit(cache=True, inline="always")
def _primary_vertical(spring, damper, unilateral):
    """Vertical force of a primary pad [N], compression +: the spring's F_p0 − k_pz Δz minus
    the damper's c_pz Δż. Linear both ways (the paper's) unless ``unilateral``; then, as the
    truth's adapter (``forward/laws.py``, one-sided contact), zero while the pad's compression
    F_p0 / k_pz − Δz is negative (the axlebox has lifted off the pad) and never pulling while
    it is closed: max(0, spring − damper). The preload F_p0 is the static wheelset load, so
    this acts only where an axlebox lifts."""
    force = spring - damper
    if unilateral and (spring <= 0.0 or force < 0.0):
        return 0.0
    return force


@njit(cache=True, error_model="numpy")
def accelerations(q, qd, u, p, acc, rec):
    """Equations of motion (1)–(4): fill ``acc`` (28) and the recorded forces ``rec`` (32).

    ``u`` holds the inputs at this time: F_ss,z (4), F_ss,y (4), rail heights (8); with
    ``P_UNILATERAL`` set the primary pads (:func:`_primary_vertical`) and the vertical nest
    inputs (a nest force below zero is taken as 0: a slack nest) never pull. The hot
    loop of every integrator: divisions by constants are multiplications by their inverses
    and ``error_model="numpy"`` drops the zero-division checks (V > 0 and the masses are
    checked where the parameters are made; a non-finite result is caught after the run).
    """
    msf = p[P_MSF]; jsf = p[P_JSF]; mw = p[P_MW]; jwx = p[P_JWX]; jspin = p[P_JWSPIN]
    jwz = p[P_JWZ]; lw = p[P_LW]; yp = p[P_YP]; bc = p[P_B]; r0 = p[P_R0]; hh = p[P_H]
    kpz = p[P_KPZ]; cpz = p[P_CPZ]; kpy = p[P_KPY]; kpx = p[P_KPX]; fp0 = p[P_FP0]
    # Kalker's f11 (longitudinal) and f22 (lateral), named as in forward/laws.py (the paper's
    # eq. (6) writes f33 for the longitudinal and f11 for the lateral coefficient)
    ch = p[P_CH]; d0 = p[P_DELTA0]; f11 = p[P_FX]; f22 = p[P_FY]; mu = p[P_MU]
    lam = p[P_LAMBDA]; vel = p[P_V]; g = p[P_G]; creep = p[P_CREEP]; kpr = p[P_KPR]
    unilateral = p[P_UNILATERAL] > 0.0
    omega = vel / r0
    inv_d0 = 1.0 / d0
    inv_v = 1.0 / vel
    lam_r0 = lam / r0
    bc_v = bc * inv_v
    inv_mw = 1.0 / mw; inv_jwx = 1.0 / jwx; inv_jwz = 1.0 / jwz
    inv_msf = 1.0 / msf; inv_jsf = 1.0 / jsf
    for i in range(2):
        base = 14 * i
        # sideframe roll, quasi-static: each sideframe sits on the bearings of both wheelsets
        # through the primary roll stiffness k_pr (its roll inertia, 79 kg m², is negligible
        # against 2 k_pr), so it rolls with their mean, and each axlebox passes the moment
        # k_pr (φ_sf − φ_w) to its wheelset
        phi_sf = 0.5 * (q[base + 6 + 2] + q[base + 10 + 2])
        # the sideframe rows of acc first accumulate forces and moments, then are divided
        for s in range(2):
            nest = 2 * i + s
            sb = base + 3 * s
            acc[sb] = -u[4 + nest]                 # reaction of the nest's lateral force
            fss = u[nest]
            if unilateral and fss < 0.0:
                fss = 0.0                          # the coils sit in their seats: no pull
            acc[sb + 1] = -fss - msf * g           # nest compression pushes the sideframe down
            acc[sb + 2] = 0.0
        for j in range(2):
            wb = base + 6 + 4 * j
            vw = q[wb]; ww = q[wb + 1]; phw = q[wb + 2]; psw = q[wb + 3]
            dvw = qd[wb]; dww = qd[wb + 1]; dphw = qd[wb + 2]; dpsw = qd[wb + 3]
            xa = lw if j == 0 else -lw
            fwy = 0.0
            fwz = -mw * g
            mwx = jspin * omega * dpsw + 2.0 * kpr * (phi_sf - phw)
            mwz = -jspin * omega * dphw
            wheelset = 2 * i + j
            for s in range(2):
                sgn = 1.0 if s == 0 else -1.0
                sb = base + 3 * s
                vs = q[sb]; ws = q[sb + 1]; th = q[sb + 2]
                dws = qd[sb + 1]; dth = qd[sb + 2]
                # primary vertical (compression +): sideframe point minus axlebox point
                dz = (ws - xa * th) - (ww + sgn * yp * phw)
                ddz = (dws - xa * dth) - (dww + sgn * yp * dphw)
                fpz = _primary_vertical(fp0 - kpz * dz, cpz * ddz, unilateral)
                # primary lateral, on the sideframe (+y)
                fpy = -kpy * (vs - vw)
                # primary longitudinal deflection: wheelset yaw minus sideframe pitch at axle height
                dx = (-sgn * yp * psw) - hh * th
                fpx_sf = kpx * dx
                acc[sb] += fpy
                acc[sb + 1] += fpz
                acc[sb + 2] += hh * fpx_sf - xa * fpz
                fwz -= fpz
                fwy -= fpy
                mwx -= sgn * yp * fpz
                mwz += sgn * yp * fpx_sf
                # wheel-rail normal force, eq. (5)
                wheel = 2 * wheelset + s
                delta = d0 + u[8 + wheel] - (ww + sgn * bc * phw)
                qn = ch * delta * math.sqrt(delta) if delta > 0.0 else 0.0
                fcx = 0.0
                fcy = 0.0
                if creep > 0.0 and qn > 0.0:
                    ex = -sgn * (lam_r0 * vw + bc_v * dpsw)
                    ey = dvw * inv_v - psw
                    # (Q/Q0)^(2/3) = δ/δ0 exactly, since Q0 = C_H δ0^(3/2) (no cube root)
                    scale = delta * inv_d0
                    fcx, fcy = _saturate(-f11 * scale * ex, -f22 * scale * ey, ex, ey, mu * qn)
                # the normal force is tilted by the tread's cone angle (tan = λ), inwards
                fly = fcy - sgn * lam * qn
                fwz += qn
                fwy += fly
                mwx += sgn * bc * qn + r0 * fly
                mwz += -sgn * bc * fcx - sgn * bc * psw * fly
                rec[wheel] = fpz
                rec[8 + wheel] = fpy
                rec[16 + wheel] = qn
                rec[24 + wheel] = fly
            acc[wb] = fwy * inv_mw
            acc[wb + 1] = fwz * inv_mw
            acc[wb + 2] = mwx * inv_jwx
            acc[wb + 3] = mwz * inv_jwz
        for s in range(2):
            sb = base + 3 * s
            acc[sb] = acc[sb] * inv_msf
            acc[sb + 1] = acc[sb + 1] * inv_msf
            acc[sb + 2] = acc[sb + 2] * inv_jsf


@njit(cache=True)
def solve_newmark(x_in, nsub, dt_in, p, tol, max_iter):
    """Implicit Newmark-β (γ = ½, β = ¼) with Newton iterations on the end accelerations (the
    Jacobian by finite differences, once per step). Returns records, final state and the largest
    number of Newton iterations used."""
    n = x_in.shape[0]
    h = dt_in / nsub
    beta = 0.25; gamma = 0.5
    q = np.zeros(NDOF); qd = np.zeros(NDOF); a = np.zeros(NDOF)
    an = np.zeros(NDOF); qn = np.zeros(NDOF); qdn = np.zeros(NDOF)
    f0 = np.zeros(NDOF); f1 = np.zeros(NDOF)
    jac = np.zeros((NDOF, NDOF))
    u = np.zeros(N_IN)
    rec = np.zeros(N_REC)
    out = np.empty((n, N_REC))
    interp_rows(x_in, 0.0, u)
    accelerations(q, qd, u, p, a, rec)
    out[0, :] = rec
    eps = JACOBIAN_PERTURBATION_M / (beta * h * h)
    worst = 0
    jinv = np.zeros((NDOF, NDOF))
    refresh = True
    age = 0
    da = np.zeros(NDOF)
    for k in range(n - 1):
        for m in range(nsub):
            interp_rows(x_in, k + (m + 1.0) / nsub, u)
            for d in range(NDOF):
                an[d] = a[d]
            converged = False
            for it in range(max_iter):
                for d in range(NDOF):
                    qn[d], qdn[d] = newmark_step(q[d], qd[d], a[d], an[d], h, gamma, beta)
                accelerations(qn, qdn, u, p, f0, rec)
                if refresh:
                    # modified Newton: the Jacobian of the residual a₊ - A(u₊(a₊), v₊(a₊)) by
                    # finite differences, kept while it converges fast
                    for c in range(NDOF):
                        qn[c] += beta * h * h * eps
                        qdn[c] += gamma * h * eps
                        accelerations(qn, qdn, u, p, f1, rec)
                        qn[c] -= beta * h * h * eps
                        qdn[c] -= gamma * h * eps
                        for r in range(NDOF):
                            jac[r, c] = -(f1[r] - f0[r]) / eps
                        jac[c, c] += 1.0
                    jinv[:, :] = np.linalg.inv(jac)
                    refresh = False
                    age = 0
                big = 0.0
                for r in range(NDOF):
                    s_ = 0.0
                    for c in range(NDOF):
                        s_ -= jinv[r, c] * (an[c] - f0[c])
                    da[r] = s_
                for d in range(NDOF):
                    an[d] += da[d]
                    if abs(da[d]) > big:
                        big = abs(da[d])
                if it + 1 > worst:
                    worst = it + 1
                if big * beta * h * h < tol:
                    converged = True
                    break
                if it >= NEWTON_SLOW_ITERATIONS:
                    refresh = True
            age += 1
            if age > JACOBIAN_MAX_AGE_STEPS or not converged:
                refresh = True
            for d in range(NDOF):
                q[d], qd[d] = newmark_step(q[d], qd[d], a[d], an[d], h, gamma, beta)
                a[d] = an[d]
        accelerations(q, qd, u, p, f0, rec)
        out[k + 1, :] = rec
    return out, q, qd, worst


INTEGRATORS = ("zhai", "newmark", "rk4", "auto")
PAPER_STEP = 3.5e-5
"""The paper's largest step for its explicit integration [s]."""
NEWMARK_STEP = 1.0e-3
"""Default step of the implicit Newmark integrator [s] (at most the input step)."""
RK4_STEP = 3.4e-4
"""Default largest step of the Runge–Kutta integrator [s] (3 steps per 1 ms sample): h ω_max
≤ 0.75 for the wheelset roll on its Hertz contacts (ω_max ≈ 2190 rad/s), a phase error of
(h ω)⁵/120 ≈ 2e-3 rad per step; smaller where :func:`rk4_stable_step` requires (below
≈ 70 km/h). Its distance from Zhai's method at 3.5e-5 s: ``benchmarks/bogie_integrators.py``
and ``inverse/README.md``."""


def cheaper_explicit(dt_in: float, wagon: WagonParameters, speed_ms: float) -> tuple[str, dict]:
    """The explicit integrator ("rk4" or "zhai") that takes fewer force evaluations per input
    sample at its default step, with the two counts: Runge–Kutta (4 per step, its step capped by
    :func:`rk4_stable_step`, which shrinks as 1/V with the creep damping) against Zhai's method
    at the paper's step (1 per step). Both give Zhai's answer at 3.5e-5 s to 0.04 % of Q0
    (``benchmarks/bogie_integrators.py``): at 1 kHz 12 against 29 at 60 km/h, 40 against 29 at
    10 km/h."""
    rk4 = 4 * substeps(dt_in, min(RK4_STEP, rk4_stable_step(wagon, speed_ms)))
    zhai = substeps(dt_in, PAPER_STEP)
    return ("rk4" if rk4 <= zhai else "zhai"), {"rk4": rk4, "zhai": zhai}


def simulate_bogies(x_in: np.ndarray, dt_in: float, wagon: WagonParameters, speed_ms: float,
                    integrator: str = "zhai", step: float | None = None, creep: bool = True,
                    primary_roll: bool = True, unilateral: bool = False,
                    newton_tol: float = 1e-13, newton_max_iter: int = 20) -> tuple[np.ndarray, dict]:
    """Solve eq. (11) for the four sideframes and wheelsets.

    Parameters
    ----------
    x_in : array (n, 16)  Inputs on the input time base: F_ss,z b1l b1r b2l b2r [N, compression +],
        F_ss,y b1l … [N], rail heights w1l w1r … w4r [m, up +]
    dt_in : float  Input step [s]
    wagon : WagonParameters  Nominal wagon
    speed_ms : float  V [m/s]
    integrator : str  "zhai" (explicit, ψ = φ = ½), "newmark" (implicit, γ = ½, β = ¼),
        "rk4" (explicit classical Runge–Kutta) or "auto" (rk4 or zhai, whichever takes fewer
        force evaluations per sample at this speed: :func:`cheaper_explicit`)
    step : float or None  Largest internal step [s]; default 3.5e-5 (zhai), 1e-3 (newmark) or
        3.4e-4 but at most :func:`rk4_stable_step` (rk4). The internal step is
        dt_in / ceil(dt_in / step), so the outputs land on the input samples.
    creep : bool  Include creep forces
    primary_roll : bool  Include the primary roll stiffness
    unilateral : bool  Compression-only primary pads and nest inputs (a lifted axlebox hangs
        free); False: the paper's linear primary

    Returns
    -------
    records : array (n, 32)  PS z, PS y, WR z, WR y per wheel (w1l … w4r) [N]
    info : dict  step, sub-steps, integrator, stability margin, Newton iterations
    """
    if integrator not in INTEGRATORS:
        raise ScenarioError(f"integrator = {integrator!r}: must be one of {INTEGRATORS}")
    if not (step is None or step > 0):
        raise ScenarioError(f"step = {step!r}: must be > 0 s")
    if not speed_ms > 0:
        raise ScenarioError(f"speed_ms = {speed_ms!r}: the creepages need a speed > 0 m/s")
    choice = None
    if integrator == "auto":
        integrator, choice = cheaper_explicit(dt_in, wagon, speed_ms)
    if integrator == "rk4":
        stable = rk4_stable_step(wagon, speed_ms)
        if step is not None and dt_in / substeps(dt_in, step) > stable:
            raise ScenarioError(f"step = {step:.3g} s: the Runge–Kutta integrator is stable "
                                f"up to {stable:.3g} s at {speed_ms * 3.6:.0f} km/h (creep "
                                "damping ∝ 1/V); use a smaller step or integrator='newmark'")
        step = min(RK4_STEP, stable) if step is None else step
    elif step is None:
        step = PAPER_STEP if integrator == "zhai" else NEWMARK_STEP
    nsub = substeps(dt_in, step)
    h = dt_in / nsub
    p = parameters(wagon, speed_ms, creep, primary_roll, unilateral)
    x_in = np.ascontiguousarray(x_in, dtype=float)
    wmax = highest_frequency(wagon)
    info = {"integrator": integrator, "step_s": h, "substeps": nsub,
            "h_omega_max": h * wmax,
            "primary": "compression-only" if unilateral else "linear"}
    if choice is not None:
        info["integrator_choice"] = (f"auto: {integrator} (force evaluations per sample: rk4 "
                                     f"{choice['rk4']}, zhai {choice['zhai']})")
    if integrator == "zhai":
        if h * wmax >= 2.0:
            raise ScenarioError(f"step = {h:.3g} s: Zhai's explicit method needs h ω_max < 2 "
                                f"(ω_max ≈ {wmax:.0f} rad/s, so h < {2 / wmax:.3g} s); use a "
                                "smaller step or integrator='newmark'")
        out, _, _ = zhai_substeps(accelerations, x_in, nsub, dt_in, p, np.zeros(NDOF), ZHAI_PSI,
                                  ZHAI_PHI, N_REC, False)
    elif integrator == "rk4":
        out, _, _ = rk4_substeps(accelerations, x_in, nsub, dt_in, p, np.zeros(NDOF), N_REC)
    else:
        out, _, _, worst = solve_newmark(x_in, nsub, dt_in, p, newton_tol, newton_max_iter)
        info["newton_iterations_max"] = int(worst)
    _check_finite(out, dt_in, integrator, h)
    return out, info


def _check_finite(out: np.ndarray, dt_in: float, integrator: str, h: float) -> None:
    """Refuse non-finite records, naming the wheels that are first and the time into the
    record."""
    bad = ~np.isfinite(out)
    if not bad.any():
        return
    row = int(np.argmax(bad.any(axis=1)))
    wheels = sorted({c % 8 for c in np.flatnonzero(bad[row])})
    names = ", ".join(f"w{w // 2 + 1}{'lr'[w % 2]}" for w in wheels)
    raise ScenarioError(f"the bogie model diverged ({integrator}, step {h:.3g} s): its forces "
                        f"at {names} are not finite from {row * dt_in:.4g} s into the record; "
                        f"{DIVERGED_ADVICE}")
