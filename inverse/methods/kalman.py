"""``kalman`` (ours): a joint input–state estimator that needs no track geometry — car-body and
sideframe accelerations (axleboxes optional), a band ``std_force_*`` for every force, an online
(causal) mode (:mod:`inverse.kalman`, :mod:`inverse.estimator`)."""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from scenarios import channels as ch
from scenarios import fra
from scenarios.errors import ScenarioError
from scenarios.wagon import WagonParameters

from .. import kalman
from ..inputs import Inputs, detrend_linear
from ..integration import LONGEST_WAVELENGTH_M, lowpass
from ..options import (DetrendOptions, FilterOptions, LateralOptions, PrimaryRollOptions,
                       RigidBodyOptions, check_value, option,
                       option_problem)
from ..registry import FIT_PASS_KEY, Estimate, Method, RecordFit, Streaming, decimate
from . import _steps


MAX_BAND_RELATIVE = 2.0
"""Largest relative 1-sigma uncertainty of a band parameter [-]: twice the parameter itself (its
band term takes it at three times its value). A calibration that pins a parameter at the edge
of its range states up to about that much (a primary pad stiffness at x0.1: 2.0); beyond, the
figure is a percentage given as a number (15 for 15 %) and the band is that many times wide."""
_BAND_RELATIVE_WHY = (f"a fraction, 0.15 for 15 %: {MAX_BAND_RELATIVE:g} "
                      f"({100 * MAX_BAND_RELATIVE:.0f} %) the most a calibration states")
MAX_BAND_FACTOR = 100.0
"""Largest 1-sigma factor of a factor band parameter [-] (the primary roll stiffness): what a
calibration states at most (a stiffness calibrated to about zero)."""
_BAND_FACTOR_WHY = (f"a factor per sigma, x{MAX_BAND_FACTOR:g} the most a calibration states; a "
                    "relative uncertainty r is the factor 1 + r")
MAX_BAND_SPEED = 0.5
"""Largest relative 1-sigma uncertainty of the speed [-]: ±2 sigma are then ±100 % of the told
speed (odometry is within a few per cent; the speed check warns far sooner)."""
MAX_BAND_SENSOR_POSITION_M = 1.0
"""Largest 1-sigma uncertainty of the car-body accelerometers' position [m]: ±2 m at 2 sigma is
no known spot on the car body (a figure in centimetres given as metres: 10 for 0.1 m)."""


@dataclass(frozen=True)
class BandOptions:
    """The stated uncertainty of what the nominal model assumes, one standard deviation each
    (a stated range taken as ±2 sigma). The bands carry each one's effect on the forces
    (:func:`inverse.kalman.parameter_sensitivities`); 0 (1 for a factor) leaves it out. A
    user who knows the wagon better narrows them."""

    band_carbody_mass: float = option(
        "float", 0.025, "band: car-body mass (payload) relative 1-sigma uncertainty (payload "
        "known to ±5 %)", ge=0.0,
        le=MAX_BAND_RELATIVE, why=_BAND_RELATIVE_WHY)
    band_primary_roll_factor: float = option(
        "float", math.sqrt(3.0), "band: primary roll stiffness 1-sigma factor (an assumed "
        "value, x0.3 … x3 plausible; 1: known)", ge=1.0,
        le=MAX_BAND_FACTOR, why=_BAND_FACTOR_WHY)
    band_wedge_friction: float = option(
        "float", 0.15, "band: wedge friction relative 1-sigma uncertainty (design range "
        "0.08–0.13 about 0.10: ±30 %)", ge=0.0,
        le=MAX_BAND_RELATIVE, why=_BAND_RELATIVE_WHY)
    band_centre_bowl_radius: float = option(
        "float", 0.1, "band: centre plate rocking radius relative 1-sigma uncertainty (an "
        "assumed value standing for the plate's contact form too: ±20 %)", ge=0.0,
        le=MAX_BAND_RELATIVE, why=_BAND_RELATIVE_WHY)
    band_primary_vertical_stiffness: float = option(
        "float", 0.4, "band: primary pads' vertical stiffness relative 1-sigma uncertainty (an "
        "assumed value, near rigid: x0.5 … x2; it moves the forces only where a rail impact "
        "rings the wheelsets above the sideframe's pitch mode on its pads)", ge=0.0,
        le=MAX_BAND_RELATIVE, why=_BAND_RELATIVE_WHY)
    band_nest_stiffness: float = option(
        "float", 0.05, "band: spring nest vertical stiffness relative 1-sigma uncertainty "
        "(coil tolerance ±10 %)", ge=0.0,
        le=MAX_BAND_RELATIVE, why=_BAND_RELATIVE_WHY)
    band_speed: float = option(
        "float", 0.01, "band: speed relative 1-sigma uncertainty (odometry/GNSS ±2 %)", ge=0.0,
        le=MAX_BAND_SPEED, why=f"a fraction, 0.01 for 1 %: ±2 sigma of more than "
        f"±{200 * MAX_BAND_SPEED:.0f} % is no known speed")
    band_sensor_position_m: float = option(
        "float", 0.1, "band: car-body accelerometer position 1-sigma uncertainty along x and "
        "y (mounted within ±0.2 m of its nominal spot)", unit="m", ge=0.0,
        le=MAX_BAND_SENSOR_POSITION_M, why=f"±2 sigma of more than "
        f"±{2 * MAX_BAND_SENSOR_POSITION_M:g} m is no known spot on the car body: metres, not "
        "centimetres?")


