"""Self-calibration: the wagon parameters the inverse's error hangs on, estimated from records.

What a nominal model gets wrong and the inverse cannot check (``inverse/README.md``,
Calibration): the car-body mass (payload), the primary roll stiffness (an *assumed* value), the
wedge friction level and the centre plate's rocking radius (*assumed*, with the plate's contact
form: where the bolster starts to rock on its plate, which the twist's wheel unloading hangs on,
most on the empty wagon). The warp (twist) stiffness is not a parameter of its own in the
inverse models: it is the nest stiffness and the wedges' friction in series with the bolsters'
rocking on the centre plates (:func:`inverse.warp.nest_warp`), so it is calibrated through the
wedge friction.

Each parameter p is estimated as a factor f = p / p_nominal by least squares
(:func:`scipy.optimize.least_squares`; on x = ln f for ``dynamics``, on f itself, bounded below
by 0, for ``forces``, whose wheel loads are affine in the primary roll stiffness: a wagon
without one is f = 0) on one of two output errors, whichever the records allow (both when they
carry what both need):

``dynamics`` (accelerations only: ordinary running)
    The car body with its bolsters, a rigid body (bounce, pitch, roll) on four Coulomb-wedge
    nests (coil stiffness k, wedge friction μ_w times the coil force, a stiff stick phase as in
    :mod:`inverse.warp`), is driven by the sideframe heights, from the rails (``rails="given"``:
    the record is on a measured track) or from the sideframe accelerations integrated twice
    with the drift high-pass (``rails="none"``); its car-body accelerations are compared with
    the measured ones. Identifies μ_w. The car-body mass enters only as k / m (every term of the
    car body's equation is divided by m; the static coil force is m g / 4): the data give k / m,
    and the nest stiffness's stated uncertainty (:data:`NEST_STIFFNESS_REL_SIGMA`) stays in the
    mass's standard error. The primary roll stiffness does not enter at all: the sideframes
    follow the rails, and the moment k_pr (φ_sf − φ_w) only shares the load between the two
    wheels of a wheelset (a few µm of Hertz deflection): no acceleration sees it.
``forces`` (a record with measured wheel–rail forces ``force_wr_z_*``: an instrumented
    wheelset, or a weighing-in-motion site's wheel loads)
    The inverse method's own wheel–rail forces (``kalman`` without rails, ``rigidbody`` with
    them) with the candidate wagon against the measured ones. The mean wheel load identifies
    the payload (a static offset no acceleration carries), the wheel-load differences over the
    track's twist the primary roll stiffness and, where the twist rocks the bolsters on their
    centre plates, the plate's radius; the dynamic part the wedge friction.

Standard errors come from the Gauss–Newton information JᵀJ / s² at the optimum, corrected for
the residuals' autocorrelation (the record's n samples are worth n / τ independent ones, τ the
integrated autocorrelation time of the residuals); for ``dynamics`` the estimate's sensitivity
to k / m over its stated uncertainty and the spread of the estimates over segments of the
records (:data:`SEGMENTS`: a model whose misfit drives the estimate gives a different value
on each) are added in quadrature (the rule: an estimate that hangs
on a parameter nobody knows carries that parameter's uncertainty). A parameter is *identified*
when the standard error of its factor is below half its stated prior uncertainty
(:data:`PARAMETERS`): the data at least halve what was known before; an estimate on a bound of
f is judged one-sided (:func:`_verdict`): identified, at the bound, when its 2σ limit lies
outside the prior's plausible range. One that is not is reported as such and left nominal.
"""
from __future__ import annotations

import contextlib
import dataclasses
import logging
import math
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np
from numba import njit
from scipy import optimize

from scenarios import channels as ch
from scenarios.errors import ScenarioError, SignalError
from scenarios.signals import Signals
from scenarios.wagon import WEDGE_TYPES, WagonParameters

from .integration import LONGEST_WAVELENGTH_M, double_integrate, drift_cutoff_hz, lowpass
from .warp import _friction_limits, sideframe_from_track, wedge_law

WEDGE_STICK_RATIO = 1000.0
"""Stiffness of a stuck wedge / the nest's in the criterion ``dynamics``'s car-body model: the
rigid-stick limit, a regularisation of the ideal Coulomb stick (the warp model of
:mod:`inverse.warp` takes the wagon's ``wedge_sticking_stiffness`` instead)."""


@dataclass(frozen=True)
class Parameter:
    """A calibrated wagon parameter: ``field`` of :class:`WagonParameters` (``carbody``: the car
    body's mass with its inertias, the payload), its prior 1-sigma uncertainty on ln f (the
    ``band_*`` defaults of the ``kalman`` method), the bounds of f and the band option it
    narrows."""

    field: str
    prior_sigma: float
    bounds: tuple[float, float]
    band_option: str
    band_kind: str          # "relative" (1-sigma fraction) or "factor" (1-sigma factor)


PARAMETERS = {
    "carbody_mass": Parameter("carbody", 0.025, (0.5, 2.0), "band_carbody_mass", "relative"),
    "primary_roll_stiffness": Parameter("primary_roll_stiffness", math.log(math.sqrt(3.0)),
                                        (0.0, 100.0), "band_primary_roll_factor", "factor"),
    "wedge_friction_ratio": Parameter("wedge_friction_ratio", 0.15, (0.2, 5.0),
                                      "band_wedge_friction", "relative"),
    "centre_bowl_radius": Parameter("centre_bowl_radius", 0.1, (0.5, 2.0),
                                    "band_centre_bowl_radius", "relative"),
    "primary_vertical_stiffness": Parameter("primary_vertical_stiffness", 0.5 * math.log(2.0),
                                            (0.1, 10.0), "band_primary_vertical_stiffness",
                                            "relative"),
}
"""Calibrated parameters. Priors: payload known to ±5 % (2σ), primary roll x0.3 … x3
plausible (an assumed value), wedge friction 0.08–0.13 about 0.10 (±30 %, 2σ), the centre
plate's rocking radius ±20 % (2σ; an assumed value, and the inverse's ring of contact stands for
whatever the plate bears on: its fitted radius is an effective one, :func:`inverse.warp.nest_warp`),
the primary pads' vertical stiffness ×0.5 … ×2 (2σ; an assumed value: "near rigid", on which
the sideframe's pitch over a rail impact hangs, :func:`inverse.equilibrium.sideframe_pitch`)."""

NEST_STIFFNESS_REL_SIGMA = 0.05
"""Stated 1-sigma uncertainty of the nest stiffness (coil tolerance ±10 %, 2σ): the car-body
dynamics see k / m, so this much of the mass stays unknown whatever the record."""

CRITERIA = ("dynamics", "forces", "primary")
CRITERION_PARAMETERS = {
    "dynamics": ("wedge_friction_ratio",),
    "forces": ("carbody_mass", "primary_roll_stiffness", "wedge_friction_ratio",
               "centre_bowl_radius"),
    "primary": ("primary_vertical_stiffness",),
}

PRIMARY_BAND_HZ = (40.0, 400.0)
"""Band [Hz] of the ``primary`` criterion: the sideframe's bounce on its primary pads (about
100 Hz nominal) and the wheelsets' ring on their Hertz contacts (~250 Hz) that drives it, above
the car body's and the bolster's motions (the nest's coils pass almost nothing up there; the
wedges' break-away kicks are what the criterion's misfit is made of). Its top is held below
0.4 of the sample rate."""

