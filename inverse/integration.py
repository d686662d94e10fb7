"""Time integration: the step formulas of Zhai's explicit method and of Newmark-β, the double
integration of a measured acceleration, and its drift control.

Zhai's explicit two-step method (Zhai, IJNME 1996; the paper's "modified Newmark-β", ref. 15)::

    u₊ = u + h v + (½ + ψ) h² a − ψ h² a₋
    v₊ = v + (1 + φ) h a − φ h a₋

with ψ = φ = ½ (ψ = φ = 0 on the first step, where a₋ is unknown). It is explicit: a₊ follows
from the equations of motion at (u₊, v₊). It is conditionally stable, h ω_max < 2 for an
undamped oscillator.

Newmark-β with γ = ½, β = ¼ (average acceleration) is implicit and unconditionally stable::

    u₊ = u + h v + h² (a + a₊) / 4
    v₊ = v + h (a + a₊) / 2

The classical fourth-order Runge–Kutta method on the first-order form (u, v)' = (v, a(u, v, t))
(:func:`rk4_substeps`) is explicit with four evaluations of a per step; it is stable for h λ in
a region that holds the left half-disc |h λ| ≤ 2.6 (h ω < 2.83 on the imaginary axis, h σ < 2.78
on the real one), so unlike Zhai's method it also takes the fast real decay of a damped mode,
and its error falls as h⁴.

For a *measured* acceleration both a and a₊ are known, so Newmark is explicit and exact for an
acceleration that is linear between samples; it is the default for the double integration of
step 1. Drift control: a zero-phase high-pass (Butterworth, applied forwards and backwards) after
each integration, with a cut-off tied to the speed and the longest track wavelength that matters
(:func:`drift_cutoff_hz`).
"""
from __future__ import annotations

import functools
import math

import numpy as np
from numba import njit, types
from scipy import signal as sps

from scenarios.errors import ScenarioError

from .reductions import column_mean

ZHAI_PSI = 0.5
ZHAI_PHI = 0.5

LONGEST_WAVELENGTH_M = 40.0
"""Longest track wavelength [m] whose effect on the spring-nest deflection is kept by default.
The nest deflection responds to the rail height like a second-order high-pass around the car-body
bounce frequency (≈ 2 Hz loaded): a wavelength λ excites at V/λ, and wavelengths much longer than
V / f_bounce move car body and sideframe together. 40 m is the upper end of the band over which
track quality is usually assessed (FRA class RMS, ``wagon-data.md``: 1.524–40 m)."""


@njit(cache=True, inline="always")
def zhai_step(u, v, a, a_prev, h, psi, phi):
    """One step of Zhai's explicit method [same units as u, v, a]; returns (u₊, v₊)."""
    u_new = u + h * v + (0.5 + psi) * h * h * a - psi * h * h * a_prev
    v_new = v + (1.0 + phi) * h * a - phi * h * a_prev
    return u_new, v_new


@njit(cache=True, inline="always")
def newmark_step(u, v, a, a_new, h, gamma=0.5, beta=0.25):
    """One step of Newmark-β given the end acceleration; returns (u₊, v₊)."""
    u_new = u + h * v + h * h * ((0.5 - beta) * a + beta * a_new)
    v_new = v + h * ((1.0 - gamma) * a + gamma * a_new)
    return u_new, v_new


@njit(cache=True)
def interp_rows(x, pos, out):
    """Catmull–Rom cubic interpolation of the rows of ``x`` at fractional row ``pos``: the
    inputs of a model between their samples."""
    n = x.shape[0]
    i = int(math.floor(pos))
    if i >= n - 1:
        i = n - 2
    if i < 0:
        i = 0
    f = pos - i
    i0 = i - 1 if i > 0 else 0
    i3 = i + 2 if i + 2 < n else n - 1
    for c in range(x.shape[1]):
        p0 = x[i0, c]; p1 = x[i, c]; p2 = x[i + 1, c]; p3 = x[i3, c]
        out[c] = p1 + 0.5 * f * (p2 - p0 + f * (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3
                                                + f * (3.0 * (p1 - p2) + p3 - p0)))


@njit(cache=True, inline="always")
def _catmull_rom_coefficients(x_in, k, c1, c2, c3):
    """The cubic coefficients of :func:`interp_rows` on the interval (k, k + 1):
    x(k + f) = x_k + f (c1 + f (c2 + f c3)) / 2."""
    n = x_in.shape[0]
    i0 = k - 1 if k > 0 else 0
    i3 = k + 2 if k + 2 < n else n - 1
    for c in range(x_in.shape[1]):
        p0 = x_in[i0, c]; p1 = x_in[k, c]; p2 = x_in[k + 1, c]; p3 = x_in[i3, c]
        c1[c] = p2 - p0
        c2[c] = 2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3
        c3[c] = 3.0 * (p1 - p2) + p3 - p0