CALIBRATION_STD = {
    # [calibration] key of a wagon parameter file: band option, kind of option
    "carbody_mass_std": ("band_carbody_mass", "relative"),
    "primary_roll_stiffness_std": ("band_primary_roll_factor", "factor"),
    "wedge_friction_ratio_std": ("band_wedge_friction", "relative"),
    "nest_vertical_stiffness_std": ("band_nest_stiffness", "relative"),
    "centre_bowl_radius_std": ("band_centre_bowl_radius", "relative"),
    "primary_vertical_stiffness_std": ("band_primary_vertical_stiffness", "relative"),
}
"""Standard errors a self-calibrated wagon file may state in its ``[calibration]`` table, each
relative to the calibrated value (0.02: ±2 % one sigma), and the band option each sets
(:func:`band_options`). A factor option gets 1 + the relative error."""


def band_options(calibration: dict | None, where: str = "calibration") -> dict[str, float]:
    """The ``band_*`` options (:class:`BandOptions`) a ``[calibration]`` table of standard
    errors sets (:data:`CALIBRATION_STD`; a ``band_options`` sub-table, as ``wagon-inverse
    calibrate`` writes, is taken as it is, the ``*_std`` keys after it); other keys of the table (the calibration's own
    record: fitted values, the record it came from …) are left alone, a ``*_std`` key it does
    not know is refused. ``None`` or an empty table: no options (the defaults stand)."""
    if calibration is not None and not isinstance(calibration, dict):
        raise ScenarioError(f"{where} = {calibration!r}: must be a table")
    out: dict[str, float] = {}
    narrowed = (calibration or {}).get("band_options")
    if isinstance(narrowed, dict):
        # the table `wagon-inverse calibrate` writes: its narrowed band options as they are
        fields = {f.name for f in dataclasses.fields(BandOptions)}
        for k, v in narrowed.items():
            if k in fields and isinstance(v, (int, float)) and not isinstance(v, bool):
                check_value(BandOptions, k, float(v), f"{where}.band_options.{k}")
                out[k] = float(v)
    for key, value in (calibration or {}).items():
        if not key.endswith("_std"):
            continue
        if key not in CALIBRATION_STD:
            raise ScenarioError(f"{where}.{key}: unknown standard error (known: "
                                f"{', '.join(sorted(CALIBRATION_STD))})")
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
                math.isfinite(value) and value >= 0):
            raise ScenarioError(f"{where}.{key} = {value!r}: must be a number >= 0 (relative "
                                "standard error)")
        option_name, kind = CALIBRATION_STD[key]
        out[option_name] = 1.0 + float(value) if kind == "factor" else float(value)
        # within the band option's bounds (a percentage given as a number: 15 for 15 %)
        problem = option_problem(BandOptions, option_name, out[option_name])
        if problem is not None:
            raise ScenarioError(f"{where}.{key} = {value!r}: a relative standard error; it "
                                f"sets option {option_name} = {out[option_name]:g}, which "
                                f"{problem}")
    return out


def band_options_from_file(path) -> dict[str, float]:
    """:func:`band_options` of the ``[calibration]`` table of a wagon parameter TOML file."""
    from scenarios.tomlio import read_toml

    return band_options(read_toml(path).get("calibration"), where=f"{path}: calibration")