PRIMARY_GRID = 41
"""Points of the ``primary`` criterion's grid over ln k_p (its bounds ×0.1 … ×10: steps of
×1.12) from whose best the least squares starts."""

PRIMARY_SKIP_S = 0.1
"""The ends of each record the ``primary`` criterion leaves out [s]: the pads' model starts at
rest and the band's filters at the ends (its memory: 0.01 s)."""

PRIMARY_SEGMENT_MIN_S = 1.0
"""Its consistency check's segments (as :data:`SEGMENT_MIN_S`), at least this long [s]: the
pads' bounce rings about 100 times a second."""

PRIMARY_MIN_BAND_HZ = 80.0
"""A record sampled too slowly to put this much of :data:`PRIMARY_BAND_HZ`'s top above its
bottom (below 200 Hz) does not see the pads' bounce: the criterion skips it."""
SKIP_S = 1.0
"""Warm-up left out of the output errors [s] (the car-body model starts at rest)."""

CARBODY_BAND_HZ = 5.0
"""Upper end of the band where the ``dynamics`` criterion compares car-body accelerations [Hz]:
the rigid car body's bounce, pitch and roll on sliding nests (≈ 1.5–3 Hz) and their first
harmonics. Above it the response is set by what a rigid car body on ideal wedges lacks (the
wedges' own stick compliance, the bolsters' motion on the centre plates, the car body's
flexibility)."""

IDENTIFIED_FRACTION = 0.5
"""Identified: standard error below this fraction of the prior uncertainty."""

PRIOR_RANGE_SIGMAS = 2.0
"""The prior's plausible range of a factor: exp(± this many prior sigmas on ln f) (primary
roll ×0.33 … ×3). An estimate at a bound of f is identified when its one-sided limit at this
many standard errors lies outside that range (the data exclude what the prior allowed)."""

BAND_FACTOR_CAP = 100.0
"""Largest narrowed factor band (a primary roll stiffness calibrated to about zero): the
largest the option takes (``inverse.methods.kalman.MAX_BAND_FACTOR``)."""


def calibrated_wagon(wagon: WagonParameters, factors: dict[str, float]) -> WagonParameters:
    """``wagon`` with each named parameter multiplied by its factor (the car body's mass with
    its inertias for ``carbody_mass``)."""
    changes: dict[str, Any] = {}
    for name, f in factors.items():
        if name not in PARAMETERS:
            raise ScenarioError(f"calibration parameter {name!r}: unknown; choose from "
                                f"{', '.join(PARAMETERS)}")
        if name == "carbody_mass":
            b = wagon.carbody
            key = "carbody_loaded" if wagon.load == "loaded" else "carbody_empty"
            changes[key] = dataclasses.replace(b, mass=b.mass * f, ixx=b.ixx * f,
                                               iyy=b.iyy * f, izz=b.izz * f)
        else:
            field_name = PARAMETERS[name].field
            changes[field_name] = getattr(wagon, field_name) * f
    return wagon.replace(**changes) if changes else wagon


# --- the car body on its nests, driven by the sideframes (criterion "dynamics") -------------
@njit(cache=True)
def _carbody_response(zsf, dt, sub, M, jy, jx, kgrav, xs, ys, f0, k, ks, wedge):
    """Car-body vertical accelerations above the four nests (n, 4) for sideframe heights zsf
    (n, 4) at the nests: rigid car body + bolsters (bounce, pitch, roll) on coil springs k with
    wedges (stick stiffness ks, the friction limits of the wedge law ``wedge``,
    :func:`inverse.warp.wedge_law`: μ (f0 + k c) for load-proportional wedges, the constant
    ones' level each way). Semi-implicit Euler, ``sub`` steps per sample."""
    n = zsf.shape[0]
    out = np.empty((n, 4))
    # start at rest on the first sample's sideframes (best rigid fit; wedges unloaded)
    zc = 0.25 * (zsf[0, 0] + zsf[0, 1] + zsf[0, 2] + zsf[0, 3])
    th = 0.0
    ph = 0.0
    sx = 0.0
    sy = 0.0
    for i in range(4):
        sx += xs[i] * xs[i]
        sy += ys[i] * ys[i]
    for i in range(4):
        th += xs[i] * zsf[0, i] / sx
        ph += ys[i] * zsf[0, i] / sy
    q = np.array([zc, th, ph])
    v = np.zeros(3)
    slip = np.empty(4)
    for i in range(4):
        slip[i] = zsf[0, i] - (q[0] + xs[i] * q[1] + ys[i] * q[2])
    h = dt / sub
    acc = np.zeros(3)
    for j in range(n):
        for s in range(sub):
            frac = (s + 1.0) / sub
            fz = 0.0
            mp = 0.0
            mr = kgrav * q[2]
            for i in range(4):
                zin = zsf[j, i] if j == 0 else zsf[j - 1, i] + frac * (zsf[j, i] - zsf[j - 1, i])
                c = zin - (q[0] + xs[i] * q[1] + ys[i] * q[2])
                fw = ks * (c - slip[i])
                lim_up, lim_down = _friction_limits(wedge, f0 + k * c)
                if fw > lim_down:
                    fw = lim_down
                    slip[i] = c - lim_down / ks
                elif fw < -lim_up:
                    fw = -lim_up
                    slip[i] = c + lim_up / ks
                f = k * c + fw
                fz += f
                mp += xs[i] * f
                mr += ys[i] * f
            acc[0] = fz / M
            acc[1] = mp / jy
            acc[2] = mr / jx
            for d in range(3):
                v[d] += h * acc[d]
                q[d] += h * v[d]
        for i in range(4):
            out[j, i] = acc[0] + xs[i] * acc[1] + ys[i] * acc[2]
    return out


def carbody_response(sideframe_z: np.ndarray, dt: float, wagon: WagonParameters) -> np.ndarray:
    """Car-body vertical accelerations above the nests b1l … b2r [m/s²] of the rigid car body
    with its bolsters on the wagon's Coulomb-wedge nests, driven by the sideframe heights at
    the nests (n, 4) [m]. The criterion ``dynamics``'s model (see the module's doc)."""
    from .nest import nest_stiffness

    cb, bol, g = wagon.carbody, wagon.bolster, wagon.gravity
    k = nest_stiffness(wagon)
    ks = WEDGE_STICK_RATIO * k
    mass = cb.mass + 2 * bol.mass
    lc = wagon.bogie_semi_distance
    jy = cb.iyy + 2 * bol.mass * lc * lc
    jx = cb.ixx + 2 * bol.ixx
    bx = wagon.bogie_x
    xs = np.array([bx[0], bx[0], bx[1], bx[1]]) - wagon.carbody_x
    ys = np.array([1.0, -1.0, 1.0, -1.0]) * wagon.sideframe_y
    # stable and accurate for the stuck nests: ω_stick h ≤ 0.1
    omega = math.sqrt(4 * (k + ks) / mass)
    sub = max(1, int(math.ceil(omega * dt / 0.1)))
    return _carbody_response(np.ascontiguousarray(sideframe_z, dtype=float), float(dt), sub,
                             mass, jy, jx, cb.mass * g * (cb.z - bol.z), xs, ys,
                             wagon.static_nest_load, k, ks, wedge_law(wagon))


# --- records ---------------------------------------------------------------------------------
@dataclass
class Record:
    """One calibration record, prepared: step, speed, what it carries."""

    name: str
    signals: Signals
    dt: float
    speed_ms: float
    rails: bool
    forces: bool