@njit(cache=True, inline="always")
def _catmull_rom_at(x_in, k, f, c1, c2, c3, u):
    """The inputs at the fraction f of the interval (k, k + 1) into ``u``."""
    for c in range(x_in.shape[1]):
        u[c] = x_in[k, c] + 0.5 * f * (c1[c] + f * (c2[c] + f * c3[c]))


def output_array(shape: tuple[int, ...]) -> np.ndarray:
    """An uninitialised float array for a compiled loop to fill. The large outputs of the
    passes are allocated here, by numpy, not inside the loops: numpy asks the kernel for huge
    pages for a large array, where an array of a long record allocated inside a loop (38 MB for
    600 s of eight channels, above the allocator's threshold for reusing freed memory) is
    faulted in 4 kB page by page on every call: the bogie balance's four (8, 600 000) outputs
    took 150 ms allocated in its loop, 33 ms allocated by numpy, 17 ms to fill when already
    faulted in (kalman with its bands calls it 25 times). The 28-DoF integrators keep theirs:
    their force evaluations, not their pages, set their cost (the same CPU either way on
    600 s)."""
    return np.empty(shape)


_VEC = types.float64[::1]
FORCE_LAW = types.FunctionType(types.void(_VEC, _VEC, _VEC, _VEC, _VEC, _VEC))
"""Type of a model's equations of motion for :func:`zhai_substeps`, ``forces(q, v, u, p, acc,
rec)``: fill the accelerations ``acc`` and the recorded forces ``rec`` at the state (q, v) and
the inputs ``u`` (every array 1-D, contiguous; p the model's parameter vector)."""


@njit(types.Tuple((types.float64[:, ::1], _VEC, _VEC))(
    FORCE_LAW, types.float64[:, ::1], types.int64, types.float64, _VEC, _VEC, types.float64,
    types.float64, types.int64, types.boolean), cache=True)
def zhai_substeps(forces, x_in, nsub, dt_in, p, q0, psi, phi, n_rec, exact_at_samples):
    """Zhai's explicit method on a model, ``nsub`` steps per input sample, from rest at ``q0``.

    The inputs between samples are interpolated (:func:`interp_rows`); at the samples
    themselves they are taken as given with ``exact_at_samples``, else interpolated there too
    (equal but for round-off at the last sample). ψ = φ = 0 on the first step. Returns the
    records at the samples (n, n_rec) and the final state (q, v)."""
    n = x_in.shape[0]
    ndof = q0.shape[0]
    h = dt_in / nsub
    q = q0.copy(); v = np.zeros(ndof)
    a = np.zeros(ndof); a_prev = np.zeros(ndof)
    nu = x_in.shape[1]
    u = np.zeros(nu)
    c1 = np.empty(nu); c2 = np.empty(nu); c3 = np.empty(nu)
    rec = np.zeros(n_rec)
    out = np.empty((n, n_rec))
    interp_rows(x_in, 0.0, u)
    forces(q, v, u, p, a, rec)
    out[0, :] = rec
    first = True
    for k in range(n - 1):
        # interp_rows on the interval (k, k + 1), its coefficients once per sample
        _catmull_rom_coefficients(x_in, k, c1, c2, c3)
        for m in range(nsub):
            ps = 0.0 if first else psi
            ph = 0.0 if first else phi
            for d in range(ndof):
                q[d], v[d] = zhai_step(q[d], v[d], a[d], a_prev[d], h, ps, ph)
                a_prev[d] = a[d]
            first = False
            if m == nsub - 1 and (exact_at_samples or k + 2 < n):
                u[:] = x_in[k + 1, :]          # interp_rows at a sample (but the last)
            else:
                _catmull_rom_at(x_in, k, (k + (m + 1.0) / nsub) - k, c1, c2, c3, u)
            forces(q, v, u, p, a, rec)
        out[k + 1, :] = rec
    return out, q, v


RK4_REACH = 2.6
"""Radius of the left half-disc of h λ inside the stability region of the classical
Runge–Kutta method (|R(z)| ≤ 0.98 on its rim)."""


@njit(types.Tuple((types.float64[:, ::1], _VEC, _VEC))(
    FORCE_LAW, types.float64[:, ::1], types.int64, types.float64, _VEC, _VEC, types.int64),
    cache=True)