MAX_BAND_DRAWS = 400
"""The most sensor-noise draws a band takes. The draws estimate the noise part of a band's
standard deviation by Monte Carlo: from N draws it is off by about 1/sqrt(2N) of itself, 3.5 %
at 400 (and that part adds in quadrature to the parameter terms, so the band's error is
smaller still), while the time grows linearly with N and with the record: 400 draws on a
4.5 s record take about 12 s, on 600 s near half an hour."""
_BAND_DRAWS_WHY = (f"a band from N draws is off by about 1/sqrt(2N) of its noise part, 3.5 % at "
                   f"{MAX_BAND_DRAWS}; more only take time")


MAX_DRIFT_BANDWIDTH_HZ = 0.5
"""Highest ``drift_bandwidth_hz`` [Hz]: a fifth of the loaded car body's bounce (about 2 Hz;
its pitch and roll on the nests 1.5–3 Hz, the drift high-pass's own bound,
:func:`inverse.integration.drift_cutoff_hz`). A drift that wide is the car body's own motion,
which the heights' model would then carry as the sensors' error (10 kHz was taken as given)."""
_DRIFT_BANDWIDTH_WHY = ("a drift is slower than the car body's bounce, about 2 Hz: wider, its "
                        "motion is taken for the sensors' drift")


@dataclass(frozen=True)
class KalmanOptions(FilterOptions, DetrendOptions, LateralOptions, RigidBodyOptions,
                    PrimaryRollOptions, BandOptions):
    noise_rms: float | None = option(
        "float", None, "accelerometer noise RMS (default: the sensor layout's, else from the "
                       "data)", unit="m/s²", ge=0.0, optional=True)
    drift_rms: float | None = option(
        "float", None, "accelerometer drift RMS, slow (a first-order process of "
        "drift_bandwidth_hz) on top of the white noise; the heights' model carries it as a state "
        "(default: the value of greatest likelihood on the record; online 0.01)", unit="m/s²",
        ge=0.0, optional=True)
    drift_bandwidth_hz: float = option("float", kalman.DRIFT_CUTOFF_HZ, "bandwidth of the "
                                       "accelerometer drift", unit="Hz", gt=0.0,
                                       le=MAX_DRIFT_BANDWIDTH_HZ, why=_DRIFT_BANDWIDTH_WHY)
    online: bool = option("bool", False, "causal filter only (online mode) instead of the RTS "
                                         "smoother")
    axlebox: bool = option("bool", True, "use the axlebox accelerations when all are present")
    wheelsets: str = option("str", "estimated", "wheelset motion without axleboxes: from the "
                                                "rail delay-line estimator (estimated) or that "
                                                "of their sideframe (sideframe)",
                            choices=("estimated", "sideframe"))
    sideframe_inertia: str = option("str", "bounded", "acceleration of the sideframe's "
                                    "inertia in its balance: its own, its departure from its "
                                    "wheelsets' mean held within twice theirs nearby "
                                    "(bounded: a rail impact's ring is kept, a wedge "
                                    "break-away's kick, internal to nest and sideframe, is "
                                    "not; without axleboxes: wheelsets), the mean of its "
                                    "wheelsets' (wheelsets) or its own (measured)",
                                    choices=("bounded", "wheelsets", "measured"))
    band_draws: int = option("int", 4, "sensor-noise draws for the uncertainty bands (0: none; "
                             f"at most {MAX_BAND_DRAWS}: {_BAND_DRAWS_WHY})", ge=0,
                             le=MAX_BAND_DRAWS, why=_BAND_DRAWS_WHY)
    band_parameters: bool = option("bool", True, "bands include the stated parameter "
                                                 "uncertainty (the band_* options)")
    band_sideframe_inertia: bool = option(
        "bool", True, "band: the sideframe's inertia read the other way too (its own measured "
        "acceleration for its wheelsets' mean, or the reverse): the two differ where a rail "
        "impact rings the primary or a nest impulse kicks the sideframe (with "
        "band_parameters)")
    band_warp: str = option("str", "linear", "the band terms' warp of the nest forces: by the "
                            "tangent of the estimate's wedge friction history (linear) or each "
                            "term's history solved afresh (nonlinear)",
                            choices=("linear", "nonlinear"))
    track_prior: str = option("str", "wheelsets", "heights from the accelerations with an FRA "
                              "track-class prior (they revert to level track where the data "
                              "carry no information) instead of the double integration with "
                              "the drift high-pass: for the wheelset rolls (wheelsets), also "
                              "the sideframe twist (both), or none (off)",
                              choices=("wheelsets", "both", "off"))
    track_class: int = option("int", kalman.TRACK_CLASS, "FRA class of the track prior "
                              "(1 roughest … 6)", ge=min(fra.FRA_CLASSES),
                              le=max(fra.FRA_CLASSES), why="the FRA track classes")
    longest_wavelength_m: float = option("float", LONGEST_WAVELENGTH_M, "longest track "
                                         "wavelength kept by the drift high-pass", unit="m",
                                         gt=0.0)