def prepare_record(signals: Signals, name: str, rails: str) -> Record:
    """Check a record: the car-body and sideframe accelerations, a uniform time base, the speed;
    the rail heights when ``rails="given"``. Measured wheel–rail forces are used if all eight
    are there."""
    if rails not in ("given", "none"):
        raise ScenarioError(f"rails = {rails!r}: must be 'given' or 'none'")
    need = ch.ACC_CARBODY_Z + ch.ACC_SIDEFRAME_Z + (ch.TRACK_Z if rails == "given" else ())
    for c in ("time",) + need:
        if c not in signals.data.columns:
            raise SignalError(f"{name}: column {c!r} is missing"
                              + (" (rails given: the record must carry the rail heights; "
                                 "use rails none without them)" if c in ch.TRACK_Z else ""))
    from .api import MIN_RATE_HZ

    try:               # as every inversion judges it (stamps jittered by a logger pass; the
        # rate too: a time column in milliseconds ended in a low-pass's "cut-off 5.0 Hz: must
        # be in (0, 0.5) Hz", the record read as sampled at 1 Hz)
        dt = signals.check_time_base(min_rate_hz=MIN_RATE_HZ)
    except SignalError as exc:
        raise SignalError(f"{name}: {exc}") from None
    t = signals.data["time"].to_numpy(float)
    if t[-1] - t[0] < 2 * SKIP_S + 1.0:
        raise SignalError(f"{name}: time: {t[-1] - t[0]:g} s long, calibration needs at least "
                          f"{2 * SKIP_S + 1.0:g} s")
    speed = signals.meta.get("speed_kmh")
    if speed is None and "speed_kmh" in signals.data.columns:
        speed = float(signals.data["speed_kmh"].median())
    if speed is None or isinstance(speed, bool) or not (isinstance(speed, (int, float))
                                                        and 0 < float(speed) <= 200):
        raise SignalError(f"{name}: speed_kmh = {speed!r}: must be a number in (0, 200] km/h "
                          "(metadata or column)")
    cols = list(need)
    forces = all(c in signals.data.columns for c in ch.FORCE_WR_Z)
    if forces:
        cols += list(ch.FORCE_WR_Z)
    values = signals.data[cols].to_numpy(float)
    if not np.all(np.isfinite(values)):
        bad = cols[int(np.argmax(~np.all(np.isfinite(values), axis=0)))]
        raise SignalError(f"{name}: column {bad!r} has non-finite values")
    return Record(name, signals, dt, float(speed) / 3.6, rails == "given", forces)


def _drift_cutoff(rec: Record, wagon: WagonParameters) -> float | None:
    """The drift high-pass corner [Hz] of a record's sideframe heights (None: from its rails)."""
    if rec.rails:
        return None
    return drift_cutoff_hz(rec.speed_ms, wagon.bounce_frequency, LONGEST_WAVELENGTH_M)


def _sideframe_heights(rec: Record, wagon: WagonParameters) -> tuple[np.ndarray, float | None]:
    d = rec.signals.data
    cutoff = _drift_cutoff(rec, wagon)
    if cutoff is None:
        return sideframe_from_track(d[list(ch.TRACK_Z)].to_numpy(float)), None
    a = d[list(ch.ACC_SIDEFRAME_Z)].to_numpy(float)
    return np.column_stack([double_integrate(a[:, m], rec.dt, cutoff)[0]
                            for m in range(4)]), cutoff


def _measured_carbody(rec: Record, cutoff: float | None) -> np.ndarray:
    a = rec.signals.data[list(ch.ACC_CARBODY_Z)].to_numpy(float)
    a = a - a.mean(axis=0)
    if cutoff is not None:
        # the same drift band as the sideframe heights that drive the model
        a = a - lowpass(a, rec.dt, cutoff)
    return a


def _primary_band(rec: Record) -> tuple[float, float] | None:
    lo, hi = PRIMARY_BAND_HZ
    hi = min(hi, 0.4 / rec.dt)
    return (lo, hi) if hi >= PRIMARY_MIN_BAND_HZ and hi > lo else None


def _has_axleboxes(rec: Record) -> bool:
    d = rec.signals.data
    return all(c in d.columns and np.all(np.isfinite(d[c].to_numpy(float)))
               for c in ch.ACC_AXLEBOX_Z)


def _residuals_primary(records, wagon, names, build=None):
    """The ``primary`` criterion's residuals as a function of x = ln f: each sideframe's
    measured acceleration (at its centre, where its pitch does not show) against that of a
    body of the sideframe's mass on its two pads, k_p and c_p each, driven by the mean of its
    two axleboxes (:func:`inverse.equilibrium.follower_filter`), both in the record's
    :data:`PRIMARY_BAND_HZ`. Its nest acts on it too: with the wedges stuck (a loaded nest's
    usual state at these amplitudes) their sticking stiffness and the coils, k_n, tie it to the
    heavy bolster above, which stands still up there: ω² = (2 k_p + k_n) / m_sf. Without k_n the
    nominal truth's Class 3 records gave ×1.26 … ×1.33, the nest's 54 MN/m over the pads' 200.
    Where the wedges slide instead the estimate comes out low (the truth's pads ×0.5, a 15 mm
    dipped joint: ×0.22, 0.43 of them), the benign side of the pitch's sensitivity
    (:func:`inverse.equilibrium.sideframe_pitch`)."""
    from .equilibrium import follower_filter
    from scipy import signal as sps

    build = build or calibrated_wagon
    prepared = []
    for rec in records:
        band = _primary_band(rec)
        if band is None or not _has_axleboxes(rec):
            continue
        d = rec.signals.data
        ab = d[list(ch.ACC_AXLEBOX_Z)].to_numpy(float)
        base = np.column_stack([0.5 * (ab[:, f] + ab[:, r]) for f, r in ch.NEST_WHEEL_INDEX])
        sf = d[list(ch.ACC_SIDEFRAME_Z)].to_numpy(float)

        def banded(x, band=band, dt=rec.dt):
            return lowpass(x, dt, band[1]) - lowpass(x, dt, band[0])

        skip = int(PRIMARY_SKIP_S / rec.dt)
        prepared.append((rec, base, banded(sf)[skip:-skip or None], banded, skip))
    if not prepared:
        return None

    def fun(x):
        w = build(wagon, dict(zip(names, np.exp(x))))
        m = float(w.sideframe.mass)
        k_n = float(w.nest_vertical_stiffness) + float(w.wedge_sticking_stiffness)
        out = []
        for rec, base, meas, banded, skip in prepared:
            b, a = follower_filter((2.0 * float(w.primary_vertical_stiffness) + k_n) / m,
                                   2.0 * float(w.primary_vertical_damping) / m, rec.dt)
            pred = banded(sps.lfilter(b, a, base, axis=0))[skip:-skip or None]
            out.append(pred - meas)
        return out
    return fun


