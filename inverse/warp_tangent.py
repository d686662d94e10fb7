"""The warp's tangent: how the nest forces' warp moves with small changes of what it is given,
along one nominal friction history.

:func:`inverse.warp.nest_warp` solves, per sample, the compatibility of the two bogies' roll
compliances for T_1 with each nest's Coulomb wedges sticking or sliding, and carries the nests'
states on. Along that nominal solution the map from its inputs (twist, T_1 + T_2, nest sums,
bowl loads, the sideframes' roll) and parameters (static nest load, nest stiffness, the wedge
law, the gravitational roll stiffness) to the warp is piecewise linear: where a nest's wedges
stick its compression moves with the stuck stiffness k + k_s (and with the state the last slide
left), where they slide with the friction level's slope k (1 ± μ); only the bolster's roll on
its centre plate is smooth and nonlinear (the rim lifts, the side bearers bear), taken by its
local slope. :func:`warp_path` runs the nominal warp once and records, per sample, each nest's
state and branch and the bolster's slopes; :func:`linearised_warp` then gives the warp for other
inputs as the nominal plus the tangent times the change, one pass of a few multiply-adds per
sample instead of a root search per sample. It is exact to first order in the change; where a
change is large enough to move a stick/slip switch, the perturbed history differs from the
tangent's within the switch's shift (a second-order term for a small change).

Used by ``kalman``'s bands, whose terms are small perturbations of its own estimate
(:func:`inverse.kalman.estimate_forces`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from .warp import _bolster_roll, _nest_compression, _warp_loop, warp_arguments

ELASTIC, STICK, SLIDE_DOWN, SLIDE_UP = 0, 1, 2, 3
"""A nest's branch at a sample: no wedges, wedges stuck, sliding with the nest compressing
(friction +F_down side), sliding with it extending (−F_up side)."""

_FIXED = (6, 9, 10, 11, 12, 13, 14, 19)
"""Entries of :func:`inverse.warp.warp_arguments`' tuple the tangent does not differentiate:
y_n, k_s, the wedge law, k_cb, r_cb, β0, k_sb y_sb², the centre plate's lever λ. A change of these takes the warp solved
afresh: the wedge law's friction limit moves every break-away and every stuck level with it,
and along a history that breaks away every few cycles the first-order change is not the
change (a 1 % higher μ_w: the tangent's warp change off the true one by 40 % RMS on the
test's history, ``tests/test_warp_tangent.py``); of the others only the plate's radius r_cb
is moved by a band term (``band_centre_bowl_radius``), solved afresh as well."""


@dataclass(frozen=True)
class WarpPath:
    """One nominal warp solution with what its tangent needs.

    Attributes
    ----------
    args : tuple  :func:`inverse.warp.warp_arguments` of the nominal
    t1, d : arrays (n,)  T_1 and T_1 + T_2 [N m]
    c, f : arrays (n, 4)  Each nest's compression [m] and wedge friction [N] after each sample
    branch : array (n, 4) int8  Each nest's branch (:data:`ELASTIC` …)
    bolster_slope : array (n, 2, 2)  Each bogie's dβ/dT [rad/(N m)] and dβ/dP [rad/N]
    phi : array (n,)  The car body's roll after each sample [rad]
    """

    args: tuple
    t1: np.ndarray
    d: np.ndarray
    c: np.ndarray
    f: np.ndarray
    branch: np.ndarray
    bolster_slope: np.ndarray
    phi: np.ndarray

    @property
    def warp(self) -> np.ndarray:
        """The nominal warp of the nest forces [N]."""
        return (2.0 * self.t1 - self.d) / self.args[6]


def warp_path(sideframe_z, roll_moment, **kwargs) -> WarpPath:
    """:func:`inverse.warp.nest_warp` (same parameters), recorded for :func:`linearised_warp`."""
    args = warp_arguments(sideframe_z, roll_moment, **kwargs)
    t1, d = _warp_loop(*args)
    c, f, branch, slope, phi = _record(t1, d, *args)
    return WarpPath(args, t1, d, c, f, branch, slope, phi)


def linearised_warp(path: WarpPath, sideframe_z, roll_moment, **kwargs):
    """The warp [N] and T_1 + T_2 [N m] for :func:`inverse.warp.nest_warp`'s inputs (same
    parameters), by ``path``'s tangent: the nominal plus the first-order change in the
    inputs, F0, k and the gravitational roll stiffness. Inputs that change what the tangent
    holds fixed (:data:`_FIXED`, the record's length) take the warp solved afresh."""
    args = warp_arguments(sideframe_z, roll_moment, **kwargs)
    nominal = path.args
    if args[0].shape != nominal[0].shape or any(args[j] != nominal[j] for j in _FIXED):
        t1, d = _warp_loop(*args)
        return (2.0 * t1 - d) / args[6], d
    inputs = [args[j] - nominal[j] for j in range(6)] + [args[17] - nominal[17]]
    params = np.array([args[7] - nominal[7], args[8] - nominal[8], args[18] - nominal[18]])
    dt1, dd = _tangent(path.t1, path.d, path.c, path.f, path.branch, path.bolster_slope,
                       path.phi, *inputs, params, *nominal)
    d = path.d + dd
    return (2.0 * (path.t1 + dt1) - d) / nominal[6], d


@njit(cache=True)
def _record(t1, d, twist, roll_moment, s1, s2, load1, load2, yn, f0, k, ks, wedge, kb, r,
            beta0, k_sb, ring_g, ring_rho, theta1, k_grav, bowl_lever):
    """The nominal friction history replayed from its roots (the warp loop's state update, the
    same operations): each nest's (c, f) and branch after each sample, each bogie's bolster
    slopes dβ/dT and dβ/dP (β is smooth between its rim and side-bearer kinks), the car body's
    roll φ after each sample."""
    n = t1.shape[0]
    c_out = np.empty((n, 4))
    f_out = np.empty((n, 4))
    branch = np.empty((n, 4), dtype=np.int8)
    slope = np.empty((n, 2, 2))
    phi = np.empty(n)
    elastic = wedge[0] <= 0.0 and wedge[1] <= 0.0 and wedge[2] <= 0.0
    c_prev = np.zeros(4)
    f_prev = np.zeros(4)
    beta_1 = 0.0
    for i in range(n):
        for b in range(2):
            tb = t1[i] if b == 0 else d[i] - t1[i]
            sb = s1[i] if b == 0 else s2[i]
            load = load1[i] if b == 0 else load2[i]
            for s in range(2):
                m = 2 * b + s
                fm = 0.5 * (sb + tb / yn) if s == 0 else 0.5 * (sb - tb / yn)
                c, f = _nest_compression(fm, c_prev[m], f_prev[m], f0, k, ks, wedge)
                if elastic:
                    branch[i, m] = ELASTIC
                else:
                    # the stuck trial, as the law computes it: the result is that or a slide
                    stuck = c_prev[m] + (fm - (f0 + k * c_prev[m]) - f_prev[m]) / (k + ks)
                    if c == stuck:
                        branch[i, m] = STICK
                    elif fm - f0 - k * stuck > 0.0:
                        branch[i, m] = SLIDE_DOWN
                    else:
                        branch[i, m] = SLIDE_UP
                c_out[i, m] = c
                f_out[i, m] = f
                c_prev[m] = c
                f_prev[m] = f
            # forward differences from the nominal β (its kinks: the slope beyond them)
            beta = _bolster_roll(tb, load, kb, r, beta0, k_sb, ring_g, ring_rho)
            h_t = 1e-6 * (abs(tb) + abs(load) * r) + 1e-6
            h_p = 1e-6 * abs(load) + 1e-3
            slope[i, b, 0] = (_bolster_roll(tb + h_t, load, kb, r, beta0, k_sb, ring_g,
                                            ring_rho) - beta) / h_t
            slope[i, b, 1] = (_bolster_roll(tb, load + h_p, kb, r, beta0, k_sb, ring_g,
                                            ring_rho) - beta) / h_p
            if b == 0:
                beta_1 = beta
        phi[i] = theta1[i] - (c_prev[0] - c_prev[1]) / (2.0 * yn) - bowl_lever * beta_1
    return c_out, f_out, branch, slope, phi


@njit(cache=True, inline="always")
def _nest_tangent(branch, force, c_prev, f_prev, dc_prev, df_prev, f0, k, ks, wedge, df0, dk):
    """A nest's compression change dc = a dF + e on its branch: returns (a, e) [m/N, m], given
    its nominal force and previous state and the changes of the previous state, F0 and k."""
    if branch == ELASTIC:                         # c = (F − F0) / k
        return 1.0 / k, -df0 / k - (force - f0) * dk / (k * k)
    if branch == STICK:                           # c = c' + (F − F0 − k c' − f') / (k + k_s)
        ke = k + ks
        return 1.0 / ke, (dc_prev + (-df0 - dk * c_prev - k * dc_prev - df_prev) / ke
                          - (force - f0 - k * c_prev - f_prev) * dk / (ke * ke))
    # sliding: c = (u − F0) / k, u = (F − s L) / (1 + μ s)
    s = 1.0 if branch == SLIDE_DOWN else -1.0
    q = 1.0 + wedge[0] * s
    u = (force - s * (wedge[1] if branch == SLIDE_DOWN else wedge[2])) / q
    return 1.0 / (k * q), -df0 / k - (u - f0) * dk / (k * k)


@njit(cache=True)
def _tangent(t1, d, c, f, branch, slope, phi, d_twist, d_roll, d_s1, d_s2, d_load1, d_load2,
             d_theta1, params, twist, roll_moment, s1, s2, load1, load2, yn, f0, k, ks, wedge,
             kb, r, beta0, k_sb, ring_g, ring_rho, theta1, k_grav, bowl_lever):
    """Changes of T_1 and T_1 + T_2 (n,) along the recorded nominal for the input changes
    ``d_*`` (n,) and parameter changes ``params`` (F0, k, k_grav): per sample
    the linearised compatibility A_1 dT_1 + E_1 − (A_2 dT_2 + E_2) = d twist, then each
    nest's state change."""
    n = t1.shape[0]
    df0, dk, dkg = params[0], params[1], params[2]
    dt1_out = np.empty(n)
    dd_out = np.empty(n)
    dc = np.zeros(4)
    df = np.zeros(4)
    a = np.empty(4)
    e = np.empty(4)
    amp = np.empty(2)
    ext = np.empty(2)
    dphi = 0.0
    for i in range(n):
        phi_prev = phi[i - 1] if i > 0 else 0.0
        dd = d_roll[i] - dkg * phi_prev - k_grav * dphi
        for b in range(2):
            tb = t1[i] if b == 0 else d[i] - t1[i]
            sb = s1[i] if b == 0 else s2[i]
            for s in range(2):
                m = 2 * b + s
                fm = 0.5 * (sb + tb / yn) if s == 0 else 0.5 * (sb - tb / yn)
                cp = c[i - 1, m] if i > 0 else 0.0
                fp = f[i - 1, m] if i > 0 else 0.0
                a[m], e[m] = _nest_tangent(branch[i, m], fm, cp, fp, dc[m], df[m], f0, k, ks,
                                           wedge, df0, dk)
            dsb = d_s1[i] if b == 0 else d_s2[i]
            dload = d_load1[i] if b == 0 else d_load2[i]
            al, ar = a[2 * b], a[2 * b + 1]
            amp[b] = (al + ar) / (4.0 * yn * yn) + slope[i, b, 0]
            ext[b] = ((0.5 * dsb * (al - ar) + e[2 * b] - e[2 * b + 1]) / (2.0 * yn)
                      + slope[i, b, 1] * dload)
        dt1 = (d_twist[i] - ext[0] + ext[1] + amp[1] * dd) / (amp[0] + amp[1])
        for b in range(2):
            dtb = dt1 if b == 0 else dd - dt1
            dsb = d_s1[i] if b == 0 else d_s2[i]
            for s in range(2):
                m = 2 * b + s
                sign = 1.0 if s == 0 else -1.0
                dfm = 0.5 * (dsb + sign * dtb / yn)
                dc[m] = a[m] * dfm + e[m]
                df[m] = 0.0 if branch[i, m] == ELASTIC else dfm - df0 - dk * c[i, m] - k * dc[m]
        dphi = (d_theta1[i] - (dc[0] - dc[1]) / (2.0 * yn)
                - bowl_lever * (slope[i, 0, 0] * dt1 + slope[i, 0, 1] * d_load1[i]))
        dt1_out[i] = dt1
        dd_out[i] = dd
    return dt1_out, dd_out