def estimate(inputs: Inputs, wagon: WagonParameters, options: KalmanOptions) -> Estimate:
    if options.track_class not in fra.FRA_CLASSES:
        raise ScenarioError(f"option track_class = {options.track_class!r}: must be one of "
                            f"{min(fra.FRA_CLASSES)}..{max(fra.FRA_CLASSES)} (FRA classes)")
    est = Estimate()
    _steps.note_filters(est, options, detrend=options.detrend)
    opts = dataclasses.asdict(options)
    opts["sensor_height_m"] = inputs.carbody_sensor_height_m
    dt = inputs.dt
    groups = {"carbody_z": ch.ACC_CARBODY_Z, "sideframe_z": ch.ACC_SIDEFRAME_Z}
    if inputs.lateral:
        groups.update(carbody_y=ch.ACC_CARBODY_Y, sideframe_y=ch.ACC_SIDEFRAME_Y)
    if options.axlebox and all(n in inputs for n in ch.ACC_AXLEBOX_Z):
        groups["axlebox_z"] = ch.ACC_AXLEBOX_Z
    if opts["drift_rms"] is None:
        opts["drift_rms"] = _stated_drift(inputs, groups)
    calib = _calibration(dt, options.online)
    acc = {}
    for key, names in groups.items():
        a = inputs.block(names)
        if options.detrend:
            # a kinematic acceleration averages to zero over a record that starts and ends at
            # rest: bias and slow drift are taken off with the fitted straight line (online:
            # the bias, the mean over the first seconds)
            a = (a - a[calib].mean(axis=0) if options.online
                 else detrend_linear(a))
        acc[key] = a
    meta = inputs.meta
    given = meta.get(kalman.FIT_KEY)
    rows = None if options.online else kalman.calibration_rows(len(inputs.time))
    preset = {}
    if given is None and opts["drift_rms"] is None and not options.online:
        # the sensors' drift, whose long periods only the whole record shows: from its
        # channels at a low rate (a chunked inversion's first pass gathers the same record
        # while it reads, STREAMING.fit.low_rate)
        low_rate = meta.get(DRIFT_RECORD_KEY)
        if low_rate is None:
            m = _drift_decimation(dt)
            low_rate = {"dt": dt * m}
            for k in ("sideframe_z", "axlebox_z"):
                if k in acc:
                    low = decimate(acc[k], m)
                    low_rate.update({n: low[:, j] for j, n in enumerate(groups[k])})
        key = kalman.drift_source(groups)
        noise = float(np.max(kalman.estimate_noise(acc[key] if rows is None
                                                   else acc[key][rows])))
        preset["drift_rms"] = _fit_drift_on_low_rate(low_rate, groups, inputs.speed_ms, opts,
                                                     dt, noise)
        if preset["drift_rms"] > 0:
            est.warnings.append(
                f"the accelerometers drift: {preset['drift_rms']:g} m/s² RMS fitted to the "
                f"record ({opts['drift_bandwidth_hz']:g} Hz band): the heights carry it as a "
                "state and the bands widen; state drift_rms in the sensor layout where it is "
                "known")
    if given is None and rows is not None:
        # a long record: its levels are those of its calibration blocks (as a chunked
        # inversion's first pass fits them)
        fit_info: dict = {}
        _estimate_forces({k: v[rows] for k, v in acc.items()}, groups, inputs,
                         wagon, {**opts, "band_draws": 0}, fit_info, _levels(None, preset),
                         stitched=True, fit_only=True)
        given = fit_info["fit"]
    # what was taken off the record (here or before), which the bands' noise draws take off
    trend = kalman.record_trend(meta, options.detrend, options.online, len(inputs.time),
                                _calibration_rows(dt))
    forces, std = _estimate_forces(acc, groups, inputs, wagon, opts, est.info,
                                   _levels(given, preset), int(meta.get(kalman.FIRST_ROW_KEY, 0)),
                                   bool(meta.get(kalman.STITCHED_KEY, False)),
                                   bool(meta.get(FIT_PASS_KEY, False)), trend)
    for names, arr in forces.items():
        est.put(names, arr)
    for names, arr in std.items():
        est.put(tuple(ch.STD_PREFIX + n for n in names), arr)
    return est