def _fit_primary(recs, wagon, sub):
    """The ``primary`` criterion on ln k_p, with the spread of its estimates over segments of
    the records added to the standard error in quadrature (the wedges' kicks, which the pads'
    model lacks, move it). On the nominal truth: Case 1, Case 2 and Class 3 records ×0.87 …
    ×1.08, a dipped joint and a 30 mm dip at 80 km/h ×0.88, ×0.77; with the truth's pads ×2,
    ×1.86 on the joint; ×0.5, ×0.22 and ×0.26 (its wedges slide). Returns factors, their
    standard errors and info; None where no record has the axleboxes at a rate that sees the
    pads."""
    fun = _residuals_primary(recs, wagon, sub)
    if fun is None:
        return None
    # the misfit is not convex in k_p (the model's bounce mode passes the wheelsets' ring):
    # least squares from the best of a grid over the bounds (from the nominal, a truth with
    # pads x2 ran to the lower bound)
    lo, hi = (math.log(b) for b in PARAMETERS[sub[0]].bounds)
    # the nominal exactly on it (least squares' first trust region is |x0| wide: at 4e-16,
    # linspace's rounding of 0, it never moved)
    grid = np.round(np.linspace(lo, hi, PRIMARY_GRID), 12)
    cost = [sum(float(np.sum(r * r)) for r in fun(np.array([g]))) for g in grid]
    x, se, info = _fit(fun, sub, np.array([grid[int(np.argmin(cost))]]), 1e-3)
    segs = [s for rec in recs for s in _segments(rec, PRIMARY_SEGMENT_MIN_S)]
    fits = [_residuals_primary([s], wagon, sub) for s in segs]
    fits = [f for f in fits if f is not None]
    if len(fits) >= 2:
        xs = np.array([_fit(f, sub, x, 1e-3)[0] for f in fits])
        spread = xs.std(axis=0, ddof=1) / math.sqrt(len(fits))
    else:
        spread = np.full(len(sub), math.inf)
    f = np.exp(x)
    info["segments"] = len(fits)
    info["segment_spread"] = {n: float(spread[i] * f[i]) for i, n in enumerate(sub)}
    info["band_hz"] = list(PRIMARY_BAND_HZ)
    return f, f * np.sqrt(se ** 2 + spread ** 2), info


# --- the criterion and its minimum -------------------------------------------------------------
def _residuals_dynamics(records, wagon, names, build=None):
    """The car-body criterion's residuals as a function of x = ln f; ``build(wagon, factors)``
    makes the candidate wagon (default :func:`calibrated_wagon`)."""
    build = build or calibrated_wagon
    prepared = []
    for rec in records:
        zsf, cutoff = _sideframe_heights(rec, wagon)
        prepared.append((rec, zsf, cutoff, _measured_carbody(rec, cutoff)))

    def fun(x):
        w = build(wagon, dict(zip(names, np.exp(x))))
        out = []
        for rec, zsf, cutoff, meas in prepared:
            pred = carbody_response(zsf, rec.dt, w)
            if cutoff is not None:
                pred = pred - lowpass(pred, rec.dt, cutoff)
            skip = int(SKIP_S / rec.dt)
            out.append(lowpass(pred - meas, rec.dt, CARBODY_BAND_HZ)[skip:-skip or None])
        return out
    return fun


@contextlib.contextmanager
def _warnings_once(logger_name: str = "inverse.api"):
    """The inverse's warnings (a lateral channel constant, ...) logged once per calibration,
    in their order, instead of once per evaluation of the objective: the records are the same
    at every candidate wagon."""
    logger = logging.getLogger(logger_name)
    seen: list[str] = []

    def hold(record: logging.LogRecord) -> bool:
        if record.levelno < logging.WARNING:
            return True
        if record.getMessage() not in seen:
            seen.append(record.getMessage())
        return False

    logger.addFilter(hold)
    try:
        yield
    finally:
        logger.removeFilter(hold)
        for message in seen:
            logger.warning(message)


def _residuals_forces(records, wagon, names, method, options, build=None):
    """The wheel-load criterion's residuals as a function of the factors themselves;
    ``build(wagon, factors)`` makes the candidate wagon (default :func:`calibrated_wagon`)."""
    from .api import invert

    build = build or calibrated_wagon
    q0 = wagon.static_wheel_load

    def fun(x):
        w = build(wagon, dict(zip(names, x)))        # factors themselves
        out = []
        for rec in records:
            sig = Signals(rec.signals.data.drop(columns=list(ch.FORCES), errors="ignore"),
                          dict(rec.signals.meta, speed_kmh=rec.speed_ms * 3.6))
            res = invert(sig, method=method, wagon=w, **options)
            pred = res.forces.data[list(ch.FORCE_WR_Z)].to_numpy(float)
            meas = rec.signals.data[list(ch.FORCE_WR_Z)].to_numpy(float)
            skip = int(SKIP_S / rec.dt)
            out.append(((pred - meas) / q0)[skip:-skip or None])
        return out
    return fun


def integrated_autocorrelation_time(e: np.ndarray, max_lag: int | None = None) -> float:
    """τ = 1 + 2 Σ ρ_k of a residual series (columns averaged), the sum stopped at the first
    non-positive ρ (the initial positive sequence): n samples are worth n / τ independent
    ones."""
    e = np.atleast_2d(np.asarray(e, dtype=float).T).T
    e = e - e.mean(axis=0)
    n = e.shape[0]
    f = np.fft.rfft(e, n=2 * n, axis=0)
    acf = np.fft.irfft(f * np.conj(f), axis=0)[:n].sum(axis=1)
    if acf[0] <= 0:
        return 1.0
    rho = acf / acf[0]
    max_lag = max_lag or n // 4
    tau = 1.0
    for k in range(1, max_lag):
        if rho[k] <= 0:
            break
        tau += 2 * rho[k]
    return float(tau)


@dataclass
class Estimate:
    """One parameter's calibration."""

    name: str
    nominal: float
    factor: float            # estimated p / p_nominal
    se_factor: float         # standard error of the factor
    prior_sigma: float
    identified: bool
    criterion: str
    note: str = ""
    limit: float | None = None   # one-sided 2σ limit of the factor when it sits at a bound

    @property
    def value(self) -> float:
        return self.nominal * self.factor

    @property
    def se_relative(self) -> float:
        """Standard error relative to the estimate."""
        return self.se_factor / self.factor if self.factor > 0 else math.inf

    def to_dict(self) -> dict[str, Any]:
        out = {"nominal": self.nominal, "estimate": self.value, "factor": self.factor,
               "se_factor": self.se_factor, "se_relative": self.se_relative,
               "prior_sigma_relative": self.prior_sigma,
               "identified": self.identified, "criterion": self.criterion, "note": self.note}
        if self.limit is not None:
            out["limit_factor"] = self.limit
        return out


@dataclass
class Calibration:
    """The result of :func:`calibrate`: the calibrated wagon (identified parameters only) and
    every parameter's estimate, standard error and verdict."""

    wagon: WagonParameters
    estimates: dict[str, Estimate]
    records: list[str]
    criteria: dict[str, dict[str, Any]] = field(default_factory=dict)

    def band_options(self) -> dict[str, float]:
        """``kalman`` band options narrowed to the calibrated standard errors (identified
        parameters only): the stated uncertainty after calibration."""
        from .methods.kalman import MAX_BAND_RELATIVE

        out = {}
        for e in self.estimates.values():
            if not e.identified:
                continue
            p = PARAMETERS[e.name]
            # a factor band: one standard error up (capped where the estimate is near zero);
            # a relative one within what the band option takes (an estimate pinned at the
            # edge of its range)
            out[p.band_option] = (min(1.0 + e.se_relative, BAND_FACTOR_CAP)
                                  if p.band_kind == "factor"
                                  else min(e.se_relative, MAX_BAND_RELATIVE))
        return out

    def provenance(self) -> dict[str, Any]:
        """The ``[calibration]`` table of the wagon TOML."""
        return {"records": list(self.records),
                "parameters": {k: e.to_dict() for k, e in self.estimates.items()},
                "criteria": self.criteria, "band_options": self.band_options()}

    def save_toml(self, path) -> None:
        """The calibrated wagon with its provenance (atomic)."""
        from scenarios.tomlio import write_toml_atomic

        data = self.wagon.to_dict()
        data["calibration"] = self.provenance()
        write_toml_atomic(path, data)


