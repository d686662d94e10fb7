"""``kalman``: a joint input–state estimator of the wagon that needs no track geometry.

Sensors: the four car-body vertical accelerometers and the four sideframe ones (at the nests)
are required; the car-body and sideframe lateral ones and the eight axlebox ones are used when
present. Everything else is estimated:

1. **Measured accelerations** (each mode its own model: the sums and differences of a group,
   :data:`MODAL_GROUPS`; the axleboxes each channel): the acceleration is a state with an
   integrated-random-walk model (x = [a, ȧ], white jerk of intensity q), measured with white
   noise of the sensor's RMS σ_n. σ_n comes from the sensor layout or the ``noise_rms``
   option, else from the data (the robust spread of the second difference, where white noise
   dominates a smooth kinematic signal); q is the maximum-likelihood value (innovations of the
   steady-state filter) on a grid. The RTS smoother (offline) or the filter alone (online,
   causal) gives the acceleration and its error variance. With noise-free data it passes the
   signal through; with noise it is the Wiener-optimal low-pass for that mode.
2. **Track input as states** (one model per rail and bogie): the rail height r under the
   leading wheelset is a stationary second-order process (corner at the longest wavelength
   kept, ``longest_wavelength_m``: drift control); the trailing wheelset runs over the same rail
   τ = 2 L_w / V later, so the state is a delay line of r over τ (at a reduced rate). Measured:
   the sideframe's vertical acceleration (the mean of its two wheelsets': the primary and the
   Hertz contacts deflect by < 1 % of the rail motion) and, if present, the axleboxes'. The
   smoothed states give each wheelset's height, roll and acceleration and the sideframe's pitch
   and twist, which a rigid body cannot sense and the paper takes from the track geometry.
   A rail wave of wavelength 2 × 2 L_w (3.56 m) moves the wheelsets but not the sideframe: with
   sideframe sensors only it is seen through the prior, and its error is in the covariance.
   The wheelsets' rolls (and with ``track_prior="both"`` the sideframes' twist) come from
   their accelerations through an FRA track-class prior (:class:`HeightEstimator`), which
   reverts to level track where the accelerations carry nothing. The accelerometers' slow
   drift is a state of those height models (stated, else fitted to the record:
   :meth:`HeightEstimator.fit_drift`), so it is not integrated twice into heights.
3. **Forces**: nest forces by Newton–Euler of the rigid car body and bolsters
   (:func:`inverse.carbody.rigid_body`) with the warp from the estimated sideframe twist
   through the Coulomb-wedge nests; primary and wheel–rail forces by Newton–Euler of the
   sideframes and wheelsets (:func:`inverse.equilibrium.bogie_equilibrium`) with the
   estimated wheelset accelerations and rolls (the primary roll moment).
4. **Bands**: for every force channel a standard deviation ``std_<channel>`` [N]: the sensor
   noise propagated through the same chain (a set of noise draws passed through the
   estimators, whose error they are, and through steps 3), and the stated uncertainty of
   the parameters the forces hang on (:data:`PARAMETER_FIELDS`, the speed and the car-body
   sensor positions: one-sided sensitivities at one standard deviation), summed in quadrature.

Steady-state gains (:mod:`inverse.estimator`) make every pass a fixed linear recursion.
"""
from __future__ import annotations

import dataclasses
import functools
import math
from typing import Any

import numpy as np
from numba import njit
from scipy import linalg
from scipy import signal as sps
from scipy.signal import fftconvolve as signal_fftconvolve

from scenarios import channels as ch
from scenarios import fra
from scenarios.errors import ScenarioError
from scenarios.wagon import WagonParameters

from . import equilibrium, estimator
from .carbody import rigid_body
from .track_plane import to_track_plane
from .warp import sideframe_from_track
from .inputs import detrend_linear
from .integration import (LONGEST_WAVELENGTH_M, _butterworth, double_integrate, drift_cutoff_hz,
                          lowpass, output_array, zero_phase)

PARAMETER_FIELDS = {
    # option (one standard deviation): wagon parameter, kind
    "band_primary_roll_factor": ("primary_roll_stiffness", "factor"),
    "band_wedge_friction": ("wedge_friction_ratio", "relative"),
    "band_nest_stiffness": ("nest_vertical_stiffness", "relative"),
    "band_carbody_mass": ("carbody", "relative"),
    "band_centre_bowl_radius": ("centre_bowl_radius", "relative"),
    "band_primary_vertical_stiffness": ("primary_vertical_stiffness", "relative"),
}
"""The wagon parameters whose stated uncertainty (the ``band_*`` options of the method,
:class:`inverse.methods.kalman.BandOptions`) the bands carry: "relative" p (1 + s), "factor"
p s. ``carbody``: the car body's mass with its inertias (the payload). The speed
(``band_speed``) and the car-body accelerometers' positions (``band_sensor_position_m``) are
carried as well (:func:`estimate_forces`)."""

SHORTEST_WAVELENGTH_M = 1.5
"""Shortest rail wavelength the rail process carries [m]: the lower end of the band over which
track geometry is measured and classed (FRA, 1.524 m); above V / 1.5 m its acceleration rolls
off. Without that roll-off the prior would put rail motion at every frequency where the
sideframe cannot see it (the wheelsets 2 L_w apart in antiphase: (2k + 1) V / (4 L_w))."""

RAIL_DELAY_STATES_MAX = 160
"""Most states of a bogie's rail delay line (:class:`RailEstimator`) [-]: its samples over
τ = 2 L_w / V. At 100 Hz, the model's rate, τ takes 100 τ of them, as many as a slow speed
makes it (1.78 m at 0.5 km/h: 1282; at 0.001 km/h 640 800, a dense 3 TB matrix), and the
Riccati solve grows with their cube (a 4.5 s record at 0.5 km/h ran for more than 10 minutes).
Below τ = 1.6 s (4 km/h) the rate is lowered instead, to this many samples over τ: the rail
band V / 1.5 m then lies 0.005 of the rate (2 L_w / (1.5 m × 160)) below it, as at 4 km/h, and
every speed above 4 km/h keeps the rate it had."""

MODEL_ERROR_FRACTION = 0.05
"""Model error of "the sideframe moves as the mean of its wheelsets", as a fraction of the RMS
sideframe acceleration, added to the sensor noise of that measurement: the primary and Hertz
springs (≈ 94 MN/m in series) deflect by ≈ 0.2 mm under ±20 kN against rail motions of
10–20 mm (1–2 %), taken with a margin."""

NOISE_FLOOR = 1e-4
"""Smallest sensor noise RMS [m/s²] assumed (keeps the Riccati equations regular)."""

_RATIO_GRID = tuple(np.logspace(-4.0, 16.0, 21))
"""Jerk intensity over noise variance, q / σ_n² [1/s⁵], tried for each channel (a decade apart)."""


SEARCH_SAMPLES = 2 ** 16
"""Samples over which the jerk intensities' likelihood is evaluated at most (65.5 s at 1 kHz):
a longer record is searched on :data:`SEARCH_BLOCKS` blocks spread evenly over it, each
after its own warm-up. The innovations of a steady-state filter are stationary, so the
likelihood per sample of 65 536 of them picks the same grid value a decade apart as that of
the whole record, at a fraction of the cost (21 filters per mode and sample)."""

SEARCH_BLOCKS = 8
"""Blocks of the likelihood search on a record longer than :data:`SEARCH_SAMPLES`."""