DRIFT_RECORD_KEY = "kalman_drift_record"
"""Metadata key of the record's sideframe and axlebox accelerations at a low rate
(:func:`inverse.registry.decimate` by :func:`_drift_decimation`, less the detrend line): the
drift's fit is made on them."""

DRIFT_FIT_RATE_HZ = 50.0
"""Rate of the record the drift is fitted on [Hz]: its anti-alias low-pass at 20 Hz is nine
times the top of the fit's band at 80 km/h (4 × V / 40 m = 2.2 Hz)."""


def _drift_decimation(dt: float) -> int:
    return max(1, int(round(1.0 / (DRIFT_FIT_RATE_HZ * dt))))


def _levels(given: dict | None, preset: dict) -> "kalman.Levels":
    """The record's levels: the given ones (a window of a chunked inversion), else fitted,
    with ``preset`` (the drift) already in them."""
    levels = kalman.Levels(given)
    if given is None:
        levels.values.update(preset)
    return levels


def _fit_drift_on_low_rate(low_rate: dict, groups: dict, speed_ms: float, opts: dict,
                           dt: float, noise_rms: float) -> float:
    """:func:`inverse.kalman.fit_sensor_drift` on the record at a low rate (``low_rate``: its
    ``dt`` and a column per channel) of the channels the wheelsets' heights come from, with the white
    noise ``noise_rms`` per sample of the record's own step ``dt`` (its spectrum below the
    anti-alias low-pass). The record's calibration rows give the noise (the same rows in a
    whole-file and a chunked inversion)."""
    key = kalman.drift_source(groups)
    names = groups[key]
    if not all(n in low_rate for n in names):
        return 0.0
    x = np.column_stack([np.asarray(low_rate[n], dtype=float) for n in names])
    return kalman.fit_sensor_drift({key: x}, {key: np.full(x.shape[1], noise_rms)},
                                   float(low_rate["dt"]), speed_ms, opts, record_dt=dt)


def _stated_drift(inputs: Inputs, groups: dict) -> float | None:
    """The drift RMS [m/s²] the sensor layout states (``meta["channel_drift_rms"]``) for the
    sensors the wheelsets' heights come from (the axleboxes where used, else the
    sideframes), the largest of theirs; None where it states none (> 0): fitted."""
    stated = inputs.meta.get("channel_drift_rms") or {}
    names = groups[kalman.drift_source(groups)]
    values = [float(stated.get(n, 0.0) or 0.0) for n in names]
    return max(values) if max(values) > 0 else None


def _calibration(dt: float, online: bool) -> slice:
    """The rows a record's bias and noise come from: online its first
    :data:`inverse.kalman.ONLINE_CALIBRATION_S`, else all."""
    return slice(0, _calibration_rows(dt)) if online else slice(None)