def _jacobian(flat, x, step, hi):
    """Forward differences of the flattened residuals with an absolute step ``step`` ×
    max(1, |x|) per parameter, taken downwards at the upper bound ``hi``. (A step relative to
    x, least_squares' ``diff_step``, vanishes at a factor of 0: a primary roll stiffness of
    zero would look unseen.)"""
    r0 = flat(x)
    J = np.empty((r0.size, len(x)))
    for i in range(len(x)):
        h = step * max(1.0, abs(float(x[i])))
        if x[i] + h > hi[i]:
            h = -h
        xp = np.array(x, dtype=float)
        xp[i] += h
        J[:, i] = (flat(xp) - r0) / h
    return J


UNSEEN_RCOND = 1e-8
"""A criterion's sensitivity to a parameter (a Jacobian column, or a direction of them) below
this fraction of the largest is taken as none: the parameter is not identified (infinite
standard error)."""

WHEEL_LOAD_LEVEL = (0.5, 2.0)
"""A calibration record's mean measured wheel load over the wagon's static wheel load must lie
in this range (kN for N, the other load state, a wrong channel give 1e-3, 8 or 1/8), over all
wheels and for each wheel on its own (a load cell of reversed polarity gives -1)."""


def _fit(fun, names, x0, diff_step, log=True, bounds=None):
    """Least squares on x = ln f (``log``) or f; returns x, its standard errors, info (with
    ``at_bound``: -1 / +1 where x ended on its lower / upper bound, else 0). ``bounds``: the
    (lo, hi) of each f, default those of :data:`PARAMETERS`."""
    cache: dict[bytes, tuple[list, np.ndarray]] = {}

    def evaluate(x):
        key = np.asarray(x, dtype=float).tobytes()
        if key not in cache:
            if len(cache) > 2 * len(names) + 2:
                cache.pop(next(iter(cache)))
            out = fun(x)
            cache[key] = (out, np.concatenate([r.ravel() for r in out]))
        return cache[key]

    bounds = bounds or [PARAMETERS[n].bounds for n in names]
    lo = np.array([b[0] for b in bounds], dtype=float)
    hi = np.array([b[1] for b in bounds], dtype=float)
    if log:
        lo, hi = np.log(lo), np.log(hi)

    def flat(x):
        return evaluate(x)[1]

    sol = optimize.least_squares(flat, x0, jac=lambda x: _jacobian(flat, x, diff_step, hi),
                                 bounds=(lo, hi), x_scale=1.0, max_nfev=60)
    x, nfev = sol.x, int(sol.nfev)
    J = _jacobian(flat, x, diff_step, hi)
    res, r = evaluate(x)
    dof = max(1, r.size - len(names))
    s2 = float(r @ r) / dof
    tau = max(integrated_autocorrelation_time(e) for e in res)
    # covariance (JᵀJ / (s² τ))⁻¹; a parameter the criterion does not see has a zero column:
    # infinite standard error
    se = np.full(len(names), math.inf)
    norms = np.linalg.norm(J, axis=0)
    seen = norms > UNSEEN_RCOND * max(float(norms.max()), 1e-300)
    if seen.any():
        # on columns scaled to one: a direction the criterion does not see (a singular value
        # below UNSEEN_RCOND of the largest: a symmetric record and the primary roll, whose
        # column is 1e-11 of the payload's) has an infinite variance, and so has every
        # parameter that loads on it; a pseudo-inverse would give it none, i.e. "identified"
        Jn = J[:, seen] / norms[seen]
        _, sv, vt = np.linalg.svd(Jn, full_matrices=False)
        inv2 = np.where(sv > UNSEEN_RCOND * sv[0], 1.0 / np.maximum(sv, 1e-300) ** 2, np.inf)
        loads = vt ** 2
        with np.errstate(invalid="ignore"):
            var_n = np.where(loads > 1e-6, loads * inv2[:, None], 0.0).sum(axis=0)
        se[seen] = np.sqrt(var_n * s2 * tau) / norms[seen]
    return x, se, {"cost": float(r @ r), "rms": math.sqrt(float(r @ r) / r.size),
                   "samples": int(r.size), "autocorrelation_time": tau, "evaluations": nfev,
                   "at_bound": [int(a) for a in sol.active_mask]}


def _fit_dynamics(recs, wagon, sub):
    """The car-body criterion on ln μ_w, and how much its estimate moves when k / m moves by
    its stated uncertainty (payload and nest stiffness; the car body sees nothing else of
    them): that sensitivity is added to the standard error in quadrature. Returns factors,
    their standard errors and info."""
    x, se, info = _fit(_residuals_dynamics(recs, wagon, sub), sub, np.zeros(len(sub)), 1e-3)
    sigma = math.hypot(PARAMETERS["carbody_mass"].prior_sigma, NEST_STIFFNESS_REL_SIGMA)
    moved = [_fit(_residuals_dynamics(recs, calibrated_wagon(wagon, {"carbody_mass": f}), sub),
                  sub, x, 1e-3)[0] for f in (math.exp(sigma), math.exp(-sigma))]
    sens = 0.5 * np.abs(moved[0] - moved[1])
    # consistency: the same estimate on each segment of the records; a model that describes
    # the car body gives the same value everywhere, one whose misfit drives the estimate does
    # not (the segments' spread over sqrt(K) is the error of their mean)
    segs = [s for rec in recs for s in _segments(rec)]
    if len(segs) >= 2:
        xs = np.array([_fit(_residuals_dynamics([s], wagon, sub), sub, x, 1e-3)[0]
                       for s in segs])
        spread = xs.std(axis=0, ddof=1) / math.sqrt(len(segs))
    else:
        spread = np.full(len(sub), math.inf)
    f = np.exp(x)
    info["k_over_m_sigma"] = sigma
    info["sensitivity_to_k_over_m"] = {n: float(sens[i] * f[i]) for i, n in enumerate(sub)}
    info["segments"] = len(segs)
    info["segment_spread"] = {n: float(spread[i] * f[i]) for i, n in enumerate(sub)}
    return f, f * np.sqrt(se ** 2 + sens ** 2 + spread ** 2), info


SEGMENTS = 4
SEGMENT_MIN_S = 3.0
"""The car-body criterion's consistency check: each record cut into up to this many segments
of at least this length [s]."""