def search_segments(n: int) -> list[tuple[slice, int]]:
    """The parts of a record of ``n`` samples the likelihood search runs over, each with the
    samples at its start left out as the filters' warm-up: the whole record (warm-up n / 50)
    up to :data:`SEARCH_SAMPLES`, else :data:`SEARCH_BLOCKS` blocks spread evenly over it
    (warm-up an eighth of each, 1 s at 1 kHz)."""
    if n <= SEARCH_SAMPLES:
        return [(slice(0, n), max(1, n // 50))]
    length = SEARCH_SAMPLES // SEARCH_BLOCKS
    starts = np.linspace(0, n - length, SEARCH_BLOCKS).astype(np.int64)
    return [(slice(int(s), int(s) + length), length // 8) for s in starts]


def calibration_rows(n: int) -> np.ndarray | None:
    """Rows of a record of ``n`` samples whose data the levels of its estimate are fitted to
    (:class:`Levels`) when they are not the whole record: the blocks of
    :func:`search_segments` of a record longer than :data:`SEARCH_SAMPLES`, one after the
    other (a bounded sample of a stationary record, read by row index: a chunked inversion
    reads the same rows in its first pass); None for a shorter record (all of it)."""
    if n <= SEARCH_SAMPLES:
        return None
    return np.concatenate([np.arange(part.start, part.stop) for part, _ in search_segments(n)])


def calibration_segments(n: int, stitched: bool) -> list[tuple[slice, int]]:
    """:func:`search_segments` of a record of ``n`` samples, or of the blocks of
    :func:`calibration_rows` laid end to end (``stitched``: each its own warm-up, as in the
    record they come from)."""
    if not stitched:
        return search_segments(n)
    length = SEARCH_SAMPLES // SEARCH_BLOCKS
    return [(slice(i * length, (i + 1) * length), length // 8) for i in range(n // length)]


def estimate_noise(a: np.ndarray) -> np.ndarray:
    """White-noise RMS of each column from the spread of its second difference (MAD, robust
    against the sparse large values of a kinematic signal); for white noise the second
    difference has variance 6 σ²."""
    d2 = np.diff(np.asarray(a, dtype=float), n=2, axis=0)
    mad = np.median(np.abs(d2 - np.median(d2, axis=0)), axis=0)
    return np.maximum(1.4826 * mad / math.sqrt(6.0), NOISE_FLOOR)


@functools.lru_cache(maxsize=256)
def _irw_unit(dt: float, ratio: float) -> estimator.SteadyState:
    """The integrated-random-walk model at unit noise variance: gains depend on q / σ_n² only,
    covariances scale with σ_n²."""
    A = np.array([[1.0, dt], [0.0, 1.0]])
    Q = ratio * np.array([[dt ** 3 / 3, dt ** 2 / 2], [dt ** 2 / 2, dt]])
    return estimator.steady_state(A, [[1.0, 0.0]], Q, [[1.0]])


ONLINE_CALIBRATION_S = 2.0
"""Online mode: the noise levels, the jerk intensities, the bias and the rail process's level
come from the first seconds of the record (the wagon at its start), then stay fixed, so that
no output depends on later samples."""


def _hadamard(m: int) -> np.ndarray:
    """Orthonormal sum/difference basis of m = 2 or 4 channels (rows: the modes)."""
    h = np.array([[1.0, 1.0], [1.0, -1.0]]) / math.sqrt(2.0)
    return h if m == 2 else np.kron(h, h)


MODAL_GROUPS = ("carbody_z", "carbody_y", "sideframe_z", "sideframe_y")
"""Channel groups smoothed in their sum/difference modes instead of sensor by sensor. Car
body vertical (b1l, b1r, b2l, b2r): bounce, pitch, roll and the combination a rigid body does
not have (a_1l − a_1r − a_2l + a_2r = 0); lateral (b1, b2): sway and yaw; the sideframes
likewise (the bogies' mean, their difference, left − right, twist). The modes have their own
spectra (in a symmetric dip the roll and twist modes carry no motion at all, only noise; the
roll acceleration enters the wheel loads through the car body's roll inertia about its roll
centre, ≈ 3.4e5 kg m²), so each gets its own maximum-likelihood smoother; sensor by sensor the
bounce's jerk intensity would be used for the roll as well."""


def smooth_accelerations(a: np.ndarray, dt: float, noise: np.ndarray, online: bool = False,
                         calibration: int | None = None,
                         basis: np.ndarray | None = None,
                         ratio_index: list[int] | None = None,
                         stitched: bool = False) -> dict[str, Any]:
    """Step 1 for the columns of ``a`` (n, m): smoothed (or filtered) accelerations, their
    error std and the models (one per mode: the rows of the orthonormal ``basis``, default the
    columns themselves). The jerk intensity is the maximum-likelihood one on the first
    ``calibration`` samples (default all; on a long record the blocks of
    :func:`search_segments`, ``stitched``: ``a`` is those blocks end to end), every grid value
    and mode in one pass; ``ratio_index``: the grid values already chosen (a first pass), no
    search. ``sm["ratio_index"]``: the chosen ones."""
    basis = np.eye(a.shape[1]) if basis is None else np.asarray(basis, dtype=float)
    noise_modes = np.sqrt((basis ** 2) @ (np.asarray(noise, dtype=float) ** 2))
    grid = tuple(_irw_unit(float(dt), r) for r in _RATIO_GRID)
    if ratio_index is None:
        ll = sum(estimator.innovation_log_likelihood(grid, a[part] @ basis.T, noise_modes, skip)
                 for part, skip in calibration_segments(len(a[:calibration]), stitched))
        ratio_index = [int(i) for i in np.argmax(ll, axis=0)]    # the first of equal maxima
    models = [grid[i] for i in ratio_index]
    sm = {"models": models, "basis": basis, "ratio_index": list(ratio_index)}
    var_modes = np.array([(m.P_filt if online else m.P_smooth)[0, 0] * s * s
                          for m, s in zip(models, noise_modes)])
    sm.update(a=apply_smoothers(sm, a, online), std=np.sqrt((basis ** 2).T @ var_modes))
    return sm


def apply_smoothers(sm: dict, x: np.ndarray, online: bool) -> np.ndarray:
    """The step-1 estimators of ``sm`` (:func:`smooth_accelerations`) run over the sensor
    columns ``x`` ((n, m) or (n, m, batch)): on the data, the estimate; on a pure noise input,
    their noise error."""
    basis = sm["basis"]
    if x.ndim == 2:
        # one product of the record with the basis each way (not one per sample)
        identity = np.array_equal(basis, np.eye(basis.shape[0]))
        modes = x if identity else x @ basis.T
        out = _pass_noise(sm["models"], modes, online)
        return out if identity else out @ basis
    modes = np.matmul(basis, x)
    return np.matmul(basis.T, _pass_noise(sm["models"], modes, online))


def _pass_noise(models, eps: np.ndarray, online: bool) -> np.ndarray:
    """The step-1 estimators (one per column of ``eps``, (n, m) or (n, m, batch)) run over
    ``eps``: on the data, the estimate; on a pure noise input, their noise error. Columns that
    share a model run as one batch."""
    e = eps[:, :, None] if eps.ndim == 2 else eps
    out = np.empty_like(e)
    for m in {id(m): m for m in models}.values():
        cols = [j for j, mj in enumerate(models) if mj is m]
        y = e[:, cols, :].reshape(e.shape[0], 1, -1)
        xf = estimator.run_filter(m, y)
        x = xf if online else estimator.run_smoother(m, xf, states=[0])
        out[:, cols, :] = x[:, 0, :].reshape(e.shape[0], len(cols), e.shape[2])
    return out[:, :, 0] if eps.ndim == 2 else out


def rail_decimation(dt: float, tau: float) -> int:
    """The rail delay line's decimation of a record at step ``dt`` [s] with the wheelsets
    ``tau`` [s] apart: at least 24 samples over τ, 100 Hz where that is more, and at most
    :data:`RAIL_DELAY_STATES_MAX` samples over τ."""
    fs = 1.0 / dt
    return max(1, int(fs // max(100.0, 24.0 / tau)), math.ceil(fs * tau / RAIL_DELAY_STATES_MAX))


class RailEstimator:
    """Step 2 for one bogie: the delay-line model of its two rails (left, right share it).

    The state is the rail's vertical acceleration under the leading wheelset (as the wagon
    sees it at speed V) over the last τ = 2 L_w / V: [u_k, u_k-1, …, u_k-N] at a reduced rate.
    u is white noise through a critically damped second-order low-pass at V / shortest
    wavelength (the rail band). The trailing wheelset's acceleration is u_k-N. All states are
    accelerations of one level, so the Riccati equation is well conditioned.

    Parameters
    ----------
    dt : float  Input step [s]
    speed_ms : float  [m/s]
    wagon : WagonParameters
    acc_rms : float  RMS of the wheelsets' vertical acceleration (the process's level) [m/s²]
    noise_sideframe, noise_axlebox : float  Noise RMS of the sideframe and axlebox channels at
        the input rate [m/s²] (model error included); ``noise_axlebox=None``: no axlebox sensors
    shortest_wavelength_m : float  Upper end of the rail band [m]
    """

    def __init__(self, dt, speed_ms, wagon, acc_rms, noise_sideframe, noise_axlebox=None,
                 shortest_wavelength_m=SHORTEST_WAVELENGTH_M):
        self.speed_ms = speed_ms
        tau = 2 * wagon.half_wheelbase / speed_ms
        self.decimation = rail_decimation(dt, tau)
        self.h = h = dt * self.decimation
        self.delay = N = max(2, int(round(tau / h)))
        dim = N + 2                     # u_k … u_k-N and u_k-N-1 (the AR(2) memory)
        A = np.zeros((dim, dim))
        pu = math.exp(-2 * math.pi * speed_ms / shortest_wavelength_m * h)
        A[0, 0], A[0, 1] = 2 * pu, -pu * pu
        A[np.arange(1, dim), np.arange(dim - 1)] = 1.0
        comp = np.array([[2 * pu, -pu * pu], [1.0, 0.0]])
        var1 = linalg.solve_discrete_lyapunov(comp, np.diag([1.0, 0.0]))[0, 0]
        Q = np.zeros((dim, dim))
        Q[0, 0] = max(acc_rms, 1e-3) ** 2 / var1      # stationary RMS of u = acc_rms
        front = np.zeros(dim)
        front[0] = 1.0
        rear = np.zeros(dim)
        rear[N] = 1.0
        # white noise through the anti-alias low-pass at 0.4 of the reduced rate
        shrink = min(1.0, 0.8 / self.decimation)
        rows, r = [0.5 * (front + rear)], [noise_sideframe ** 2 * shrink]
        if noise_axlebox is not None:
            rows += [front, rear]
            r += [noise_axlebox ** 2 * shrink] * 2
        self.ss = estimator.steady_state(A, np.array(rows), Q, np.diag(r))
        self.H_acc = np.array([front, rear])     # leading, trailing wheelset acceleration

    def _down(self, x: np.ndarray, online: bool) -> np.ndarray:
        """x at the model's reduced rate, low-passed at 0.4 of it (4th-order Butterworth)."""
        if self.decimation > 1:
            dt = self.h / self.decimation
            if online:                                      # causal (a few ms of lag)
                sos, _ = _butterworth(4, 0.4 / self.h / (0.5 / dt), "lowpass")
                x = sps.sosfilt(sos, x, axis=0)
            else:
                x = zero_phase(x, dt, 0.4 / self.h, 4)
        return x[::self.decimation]

    def estimate(self, acc_sideframe: np.ndarray, acc_axlebox: np.ndarray | None,
                 online: bool, distance_m: np.ndarray | None = None) -> np.ndarray:
        """Wheelset accelerations of one bogie (n, 4): leading l, r, trailing l, r, at the input
        rate. ``acc_sideframe`` (n, 2) left, right; ``acc_axlebox`` (n, 4) or None.

        ``distance_m`` (n,): the distance run at each sample, for a record whose speed varies.
        The delay line then runs on the time the wagon would take at ``speed_ms`` (distance /
        speed_ms, resampled uniformly), where the trailing wheelset meets the leading one's
        rail 2 L_w later at every sample; the estimate is mapped back to the samples."""
        if distance_m is not None:
            t_model = np.asarray(distance_m, float) / self.speed_ms
            dt = self.h / self.decimation
            # the grid of the whole record (from its first row's distance 0): a window of it
            # (a distance from the record's start) is resampled at the same instants and
            # decimated at the same ones (a multiple of the decimation; rounded alike where a
            # window's distance differs from the record's by rounding)
            dec = self.decimation
            first = dec * int(math.ceil(t_model[0] / (dt * dec) - 1e-6))
            t_u = np.arange(first, int(math.floor(t_model[-1] / dt + 1e-6)) + 1) * dt

            def warp(x):
                return None if x is None else np.column_stack(
                    [np.interp(t_u, t_model, c) for c in x.T])
            out = self.estimate(warp(acc_sideframe), warp(acc_axlebox), online)
            return np.column_stack([np.interp(t_model, t_u, c) for c in out.T])
        n = acc_sideframe.shape[0]
        ys = [self._down(acc_sideframe, online)]
        if acc_axlebox is not None:
            ys += [self._down(acc_axlebox[:, 0:2], online),
                   self._down(acc_axlebox[:, 2:4], online)]
        y = np.stack(ys, axis=1)                    # (n_e, m, 2 rails)
        xf = estimator.run_filter(self.ss, y)
        x = xf if online else estimator.run_smoother(self.ss, xf)
        accs = np.matmul(self.H_acc, x)                          # (n_e, 2, rails)
        t_e = np.arange(x.shape[0]) * self.h
        t = np.arange(n) * self.h / self.decimation
        cols = [accs[:, 0, 0], accs[:, 0, 1], accs[:, 1, 0], accs[:, 1, 1]]
        return np.column_stack([np.interp(t, t_e, c) for c in cols])

    def acc_std(self, online: bool) -> np.ndarray:
        """Error std of the leading and trailing wheelset accelerations [m/s²]."""
        return estimator.output_std(self.ss.P_filt if online else self.ss.P_smooth, self.H_acc)


TRACK_CLASS = 3
"""FRA class of the track prior of the heights (:class:`HeightEstimator`, option
``track_class``): the spectrum the rails are assumed to come from where the accelerations carry
no information. A rougher class (lower number) pulls less."""


@functools.lru_cache(maxsize=64)
def _height_model(dt: float, speed_ms: float, component: str, track_class: int,
                  longest_wavelength_m: float, shortest_wavelength_m: float):
    """The discrete model (A, Q, C, scale) of a rail height with an FRA ``component``
    spectrum seen at ``speed_ms``: white noise through 1 / D(s), D of 4th order, states
    [y, ẏ, ÿ, y⃛] scaled to unit stationary variance; the height is ``scale[0]`` x[0], its
    acceleration ``scale[2]`` x[2].

    FRA (scenarios.fra): vertical K A_v Ω_c² / (Ω² (Ω² + Ω_c²)), cross level
    4 K A_v Ω_c² / ((Ω² + Ω_c²)(Ω² + Ω_s²)); in time ω = V Ω. The vertical's Ω² becomes
    Ω² + Ω_0², Ω_0 = 2π / longest wavelength (a stationary process); both roll off as
    (ω_u / (s + ω_u))², ω_u = 2π V / shortest wavelength (the band over which track geometry is
    classed). The white noise's two-sided intensity q = π × the spectrum's numerator × V³ makes
    the height's variance the spectrum's integral over Ω (one-sided, m²/(rad/m))."""
    a_v, _a_a, omega_s = fra.FRA_CLASSES[track_class]
    numerator = fra.K * a_v * fra.OMEGA_C ** 2 * fra.CM2_TO_M2
    if component == "vertical":
        poles = (2 * math.pi / longest_wavelength_m, fra.OMEGA_C)
    else:
        numerator *= 4.0
        poles = (fra.OMEGA_C, omega_s)
    wu = 2 * math.pi * speed_ms / shortest_wavelength_m
    roots = [speed_ms * p for p in poles] + [wu, wu]
    d = np.poly(-np.array(roots))                     # D(s) = s⁴ + d1 s³ + … + d4
    gain = wu * wu                                    # the roll-off's unit DC gain
    Ac = np.zeros((4, 4))
    Ac[np.arange(3), np.arange(1, 4)] = 1.0
    Ac[3] = -d[:0:-1]
    q = math.pi * numerator * speed_ms ** 3 * gain ** 2
    Bq = np.zeros((4, 4))
    Bq[3, 3] = q
    P = linalg.solve_continuous_lyapunov(Ac, -Bq)
    scale = np.sqrt(np.diag(P))
    Ti = np.diag(1.0 / scale)
    Ac, Bq = Ti @ Ac @ np.diag(scale), Ti @ Bq @ Ti
    # Van Loan: A = exp(Ac h), Q = ∫ exp(Ac t) Bq exp(Ac t)ᵀ dt over one step
    M = np.zeros((8, 8))
    M[:4, :4], M[:4, 4:], M[4:, 4:] = -Ac, Bq, Ac.T
    E = linalg.expm(M * dt)
    A = E[4:, 4:].T
    Q = A @ E[:4, 4:]
    Q = 0.5 * (Q + Q.T)
    C = np.array([[0.0, 0.0, scale[2], 0.0]])
    return A, Q, C, scale


DRIFT_GRID_M_S2 = (0.0, 0.001, 0.002, 0.005, 0.01, 0.02, 0.05, 0.1)
"""Drift RMS per accelerometer [m/s²] the heights' likelihood search tries
(:meth:`HeightEstimator.fit_drift`): none, then from well below a MEMS sensor's warm-up and
temperature drift (a few mg) to well above it."""

DRIFT_CUTOFF_HZ = 0.05
"""Bandwidth of the accelerometers' drift [Hz] (option ``drift_cutoff_hz``): a first-order
low-pass of white noise (a temperature or warm-up drift of a few seconds' memory and longer)."""

ONLINE_DRIFT_RMS = 0.01
"""Drift RMS per accelerometer [m/s²] the online mode assumes where none is stated: its first
seconds are too short to fit a drift of :data:`DRIFT_CUTOFF_HZ` (20 s per cycle)."""


DRIFT_FIT_FACTOR = 4.0
"""Upper end of the band of the drift's fit (:meth:`HeightEstimator.fit_drift`): this many
times the higher of the drift's bandwidth and the speed over the longest wavelength kept."""

DRIFT_FIT_BINS = 4
"""Fewest periodogram bins in the band of the drift's fit for a fit to be made (Case 1, 4.5 s
at 60 km/h, has 6 from its second bin to 1.67 Hz: with a 0.02 m/s² drift, fitted, its WR error
with axleboxes is 1.72 %, unfitted 6.88 %)."""

DRIFT_LEVEL_GRID = tuple(np.logspace(-2.0, 2.0, 17))
"""Factors on the track prior's spectrum tried with each drift level (the track may be rougher
or smoother than its class)."""


def _acceleration_spectrum(f: np.ndarray, dt: float, speed_ms: float, component: str,
                           track_class: int, longest_wavelength_m: float,
                           shortest_wavelength_m: float) -> np.ndarray:
    """One-sided spectrum [(m/s²)²/Hz] at the frequencies ``f`` [Hz] of the acceleration of
    one height component's discrete model (:func:`_height_model`): 2 dt C (zI − A)⁻¹ Q
    (zI − A)⁻ᴴ Cᵀ, z = exp(i 2π f dt)."""
    A, Q, C, _ = _height_model(float(dt), float(speed_ms), component, int(track_class),
                               float(longest_wavelength_m), float(shortest_wavelength_m))
    z = np.exp(2j * math.pi * np.asarray(f, dtype=float) * dt)
    M = z[:, None, None] * np.eye(A.shape[0]) - A
    g = np.linalg.solve(np.swapaxes(M, 1, 2), np.broadcast_to(C[0], (len(z), A.shape[0]))
                        .astype(complex)[:, :, None])[:, :, 0]          # C (zI − A)⁻¹
    return 2 * dt * np.real(np.einsum("fi,ij,fj->f", g, Q, g.conj()))


TAPER_OVERSAMPLING = 4
"""Points per periodogram bin of the grid on which a spectrum is smoothed by the Hann taper's
kernel (:func:`_expected_periodogram`)."""

TAPER_LEAK_BINS = 32
"""Bins beyond the highest one of a fit over which the taper's kernel is summed (its power
falls as the sixth power of the distance in bins)."""


def _hann_kernel(x: np.ndarray) -> np.ndarray:
    """Power of the Hann taper's spectrum at ``x`` bins from its centre, 1 at 0:
    (sinc x / (1 − x²))², ¼ at x = ±1."""
    x = np.asarray(x, dtype=float)
    near = np.abs(np.abs(x) - 1.0) < 1e-9
    den = np.where(near, 1.0, 1.0 - x * x)
    return np.where(near, 0.25, (np.sinc(x) / den) ** 2)


def _expected_periodogram(bins: np.ndarray, duration_s: float, spectrum) -> np.ndarray:
    """The expected Hann-tapered periodogram at the bins ``bins`` (integers: frequency bins /
    ``duration_s``) of a process of one-sided spectrum ``spectrum(f)`` [unit²/Hz] (f ≥ 0
    [Hz]): the spectrum smoothed by the taper's kernel (:func:`_hann_kernel`). A spectrum that
    rises as f⁴ leaks into its lowest bins (a quarter of the next bin's power), which a fit
    against the spectrum itself takes for a drift there."""
    o = TAPER_OVERSAMPLING
    J = o * (int(np.max(bins)) + TAPER_LEAK_BINS)
    g = np.arange(J + 1) / (o * duration_s)
    S = np.asarray(spectrum(g), dtype=float)
    s_full = np.concatenate([S[:0:-1], S])                    # −J … J (symmetric)
    L = 2 * J
    kern = _hann_kernel(np.arange(-L, L + 1) / o)
    out = signal_fftconvolve(s_full, kern)
    return out[o * np.asarray(bins, dtype=np.int64) + J + L] / float(np.sum(kern))


def _with_drift(A, Q, C, dt: float, drift_var: float, cutoff_hz: float):
    """A height model (:func:`_height_model`) measured with a sensor drift: one more state, the
    drift d / σ_d (unit variance), first order, d_k+1 = a d_k + w, a = exp(−2π f_c dt), added to
    the measured acceleration with weight σ_d. ``drift_var`` σ_d² [m²/s⁴]; 0: the model as
    it is."""
    if drift_var <= 0:
        return A, Q, C
    a = math.exp(-2 * math.pi * cutoff_hz * dt)
    return (linalg.block_diag(A, [[a]]), linalg.block_diag(Q, [[1.0 - a * a]]),
            np.hstack([C, [[math.sqrt(drift_var)]]]))


@functools.lru_cache(maxsize=256)
def _height_steady_state(dt: float, speed_ms: float, component: str, track_class: int,
                         longest_wavelength_m: float, shortest_wavelength_m: float, r: float,
                         drift_var: float, cutoff_hz: float) -> estimator.SteadyState:
    """Steady state of one height component's model (:func:`_height_model`) measured through
    its acceleration with white noise of variance ``r`` and a drift of variance ``drift_var``
    (:func:`_with_drift`) [m²/s⁴]."""
    A, Q, C, _ = _height_model(dt, speed_ms, component, track_class, longest_wavelength_m,
                               shortest_wavelength_m)
    A, Q, C = _with_drift(A, Q, C, dt, drift_var, cutoff_hz)
    return estimator.steady_state(A, C, Q, [[max(r, NOISE_FLOOR ** 2)]])


_COMPONENT_SHARE = {"vertical": 0.5, "crosslevel": 2.0}
"""Variance of a component, (l + r) / 2 or l − r, of two independent sensors' errors of unit
variance."""


def _out_of_band_variance(y: np.ndarray, dt: float, f_band: float) -> np.ndarray:
    """Variance per column of ``y`` above ``f_band`` [Hz] (2nd-order Butterworth high-pass
    at twice it), scaled to the whole band 0 … 1 / (2 dt) as for white noise."""
    nyq = 0.5 / dt
    fc = min(2.0 * f_band, 0.5 * nyq)
    hp = zero_phase(y, dt, fc, 2, "highpass", "odd")
    return np.mean(hp ** 2, axis=0) * nyq / (nyq - fc)


class HeightEstimator:
    """Heights from accelerations with a track prior (replaces the double integration with a
    drift high-pass where ``track_prior`` is on).

    Columns come in left/right pairs (a sideframe pair or a wheelset): their mean is a rail
    profile (FRA "vertical"), their difference a cross level (FRA "crosslevel"), each the
    output of :func:`_height_model`, measured through its acceleration with white noise of
    the given RMS; the RTS smoother (online: the filter) gives the height and its error
    variance. Where the accelerations carry the height (a few times (2πf)² above their noise)
    it is their double integral; below, it reverts to the prior's mean, zero, and its variance
    to the prior's: a twist the data do not show is not invented.
    """

    def __init__(self, dt, speed_ms, acc: np.ndarray | None, noise_rms: float, track_class: int,
                 longest_wavelength_m: float, online: bool, calibration: int | None = None,
                 shortest_wavelength_m: float = SHORTEST_WAVELENGTH_M,
                 variance: dict[str, float] | None = None, drift_rms: float = 0.0,
                 drift_cutoff_hz: float = DRIFT_CUTOFF_HZ):
        self.online = online
        self.models = {}
        self.variance = variance or self.measurement_variance(
            acc[:calibration], dt, speed_ms / shortest_wavelength_m, noise_rms)
        for component, r in self.variance.items():
            ss = _height_steady_state(float(dt), float(speed_ms), component, int(track_class),
                                      float(longest_wavelength_m), float(shortest_wavelength_m),
                                      float(r), _COMPONENT_SHARE[component] * drift_rms ** 2,
                                      float(drift_cutoff_hz))
            scale = _height_model(float(dt), float(speed_ms), component, int(track_class),
                                  float(longest_wavelength_m), float(shortest_wavelength_m))[3]
            P = ss.P_filt if online else ss.P_smooth
            self.models[component] = (ss, scale[0], math.sqrt(max(P[0, 0], 0.0)) * scale[0])

    @classmethod
    def fit_drift(cls, acc: np.ndarray, dt: float, speed_ms: float, noise_rms: float,
                  track_class: int, longest_wavelength_m: float,
                  drift_cutoff_hz: float = DRIFT_CUTOFF_HZ,
                  shortest_wavelength_m: float = SHORTEST_WAVELENGTH_M,
                  record_dt: float | None = None) -> float:
        """The drift RMS [m/s²] on :data:`DRIFT_GRID_M_S2` of the accelerometers of ``acc``
        (n, 2 k: left/right pairs, white noise ``noise_rms`` per sample of ``record_dt``, the
        step of the record ``acc`` was decimated from, default ``dt``) of greatest likelihood
        (Whittle's, on the periodogram of the pairs' cross levels), from its second bin (the lowest is the
        record's straight line's, taken off) to :data:`DRIFT_FIT_FACTOR` times the
        higher of the drift's bandwidth and the longest wavelength's frequency, with the
        cross level's track spectrum (the acceleration of :func:`_height_model`'s) scaled by a
        level fitted with it (:data:`DRIFT_LEVEL_GRID`).

        The periodogram is of the Hann-tapered record and is compared with each part's
        expected periodogram, its spectrum smoothed by the taper's kernel (the debiased
        Whittle likelihood): the track's acceleration, rising as f⁴, leaks a quarter of a
        bin's power into the bin below, and against the bare spectrum the lowest bin of a
        clean Case 2 read as a 0.01 m/s² drift. A drift is taken only where it gains more than
        the Bayesian information criterion's price of one parameter, ½ ln N.

        A rail's cross level is stationary (the FRA spectrum is flat below Ω_s), so its
        acceleration falls as ω⁴ at long wavelengths; a sensor's drift does not. The two are
        told apart by the shape of the spectrum, whatever the track's roughness (its level is
        fitted). A drift the model lacks is taken for track and integrated twice into heights
        (0.02 m/s² at 0.05 Hz is 0.2 m). The fit is in the frequency domain because there the
        band that holds the drift can be chosen (a filter's likelihood at 1 kHz is ruled by
        the kHz band the model does not describe), and on the cross level, the component the
        forces take (the warp's twist, the wheelsets' roll): the mean rail's long waves below
        the longest wavelength kept are the prior's choice, not the track's. Fewer than
        :data:`DRIFT_FIT_BINS` periodogram bins in the band (a short or fast record, whose
        drift is what its straight line takes off): no drift."""
        f_fit = DRIFT_FIT_FACTOR * max(drift_cutoff_hz, speed_ms / longest_wavelength_m)
        f_fit = min(f_fit, speed_ms / shortest_wavelength_m)
        y = cls._components(acc)["crosslevel"]
        n = y.shape[0]
        f = np.fft.rfftfreq(n, dt)
        # from the second bin: the record's straight line, taken off, leaves its lowest bin
        # not of any stationary spectrum (nor does a record's own start and end)
        k = np.flatnonzero((np.arange(f.size) >= 2) & (f <= f_fit))
        if k.size < DRIFT_FIT_BINS:
            return 0.0
        t = np.arange(n) - 0.5 * (n - 1)
        y = y - y.mean(axis=0) - np.outer(t, t @ y) / (t @ t)          # the line off
        window = np.hanning(n)
        spec = np.abs(np.fft.rfft(y * window[:, None], axis=0)[k]) ** 2
        periodogram = (2 * dt / np.sum(window ** 2)) * spec.mean(axis=1)
        # the spectra are those of the record at its own step (``record_dt``; ``acc`` may be
        # it decimated after an anti-alias low-pass, which keeps the spectrum below it: the
        # model sampled at the coarser step would fold the track's content above its Nyquist
        # frequency onto the lowest bins), the white noise's of ``noise_rms`` per sample of it
        sdt = record_dt or dt
        white = 2 * sdt * max(_COMPONENT_SHARE["crosslevel"] * noise_rms ** 2, NOISE_FLOOR ** 2)
        # each part's expected periodogram (the taper's leakage included: debiased)
        track = _expected_periodogram(k, n * dt, lambda g: _acceleration_spectrum(
            g, sdt, speed_ms, "crosslevel", track_class, longest_wavelength_m,
            shortest_wavelength_m))
        drift = _expected_periodogram(k, n * dt, lambda g: (2 / math.pi) * drift_cutoff_hz
                                      / (g ** 2 + drift_cutoff_hz ** 2))
        s2 = np.square(DRIFT_GRID_M_S2)
        S = (np.asarray(DRIFT_LEVEL_GRID)[:, None, None] * track
             + _COMPONENT_SHARE["crosslevel"] * s2[None, :, None] * drift + white)
        total = -y.shape[1] * np.sum(np.log(S) + periodogram / S, axis=2)
        values = y.shape[1] * k.size
        # the track's level is a nuisance: the drift of greatest likelihood over it; a drift
        # is taken only where it raises the likelihood by more than the Bayesian information
        # criterion's price of one parameter, ½ ln N over the N periodogram values (a
        # rougher or smoother track than the prior's shape, or a record's own end effects,
        # otherwise buy the grid's least drift, whose slow state lengthens the heights'
        # memory and a chunked inversion's overlaps)
        best = total.max(axis=0)
        i = int(np.argmax(best))
        if best[i] - best[0] <= 0.5 * math.log(max(values, 2)):
            return 0.0
        return float(DRIFT_GRID_M_S2[i])

    @classmethod
    def measurement_variance(cls, acc: np.ndarray, dt: float, f_band: float,
                             noise_rms: float) -> dict[str, float]:
        """Measurement noise variance of each component's acceleration [m²/s⁴]: the sensor
        noise's share and what the rail model does not explain, the content of ``acc`` above
        the rail band ``f_band`` [Hz] (the sideframe ringing on its primary, wedge kicks),
        taken as white over the band."""
        out = {}
        for component, y in cls._components(acc).items():
            out_of_band = _out_of_band_variance(y, dt, f_band)
            share = 0.5 if component == "vertical" else 2.0     # (l + r) / 2, l − r
            out[component] = share * noise_rms ** 2 + float(np.max(out_of_band))
        return out

    @staticmethod
    def _components(acc: np.ndarray) -> dict[str, np.ndarray]:
        left, right = acc[:, 0::2], acc[:, 1::2]
        return {"vertical": 0.5 * (left + right), "crosslevel": left - right}

    def heights(self, acc: np.ndarray) -> np.ndarray:
        """Heights [m] of the columns of ``acc`` (n, 2 k), left/right pairs."""
        out = np.empty_like(acc)
        parts = {}
        for component, y in self._components(acc).items():
            ss, scale, _ = self.models[component]
            xf = estimator.run_filter(ss, y[:, None, :])
            x = xf if self.online else estimator.run_smoother(ss, xf, states=[0])
            parts[component] = scale * x[:, 0, :]
        out[:, 0::2] = parts["vertical"] + 0.5 * parts["crosslevel"]
        out[:, 1::2] = parts["vertical"] - 0.5 * parts["crosslevel"]
        return out

    @property
    def crosslevel_std(self) -> float:
        """Error std of each pair's estimated cross level [m]."""
        return self.models["crosslevel"][2]


def _integrate_twice(acc: np.ndarray, dt: float, cutoff: float, online: bool) -> np.ndarray:
    """Heights from accelerations (columns) with drift control: zero-phase (offline, as the
    other methods) or causal (online: trapezoidal integration, each integral high-passed by a
    causal 2nd-order Butterworth)."""
    if not online:
        return double_integrate(acc, dt, cutoff)[0]
    sos = sps.butter(2, cutoff * 2 * dt, btype="highpass", output="sos")
    v = sps.sosfilt(sos, np.cumsum(acc - acc[:1], axis=0) * dt, axis=0)
    return sps.sosfilt(sos, np.cumsum(v, axis=0) * dt, axis=0)


def _car_body(acc_cz, acc_cy, z_sf, wagon, dt, opts, about=None, record=False) -> dict:
    """The car body's nest forces (:func:`inverse.carbody.rigid_body`; ``about``: the warp by
    the tangent of that nominal, ``record``: the nominal's warp recorded as ``warp_path``)."""
    return rigid_body(acc_cz, wagon, dt, acc_carbody_y=acc_cy,
                      sensor_height_m=opts["sensor_height_m"],
                      bolster_compliance=bool(opts["bolster_compliance"]), sideframe_z=z_sf,
                      warp_model=opts["warp"], gravity_roll=bool(opts["gravity_roll"]),
                      warp_about=about, record_warp=record)


def _sideframe_reading(acc_sz, acc_w, dt, opts) -> np.ndarray:
    """The sideframes' acceleration (n, 4) [m/s²] their balances take by
    ``opts["sideframe_inertia"]`` (:func:`_forces`), from their own (``acc_sz``) and their
    wheelsets' (``acc_w``, (n, 8)) accelerations."""
    reading = opts["sideframe_inertia"]
    if reading == "bounded" and not opts.get(MEASURED_WHEELSETS_KEY, False):
        reading = "wheelsets"      # the bound needs the wheelsets' own measured motion
    if reading == "wheelsets":
        return _sideframe_of(acc_w)
    if reading == "bounded":
        return bounded_sideframe(acc_sz, _sideframe_of(acc_w), dt)
    return acc_sz


def _wheel_motion(acc_w, wagon, dt, opts, lateral: bool) -> dict:
    """:func:`inverse.equilibrium.wheel_motion` of the wheelsets' accelerations ``acc_w`` at
    the options' speed (``lateral``: the balance has the primary's lateral forces)."""
    return equilibrium.wheel_motion(acc_w, dt, opts[SPEED_KEY], wagon, lateral)


def _forces(acc_cz, acc_cy, acc_sz, acc_sy, acc_w, z_w, z_sf, wagon, dt, opts,
            rb=None, about=None, motion=None, sideframe_acc=None) -> dict:
    """Step 3: nest, primary and wheel–rail forces from (estimated) kinematics (``rb``: the
    car body's nest forces, if already known for these kinematics; ``about``: a band term's
    warp by the tangent of the estimate's, :mod:`inverse.warp_tangent`; ``motion``: the
    wheels' pitch and lateral motion, :func:`_wheel_motion`, if already known for these
    wheelset accelerations, this speed and the wagon parameters it reads
    (:data:`_WHEEL_MOTION_FREE`); ``sideframe_acc``: the sideframes' acceleration as their
    balances read it, :func:`_sideframe_reading`, if already known for these sideframe and
    wheelset accelerations and this reading). The band terms that change none of what these
    are made of take the estimate's: the same numbers, without the pitch filter's, the creep
    relaxation's and the bound's moving maximum's passes over the record (18 of the 26 force
    steps of an estimate with its default bands).

    The sideframe's inertia in its Newton–Euler balance, F_P = F_S + m_sf (a_sf + g), is by
    default (``sideframe_inertia="bounded"``, with axleboxes) its own measured acceleration
    with its departure from its wheelsets' mean held within what the wheelsets drive
    (:func:`bounded_sideframe`); ``"wheelsets"`` (the default without axleboxes): the mean of
    its two wheelsets' accelerations, the motion its primary imposes; ``"measured"``: its own.
    Where a wedge breaks away the friction force steps inside the nest and kicks the 482 kg
    sideframe (single samples of tens of m/s²): that impulse is internal to nest and
    sideframe, the car body's nest force F_S does not contain it, and m_sf a_sf alone puts it
    on the primary (Class 3, 20–50 km/h: wheel unloading over-predicted by 27–40 % on the
    bristle-wedge truth)."""
    rb = rb or _car_body(acc_cz, acc_cy, z_sf, wagon, dt, opts, about)
    if sideframe_acc is None:
        sideframe_acc = _sideframe_reading(acc_sz, acc_w, dt, opts)
    if motion is None:
        motion = _wheel_motion(acc_w, wagon, dt, opts, rb["y"] is not None)
    eq = equilibrium.bogie_equilibrium(rb["z"], sideframe_acc, acc_w, wagon, rb["y"], acc_sy,
                                       z_w if opts["primary_roll"] else None, **motion)
    out = {ch.FORCE_SS_Z: rb["z"], ch.FORCE_PS_Z: eq["ps_z"], ch.FORCE_WR_Z: eq["wr_z"]}
    if rb["y"] is not None:
        out.update({ch.FORCE_SS_Y: rb["y"], ch.FORCE_PS_Y: eq["ps_y"],
                    ch.FORCE_WR_Y: eq["wr_y"]})
        # the balances' lateral forces are inertial; turned into the track plane by the
        # wheelsets' estimated rolls (their heights are those of the axleboxes, or of the
        # rail estimate under the sideframes: both at ±y_p)
        out = to_track_plane(out, z_w, wagon.sideframe_y)
    return out


SPEED_KEY = "_speed_ms"
"""Key of the options dict :func:`estimate_forces` hands its steps: the speed [m/s], a number
or one per sample (the wheelsets' creep relaxation,
:func:`inverse.equilibrium.wheelset_lateral`)."""

MEASURED_WHEELSETS_KEY = "_wheelsets_measured"
"""Key of the options dict :func:`estimate_forces` hands its steps: whether the wheelsets'
accelerations are the axleboxes' (measured) or the rail estimator's."""

SIDEFRAME_BOUND_FACTOR = 2.0
"""The ``bounded`` reading: the sideframe's departure from its wheelsets' mean is kept up to
this multiple of the wheelsets' own largest acceleration nearby (:func:`bounded_sideframe`)."""

SIDEFRAME_BOUND_S = 0.003
"""... within ± this time [s] (at least one sample)."""


def bounded_sideframe(acc_sf: np.ndarray, acc_wheelsets: np.ndarray, dt: float) -> np.ndarray:
    """The sideframe's acceleration for its balance (``sideframe_inertia="bounded"``): its own
    measured one, a_w + r with r = a_sf − a_w (a_w the mean of its two wheelsets'), but r
    held within ±k max|a_w| over ±3 ms (k = :data:`SIDEFRAME_BOUND_FACTOR`).

    The sideframe rides its wheelsets on the stiff primary: what the wheelsets do to it (a
    rail impact rings them at ~190 Hz by ±150 m/s² on the axleboxes, the sideframe by ±30)
    moves it relative to them by the order of their own motion, and its own acceleration is
    then the right one in its balance (the wheelsets' mean took a 15 mm triangular dip's WR
    peaks 48 % off, the measured reading 11 %). A departure far beyond the wheelsets' own came
    from the nest side: a wedge's break-away impulse (the bristle wedge's nest force +48 kN for
    one sample, the sideframe −95 m/s², the axleboxes −2), which the car body's nest force
    does not carry, and which, taken as the sideframe's inertia, would put m_sf a on the
    primary (Class 3 at 30 km/h: 21.9 % against 6.5 % by the wheelsets' mean; bounded 4.7 %).
    Columns b1l … b2r (n, 4) [m/s²]."""
    from scipy.ndimage import maximum_filter1d

    half = max(1, int(round(SIDEFRAME_BOUND_S / dt)))
    aw = np.asarray(acc_wheelsets, dtype=float)
    bound = SIDEFRAME_BOUND_FACTOR * maximum_filter1d(np.abs(aw), 2 * half + 1, axis=0,
                                                       mode="nearest")
    return aw + np.clip(np.asarray(acc_sf, dtype=float) - aw, -bound, bound)


def _perturbed(wagon: WagonParameters, option: str, sigma: float) -> WagonParameters:
    """The wagon with one parameter moved by one standard deviation ``sigma``."""
    name, kind = PARAMETER_FIELDS[option]
    f = sigma if kind == "factor" else 1.0 + sigma
    if name == "carbody":
        b = wagon.carbody
        field = "carbody_loaded" if wagon.load == "loaded" else "carbody_empty"
        return wagon.replace(**{field: dataclasses.replace(
            b, mass=b.mass * f, ixx=b.ixx * f, iyy=b.iyy * f, izz=b.izz * f)})
    return wagon.replace(**{name: getattr(wagon, name) * f})


def _moved_sensors(acc_cz: np.ndarray, wagon: WagonParameters, sigma_m: float):
    """The car-body vertical accelerations (b1l, b1r, b2l, b2r) with one sensor at a time
    moved by ``sigma_m`` along x, then along y: the rigid car body's acceleration there,
    from the gradient between the sensors (as a sensor off its spot measures)."""
    bx = wagon.bogie_x
    xs = np.array([bx[0], bx[0], bx[1], bx[1]])
    ys = np.array([1.0, -1.0, 1.0, -1.0]) * wagon.sideframe_y
    for j in range(4):
        for other, span in ((j ^ 2, xs[j ^ 2] - xs[j]), (j ^ 1, ys[j ^ 1] - ys[j])):
            moved = acc_cz.copy()
            moved[:, j] += sigma_m * (acc_cz[:, other] - acc_cz[:, j]) / span
            yield moved


def _add_squared_change(total: np.ndarray, changed: np.ndarray, nominal: np.ndarray,
                        divisor: float = 1.0) -> None:
    """total += (changed − nominal)² / divisor in place [N²]: one band term's variance.
    Arrays of one memory layout run as one compiled pass over their memory (no temporary
    of the record's size); others through numpy (the same numbers)."""
    arrays = (total, changed, nominal)
    if (all(a.flags.c_contiguous for a in arrays) or all(a.flags.f_contiguous
                                                        for a in arrays)):
        _add_squared_change_flat(total.ravel(order="K"), changed.ravel(order="K"),
                                 nominal.ravel(order="K"), float(divisor))
    else:
        total += (changed - nominal) ** 2 / divisor


@njit(cache=True)
def _add_squared_change_flat(total, changed, nominal, divisor):
    """:func:`_add_squared_change` on flat arrays of one layout."""
    for i in range(total.shape[0]):
        d = changed[i] - nominal[i]
        total[i] += d * d / divisor


def _moving_rms(x: np.ndarray, n: int) -> np.ndarray:
    """Square root of the moving mean of the variances ``x`` (samples, columns) [N²] over
    ``n`` samples, centred as ``np.convolve(column, ones(n) / n, "same")`` (zeros beyond the
    record) [N]."""
    if n <= 1:
        return np.sqrt(x)
    x = np.asarray(x, dtype=float)
    out = output_array(x.shape)
    _moving_mean(x, n, out)
    return np.sqrt(np.maximum(out, 0.0, out=out), out=out)


@njit(cache=True)
def _moving_mean(x, w, out):
    """Mean of x[t − w // 2 … t + (w − 1) // 2] (zeros outside the record) for each column of
    x (n, k), into ``out`` (n, k; :func:`inverse.integration.output_array`): a running
    sum, summed afresh every w samples so that no rounding of a large value that has left the
    window lingers. O(n) per column where a convolution is O(n w)."""
    n, k = x.shape
    lo, hi = w // 2, (w - 1) // 2
    for c in range(k):
        s = 0.0
        for t in range(n):
            if t % w == 0:
                s = 0.0
                for i in range(max(t - lo, 0), min(t + hi, n - 1) + 1):
                    s += x[i, c]
            else:
                if t + hi < n:
                    s += x[t + hi, c]
                if t - lo - 1 >= 0:
                    s -= x[t - lo - 1, c]
            out[t, c] = s / w


FIT_KEY = "kalman_fit"
"""Metadata key of a record's fitted levels (:class:`Levels`, from a first pass over the whole
record), given to each window of a chunked inversion."""

from .registry import FIRST_ROW_KEY, RECORD_DETREND_KEY  # noqa: E402,F401  (a window's first
# row and what was taken off the record before: the bands' draws)

STITCHED_KEY = "kalman_calibration_record"
"""Metadata key (true) of a record made of the blocks of :func:`calibration_rows` end to end,
inverted to fit the levels of a long record."""


class Levels:
    """What an estimate fits to the record as a whole (noise RMS, the jerk intensities' grid
    values, the sideframes' and wheelsets' RMS accelerations, the heights' measurement
    variances): ``given`` by a first pass (a chunked inversion: every window uses the whole
    record's), else computed on the first use from the record's calibration data and kept.
    ``values`` is JSON-able (numbers, lists, dicts by name)."""

    def __init__(self, given: dict | None = None):
        self.given = given is not None
        self.values: dict[str, Any] = dict(given or {})

    def get(self, name: str, compute):
        """The level ``name``: the given one, else ``compute()`` (once)."""
        if name not in self.values:
            if self.given:
                raise ScenarioError(f"metadata {FIT_KEY}: level {name!r} is missing (the "
                                    "first pass fitted another option set)")
            self.values[name] = compute()
        return self.values[name]


BAND_WINDOW_S = 0.1
"""Moving window of the bands' variances [s] (centred)."""

SEED = 12345
"""Seed of the bands' noise draws."""

DRAW_BLOCK_ROWS = 4096
"""Rows per block of the bands' noise draws, each block from its own generator."""


def row_normals(seed: tuple[int, ...], first_row: int, n: int, m: int) -> np.ndarray:
    """Standard normal draws (n, m) for the rows first_row … first_row + n − 1 of a record:
    block b of :data:`DRAW_BLOCK_ROWS` rows from a generator seeded by (``seed``, b), so that
    a window of a record draws on its rows what the whole record draws there."""
    b0 = first_row // DRAW_BLOCK_ROWS
    b1 = (first_row + n - 1) // DRAW_BLOCK_ROWS + 1
    out = np.concatenate([np.random.default_rng((*seed, b)).standard_normal((DRAW_BLOCK_ROWS, m))
                          for b in range(b0, b1)])
    return out[first_row - b0 * DRAW_BLOCK_ROWS:][:n]


def record_trend(meta: dict, detrend: bool, online: bool, n: int,
                 calibration_rows: int) -> tuple[str, int] | None:
    """What was taken off the record's accelerations, as its noise draws take it off theirs:
    ("rows", N) the straight line over the record's N rows, ("bias_rows", k) the mean of its
    first k rows, None nothing. ``detrend``: the method takes it off here (``online``: the
    bias of the first ``calibration_rows``, else the line of these ``n`` rows); else what the
    metadata says was taken off before (:data:`inverse.registry.RECORD_DETREND_KEY`)."""
    if detrend:
        return ("bias_rows", min(n, calibration_rows)) if online else ("rows", n)
    told = meta.get(RECORD_DETREND_KEY)
    if not told:
        return None
    try:
        (kind, rows), = dict(told).items()
        rows = int(rows)
    except (TypeError, ValueError):
        kind, rows = None, 0
    if kind not in ("rows", "bias_rows") or rows < 1:
        raise ScenarioError(f"metadata {RECORD_DETREND_KEY} = {told!r}: must be {{'rows': N}} "
                            "or {'bias_rows': k} with a count of rows ≥ 1")
    return str(kind), rows


@functools.lru_cache(maxsize=64)
def _draw_line(seed: tuple[int, ...], trend: tuple[str, int], m: int):
    """Mean and slope per row (m,) of the draws :func:`row_normals` gives the record's rows
    for ``seed``, as ``trend`` fits them (:func:`record_trend`), block by block (a long
    record's draws are never held whole)."""
    kind, rows = trend
    centre = 0.5 * (rows - 1)
    total, moment = np.zeros(m), np.zeros(m)
    for b in range(-(-rows // DRAW_BLOCK_ROWS)):
        x = np.random.default_rng((*seed, b)).standard_normal((DRAW_BLOCK_ROWS, m))
        x = x[:rows - b * DRAW_BLOCK_ROWS]
        total += x.sum(axis=0)
        if kind == "rows":
            moment += (np.arange(b * DRAW_BLOCK_ROWS, b * DRAW_BLOCK_ROWS + len(x))
                       - centre) @ x
    slope = moment / (rows * (rows * rows - 1.0) / 12.0) if kind == "rows" and rows > 1 \
        else np.zeros(m)
    mean = total / rows
    mean.flags.writeable = slope.flags.writeable = False
    return mean, slope


def detrended_normals(seed: tuple[int, ...], first_row: int, n: int, m: int,
                      trend: tuple[str, int] | None) -> np.ndarray:
    """:func:`row_normals` less what ``trend`` took off the record's data
    (:func:`record_trend`), fitted to the whole record's draws: the noise of the data was
    taken off with it (a draw's mean and slope over a 20 s record, σ/√n and so, are what a
    smoother of a mode without signal makes a slow ramp of, and the track prior mm of
    twist)."""
    x = row_normals(seed, first_row, n, m)
    if trend is not None and first_row == 0 and n >= trend[1]:
        # the whole record (or, online, its first rows) at hand: fitted on these draws
        if trend[0] == "rows" and n == trend[1]:
            return detrend_linear(x)
        if trend[0] == "bias_rows":
            return x - x[:trend[1]].mean(axis=0)
    if trend is not None:
        mean, slope = _draw_line(tuple(seed), trend, m)
        k = np.arange(first_row, first_row + n, dtype=float) - 0.5 * (trend[1] - 1)
        x -= mean + np.multiply.outer(k, slope)
    return x


_DRAW_GROUPS = ("carbody_z", "carbody_y", "sideframe_z", "sideframe_y", "axlebox_z")
"""The channel groups in the order of their noise draws' seeds."""


def decay_rates(ss: estimator.SteadyState, step: float) -> tuple[float, float]:
    """Slowest decay rates [1/s] of a steady-state filter's memory of the past (its closed loop
    (I − K C) A: a start from x = 0 is forgotten as its spectral radius ρ to the power of the
    steps) and of the RTS smoother's of the future (its gain G: an end at x_s = x_f), −ln ρ per
    ``step`` [s]."""
    n = ss.A.shape[0]
    rho_f = np.max(np.abs(np.linalg.eigvals((np.eye(n) - ss.K @ ss.C) @ ss.A)))
    rho_g = np.max(np.abs(np.linalg.eigvals(ss.G)))
    return tuple(-math.log(min(max(float(r), 1e-300), 1.0 - 1e-15)) / step
                 for r in (rho_f, rho_g))


def butterworth_rate(cutoff_hz: float, order: int) -> float:
    """Decay rate [1/s] of a Butterworth filter's slowest poles: ω_c sin(π / (2 N))."""
    return 2 * math.pi * cutoff_hz * math.sin(math.pi / (2 * order))


def _rms(x: np.ndarray) -> float:
    """RMS of all of ``x`` [its unit]."""
    return float(np.sqrt(np.mean(x ** 2)))


def _rms_columns(x: np.ndarray) -> np.ndarray:
    """RMS of each column of ``x`` (n, m) [its unit]."""
    return np.sqrt(np.mean(x ** 2, axis=0))


def drift_source(groups) -> str:
    """The channel group the wheelsets' heights, and so the drift's fit, come from: the
    axleboxes where ``groups`` (a mapping by group) has them, else the sideframes (their drift
    reaches the wheelsets through the rail estimator)."""
    return "axlebox_z" if "axlebox_z" in groups else "sideframe_z"


def fit_sensor_drift(acc: dict[str, np.ndarray], noise: dict[str, np.ndarray], dt: float,
                     speed_ms: float, opts: dict, record_dt: float | None = None) -> float:
    """The accelerometers' drift RMS [m/s²] (:meth:`HeightEstimator.fit_drift`) of the
    sensors of :func:`drift_source` in ``acc`` (``record_dt``: the step ``acc`` was decimated
    from)."""
    key = drift_source(acc)
    return HeightEstimator.fit_drift(acc[key], dt, speed_ms, float(np.max(noise[key])),
                                     int(opts["track_class"]),
                                     float(opts["longest_wavelength_m"]),
                                     float(opts["drift_bandwidth_hz"]), record_dt=record_dt)


def estimate_forces(acc: dict[str, np.ndarray], dt: float, speed_ms: float,
                    wagon: WagonParameters, opts: dict, noise: dict[str, np.ndarray],
                    info: dict, distance_m: np.ndarray | None = None,
                    levels: Levels | None = None, first_row: int = 0,
                    stitched: bool = False, fit_only: bool = False,
                    trend: tuple[str, int] | None = None) -> tuple[dict, dict]:
    """Steps 1–4. ``acc``: "carbody_z" (n,4), "sideframe_z" (n,4) and optionally "carbody_y"
    (n,2), "sideframe_y" (n,4), "axlebox_z" (n,8) [m/s², detrended]; ``noise``: the same keys,
    noise RMS per column [m/s²]; ``distance_m`` (n,): the distance run per sample where the
    speed varies (the rail model's delay follows it; ``speed_ms`` is then the mean speed).
    ``levels``: the record's fitted levels (default: fitted here, on the calibration data);
    ``first_row``: the record's row of the first sample (the bands' noise draws);
    ``stitched``: ``acc`` is the blocks of :func:`calibration_rows` end to end;
    ``fit_only``: a first pass, of which only the levels and the memories (``info``) are used:
    the bands' kinematics are fitted as with bands (their levels, their models' memories),
    their forces are not computed (the std is zero); ``trend``: what was taken off the
    record's accelerations (:func:`record_trend`), which its noise draws take off theirs.
    Returns (forces per channel group, std per channel group); ``info["fit"]``: the levels."""
    online = bool(opts["online"])
    levels = levels or Levels()
    memory = info.setdefault("memory_rates_per_s", {})

    def note(name, causal, anticausal=None, amplitude=1.0, causal_only=False):
        # the decay rates [1/s] of what a sample's estimate remembers of the samples before
        # it and (offline, unless a causal filter's) after it, and the size of that memory
        # (the state's RMS) relative to its group's largest: the overlaps of a chunked
        # inversion
        memory[name] = [float(causal), None if online or causal_only
                        else float(anticausal or causal), float(amplitude)]

    n = acc["carbody_z"].shape[0]
    calib = max(2, int(ONLINE_CALIBRATION_S / dt)) if online else n
    sm = {}
    for k, v in acc.items():
        basis = _hadamard(v.shape[1]) if k in MODAL_GROUPS else None
        given = levels.values.get(f"ratio/{k}")
        sm[k] = smooth_accelerations(v, dt, noise[k], online, calib, basis, given, stitched)
        levels.get(f"ratio/{k}", lambda: sm[k]["ratio_index"])
        # a mode's estimate starts from zero in a window where the whole record's has its
        # state: what it forgets is as large as the mode (a mode a rigid body does not have
        # is noise alone, its slow smoother forgets nothing that matters)
        modes = _rms_columns(sm[k]["a"][:calib] @ sm[k]["basis"].T)
        for i, m in enumerate(sm[k]["models"]):
            note(f"acceleration/{k}/{i}", *decay_rates(m, dt),
                 amplitude=modes[i] / max(float(modes.max()), 1e-300))
    a = {k: v["a"] for k, v in sm.items()}
    info["noise_rms_m_s2"] = {k: [float(x) for x in v] for k, v in noise.items()}
    info["acc_error_std_m_s2"] = {k: [float(x) for x in v["std"]] for k, v in sm.items()}

    has_ab = "axlebox_z" in acc
    opts = {**opts, MEASURED_WHEELSETS_KEY: has_ab,
            SPEED_KEY: speed_ms if distance_m is None else np.gradient(distance_m, dt)}
    sf_noise = float(np.max(noise["sideframe_z"]))
    rms_sf = levels.get("rms_sideframe_z", lambda: _rms(a["sideframe_z"][:calib]))
    sf_total = math.hypot(sf_noise, MODEL_ERROR_FRACTION * rms_sf)

    def rail_estimator(v):
        # only without axleboxes: with them each wheelset's motion is measured (kinematics)
        if has_ab:
            return None
        est = RailEstimator(dt, v, wagon, rms_sf, sf_total)
        info.setdefault("rail_decimations", []).append(est.decimation)
        note(f"rails/{v!r}", *decay_rates(est.ss, est.h))
        if est.decimation > 1:
            note(f"rails_antialias/{v!r}", butterworth_rate(0.4 / est.h, 4))
        return est

    rails = rail_estimator(speed_ms)
    info["sensors"] = "car body + sideframes" + (" + axleboxes" if has_ab else "")
    if rails is not None:
        info.update(rail_model_rate_hz=1.0 / rails.h, rail_model_delay_samples=rails.delay)

    def drift_cutoff(v):
        return drift_cutoff_hz(v, wagon.bounce_frequency, opts["longest_wavelength_m"])

    wheelsets = opts["wheelsets"]

    prior = {"off": (), "wheelsets": ("wheelsets",),
             "both": ("wheelsets", "sideframes")}[opts["track_prior"]]
    # the heights' measurement noise: the sensors' own (see the axleboxes' below)
    sf_height_noise = math.hypot(sf_noise, MODEL_ERROR_FRACTION * rms_sf)

    height_estimators: dict = {}    # per (heights, speed): built on the data, reused by the
    cross_std: dict[str, float] = {}  # noise draws (same gains: their error is the noise's)

    def sensor_drift():
        # the accelerometers' drift: stated, else (offline) of greatest likelihood on the
        # record (the nominal speed's; a band term's speed keeps it)
        if opts["drift_rms"] is not None:
            return float(opts["drift_rms"])
        if online:
            return ONLINE_DRIFT_RMS
        return levels.get("drift_rms", lambda: fit_sensor_drift(acc, noise, dt, speed_ms, opts))

    def heights(acc_, v, noise_rms, key):
        # where the sensors drift, the sideframes' heights too come through the track prior
        # with the drift as a state (unless the prior is off): the drift high-pass of a
        # double integration cannot tell a drift from a long rail wave
        if key in prior or (key == "sideframes" and prior and sensor_drift() > 0):
            if key == "sideframes" and key in prior:
                # the rail band only, as the axleboxes' below: above it the sideframe rings
                # on its primary and takes the wedges' kicks, content of tens of m/s² that
                # is not rail motion; as measurement noise it would swamp the long waves of
                # the twist (Class 3 at 30 km/h: its variance 0.29 against 1e-4 m²/s⁴ in
                # the band, the warp 14 against 4.5 kN RMS off), and the prior would put
                # level track there (online by a causal low-pass: the heights' filter is)
                acc_ = rail_band_lowpass(acc_, v, causal=online)
            est = height_estimators.get((key, v))
            if est is None:
                var = levels.get(f"height_variance/{key}/{v!r}", lambda: HeightEstimator.
                                 measurement_variance(acc_[:calib], dt,
                                                      v / SHORTEST_WAVELENGTH_M, noise_rms))
                drift = sensor_drift()
                info["drift_rms_m_s2"] = drift
                est = height_estimators[key, v] = HeightEstimator(
                    dt, v, None, noise_rms, int(opts["track_class"]),
                    float(opts["longest_wavelength_m"]), online, variance=var,
                    drift_rms=drift, drift_cutoff_hz=float(opts["drift_bandwidth_hz"]))
                cross_std.setdefault(key, est.crosslevel_std)
                for component, (ss, _, _) in est.models.items():
                    # the forces take the heights as left − right differences only (the
                    # warp's twist and cross level, the wheelsets' roll): the mean rail's
                    # memory, the track prior's longest wavelength, does not reach them
                    note(f"heights/{key}/{component}/{v!r}", *decay_rates(ss, dt),
                         amplitude=float(component == "crosslevel"))
            return est.heights(acc_)
        info.setdefault("drift_cutoff_hz", {})[key] = min(
            info.get("drift_cutoff_hz", {}).get(key, math.inf), drift_cutoff(v))
        return _integrate_twice(acc_, dt, drift_cutoff(v), online)

    def rail_band_lowpass(x, v, causal=False):
        # zero-phase, online too (a few ms), unless ``causal``: one forward pass, from rest at
        # the first sample
        fc = min(v / SHORTEST_WAVELENGTH_M, 0.4 / dt)
        if causal:
            memory[f"rail_band_causal/{v!r}"] = [butterworth_rate(fc, 2), None, 1.0]
            sos, zi = _butterworth(2, fc * 2 * dt, "lowpass")
            x = np.asarray(x, dtype=float)
            return sps.sosfilt(sos, x, axis=0, zi=zi[:, :, None] * x[0])[0]
        memory[f"rail_band/{v!r}"] = [butterworth_rate(fc, 2)] * 2 + [1.0]
        return lowpass(x, dt, fc)

    # the heights' measurement noise is the sensors' own, not the smoothed acceleration's
    # error std: the smoother takes the noise off above its corner only, and the heights are
    # made of the long waves below it, where the noise is as white as the sensor's
    ab_height_noise = (math.hypot(float(np.max(noise["axlebox_z"])), MODEL_ERROR_FRACTION
                                  * levels.get("rms_axlebox_z",
                                               lambda: _rms(a["axlebox_z"][:calib])))
                       if has_ab else None)

    def kinematics(raw_sz, smooth_sz, smooth_ab, v=speed_ms, rails=rails):
        if smooth_ab is not None:
            # the axleboxes measure each wheelset: its acceleration and heights from those,
            # and the sideframe's heights are the mean of its axleboxes' (the primary deflects
            # by ~0.2 mm); the sideframe's own acceleration carries the wedge kicks, whose
            # sampled area integrates to a random walk (Class 3 at 10 km/h: its twist 42 mm
            # RMS off, the axleboxes' 1 mm), and they reach the rail estimate. The heights
            # come from the rail band (the wheelsets ring on their Hertz contacts above it:
            # not rail motion, and not white noise within it)
            in_band = rail_band_lowpass(smooth_ab, v)
            z_w = heights(in_band, v, ab_height_noise, "wheelsets")
            return smooth_ab, z_w, _sideframe_of(z_w)
        # the sideframes' own heights from their accelerations (with the track prior, or
        # integrated twice with the drift high-pass as the other methods); each wheelset's
        # from its estimated acceleration
        z_sf = heights(smooth_sz, v, sf_height_noise, "sideframes")
        if wheelsets == "sideframe":
            # the wheelsets follow their sideframe's motion within the rail band: above
            # V / shortest wavelength the sideframe rattles on its stiff primary (single-sample
            # kicks of tens of m/s² where a wedge breaks away) while the 1.3 t wheelsets on
            # their Hertz contacts follow the rails
            acc_w = rail_band_lowpass(smooth_sz, v)[:, WHEEL_SIDEFRAME]
            return acc_w, z_sf[:, WHEEL_SIDEFRAME], z_sf
        acc_w = np.hstack([rails.estimate(raw_sz[:, 2 * b:2 * b + 2], None, online,
                                          distance_m) for b in range(2)])
        w_noise = math.hypot(float(np.max(rails.acc_std(online))), MODEL_ERROR_FRACTION
                             * levels.get(f"rms_wheelsets/{v!r}",
                                          lambda: _rms(acc_w[:calib])))
        return acc_w, heights(acc_w, v, w_noise, "wheelsets"), z_sf

    acc_w, z_w, z_sf = kinematics(acc["sideframe_z"], a["sideframe_z"], a.get("axlebox_z"))
    # the sideframes' pitch on their pads (causal: nothing of the samples after)
    note("sideframe_pitch", equilibrium.pitch_decay_rate(wagon), causal_only=True)
    # the wheelsets' lateral motion on their rails (causal as well)
    note("wheelset_lateral", equilibrium.lateral_decay_rate(
        wagon, float(np.max(opts[SPEED_KEY]))), causal_only=True)
    args = (a["carbody_z"], a.get("carbody_y"), a["sideframe_z"], a.get("sideframe_y"))
    draws = 0 if fit_only else int(opts["band_draws"])
    if fit_only:
        if opts["band_parameters"] and float(opts["band_speed"]) > 0:
            # the speed's band term: its rail model, heights and rail band at the other speed
            v = speed_ms * (1.0 + float(opts["band_speed"]))
            kinematics(acc["sideframe_z"], a["sideframe_z"], a.get("axlebox_z"), v,
                       rail_estimator(v))
        opts = {**opts, "band_parameters": False}
    # the band terms' warp: by the tangent of the estimate's friction history ("linear"), or
    # each term's history solved afresh ("nonlinear")
    rb = _car_body(args[0], args[1], z_sf, wagon, dt, opts,
                   record=opts["band_warp"] == "linear" and (draws > 0
                                                             or opts["band_parameters"]))
    about = rb.get("warp_path")
    # the wheels' motion and the sideframes' reading of the estimate's kinematics: each band
    # term that changes neither the wheelsets' nor the sideframes' accelerations, nor the
    # speed, nor what of the wagon they read takes them as they are (:func:`_forces`)
    motion = _wheel_motion(acc_w, wagon, dt, opts, rb["y"] is not None)
    sf_read = _sideframe_reading(args[2], acc_w, dt, opts)
    forces = _forces(*args, acc_w, z_w, z_sf, wagon, dt, opts, rb=rb, motion=motion,
                     sideframe_acc=sf_read)

    var = {g: np.zeros_like(v) for g, v in forces.items()}
    # sensor noise: draws through the same estimators and force equations
    window = max(1, int(round(BAND_WINDOW_S / dt)))
    info["band_window_s"] = window * dt
    for i in range(draws):
        # one draw at a time (a record's rows hold one draw's noise, not all of them at
        # once); the variance is summed into ``var`` (zero before: the same sum)
        e = {k: apply_smoothers(sm[k], detrended_normals((SEED, i, _DRAW_GROUPS.index(k)),
                                                         first_row, *v.shape, trend)
                                * noise[k], online)
             for k, v in acc.items()}
        e_sz_raw = detrended_normals((SEED, i, len(_DRAW_GROUPS)), first_row,
                                     *acc["sideframe_z"].shape, trend) * sf_total
        acc_w2, z_w2, z_sf2 = kinematics(acc["sideframe_z"] + e_sz_raw,
                                         a["sideframe_z"] + e["sideframe_z"],
                                         a["axlebox_z"] + e["axlebox_z"] if has_ab else None)
        args2 = tuple(None if v is None else v + e[k] for k, v in
                      zip(("carbody_z", "carbody_y", "sideframe_z", "sideframe_y"), args))
        del e, e_sz_raw
        f2 = _forces(*args2, acc_w2, z_w2, z_sf2, wagon, dt, opts, about=about)
        del acc_w2, z_w2, z_sf2, args2
        for g in forces:
            _add_squared_change(var[g], f2[g], forces[g], draws)
        del f2
    # the stated parameter uncertainty: one-sided sensitivities, one standard deviation each
    carried = []
    if opts["band_parameters"]:
        for f2 in _parameter_forces(args, acc_w, z_w, z_sf, wagon, dt, opts, acc, a, speed_ms,
                                    kinematics, rail_estimator, carried, rb, about, motion,
                                    sf_read):
            for g in forces:
                _add_squared_change(var[g], f2[g], forces[g])
        if opts["band_sideframe_inertia"]:
            # the sideframe's balance read the other way: with its own measured acceleration
            # where the estimate takes its wheelsets' mean (or the reverse). Where it moves
            # with its wheelsets the two agree; where the primary rings after a rail impact
            # (a dipped joint, a kink: ±100 m/s² at the axleboxes, a third of it on the
            # sideframe) or a nest impulse kicks the sideframe they part by m_sf times the
            # relative acceleration, and which is right depends on where the force came from
            # (the wheels or the nest), which no acceleration here tells
            carried.append("band_sideframe_inertia")
            # each reading the estimate is not (the larger change per sample); without
            # axleboxes "bounded" is "wheelsets"
            own = opts["sideframe_inertia"]
            readings = ("wheelsets", "measured", "bounded") if has_ab else ("wheelsets",
                                                                               "measured")
            change = {}
            for other in readings:
                if other == own or (not has_ab and own == "bounded" and other == "wheelsets"):
                    continue
                # the wheels' motion is the estimate's (the reading does not enter it)
                f2 = _forces(*args, acc_w, z_w, z_sf, wagon, dt,
                             {**opts, "sideframe_inertia": other}, rb=rb, motion=motion)
                for g in forces:
                    d = np.abs(f2[g] - forces[g])
                    change[g] = d if g not in change else np.maximum(change[g], d)
            for g in change:
                var[g] += change[g] ** 2
        if cross_std:
            # the track prior's error: each bogie's sideframe cross level (the warp) and each
            # wheelset's (the primary roll moment) moved by its error std, one at a time
            for f2 in _height_forces(args, acc_w, z_w, z_sf, wagon, dt, opts, cross_std, rb,
                                     about, motion, sf_read):
                for g in forces:
                    _add_squared_change(var[g], f2[g], forces[g])
    if wheelsets == "estimated" and rails is not None:
        # the rail estimator's own error covariance: each wheel load carries half its
        # wheelset's mass times the wheelset's acceleration error
        sa = rails.acc_std(online)
        wheel_sd = np.tile(np.repeat(sa, 2), 2)          # w1l, w1r (leading), w2l, w2r …
        var[ch.FORCE_WR_Z] = var[ch.FORCE_WR_Z] + (0.5 * wagon.wheelset.mass * wheel_sd) ** 2
        if opts["band_parameters"] and not has_ab:
            # without axleboxes the wheelsets' ring above the rail band (a rail impact:
            # ~190 Hz, ±150 m/s²) is not seen: each sideframe follows its wheelsets through
            # the stiff primary, so its own acceleration above the rail band is what its
            # wheelsets do there at least (a fifth of it in a 15 mm dip's kink)
            ring = a["sideframe_z"] - rail_band_lowpass(a["sideframe_z"], speed_ms)
            var[ch.FORCE_WR_Z] = var[ch.FORCE_WR_Z] + (
                0.5 * wagon.wheelset.mass * ring[:, WHEEL_SIDEFRAME]) ** 2
    lateral_split = bool(opts["band_parameters"]) and ch.FORCE_WR_Y in var
    if lateral_split:
        # a wheelset's balance gives the sum of its two wheels' lateral forces, not their
        # split: the axle's own tension (opposite creep forces, a flange contact on one wheel:
        # up to 80 kN of opposite forces on Class 3 track) is seen by no acceleration. Each
        # wheel's share is known only within its creep forces' saturation, ±μ Q, taken as ±2σ
        var[ch.FORCE_WR_Y] = (var[ch.FORCE_WR_Y]
                              + (0.5 * wagon.friction_coefficient * forces[ch.FORCE_WR_Z]) ** 2)
    std = {g: _moving_rms(v, window) for g, v in var.items()}
    info["band"] = {"sensor_noise_draws": draws, "parameters": carried,
                    "track_prior": bool(cross_std) and bool(opts["band_parameters"]),
                    "lateral_wheel_split": lateral_split}
    info["fit"] = levels.values
    return forces, std


def _parameter_forces(args, acc_w, z_w, z_sf, wagon, dt, opts, acc, a, speed_ms, kinematics,
                      rail_estimator, carried, rb, about, motion, sf_read):
    """The forces with each stated uncertainty at one standard deviation (one at a time);
    ``carried`` gets the names of those carried; ``rb`` the nominal car body's nest forces,
    ``about`` its warp's recorded solution (None: each term's warp solved afresh);
    ``motion``, ``sf_read`` the nominal wheels' motion and sideframes' reading
    (:func:`_forces`), taken by each term that leaves their inputs as they are."""
    for option, (name, kind) in PARAMETER_FIELDS.items():
        sigma = float(opts[option])
        if sigma == (1.0 if kind == "factor" else 0.0) or (
                name == "primary_roll_stiffness" and not opts["primary_roll"]):
            continue
        carried.append(option)
        # the sideframes' reading takes no wagon parameter; the wheels' motion the pads'
        # stiffness (the pitch filter) and the car body's mass (the wheel load, the creep)
        yield _forces(*args, acc_w, z_w, z_sf, _perturbed(wagon, option, sigma), dt, opts,
                      rb=rb if name in _BOGIE_ONLY else None, about=about,
                      motion=motion if name in _WHEEL_MOTION_FREE else None,
                      sideframe_acc=sf_read)
    sigma = float(opts["band_speed"])
    if sigma > 0:
        # the speed sets the rail delay line (2 L_w / V), the rail band and the drift cutoff
        carried.append("band_speed")
        v = speed_ms * (1.0 + sigma)
        acc_w2, z_w2, z_sf2 = kinematics(acc["sideframe_z"], a["sideframe_z"],
                                         a.get("axlebox_z"), v, rail_estimator(v))
        # its own wheelsets' accelerations (the rail estimator's at that speed): its own motion
        yield _forces(*args, acc_w2, z_w2, z_sf2, wagon, dt, opts, about=about)
    sigma = float(opts["band_sensor_position_m"])
    if sigma > 0:
        carried.append("band_sensor_position_m")
        for moved in _moved_sensors(args[0], wagon, sigma):
            # the car body's sensors only: the bogies' motion is the estimate's
            yield _forces(moved, *args[1:], acc_w, z_w, z_sf, wagon, dt, opts, about=about,
                          motion=motion, sideframe_acc=sf_read)


_BOGIE_ONLY = ("primary_roll_stiffness", "primary_vertical_stiffness")
"""The band parameters the car body and its nests do not see: their forces are reused."""

_WHEEL_MOTION_FREE = ("primary_roll_stiffness", "wedge_friction_ratio",
                      "nest_vertical_stiffness", "centre_bowl_radius")
"""The band parameters :func:`inverse.equilibrium.wheel_motion` does not read: the wheels'
motion is reused. It reads the pads' vertical stiffness and damping (the sideframe's pitch on
them), the sideframe's pitch inertia, the wheelbase, the wheelset's mass, the wheel radius,
the sideframes' lateral position, the lateral creep coefficient at the static wheel load
(the car body's mass) and the pads' lateral stiffness: a parameter not listed here (one added
to :data:`PARAMETER_FIELDS` too) has its term's motion computed afresh."""


def _height_forces(args, acc_w, z_w, z_sf, wagon, dt, opts, cross_std, rb, about, motion,
                   sf_read):
    """The forces with one pair's estimated cross level moved by its error std (one at a
    time): each bogie's sideframes (``about``: their warp by the estimate's tangent), then
    each wheelset. The heights enter neither the wheels' motion nor the sideframes' reading:
    the estimate's, ``motion`` and ``sf_read`` (:func:`_forces`), are taken."""
    s_sf = cross_std.get("sideframes", 0.0)
    for b in range(2 if s_sf > 0 else 0):
        z2 = z_sf.copy()
        z2[:, 2 * b] += 0.5 * s_sf
        z2[:, 2 * b + 1] -= 0.5 * s_sf
        yield _forces(*args, acc_w, z_w, z2, wagon, dt, opts, about=about, motion=motion,
                      sideframe_acc=sf_read)
    s_w = cross_std.get("wheelsets", 0.0)
    for k in range(4 if s_w > 0 and opts["primary_roll"] else 0):
        z2 = z_w.copy()
        z2[:, 2 * k] += 0.5 * s_w
        z2[:, 2 * k + 1] -= 0.5 * s_w
        yield _forces(*args, acc_w, z2, z_sf, wagon, dt, opts, rb=rb, motion=motion,
                      sideframe_acc=sf_read)


WHEEL_SIDEFRAME = np.array([0, 1, 0, 1, 2, 3, 2, 3])
"""The sideframe (b1l, b1r, b2l, b2r) of each wheel (w1l … w4r)."""


def _sideframe_of(acc_w: np.ndarray) -> np.ndarray:
    """Mean of each sideframe's two wheels (accelerations or heights, any unit): (n, 8)
    w1l … w4r -> (n, 4) b1l … b2r."""
    return 0.5 * (acc_w[:, [0, 1, 4, 5]] + acc_w[:, [2, 3, 6, 7]])