def _estimate_forces(acc: dict, groups: dict, inputs: Inputs, wagon: WagonParameters,
                     opts: dict, info: dict, levels: "kalman.Levels", first_row: int = 0,
                     stitched: bool = False, fit_only: bool = False, trend=None):
    """:func:`inverse.kalman.estimate_forces` on the (detrended) accelerations ``acc`` with
    the low-pass of the options and each channel's noise RMS: the sensor layout's where it
    states one (> 0), the ``noise_rms`` option, else the record's level (``levels``);
    ``fit_only``: a first pass, whose levels and memories alone are used (no bands);
    ``trend``: what was taken off the record (:func:`inverse.kalman.record_trend`)."""
    dt = inputs.dt
    calib = _calibration(dt, opts["online"])
    stated = dict(inputs.meta.get("channel_noise_rms") or {})
    noise = {}
    for key, names in groups.items():
        if opts["lowpass_hz"] is not None:
            acc[key] = lowpass(acc[key], dt, opts["lowpass_hz"])
        a = acc[key]
        if opts["noise_rms"] is not None:
            noise[key] = np.full(a.shape[1], max(float(opts["noise_rms"]), kalman.NOISE_FLOOR))
        else:
            est_noise = levels.get(f"noise/{key}",
                                   lambda: [float(x) for x in kalman.estimate_noise(a[calib])])
            noise[key] = np.array([max(float(stated[n]), kalman.NOISE_FLOOR)
                                   if stated.get(n, 0) > 0 else est_noise[j]
                                   for j, n in enumerate(names)])
    info["smoother"] = "causal filter (online)" if opts["online"] else "RTS"
    distance = inputs.distance_m()
    return kalman.estimate_forces(acc, dt, inputs.speed_ms, wagon, opts, noise, info,
                                  None if stitched else distance, levels, first_row, stitched,
                                  fit_only, trend)


def _fit_rows(n_rows: int, dt: float, options: dict):
    """The rows a chunked inversion's first pass fits the levels on (:class:`RecordFit`):
    online the first :data:`inverse.kalman.ONLINE_CALIBRATION_S` and as long again after them
    (for the zero-phase rail-band filter to forget the end); offline the record's calibration
    rows (:func:`inverse.kalman.calibration_rows`: all of a record up to 65.5 s at 1 kHz, else
    the blocks of its likelihood search, stitched end to end)."""
    if options["online"]:
        return np.arange(min(n_rows, 2 * _calibration_rows(dt))), False
    rows = kalman.calibration_rows(n_rows)
    return rows, rows is not None


def _bias_rows(n_rows: int, dt: float, options: dict):
    """Online the bias is the mean of the first rows (:func:`_calibration`); offline the whole
    record's straight line."""
    return _calibration_rows(dt) if options["online"] else None


def _calibration_rows(dt: float) -> int:
    return max(2, int(kalman.ONLINE_CALIBRATION_S / dt))


def _drift_record(dt: float, options: dict):
    """The channels (sideframes' and axleboxes' vertical) and the decimation of the low-rate
    record the first pass gathers for the drift's fit (:class:`RecordFit`): none where the
    drift is stated or the mode is online."""
    if options["online"] or options["drift_rms"] is not None:
        return (), 1
    return ch.ACC_SIDEFRAME_Z + ch.ACC_AXLEBOX_Z, _drift_decimation(dt)


STREAMING = Streaming(
    chunk_s=30.0,
    detrended=(ch.ACC_CARBODY_Z + ch.ACC_CARBODY_Y + ch.ACC_SIDEFRAME_Z + ch.ACC_SIDEFRAME_Y
               + ch.ACC_AXLEBOX_Z),
    fit=RecordFit(meta_key=kalman.FIT_KEY, rows=_fit_rows, bias_rows=_bias_rows,
                  stitched_key=kalman.STITCHED_KEY, fit_options={"band_draws": 0},
                  low_rate=_drift_record, low_rate_key=DRIFT_RECORD_KEY))
"""Chunked, ``kalman`` holds about 3.1 kB per row of a window at its peak (its band terms for
every channel, one noise draw at a time) over a process of about 0.6 GB: its default chunk of
30 s with its overlaps (10–12 s each way at 60 km/h with axleboxes) stays under 1 GB, and so
does 60 s (``benchmarks/long_recording.py --hours 2 --method kalman [--chunk-s 60]``: 952 MB
and 965 MB peak on 2 h); 30 s keeps an online installation's latency (chunk + look-ahead)
at half a minute. Its levels are fitted once to the record; its memory it states itself
(``info["memory_rates_per_s"]``)."""


METHODS = (Method(
    "kalman", estimate, KalmanOptions,
    required=ch.ACC_CARBODY_Z + ch.ACC_SIDEFRAME_Z,
    optional=ch.ACC_CARBODY_Y + ch.ACC_SIDEFRAME_Y, extra=ch.ACC_AXLEBOX_Z,
    summary="joint input-state Kalman/RTS estimator from car-body and sideframe accelerations "
            "(no track needed; axleboxes optional), with bands std_force_*", order=50,
    streaming=STREAMING),)