def _segments(rec: Record, min_s: float = SEGMENT_MIN_S) -> list[Record]:
    d = rec.signals.data
    n = len(d)
    k = min(SEGMENTS, int(n * rec.dt // min_s))
    out = []
    for i in range(k if k >= 2 else 0):
        part = d.iloc[i * n // k:(i + 1) * n // k].reset_index(drop=True)
        out.append(dataclasses.replace(rec, name=f"{rec.name} [{i + 1}/{k}]",
                                       signals=Signals(part, dict(rec.signals.meta))))
    return out


# --- the wedge type: a discrete model choice on the car-body criterion ------------------------
WEDGE_LEVEL_FIELD = {"variable": "wedge_friction_ratio", "constant": "wedge_column_friction"}
"""The friction level each wedge type's candidate fits, one factor each (the two candidates are
compared at equal freedom): μ_w of load-proportional wedges, the column friction μ_c of
constant ones (:func:`inverse.warp.wedge_law`)."""

WEDGE_TYPE_EVIDENCE = math.log(100.0)
"""Log-evidence ratio (:func:`_log_evidence_ratio`) by which the other wedge type must explain
a criterion better than the nominal's to be chosen: a Bayes factor of 100 at equal freedom
(Jeffreys' "decisive"); on the car-body criterion it must also be better on every segment of
the records (:func:`_segments`); else the nominal is kept."""

MODEL_CHOICE_EXPLAINED = 0.5
"""Share of the car-body acceleration's variance (below :data:`CARBODY_BAND_HZ`, after the
warm-up) the better of the two wedge types' car-body models must explain for the car-body
criterion to choose between them: the evidence ratio of two models that both miss most of the
record measures which misses it less, not which wedge the wagon has. On the robustness suite's
calibration records (``validation/calibration_suite.py``) the loaded wagon's model explains
67–72 %, the empty wagon's 17–29 %; there, on a truth with variable wedges, constant ones had
been chosen by Δln p = +42 on every segment."""

WEDGE_LOCK_MARGIN = 0.9
"""A constant wedge's column friction is fitted up to this fraction of tan α (at tan α the
wedge locks: its normal force F_c / (tan α − μ_c) is unbounded)."""


def _with_level(wagon: WagonParameters, factors: dict[str, float]) -> WagonParameters:
    """``wagon`` with its wedge type's friction level (:data:`WEDGE_LEVEL_FIELD`) times
    ``factors["level"]``."""
    name = WEDGE_LEVEL_FIELD[wagon.wedge_type]
    return wagon.replace(**{name: getattr(wagon, name) * factors["level"]})


def _level_bounds(wagon: WagonParameters) -> tuple[float, float]:
    """Bounds of the level factor: those of μ_w (:data:`PARAMETERS`); for constant wedges up
    to :data:`WEDGE_LOCK_MARGIN` of the lock μ_c = tan α."""
    lo, hi = PARAMETERS["wedge_friction_ratio"].bounds
    if wagon.wedge_type == "constant":
        hi = min(hi, WEDGE_LOCK_MARGIN * math.tan(wagon.wedge_angle)
                 / wagon.wedge_column_friction)
    return lo, hi


def _wedge_fit(recs, wagon: WagonParameters, x0=0.0) -> tuple[float, dict]:
    """The car-body criterion with ``wagon``'s wedge type, its level fitted: (ln factor, fit
    info with the residual sum ``cost`` and ``n_eff`` = samples / autocorrelation time)."""
    x, _se, info = _fit(_residuals_dynamics(recs, wagon, ("level",), _with_level), ("level",),
                        np.array([x0]), 1e-3, bounds=[_level_bounds(wagon)])
    info["n_eff"] = info["samples"] / info["autocorrelation_time"]
    return float(x[0]), info


def _log_evidence_ratio(fit_a: dict, level_a: float, fit_b: dict, level_b: float
                        ) -> tuple[float, float]:
    """ln p_b − ln p_a of two candidates fitted to the same samples: the log likelihood of
    Gaussian residuals of unknown variance, (n_eff / 2) ln(J_a / J_b) (J the residual sums,
    n_eff the smaller of the two), plus the log prior of each candidate's friction level
    factor f, −½ (ln f / σ)² with the wedge friction's stated σ (:data:`PARAMETERS`: both
    types' levels known to ±30 %, 2σ): a type that fits only with its friction far from its
    nominal is the less plausible. The candidates' other parameters are common and left out.
    Returns (ratio, n_eff)."""
    n_eff = min(fit_a["n_eff"], fit_b["n_eff"])
    tiny = np.finfo(float).tiny            # an exact fit: as good as a float can tell
    sigma = PARAMETERS["wedge_friction_ratio"].prior_sigma
    prior = -0.5 * ((math.log(level_b) / sigma) ** 2 - (math.log(level_a) / sigma) ** 2)
    return (0.5 * n_eff * math.log(max(fit_a["cost"], tiny) / max(fit_b["cost"], tiny))
            + prior, n_eff)


def _level_of_type(wagon: WagonParameters, factors: dict[str, float]) -> WagonParameters:
    """:func:`calibrated_wagon` with the ``wedge_friction_ratio`` factor applied to the wedge
    type's own friction level (:data:`WEDGE_LEVEL_FIELD`)."""
    rest = {k: v for k, v in factors.items() if k != "wedge_friction_ratio"}
    w = calibrated_wagon(wagon, rest)
    if "wedge_friction_ratio" in factors:
        w = _with_level(w, {"level": factors["wedge_friction_ratio"]})
    return w


def _switch(ratio: float, better: int | None, segments: int | None) -> bool:
    """Whether the other wedge type is chosen: Δ ln p ≥ :data:`WEDGE_TYPE_EVIDENCE` (and, with
    segments, better on every one)."""
    return ratio >= WEDGE_TYPE_EVIDENCE and (segments is None or better == segments)


def _verdict_text(nominal: str, other: str, ratio: float, n_eff: float, switch: bool,
                  segments: str = "", blocked: str = "") -> str:
    text = (f"{other} preferred by Δln p = {ratio:.1f} (n_eff {n_eff:.0f}{segments})"
            if ratio > 0 else f"{nominal} preferred by Δln p = {-ratio:.1f} (n_eff {n_eff:.0f})")
    if blocked:
        return text + f": kept {nominal} ({blocked})"
    return text + (": chosen" if switch else f": kept {nominal}" + (
        f" (switching needs Δln p ≥ {WEDGE_TYPE_EVIDENCE:.1f}"
        + (" and every segment)" if segments else ")") if ratio > 0 else ""))


def _forces_wedge_type(recs, wagon, sub, method, opts, fit, earlier):
    """The wedge type on the wheel-load criterion: the fit ``fit`` (factors, s.e., info) of
    ``wagon``'s type against the other type's, its own friction level in place of μ_w
    (:func:`_level_of_type`), compared by :func:`_log_evidence_ratio`; the other is chosen at
    Δ ln p ≥ :data:`WEDGE_TYPE_EVIDENCE`.
    Returns (wagon, fit, verdict) of the type chosen (``earlier``: the car-body criterion's
    verdict, kept in it)."""
    nominal = wagon.wedge_type
    other = next(t for t in WEDGE_TYPES if t != nominal)
    wo = wagon.replace(wedge_type=other)
    bounds = [_level_bounds(wo) if n == "wedge_friction_ratio" else PARAMETERS[n].bounds
              for n in sub]
    fit_o = _fit(_residuals_forces(recs, wo, sub, method, opts, _level_of_type), sub,
                 np.ones(len(sub)), 1e-2, log=False, bounds=bounds)
    for i in (fit[2], fit_o[2]):
        i["n_eff"] = i["samples"] / i["autocorrelation_time"]
    k = sub.index("wedge_friction_ratio")
    ratio, n_eff = _log_evidence_ratio(fit[2], float(fit[0][k]), fit_o[2], float(fit_o[0][k]))
    switch = _switch(ratio, None, None)
    verdict = {"criterion": "forces", "nominal": nominal, "chosen": other if switch else nominal,
               "switched": int(switch), "log_evidence_ratio": ratio, "n_eff": n_eff,
               "level_factor": {nominal: float(fit[0][k]), other: float(fit_o[0][k])},
               "rms": {nominal: fit[2]["rms"], other: fit_o[2]["rms"]},
               "verdict": _verdict_text(nominal, other, ratio, n_eff, switch)}
    if earlier is not None:
        verdict["dynamics"] = earlier
    return (wo, fit_o, verdict) if switch else (wagon, fit, verdict)


def choose_wedge_type(recs: Sequence[Record], wagon: WagonParameters) -> dict[str, Any]:
    """Which wedge type (:data:`WEDGE_TYPES`) the records' car-body accelerations support: the
    car-body criterion fitted with each (its friction level free), the log-evidence ratio
    Δ ln p of the other type over the nominal's (:func:`_log_evidence_ratio`: likelihood and
    the level's prior), on the whole records and on each segment. The other type is chosen
    when Δ ln p ≥ :data:`WEDGE_TYPE_EVIDENCE`, it is better on every segment and the better
    model explains at least :data:`MODEL_CHOICE_EXPLAINED` of the car-body acceleration; else
    the nominal is kept (the data cannot tell). Returns the verdict (``chosen``,
    ``log_evidence_ratio``, ``n_eff``, per type the level factor and RMS residual,
    ``signal_rms``, ``explained``, ``segments_preferring``, ``verdict``)."""
    nominal = wagon.wedge_type
    other = next(t for t in WEDGE_TYPES if t != nominal)
    fits = {t: _wedge_fit(recs, wagon.replace(wedge_type=t)) for t in (nominal, other)}
    ratio, n_eff = _log_evidence_ratio(fits[nominal][1], math.exp(fits[nominal][0]),
                                       fits[other][1], math.exp(fits[other][0]))
    segs = [s for rec in recs for s in _segments(rec)]
    better = 0
    for seg in segs:
        part = {t: _wedge_fit([seg], wagon.replace(wedge_type=t), fits[t][0]) for t in fits}
        better += _log_evidence_ratio(part[nominal][1], math.exp(part[nominal][0]),
                                      part[other][1], math.exp(part[other][0]))[0] > 0
    signal = _carbody_band_rms(recs, wagon)
    explained = 1.0 - (min(f[1]["rms"] for f in fits.values()) / signal) ** 2 if signal > 0 \
        else 0.0
    switch = _switch(ratio, better, len(segs))
    blocked = ""
    if switch and explained < MODEL_CHOICE_EXPLAINED:
        switch = False
        blocked = (f"the car-body model explains {100 * explained:.0f} % of the car body's "
                   f"acceleration below {CARBODY_BAND_HZ:g} Hz: a choice needs "
                   f"{100 * MODEL_CHOICE_EXPLAINED:.0f} %")
    chosen = other if switch else nominal
    verdict = _verdict_text(nominal, other, ratio, n_eff, switch,
                            f"; better on {better}/{len(segs)} segments", blocked)
    return {"criterion": "dynamics", "nominal": nominal, "chosen": chosen,
            "switched": int(switch), "log_evidence_ratio": ratio,
            "n_eff": n_eff, "segments": len(segs), "segments_preferring": better,
            "level_factor": {t: math.exp(f[0]) for t, f in fits.items()},
            "rms": {t: f[1]["rms"] for t, f in fits.items()}, "signal_rms": signal,
            "explained": explained, "verdict": verdict}


def _carbody_band_rms(recs: Sequence[Record], wagon: WagonParameters) -> float:
    """RMS [m/s²] of the measured car-body accelerations the car-body criterion compares (below
    :data:`CARBODY_BAND_HZ`, after the warm-up), over all records."""
    total, count = 0.0, 0
    for rec in recs:
        cutoff = _drift_cutoff(rec, wagon)
        skip = int(SKIP_S / rec.dt)
        m = lowpass(_measured_carbody(rec, cutoff), rec.dt, CARBODY_BAND_HZ)[skip:-skip or None]
        total += float(np.sum(m ** 2))
        count += m.size
    return math.sqrt(total / count) if count else 0.0


def calibrate(records: Sequence[Signals], wagon: WagonParameters, rails: str = "none",
              names: Sequence[str] | None = None, criteria: Sequence[str] | None = None,
              method_options: dict | None = None, choose_wedge: bool = True) -> Calibration:
    """Estimate the wagon parameters of :data:`PARAMETERS` from calibration records, and the
    wedge type (:func:`choose_wedge_type`).

    Parameters
    ----------
    records : Signals  accelerations (car body and sideframes at least), ``speed_kmh``; with
        ``rails="given"`` the rail heights ``track_z_w*``; optionally the measured wheel–rail
        forces ``force_wr_z_*`` (criterion ``forces``)
    wagon : WagonParameters  the nominal wagon (its load state is the records')
    rails : "given" | "none"
    names : the parameters to estimate (default all)
    criteria : default: ``dynamics``, and ``forces`` when every record has measured forces
    method_options : options of the inverse method of the ``forces`` criterion
    choose_wedge : with the ``dynamics`` criterion, choose the wedge type from the records
        (criteria ``wedge_type``: the verdict); the other parameters are then estimated with
        the type chosen. False: the nominal's

    Returns
    -------
    Calibration  (a parameter is taken from ``forces`` where that ran, else ``dynamics``; one
    that is not identified stays nominal; the wagon has the wedge type chosen)
    """
    if not records:
        raise ScenarioError("calibration: needs at least one record")
    names = tuple(names or PARAMETERS)
    for n in names:
        if n not in PARAMETERS:
            raise ScenarioError(f"calibration parameter {n!r}: unknown; choose from "
                                f"{', '.join(PARAMETERS)}")
    recs = [r if isinstance(r, Record) else prepare_record(r, f"record {i + 1}", rails)
            for i, r in enumerate(records)]
    for r in recs:
        if r.forces:
            level = float(np.mean(r.signals.data[list(ch.FORCE_WR_Z)].to_numpy(float)))
            q0 = wagon.static_wheel_load
            if not WHEEL_LOAD_LEVEL[0] <= level / q0 <= WHEEL_LOAD_LEVEL[1]:
                raise SignalError(
                    f"{r.name}: force_wr_z_*: mean wheel load {level:.4g} N against the "
                    f"{wagon.load} wagon's static {q0:.4g} N (x{level / q0:.3g}): forces in kN "
                    "rather than N, or the other load state (--load)?")
            for c in ch.FORCE_WR_Z:     # one load cell reversed or on the wrong wheel
                mean = float(np.mean(r.signals.data[c].to_numpy(float)))
                if not WHEEL_LOAD_LEVEL[0] <= mean / q0 <= WHEEL_LOAD_LEVEL[1]:
                    raise SignalError(
                        f"{r.name}: {c}: mean wheel load {mean:.4g} N against the "
                        f"{wagon.load} wagon's static {q0:.4g} N (x{mean / q0:.3g}; the "
                        f"wheels' mean x{level / q0:.3g}): a load cell of reversed polarity, "
                        "or another channel?")
    with_forces = all(r.forces for r in recs)
    if criteria is None:
        criteria = (("dynamics", "forces") if with_forces else ("dynamics",)) + (
            ("primary",) if any(_has_axleboxes(r) and _primary_band(r) for r in recs) else ())
    for c in criteria:
        if c not in CRITERIA:
            raise ScenarioError(f"calibration criterion {c!r}: must be one of {CRITERIA}")
        if c == "forces" and not with_forces:
            raise ScenarioError("calibration criterion 'forces': every record needs the "
                                "measured wheel-rail forces " + ", ".join(ch.FORCE_WR_Z[:2])
                                + " …")
    found: dict[str, list[tuple[float, float, str, int]]] = {n: [] for n in names}
    crit_info: dict[str, dict] = {}
    if choose_wedge and "dynamics" in criteria:
        crit_info["wedge_type"] = choose_wedge_type(recs, wagon)
        wagon = wagon.replace(wedge_type=crit_info["wedge_type"]["chosen"])
    for c in criteria:
        sub = [n for n in CRITERION_PARAMETERS[c] if n in names]
        if not sub:
            continue
        if c == "dynamics":
            f, se, info = _fit_dynamics(recs, wagon, sub)
        elif c == "primary":
            fitted = _fit_primary(recs, wagon, sub)
            if fitted is None:
                raise ScenarioError("calibration criterion 'primary': needs a record with the "
                                    "eight acc_axlebox_z_* channels sampled at 200 Hz or more")
            f, se, info = fitted
        else:
            method = "rigidbody" if rails == "given" else "kalman"
            opts = dict(method_options or {})
            if method == "kalman":
                opts = {"band_draws": 0, "band_parameters": False, **opts}
            # on f itself: the wheel loads are affine in the primary roll stiffness (a
            # calibrated "none" is f = 0) and in the car body's inertial terms
            with _warnings_once():
                f, se, info = _fit(_residuals_forces(recs, wagon, sub, method, opts), sub,
                                   np.ones(len(sub)), 1e-2, log=False)
                if choose_wedge and "wedge_friction_ratio" in sub:
                    wagon, (f, se, info), crit_info["wedge_type"] = _forces_wedge_type(
                        recs, wagon, sub, method, opts, (f, se, info),
                        crit_info.get("wedge_type"))
        info["parameters"] = {n: {"factor": float(f[i]), "se_factor": float(se[i])}
                              for i, n in enumerate(sub)}
        crit_info[c] = info
        for i, n in enumerate(sub):
            found[n].append((float(f[i]), float(se[i]), c, info["at_bound"][i]))
    estimates: dict[str, Estimate] = {}
    factors: dict[str, float] = {}
    nominal_values = {"carbody_mass": wagon.carbody.mass}
    for n in names:
        p = PARAMETERS[n]
        nominal = nominal_values.get(n, getattr(wagon, p.field))
        if not found[n]:
            estimates[n] = Estimate(n, nominal, 1.0, math.inf, p.prior_sigma, False, "",
                                    _NOT_SEEN[n])
            continue
        # the forces criterion, where there is one, measures what the inverse is for
        f, se, c, bound = next((t for t in found[n] if t[2] == "forces"), found[n][0])
        ok, f, limit, note = _verdict(p, f, se, bound)
        if n == "wedge_friction_ratio" and wagon.wedge_type == "constant":
            ok, note = False, CONSTANT_WEDGE_NOTE
        if not ok and not note:
            note = _NOT_SEEN.get(n, "") if c == "dynamics" else "the record does not pin it down"
        estimates[n] = Estimate(n, nominal, f if ok else 1.0, se, p.prior_sigma, ok, c, note,
                                limit)
        if ok:
            factors[n] = f
    return Calibration(calibrated_wagon(wagon, factors), estimates,
                       [r.name for r in recs], crit_info)


CONSTANT_WEDGE_NOTE = ("the wedges are constant (control springs): μ_w does not enter their "
                       "friction (inverse.warp.wedge_law)")


def _verdict(p: Parameter, f: float, se: float, bound: int
             ) -> tuple[bool, float, float | None, str]:
    """Whether the factor estimate f ± se of parameter ``p`` is identified; returns (verdict,
    factor to use, one-sided 2σ limit or None, note).

    Inside the bounds: identified when the standard error is below
    :data:`IDENTIFIED_FRACTION` of the prior's. At a bound (``bound`` -1 / +1: the least
    squares ended there, the unconstrained optimum lies beyond, e.g. a primary roll stiffness
    of 0) the standard error is one-sided: the limit f + 2 se (f − 2 se at the upper bound) is
    what the data allow; identified, at the bound's value, when that limit lies outside the
    prior's plausible range exp(± :data:`PRIOR_RANGE_SIGMAS` σ) (the data exclude every value
    the prior found plausible); otherwise not identified with the limit reported. ``f`` at a
    bound is the solver's (strictly feasible, a hair inside); the bound itself is used."""
    if not bound:
        return se < IDENTIFIED_FRACTION * p.prior_sigma, f, None, ""
    at = p.bounds[0] if bound < 0 else p.bounds[1]
    plausible = math.exp(bound * PRIOR_RANGE_SIGMAS * p.prior_sigma)
    limit = at - bound * PRIOR_RANGE_SIGMAS * se
    ok = bool(limit < plausible if bound < 0 else limit > plausible)
    side, word = ("upper", "below") if bound < 0 else ("lower", "above")
    note = (f"at the bound ×{at:.3g}: one-sided 2σ {side} limit ×{limit:.3g}, "
            f"{word if ok else 'not ' + word} the prior's plausible ×{plausible:.3g}")
    return ok, at, limit, note


_NOT_SEEN = {
    "carbody_mass": "accelerations carry k/m only (with the nest stiffness's 5 % it stays at "
                    "the prior); a record with measured wheel loads (weighing) identifies it",
    "primary_roll_stiffness": "no acceleration sees it (it shares the load between a "
                              "wheelset's wheels); a record with measured wheel loads over a "
                              "twisted track identifies it",
    "centre_bowl_radius": "not from accelerations (the car-body model of this criterion has "
                          "no centre plate: the plates rock under slow twist, which moves the "
                          "car body too little); a record with measured wheel loads over a "
                          "twisted track identifies it",
    "primary_vertical_stiffness": "needs the axleboxes (the sideframes' bounce on their pads "
                                  "against them, about 100 Hz: a record sampled at 200 Hz or "
                                  "more)",
    "wedge_friction_ratio": "from accelerations the car-body model's estimate differs between "
                            "segments of the record (its misfit drives it) or moves with k/m "
                            "(payload, nest stiffness); a record with measured wheel loads "
                            "identifies it",
}


def read_provenance(path) -> dict[str, Any] | None:
    """The ``[calibration]`` table of a wagon TOML (None if it has none)."""
    from scenarios.tomlio import read_toml

    cal = read_toml(path).get("calibration")
    if cal is not None and not isinstance(cal, dict):
        raise ScenarioError(f"{path}: calibration = {cal!r}: must be a table")
    return cal


def band_options_of(path) -> dict[str, float]:
    """The ``kalman`` band options a calibrated wagon TOML narrows (``[calibration]
    band_options``; empty for a wagon without calibration)."""
    cal = read_provenance(path) or {}
    opts = cal.get("band_options", {})
    where = f"{path}: calibration.band_options"
    if not isinstance(opts, dict):
        raise ScenarioError(f"{where}: must be a table")
    from .methods.kalman import KalmanOptions
    from .options import check_value

    known = {p.band_option for p in PARAMETERS.values()}
    out = {}
    for k, v in opts.items():
        if k not in known:
            raise ScenarioError(f"{where}.{k}: unknown; one of {', '.join(sorted(known))}")
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ScenarioError(f"{where}.{k} = {v!r}: must be a number")
        # the option's own bounds, the file's key named (a hand-edited 15 for 0.15 was refused
        # as the --band-* flag no one had given, a factor below 1 not at all here)
        check_value(KalmanOptions, k, float(v), f"{where}.{k}")
        out[k] = float(v)
    return out