def rk4_substeps(forces, x_in, nsub, dt_in, p, q0, n_rec):
    """The classical Runge–Kutta method on a model, ``nsub`` steps per input sample, from rest
    at ``q0``: four evaluations of the accelerations per step (the last one, at the step's end,
    is also the first of the next). The inputs are interpolated (:func:`interp_rows`) at the
    half and whole steps, and taken as given at the samples. Returns the records at the samples
    (n, n_rec) and the final state (q, v)."""
    n = x_in.shape[0]
    ndof = q0.shape[0]
    h = dt_in / nsub
    q = q0.copy(); v = np.zeros(ndof)
    a1 = np.zeros(ndof); a2 = np.zeros(ndof); a3 = np.zeros(ndof); a4 = np.zeros(ndof)
    qs = np.zeros(ndof); v2 = np.zeros(ndof); v3 = np.zeros(ndof); v4 = np.zeros(ndof)
    nu = x_in.shape[1]
    u = x_in[0, :].copy()
    c1 = np.empty(nu); c2 = np.empty(nu); c3 = np.empty(nu)
    rec = np.zeros(n_rec)
    out = np.empty((n, n_rec))
    forces(q, v, u, p, a1, rec)
    out[0, :] = rec
    for k in range(n - 1):
        _catmull_rom_coefficients(x_in, k, c1, c2, c3)
        for m in range(nsub):
            _catmull_rom_at(x_in, k, (m + 0.5) / nsub, c1, c2, c3, u)
            for d in range(ndof):
                qs[d] = q[d] + 0.5 * h * v[d]
                v2[d] = v[d] + 0.5 * h * a1[d]
            forces(qs, v2, u, p, a2, rec)
            for d in range(ndof):
                qs[d] = q[d] + 0.5 * h * v2[d]
                v3[d] = v[d] + 0.5 * h * a2[d]
            forces(qs, v3, u, p, a3, rec)
            if m == nsub - 1:
                u[:] = x_in[k + 1, :]
            else:
                _catmull_rom_at(x_in, k, (m + 1.0) / nsub, c1, c2, c3, u)
            for d in range(ndof):
                qs[d] = q[d] + h * v3[d]
                v4[d] = v[d] + h * a3[d]
            forces(qs, v4, u, p, a4, rec)
            for d in range(ndof):
                q[d] += h / 6.0 * (v[d] + 2.0 * (v2[d] + v3[d]) + v4[d])
                v[d] += h / 6.0 * (a1[d] + 2.0 * (a2[d] + a3[d]) + a4[d])
            forces(q, v, u, p, a1, rec)
        out[k + 1, :] = rec
    return out, q, v


@njit(cache=True)
def _integrate_newmark(acc, h, u0, v0):
    """Newmark (γ = ½, β = ¼) over each column of acc (n, k), all columns in one pass."""
    n, k = acc.shape
    u = np.empty((n, k))
    v = np.empty((n, k))
    u[0, :] = u0
    v[0, :] = v0
    for i in range(n - 1):
        for c in range(k):
            u[i + 1, c], v[i + 1, c] = newmark_step(u[i, c], v[i, c], acc[i, c], acc[i + 1, c],
                                                    h, 0.5, 0.25)
    return u, v


@njit(cache=True)
def _integrate_zhai(acc, h, u0, v0, psi, phi):
    """Zhai's method over each column of acc (n, k), ψ = φ = 0 on the first step."""
    n, k = acc.shape
    u = np.empty((n, k))
    v = np.empty((n, k))
    u[0, :] = u0
    v[0, :] = v0
    for i in range(n - 1):
        for c in range(k):
            if i == 0:
                u[1, c], v[1, c] = zhai_step(u[0, c], v[0, c], acc[0, c], acc[0, c], h, 0.0, 0.0)
            else:
                u[i + 1, c], v[i + 1, c] = zhai_step(u[i, c], v[i, c], acc[i, c], acc[i - 1, c],
                                                     h, psi, phi)
    return u, v


def _integrate(acc2d: np.ndarray, dt: float, scheme: str, u0: float, v0: float):
    """The compiled integration of the columns of ``acc2d`` (n, k) by ``scheme``."""
    if scheme == "newmark":
        return _integrate_newmark(acc2d, float(dt), float(u0), float(v0))
    if scheme == "zhai":
        return _integrate_zhai(acc2d, float(dt), float(u0), float(v0), ZHAI_PSI, ZHAI_PHI)
    raise ScenarioError(f"integration scheme = {scheme!r}: must be 'newmark' or 'zhai'")


def integrate_acceleration(acc: np.ndarray, dt: float, scheme: str = "newmark",
                           u0: float = 0.0, v0: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Velocity and displacement of a sampled acceleration, without drift control.

    Parameters
    ----------
    acc : array  Acceleration samples [m/s²], uniform step
    dt : float  Sample step [s]
    scheme : str  "newmark" (γ = ½, β = ¼: exact for piecewise-linear acceleration) or "zhai"
        (explicit, ψ = φ = ½, the paper's)
    u0, v0 : float  Initial displacement [m] and velocity [m/s]

    Returns
    -------
    (u, v) : arrays  Displacement [m] and velocity [m/s] at the samples
    """
    acc = np.ascontiguousarray(acc, dtype=float)
    u, v = _integrate(acc.reshape(acc.shape[0], 1), dt, scheme, u0, v0)
    return u[:, 0], v[:, 0]


def _integrate_columns(acc: np.ndarray, dt: float, scheme: str) -> tuple[np.ndarray, np.ndarray]:
    """:func:`integrate_acceleration` of a record (n,) or of each column of (n, k, …), from
    rest, all columns in one compiled pass."""
    acc = np.ascontiguousarray(acc, dtype=float)
    u, v = _integrate(acc.reshape(acc.shape[0], -1), dt, scheme, 0.0, 0.0)
    return u.reshape(acc.shape), v.reshape(acc.shape)


def drift_cutoff_hz(speed_ms: float, bounce_hz: float,
                    longest_wavelength_m: float = LONGEST_WAVELENGTH_M) -> float:
    """High-pass cut-off [Hz] of the drift control: f_c = min(V / λ_max, f_bounce / 5).

    V / λ_max keeps every wavelength up to λ_max at this speed; the cap f_bounce / 5 keeps the
    filter's loss at the car-body bounce (where the nest deflection peaks) below 0.3 % at any
    speed (two zero-phase 2nd-order passes: gain (r⁴/(1+r⁴))² at r = f/f_c).

    Parameters
    ----------
    speed_ms : float  Wagon speed [m/s]
    bounce_hz : float  Car-body bounce frequency [Hz]
    longest_wavelength_m : float  λ_max [m]
    """
    if not (speed_ms > 0 and longest_wavelength_m > 0):
        raise ScenarioError(f"drift cut-off: speed {speed_ms!r} m/s and longest wavelength "
                            f"{longest_wavelength_m!r} m must be > 0")
    return min(speed_ms / longest_wavelength_m, bounce_hz / 5.0)


HIGHPASS_PAD_PERIODS = 3.0
"""Padding of the drift high-pass at each end of a record, in periods of its cut-off (3 / f_c),
also the length of record over which the line it reflects about is fitted."""


def highpass(x: np.ndarray, dt: float, cutoff_hz: float, order: int = 2) -> np.ndarray:
    """Zero-phase Butterworth high-pass (forwards and backwards) along the first axis [same
    units as x]: a record (n,) or several at once (n, k), each column on its own.

    Each end is padded by reflection about the straight line fitted to the record next to it
    (over the padding length, :data:`HIGHPASS_PAD_PERIODS` / f_c): the local trend continues, the oscillation about it is
    mirrored, so that neither a drift nor a non-zero value at an end starts a transient. The
    filter takes off a straight line exactly, so no line fitted to the whole record is needed:
    the output at a sample depends only on the record within the filter's settling time of it
    (≈ 2 / f_c for 1e-4) and within 3 / f_c of the record's ends, which lets a long recording be
    inverted chunk by chunk with the same result. A record shorter than the padding is
    reflected about its own line (the straight line fitted to the whole record).
    """
    nyq = 0.5 / dt
    if not (0 < cutoff_hz < nyq):
        raise ScenarioError(f"high-pass cut-off {cutoff_hz!r} Hz: must be in (0, {nyq:g}) Hz")
    sos, zi = _butterworth(order, cutoff_hz / nyq, "highpass")
    x = np.asarray(x, dtype=float)
    n = x.shape[0]
    pad = min(n - 1, int(HIGHPASS_PAD_PERIODS / (cutoff_hz * dt)))
    j = np.arange(1, pad + 1, dtype=float).reshape((pad,) + (1,) * (x.ndim - 1))
    head = x[pad:0:-1] - 2.0 * line_slope(x[:pad + 1]) * j[::-1]
    tail = x[-2:-pad - 2:-1] + 2.0 * line_slope(x[-pad - 1:]) * j
    y = _filtfilt(sos, zi, np.concatenate([head, x, tail]), overwrite=True)
    return y[pad:pad + n]


@functools.lru_cache(maxsize=64)
def _butterworth(order: int, wn: float, btype: str) -> tuple[np.ndarray, np.ndarray]:
    """Butterworth sections and their step-response initial state (``sosfilt_zi``), designed
    once per (order, normalised cut-off, type): the design costs more than filtering a record.
    Shared: not to be modified."""
    sos = sps.butter(order, wn, btype=btype, output="sos")
    return sos, sps.sosfilt_zi(sos)


def _filtfilt(sos: np.ndarray, zi: np.ndarray, x: np.ndarray,
              overwrite: bool = False) -> np.ndarray:
    """``scipy.signal.sosfiltfilt(sos, x, padtype=None)`` along the first axis of x ((n,) or
    (n, k, …), every column in one pass) with the initial state ``zi`` given: forwards from
    x[0], backwards from the forward pass's end. ``overwrite``: x is the caller's temporary
    (a padded copy), filtered in place where it is a C-contiguous float array; else the result
    is a new array (allocated by numpy: its pages come faster than a compiled loop's)."""
    x = np.asarray(x, dtype=float)
    if overwrite and x.flags.c_contiguous and x.flags.writeable:
        y = x
    else:
        y = np.array(x, dtype=float, order="C")
    _sos_filtfilt_inplace(np.ascontiguousarray(sos), np.ascontiguousarray(zi),
                          y.reshape(y.shape[0], -1))
    return y


@njit(cache=True)
def _sos_pass(sos, zi, y, reverse):
    """One pass of the sections over the columns of y (n, k), in place: transposed direct
    form II, each column's state started at ``zi`` × its first sample (the arithmetic of
    ``scipy.signal.sosfilt``)."""
    n, k = y.shape
    ns = sos.shape[0]
    z = np.empty((k, ns, 2))
    first = n - 1 if reverse else 0
    for c in range(k):
        for s in range(ns):
            z[c, s, 0] = zi[s, 0] * y[first, c]
            z[c, s, 1] = zi[s, 1] * y[first, c]
    for step in range(n):
        i = n - 1 - step if reverse else step
        for c in range(k):
            x_n = y[i, c]
            for s in range(ns):
                out = sos[s, 0] * x_n + z[c, s, 0]
                z[c, s, 0] = sos[s, 1] * x_n - sos[s, 4] * out + z[c, s, 1]
                z[c, s, 1] = sos[s, 2] * x_n - sos[s, 5] * out
                x_n = out
            y[i, c] = x_n


@njit(cache=True)
def _sos_filtfilt_inplace(sos, zi, y):
    """Forwards then backwards over the columns of y (n, k), in place: one section (a
    second-order filter) by :func:`_section_passes`, else :func:`_sos_pass`."""
    if sos.shape[0] == 1:
        _section_passes(sos, zi, y, False)
        _section_passes(sos, zi, y, True)
    else:
        _sos_pass(sos, zi, y, False)
        _sos_pass(sos, zi, y, True)


@njit(cache=True)
def _section_passes(sos, zi, y, reverse):
    """:func:`_sos_pass` of a single section, the same arithmetic column by column, with each
    column's state in locals (in a register, not in memory) and 8, 4, 2 or 1 columns stepped
    together (independent chains of additions that the processor overlaps): 1.2-2.5 times
    faster on 1-8 columns."""
    b0, b1, b2, a1, a2 = sos[0, 0], sos[0, 1], sos[0, 2], sos[0, 4], sos[0, 5]
    zi0, zi1 = zi[0, 0], zi[0, 1]
    k = y.shape[1]
    c = 0
    while c + 8 <= k:
        _section_pass_8(b0, b1, b2, a1, a2, zi0, zi1, y, c, reverse)
        c += 8
    if c + 4 <= k:
        _section_pass_4(b0, b1, b2, a1, a2, zi0, zi1, y, c, reverse)
        c += 4
    if c + 2 <= k:
        _section_pass_2(b0, b1, b2, a1, a2, zi0, zi1, y, c, reverse)
        c += 2
    if c < k:
        _section_pass_1(b0, b1, b2, a1, a2, zi0, zi1, y, c, reverse)


@njit(cache=True)
def _section_pass_8(b0, b1, b2, a1, a2, zi0, zi1, y, c, reverse):
    """:func:`_section_passes` on the 8 columns of y from column c."""
    n = y.shape[0]
    first = n - 1 if reverse else 0
    p0, q0 = zi0 * y[first, c], zi1 * y[first, c]
    p1, q1 = zi0 * y[first, c + 1], zi1 * y[first, c + 1]
    p2, q2 = zi0 * y[first, c + 2], zi1 * y[first, c + 2]
    p3, q3 = zi0 * y[first, c + 3], zi1 * y[first, c + 3]
    p4, q4 = zi0 * y[first, c + 4], zi1 * y[first, c + 4]
    p5, q5 = zi0 * y[first, c + 5], zi1 * y[first, c + 5]
    p6, q6 = zi0 * y[first, c + 6], zi1 * y[first, c + 6]
    p7, q7 = zi0 * y[first, c + 7], zi1 * y[first, c + 7]
    for step in range(n):
        i = n - 1 - step if reverse else step
        x0 = y[i, c]
        o0 = b0 * x0 + p0
        p0 = b1 * x0 - a1 * o0 + q0
        q0 = b2 * x0 - a2 * o0
        y[i, c] = o0
        x1 = y[i, c + 1]
        o1 = b0 * x1 + p1
        p1 = b1 * x1 - a1 * o1 + q1
        q1 = b2 * x1 - a2 * o1
        y[i, c + 1] = o1
        x2 = y[i, c + 2]
        o2 = b0 * x2 + p2
        p2 = b1 * x2 - a1 * o2 + q2
        q2 = b2 * x2 - a2 * o2
        y[i, c + 2] = o2
        x3 = y[i, c + 3]
        o3 = b0 * x3 + p3
        p3 = b1 * x3 - a1 * o3 + q3
        q3 = b2 * x3 - a2 * o3
        y[i, c + 3] = o3
        x4 = y[i, c + 4]
        o4 = b0 * x4 + p4
        p4 = b1 * x4 - a1 * o4 + q4
        q4 = b2 * x4 - a2 * o4
        y[i, c + 4] = o4
        x5 = y[i, c + 5]
        o5 = b0 * x5 + p5
        p5 = b1 * x5 - a1 * o5 + q5
        q5 = b2 * x5 - a2 * o5
        y[i, c + 5] = o5
        x6 = y[i, c + 6]
        o6 = b0 * x6 + p6
        p6 = b1 * x6 - a1 * o6 + q6
        q6 = b2 * x6 - a2 * o6
        y[i, c + 6] = o6
        x7 = y[i, c + 7]
        o7 = b0 * x7 + p7
        p7 = b1 * x7 - a1 * o7 + q7
        q7 = b2 * x7 - a2 * o7
        y[i, c + 7] = o7


@njit(cache=True)
def _section_pass_4(b0, b1, b2, a1, a2, zi0, zi1, y, c, reverse):
    """:func:`_section_passes` on the 4 columns of y from column c."""
    n = y.shape[0]
    first = n - 1 if reverse else 0
    p0, q0 = zi0 * y[first, c], zi1 * y[first, c]
    p1, q1 = zi0 * y[first, c + 1], zi1 * y[first, c + 1]
    p2, q2 = zi0 * y[first, c + 2], zi1 * y[first, c + 2]
    p3, q3 = zi0 * y[first, c + 3], zi1 * y[first, c + 3]
    for step in range(n):
        i = n - 1 - step if reverse else step
        x0 = y[i, c]
        o0 = b0 * x0 + p0
        p0 = b1 * x0 - a1 * o0 + q0
        q0 = b2 * x0 - a2 * o0
        y[i, c] = o0
        x1 = y[i, c + 1]
        o1 = b0 * x1 + p1
        p1 = b1 * x1 - a1 * o1 + q1
        q1 = b2 * x1 - a2 * o1
        y[i, c + 1] = o1
        x2 = y[i, c + 2]
        o2 = b0 * x2 + p2
        p2 = b1 * x2 - a1 * o2 + q2
        q2 = b2 * x2 - a2 * o2
        y[i, c + 2] = o2
        x3 = y[i, c + 3]
        o3 = b0 * x3 + p3
        p3 = b1 * x3 - a1 * o3 + q3
        q3 = b2 * x3 - a2 * o3
        y[i, c + 3] = o3


@njit(cache=True)
def _section_pass_2(b0, b1, b2, a1, a2, zi0, zi1, y, c, reverse):
    """:func:`_section_passes` on the 2 columns of y from column c."""
    n = y.shape[0]
    first = n - 1 if reverse else 0
    p0, q0 = zi0 * y[first, c], zi1 * y[first, c]
    p1, q1 = zi0 * y[first, c + 1], zi1 * y[first, c + 1]
    for step in range(n):
        i = n - 1 - step if reverse else step
        x0 = y[i, c]
        o0 = b0 * x0 + p0
        p0 = b1 * x0 - a1 * o0 + q0
        q0 = b2 * x0 - a2 * o0
        y[i, c] = o0
        x1 = y[i, c + 1]
        o1 = b0 * x1 + p1
        p1 = b1 * x1 - a1 * o1 + q1
        q1 = b2 * x1 - a2 * o1
        y[i, c + 1] = o1


@njit(cache=True)
def _section_pass_1(b0, b1, b2, a1, a2, zi0, zi1, y, c, reverse):
    """:func:`_section_passes` on the 1 column of y from column c."""
    n = y.shape[0]
    first = n - 1 if reverse else 0
    p0, q0 = zi0 * y[first, c], zi1 * y[first, c]
    for step in range(n):
        i = n - 1 - step if reverse else step
        x0 = y[i, c]
        o0 = b0 * x0 + p0
        p0 = b1 * x0 - a1 * o0 + q0
        q0 = b2 * x0 - a2 * o0
        y[i, c] = o0


def line_slope(x: np.ndarray) -> float | np.ndarray:
    """Slope per sample of the straight line fitted to x by least squares (along the first
    axis: one per column of a 2-D x)."""
    if x.shape[0] < 2:
        return np.zeros(x.shape[1:]) if x.ndim > 1 else 0.0
    k = np.arange(x.shape[0], dtype=float) - 0.5 * (x.shape[0] - 1)
    s = k @ x / (k @ k)
    return s if x.ndim > 1 else float(s)


def zero_phase(x: np.ndarray, dt: float, cutoff_hz: float, order: int = 2,
               btype: str = "lowpass", padtype: str = "even") -> np.ndarray:
    """``scipy.signal.sosfiltfilt(butter(order, cutoff, btype), x, axis=0, padtype=padtype)``
    with the filter and its initial state designed once (:func:`_butterworth`): every column
    of x in one pass, padded at each end by its even (or odd: about the end value) reflection
    over 3 × the sections' length of samples (scipy's default) [same units as x]."""
    nyq = 0.5 / dt
    sos, zi = _butterworth(order, cutoff_hz / nyq, btype)
    x = np.asarray(x, dtype=float)
    edge = _edge(sos)
    if x.shape[0] <= edge:
        raise ScenarioError(f"zero-phase filter: a record of {x.shape[0]} samples, needs more "
                            f"than {edge}")
    head, tail = x[edge:0:-1], x[-2:-edge - 2:-1]
    if padtype == "odd":
        head, tail = 2.0 * x[0] - head, 2.0 * x[-1] - tail
    elif padtype != "even":
        raise ScenarioError(f"zero-phase filter padtype = {padtype!r}: must be 'even' or 'odd'")
    return _filtfilt(sos, zi, np.concatenate([head, x, tail]), overwrite=True)[
        edge:edge + x.shape[0]]


def _edge(sos: np.ndarray) -> int:
    """The samples :func:`zero_phase` pads each end with (scipy's default for the sections)."""
    return 3 * (2 * sos.shape[0] + 1 - min((sos[:, 2] == 0).sum(), (sos[:, 5] == 0).sum()))


def zero_phase_band(x: np.ndarray, dt: float, band: tuple[float, float],
                    order: int = 2) -> np.ndarray:
    """``zero_phase(zero_phase(x, dt, band[1], order), dt, band[0], order, "highpass")``, the
    same numbers (errors too), with the high-pass padded and run in the low-pass's padded
    buffer (its reflections written over the low-pass's padding) where the two pad alike: one
    copy of x, not two. ``x``: an array (n,) or (n, k), or a list of k columns (n,), stacked
    as ``np.column_stack`` stacks them, straight into the padded buffer."""
    nyq = 0.5 / dt
    sos_lp, zi_lp = _butterworth(order, band[1] / nyq, "lowpass")
    columns = isinstance(x, (list, tuple))
    n = (len(x[0]) if columns else np.shape(x)[0])
    edge = _edge(sos_lp)
    sos_hp, zi_hp = (_butterworth(order, band[0] / nyq, "highpass") if n > edge
                     else (None, None))
    if n <= edge or _edge(sos_hp) != edge:      # zero_phase's refusal, or padded unlike
        x = np.column_stack(x) if columns else x
        return zero_phase(zero_phase(x, dt, band[1], order), dt, band[0], order, "highpass")
    if columns:
        y = np.empty((n + 2 * edge, len(x)))
        for j, c in enumerate(x):
            y[edge:edge + n, j] = c
        y[:edge] = y[2 * edge:edge:-1]
        y[edge + n:] = y[edge + n - 2:n - 2:-1]
    else:
        x = np.asarray(x, dtype=float)
        y = np.concatenate([x[edge:0:-1], x, x[-2:-edge - 2:-1]])
    y = _filtfilt(sos_lp, zi_lp, y, overwrite=True)
    # the low-passed record y[edge:edge + n], padded again by its own even reflections
    y[:edge] = y[2 * edge:edge:-1]
    y[edge + n:] = y[edge + n - 2:n - 2:-1]
    return _filtfilt(sos_hp, zi_hp, y, overwrite=True)[edge:edge + n]


def lowpass(x: np.ndarray, dt: float, cutoff_hz: float, order: int = 2) -> np.ndarray:
    """Zero-phase Butterworth low-pass along the first axis [same units as x]."""
    nyq = 0.5 / dt
    if not (0 < cutoff_hz < nyq):
        raise ScenarioError(f"low-pass cut-off {cutoff_hz!r} Hz: must be in (0, {nyq:g}) Hz")
    return zero_phase(x, dt, cutoff_hz, order)


def double_integrate(acc: np.ndarray, dt: float, cutoff_hz: float | None,
                     scheme: str = "newmark",
                     anchor: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Displacement and velocity of a measured acceleration with drift control.

    The mean is taken off the acceleration; each integral is high-passed (zero phase) at
    ``cutoff_hz`` before it is integrated again. ``cutoff_hz=None`` integrates from rest with no
    filtering (exact for noise-free signals that start in static equilibrium).

    ``anchor`` (a displacement known at low frequency, such as the quasi-static deflection the
    track geometry imposes) makes the drift control a complementary filter: the high-pass acts
    on the difference between the integral and the anchor (and between their velocities), so
    the result is the integral above the cut-off and the anchor below it, where the integral
    drifts: u = u_a + HP(u_int − u_a). Without it the part below the cut-off is lost.

    Parameters
    ----------
    acc : array (n,) or (n, k)  [m/s²]: one record, or k at once (each column on its own)
    dt : float  [s]
    cutoff_hz : float or None  High-pass cut-off [Hz]
    scheme : str  "newmark" or "zhai"
    anchor : array or None  Low-frequency displacement [m], same samples (ignored when
        ``cutoff_hz`` is None)

    Returns
    -------
    (u, v) : arrays  [m], [m/s]
    """
    acc = np.asarray(acc, dtype=float)
    if cutoff_hz is None:
        return _integrate_columns(acc, dt, scheme)
    if anchor is not None:
        u_a = np.asarray(anchor, dtype=float)
        if u_a.shape != acc.shape:
            raise ScenarioError(f"drift anchor: {u_a.shape} samples for an acceleration of "
                                f"{acc.shape}")
        v_a = np.gradient(u_a, dt, axis=0)
    # the velocity alone (the first integral's displacement is not used), from the
    # acceleration less its mean (numpy's numbers, in one compiled pass where it has columns)
    v = _velocity_columns(acc - column_mean(acc), dt, scheme)
    if anchor is None:
        # without an anchor its terms are zeros: x − 0 is x to the bit, 0 + y is y but for
        # the sign of a zero, which the in-place addition keeps as it was
        v = highpass(v, dt, cutoff_hz)
        np.add(v, 0.0, out=v)
    else:
        v = v_a + highpass(v - v_a, dt, cutoff_hz)
    # integrate the filtered velocity (trapezoid = Newmark's displacement for this velocity)
    u = _trapezoid(v, dt)
    if anchor is None:
        u = highpass(u, dt, cutoff_hz)
        return np.add(u, 0.0, out=u), v
    return u_a + highpass(u - u_a, dt, cutoff_hz), v


def _velocity_columns(acc: np.ndarray, dt: float, scheme: str) -> np.ndarray:
    """The velocity of :func:`_integrate_columns` alone (the same step formulas, from rest),
    into an array allocated by numpy."""
    acc = np.ascontiguousarray(acc, dtype=float)
    flat = acc.reshape(acc.shape[0], -1)
    v = output_array(flat.shape)
    if scheme == "newmark":
        _velocity_newmark(flat, float(dt), v)
    elif scheme == "zhai":
        _velocity_zhai(flat, float(dt), ZHAI_PSI, ZHAI_PHI, v)
    else:
        raise ScenarioError(f"integration scheme = {scheme!r}: must be 'newmark' or 'zhai'")
    return v.reshape(acc.shape)


@njit(cache=True)
def _velocity_newmark(acc, h, v):
    """The velocity of :func:`_integrate_newmark` from rest, into ``v`` (n, k)."""
    n, k = acc.shape
    for c in range(k):
        v[0, c] = 0.0
    for i in range(n - 1):
        for c in range(k):
            _u, v[i + 1, c] = newmark_step(0.0, v[i, c], acc[i, c], acc[i + 1, c], h, 0.5, 0.25)


@njit(cache=True)
def _velocity_zhai(acc, h, psi, phi, v):
    """The velocity of :func:`_integrate_zhai` from rest, into ``v`` (n, k)."""
    n, k = acc.shape
    for c in range(k):
        v[0, c] = 0.0
    for i in range(n - 1):
        for c in range(k):
            if i == 0:
                _u, v[1, c] = zhai_step(0.0, v[0, c], acc[0, c], acc[0, c], h, 0.0, 0.0)
            else:
                _u, v[i + 1, c] = zhai_step(0.0, v[i, c], acc[i, c], acc[i - 1, c], h, psi, phi)


def _trapezoid(v: np.ndarray, dt: float) -> np.ndarray:
    """``concatenate((0, cumsum(0.5 * (v[1:] + v[:-1]) * dt, axis=0)))``: the displacement of
    the velocity v ((n,) or (n, k, …)) by the trapezoid rule from 0, the same numbers (each
    column summed in order, as numpy's cumulative sum does) in one pass."""
    vc = np.ascontiguousarray(v, dtype=float)
    flat = vc.reshape(vc.shape[0], -1)
    u = output_array(flat.shape)
    _trapezoid_columns(flat, float(dt), u)
    return u.reshape(vc.shape)


@njit(cache=True)
def _trapezoid_columns(v, dt, u):
    n, k = v.shape
    for c in range(k):
        u[0, c] = 0.0
    for i in range(n - 1):
        for c in range(k):
            step = 0.5 * (v[i + 1, c] + v[i, c]) * dt
            u[i + 1, c] = step if i == 0 else u[i, c] + step


def substeps(dt_in: float, h_max: float) -> int:
    """Number of internal steps per input sample so that the step is at most ``h_max``."""
    return max(1, int(math.ceil(dt_in / h_max - 1e-9)))
