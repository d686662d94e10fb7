"""``invert(signals, method=...)``: measured accelerations (+ speed, nominal wagon, rail heights)
to predicted SS, PS and WR forces on the input's time base.

A plain dispatcher over the registry (:mod:`inverse.registry`; one module per method in
:mod:`inverse.methods`). Everything is checked before any work: the method and its options, the
speed, the time base and its rate, every column the method needs (missing or non-finite columns
are named), the load state, and whether the accelerations can be what they claim
(:mod:`inverse.checks`); a diverged result is an error.
"""
from __future__ import annotations

import dataclasses
import logging
import math
import time as _time
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Mapping

import numpy as np
import pandas as pd

from scenarios import channels as ch
from scenarios.errors import InversionError, ScenarioError, SignalError
from scenarios.layout import unread_warning
from scenarios.signals import Signals, meta_number, numeric_column, sample_rate_warnings
from scenarios.wagon import LOAD_STATES, WagonParameters

from . import checks, registry
from .inputs import Inputs, column_view, detrend_linear, record_speed

log = logging.getLogger(__name__)

MIN_RATE_HZ = 200.0
"""Lowest input sample rate [Hz] accepted: the inputs are interpolated (cubic) to the internal
step, and a 1.5 m rail wavelength (the shortest of the FRA band) at 80 km/h is 15 Hz; the wheel
loads respond up to the sideframe and wheelset modes (tens of Hz)."""


STATED_NOISE_MAX = 2.0
"""Largest ratio of a channel's stated noise RMS (a sensor layout's ``noise_rms``, through its
fit: ``meta["channel_noise_rms"]``) to the channel's own RMS about its mean [-] before a
warning. A reading holds the sensor's noise and the motion, so its RMS is at least the noise's
(independent of the motion): a noise stated larger cannot be the channel's (units, mg for g, a
figure of another sensor). The margin of 2 leaves room for a noise figure stated over a wider
band than the logger records. Unwarned, ``noise_rms = 50`` m/s² on a 0.2 m/s² car-body
reading took ``kalman``'s wheel loads 24 % of Q0 off: the filter weighed the car body as
noise and trusted its models instead."""


RAIL_CONSTANT_M = 1e-6
"""A rail-height column whose standard deviation is below this [m] is constant: a track
recording car's heights vary by tenths of a millimetre even on new track."""

RAIL_DRIVEN_MS2 = 0.02
"""Vertical RMS [m/s²] of the sideframes (else the car body) from which they move more than a
wagon on level rails can: the floor of the rails' own acceleration at which the unit check
compares them (``inverse.checks``); a sensor's noise is ~1e-3 m/s², Case 2's sideframes move
by 0.2 m/s²."""


@dataclass
class InverseResult:
    """Predicted forces and what the method did.

    Attributes
    ----------
    forces : Signals  ``time`` + ``force_ss_z_*``, ``force_ps_z_*``, ``force_wr_z_*`` (and
        lateral ones where the method gives them) [N], on the input's time base
    info : dict  method, options, load, speed, steps, filters and cut-offs, wedge damping,
        warnings, wall time
    """

    forces: Signals
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def method(self) -> str:
        return self.info["method"]

    @property
    def warnings(self) -> list[str]:
        return self.info.get("warnings", [])


def resolve_wagon(signals: Signals, wagon: WagonParameters | None,
                  warnings: list[str]) -> WagonParameters:
    """The nominal wagon: ``wagon``, else the one of the table's ``load`` metadata; a table
    without ``load`` and no wagon is an error (an empty wagon inverted as loaded is 4x off)."""
    meta_load = signals.meta.get("load")
    if meta_load is not None and meta_load not in LOAD_STATES:
        raise ScenarioError(f"metadata load = {meta_load!r}: must be one of {LOAD_STATES}")
    if wagon is None:
        if meta_load is None:
            raise ScenarioError("load state unknown: the table has no 'load' metadata; give "
                                f"it (one of {', '.join(LOAD_STATES)}) or a wagon "
                                "(WagonParameters(load=...), --load)")
        return WagonParameters(load=meta_load)
    if not isinstance(wagon, WagonParameters):
        raise ScenarioError(f"wagon = {wagon!r}: must be a WagonParameters")
    if meta_load is not None and meta_load != wagon.load:
        warnings.append(f"metadata load {meta_load!r} differs from wagon.load {wagon.load!r}: "
                        "using the wagon's")
    return wagon


SPEED_SOURCES = ("told", "bogies", "axles")
"""Where the inverse takes the speed from: the one it is told (metadata or ``speed_kmh``
column), or that scaled to the speed the bogies' delay gives
(:func:`inverse.checks.speed_from_bogie_delay`: an odometer's scale error, worn wheels), or
the axles' delay within each bogie (:func:`inverse.checks.speed_from_axle_delay`: the
axleboxes needed; within 0.1 % and whatever the two bogies' loggers' clocks)."""


def _speed_factor(signals: Signals, wagon: WagonParameters, dt: float, speed_ms: float,
                  speed_source: str, delays: dict[str, float] | None = None
                  ) -> tuple[float, dict | None]:
    """The factor the told speed is scaled by: the chunker's for the whole record
    (:data:`inverse.registry.SPEED_FACTOR_KEY`), else the bogies' delay's (``speed_source``
    "bogies"), else 1; ``delays``: the channels' alignment (:func:`_alignment`)."""
    if speed_source not in SPEED_SOURCES:
        raise ScenarioError(f"speed_source = {speed_source!r}: must be one of "
                            f"{', '.join(SPEED_SOURCES)}")
    given = signals.meta.get(registry.SPEED_FACTOR_KEY)
    if given is not None:
        try:
            factor = meta_number(given, registry.SPEED_FACTOR_KEY)
        except SignalError:
            factor = math.nan
        if not (math.isfinite(factor) and 0.25 <= factor <= 4.0):
            raise SignalError(f"metadata {registry.SPEED_FACTOR_KEY} = {given!r}: must be a "
                              "number in [0.25, 4]")
        source = str(signals.meta.get(registry.SPEED_FACTOR_SOURCE_KEY, "bogies"))
        return factor, {"source": f"{source} (the whole record's)", "factor": factor}
    if speed_source == "told":
        return 1.0, None
    if speed_source == "axles":
        names = [n for n in ch.ACC_AXLEBOX_Z if n in signals]
        if len(names) < len(ch.ACC_AXLEBOX_Z):
            raise SignalError("speed_source = 'axles': needs the eight acc_axlebox_z_* channels "
                              f"(missing {sorted(set(ch.ACC_AXLEBOX_Z) - set(names))[0]!r})")
        _require(signals, names)
        found = checks.speed_from_axle_delay(checks.aligned(
            Inputs.from_signals(signals, names, dt, speed_ms), delays or {}), wagon)
        if found is None:
            raise SignalError("speed_source = 'axles': the wheelsets of a bogie meet no common "
                              f"track in this record (correlation below "
                              f"{checks.AXLE_SPEED_MIN_CORRELATION:g}): give the speed "
                              "(speed_source 'told')")
        return found["factor"], {"source": "axles", **found}
    names = [n for n in ch.ACC_SIDEFRAME_Z if n in signals]
    if len(names) < len(ch.ACC_SIDEFRAME_Z):
        raise SignalError("speed_source = 'bogies': needs the four acc_sideframe_z_* "
                          f"channels (missing {sorted(set(ch.ACC_SIDEFRAME_Z) - set(names))[0]!r})")
    _require(signals, names)
    found = checks.speed_from_bogie_delay(
        checks.aligned(Inputs.from_signals(signals, names, dt, speed_ms), delays or {}), wagon)
    level = checks.no_speed_verdict(found)
    if level is not None:
        raise SignalError(f"speed_source = 'bogies': the two bogies' sideframes meet no common "
                          f"track in this record ({level}): give the speed (speed_source "
                          "'told')")
    return found["factor"], {"source": "bogies", **found}


def _alignment(signals: Signals, inputs: Inputs, align: str, wagon: WagonParameters,
               trust_told: bool) -> tuple[dict[str, float], str]:
    """The delays [s] to read the channels late by: the chunker's for the whole record
    (:data:`inverse.registry.ALIGNMENT_KEY`), else those measured on this record (``align``
    "measured": :func:`inverse.checks.measure_alignment`, the told speed trusted unless
    ``trust_told`` is false), else none; and where they came from."""
    if align not in checks.ALIGN_MODES:
        raise ScenarioError(f"align = {align!r}: must be one of {', '.join(checks.ALIGN_MODES)}")
    given = signals.meta.get(registry.ALIGNMENT_KEY)
    if given is not None:
        return checks.check_alignment(given, registry.ALIGNMENT_KEY), "the whole record's"
    if align == "measured":
        # judged on every acceleration of the record, also those the method does not read
        # (a method without axleboxes still has the axles' speed from them)
        names = [n for n in ch.ACCELERATIONS if n in signals and n not in inputs.columns
                 and np.isfinite(np.sum(column_view(signals, n)))]   # a gap: not judged
        every = inputs
        if names:
            extra = Inputs.from_signals(signals, names, inputs.dt, inputs.speed_ms)
            every = dataclasses.replace(inputs, columns=MappingProxyType(
                {**inputs.columns, **extra.columns}))
        delays = checks.measure_alignment(every, wagon, trust_told)
        return {n: d for n, d in delays.items() if n in inputs.columns}, "measured"
    return {}, ""


def _detrended_first(spec, opts, inputs: Inputs):
    """Before channels are read late: the straight line the method's ``detrend`` fits to the
    whole record (a sensor's bias and drift, in its own time) taken off its channels here, the
    method told not to (the chunker does the same with the whole file's line). A line fitted
    after the shift would also fit the shift's held end values (a 0.74 m/s² car-body reading
    held 0.16 s moves the line by 0.03 m/s² across a 24 s record)."""
    if not getattr(opts, "detrend", False) or getattr(opts, "online", False):
        return inputs, opts
    names = [n for n in (spec.streaming or registry.Streaming()).detrended
             if n in inputs.columns]
    if not names:
        return inputs, opts
    lines = detrend_linear(np.column_stack([inputs.columns[n] for n in names]))
    columns = {**inputs.columns, **{n: lines[:, j] for j, n in enumerate(names)}}
    meta = {**inputs.meta, registry.RECORD_DETREND_KEY: {"rows": len(inputs.time)}}
    return (dataclasses.replace(inputs, columns=MappingProxyType(columns),
                                meta=MappingProxyType(meta)),
            dataclasses.replace(opts, detrend=False))


def prepare(signals: Signals, method: str = "full2d", wagon: WagonParameters | None = None,
            carbody_sensor_height_m: float | None = None, speed_source: str = "told",
            align: str = "none", **options):
    """Everything :func:`invert` checks before any work.

    Returns
    -------
    (Method, Options, Inputs, WagonParameters, warnings)
    """
    if not isinstance(signals, Signals):
        raise SignalError(f"signals = {type(signals).__name__}: must be a Signals table")
    spec = registry.get(method)
    opts = spec.make_options(**options)
    record = record_speed(signals.meta)     # a window of a record: the whole record's mean
    speed_ms = (signals.speed_kmh if record is None else record["mean_kmh"]) / 3.6
    dt = signals.check_time_base(min_rate_hz=MIN_RATE_HZ,
                                 step=signals.meta.get(registry.RECORD_STEP_KEY))
    t = signals.time
    checks.check_record(float(t[-1] - t[0]), speed_ms * 3.6)
    _require(signals, spec.required)
    warnings: list[str] = []
    if registry.RECORD_STEP_KEY not in signals.meta:   # a part: its record's first pass said it
        warnings += sample_rate_warnings(signals.meta, dt)
    lateral = False
    if spec.optional and getattr(opts, "lateral", True):
        if all(n in signals for n in spec.optional):
            _require(signals, spec.optional)
            lateral = True
    wagon = resolve_wagon(signals, wagon, warnings)
    extra = spec.extra if spec.extra and all(n in signals for n in spec.extra) else ()
    present = [n for n in spec.extra if n in signals]
    if present and not extra and getattr(opts, "axlebox", True):
        missing = [n for n in spec.extra if n not in signals]
        group = spec.extra[0].rsplit("_", 1)[0] + "_*"
        warnings.append(f"{', '.join(missing)} missing ({len(present)} of {len(spec.extra)} "
                        f"{group} channels present): none of the {group} channels are used; "
                        "give all of them or none")
    if extra:
        _require(signals, extra)
    names = spec.required + (spec.optional if lateral else ()) + extra
    inputs = Inputs.from_signals(signals, names, dt, speed_ms, lateral, carbody_sensor_height_m)
    delays, source = _alignment(signals, inputs, align, wagon, speed_source == "told")
    if delays:
        inputs, opts = _detrended_first(spec, opts, inputs)
        inputs = dataclasses.replace(checks.aligned(inputs, delays),
                                     alignment=MappingProxyType(delays))
    if source:
        log.info("channels read late by (%s): %s", source, delays or "none")
    factor, speed_info = _speed_factor(signals, wagon, dt, speed_ms, speed_source, delays)
    if speed_info is not None:
        # every speed of the record scaled alike: the told mean, the column, the whole
        # record's slowest and distance (a window's)
        speed_info.update(told_kmh=speed_ms * 3.6, used_kmh=speed_ms * factor * 3.6)
        inputs = dataclasses.replace(
            inputs, speed_ms=speed_ms * factor,
            speed_series_ms=(None if inputs.speed_series_ms is None
                             else inputs.speed_series_ms * factor),
            record_slowest_ms=(None if inputs.record_slowest_ms is None
                               else inputs.record_slowest_ms * factor),
            distance_start_m=inputs.distance_start_m * factor,
            speed_info=MappingProxyType(speed_info))
        checks.check_record(float(t[-1] - t[0]), inputs.speed_ms * 3.6)
    warnings += checks.check_inputs(inputs, wagon)
    warnings += _unread_axleboxes(signals, inputs, spec.name, delays)
    warnings += _stated_noise_warnings(signals.meta, inputs, opts)
    warnings += _constant_rails_warnings(inputs, spec)
    # a file's channels a sensor layout did not read, where the method reads them
    warnings += unread_warning(signals.meta, spec.required + spec.optional + spec.extra)
    if spec.optional and not lateral:
        warnings.append("lateral accelerations absent (or lateral=False): lateral SS forces "
                        "taken as zero")
    return spec, opts, inputs, wagon, warnings


def _unread_axleboxes(signals: Signals, inputs: Inputs, method: str,
                      delays: Mapping[str, float]) -> list[str]:
    """:func:`inverse.checks.unread_wiring_warning` where the record has axlebox channels the
    method does not read (finite ones) and the method reads the sideframes'."""
    if not all(n in inputs.columns for n in ch.ACC_SIDEFRAME_Z):
        return []
    unread = [n for n in ch.ACC_AXLEBOX_Z if n not in inputs.columns and n in signals
              and np.isfinite(np.sum(column_view(signals, n)))]
    if not unread:
        return []
    both = Inputs.from_signals(signals, ch.ACC_SIDEFRAME_Z + tuple(unread), inputs.dt,
                               inputs.speed_ms)
    if delays:
        both = checks.aligned(both, delays)
    return checks.unread_wiring_warning(both, inputs.columns, method)


def _constant_rails_warnings(inputs: Inputs, spec) -> list[str]:
    """A warning where a method that reads the rail heights is given every ``track_z_*``
    constant (a user without rail data fills them with zeros) while the sideframes (else the
    car body) move by :data:`RAIL_DRIVEN_MS2` or more: the method then takes the record for a
    wagon on level rails and its wheel loads miss what the rails did (``rigidbody`` on Case 2
    with the rails zero: 8.2 % of Q0 off in silence before). The methods that need no rails
    are named."""
    rails = [n for n in ch.TRACK_Z if n in spec.required and n in inputs.columns]
    if not rails or any(np.std(inputs.columns[n]) > RAIL_CONSTANT_M for n in rails):
        return []
    for group in (ch.ACC_SIDEFRAME_Z, ch.ACC_CARBODY_Z):
        moving = [n for n in group if n in inputs.columns]
        if moving:
            break
    if not moving:
        return []
    rms = max(float(np.std(inputs.columns[n])) for n in moving)
    if rms < RAIL_DRIVEN_MS2:
        return []
    level = float(np.mean(inputs.columns[rails[0]]))
    free = [m for m in registry.METHODS if ch.TRACK_Z[0] not in registry.get(m).required]
    return [f"every rail height track_z_* is constant ({level:.6g} m) while "
            f"{moving[0].rsplit('_', 1)[0]}_* move by up to {rms:.3g} m/s² RMS: no track "
            f"geometry given? Method {spec.name} reads the rails and takes them as level; "
            f"{' and '.join(free)} need no rail heights"]


def _stated_noise_warnings(meta: Mapping, inputs: Inputs, opts) -> list[str]:
    """Warnings naming the channels whose stated noise or drift RMS is more than
    :data:`STATED_NOISE_MAX` times their own RMS about the mean, where the method weighs its
    channels by it (it has the ``noise_rms``, ``drift_rms`` option: ``kalman``). Stated by the
    option, where given (one level for every channel it applies to: the noise for each
    acceleration the method reads, the drift for the sideframes' and axleboxes' it carries as a
    state; a dead channel is left to the dead-channel check), else by the sensor layout
    (``meta["channel_noise_rms"]``, ``meta["channel_drift_rms"]``, > 0). A reading holds its
    noise, its drift and the motion: ``--noise-rms 50`` on Case 2 took ``kalman``'s wheel loads
    29 % of Q0 off in silence, ``--drift-rms 0.5`` made the time-history error 48 % (10 %)."""
    out = []
    for kind, option, key, prefixes in (
            ("noise", "noise_rms", "channel_noise_rms", ("acc_",)),
            ("drift", "drift_rms", "channel_drift_rms", ("acc_sideframe_z_", "acc_axlebox_z_"))):
        if not hasattr(opts, option):
            continue
        given = getattr(opts, option)
        if given is not None:
            stated = {n: float(given) for n in inputs.columns if n.startswith(prefixes)
                      and float(np.std(inputs.columns[n])) > checks.DEAD_STD_MS2}
            source = f"the {option} option (--{option.replace('_', '-')})"
        else:
            stated = meta.get(key) or {}
            source = f"the sensor layout's {option}"
        off = []
        for name, sigma in stated.items():
            if name in inputs.columns and isinstance(sigma, (int, float)) and sigma > 0:
                rms = float(np.std(inputs.columns[name]))
                if sigma > STATED_NOISE_MAX * rms:
                    off.append(f"{name} {sigma:.3g} against {rms:.3g}")
        if not off:
            continue
        listed = ", ".join(off[:4]) + (f" and {len(off) - 4} more channels" if len(off) > 4
                                       else "")
        out.append(f"stated {kind} RMS above what the channel itself measures (m/s², stated "
                   f"against its RMS about the mean): {listed}: a reading holds its {kind} and "
                   f"the motion, so the stated {kind} cannot be right ({source}: units? another "
                   f"sensor's figure?); it weighs these channels as mostly {kind}")
    return out


def _require(signals: Signals, names) -> None:
    """``Signals.require`` (names the first missing or non-finite column) on the columns,
    each of numbers (:func:`scenarios.signals.numeric_column`: not booleans, not dates).

    Read in place (no copy of the table): a column's sum is finite exactly when every value is,
    unless finite values overflow it, where the column-by-column check decides."""
    missing = [n for n in names if n not in signals]
    if missing:
        raise SignalError(f"column {missing[0]!r} is missing")
    for n in names:
        numeric_column(signals.data[n], n, None)   # booleans or dates: not numbers
        if not np.isfinite(np.sum(column_view(signals, n))):
            signals.require([n])


def invert(signals: Signals, method: str = "full2d", wagon: WagonParameters | None = None,
           carbody_sensor_height_m: float | None = None, diverged: str = "raise",
           speed_source: str = "told", align: str = "none", **options) -> InverseResult:
    """Predict the SS, PS and WR forces of a run from its accelerations.

    Parameters
    ----------
    signals : Signals  ``time`` [s, uniform, ≥ 200 Hz, ≥ 1 s], accelerations [m/s², gravity not
        included], ``track_z_w*`` [m] for the methods that use the rail heights, ``speed_kmh``
        (metadata or column) [km/h, in (0, 200]], ``load`` metadata ("loaded" | "empty")
        unless ``wagon`` is given
    method : str  One of :data:`inverse.METHODS` (see ``inverse/README.md``)
    wagon : WagonParameters or None  Nominal wagon; default from ``signals.meta["load"]``
    carbody_sensor_height_m : float or None  Height of the car-body accelerometers above rail
        [m]; default the metadata key of that name, else
        :data:`scenarios.channels.CARBODY_SENSOR_HEIGHT_M`
    diverged : str  "raise": a diverged result (:func:`inverse.checks.check_result`) is an
        :class:`~scenarios.errors.InversionError`; "warn": it is returned with a warning (a
        study of where a method fails, as the reproduction's Table 1)
    speed_source : str  "told": the speed as given; "bogies": the told speed (and column)
        scaled to the one the delay between the two bogies' sideframes gives
        (:func:`inverse.checks.speed_from_bogie_delay`, within 0.5 % on the truth's Case 1 and
        Case 2, loaded and empty: ``tests/test_speed_check.py``): an
        odometer's scale error (worn wheels) taken out; "axles": scaled to the one the delay
        between each bogie's two wheelsets' axleboxes gives
        (:func:`inverse.checks.speed_from_axle_delay`: within 0.1 %, and unmoved by a
        logger per bogie); ``info["speed"]`` has both
    align : str  "none": each reading at its stamped time; "measured": each group of channels
        the sync check finds late beyond its limit (loggers not synchronised: the car body's,
        the axleboxes', a logger per bogie) read at its stamped time plus the delay it measures
        (:func:`inverse.checks.measure_alignment`); ``info["alignment_s"]`` has the delays
    **options : the method's options (``inverse.options_of(method)``); one the method does not
        take is an error naming it

    Returns
    -------
    InverseResult
    """
    if diverged not in ("raise", "warn"):
        raise ScenarioError(f"diverged = {diverged!r}: must be 'raise' or 'warn'")
    spec, opts, inputs, wagon, warnings = prepare(signals, method, wagon,
                                                  carbody_sensor_height_m, speed_source,
                                                  align, **options)
    t0 = _time.perf_counter()
    est = spec.estimate(inputs, wagon, opts)
    warnings = warnings + est.warnings
    try:
        warnings += checks.check_result(est.forces, inputs.time, wagon, spec.name)
    except InversionError as exc:
        if diverged == "raise":
            raise
        warnings.append(str(exc).replace("; nothing written", ""))
        warnings += checks.unloading_warnings(est.forces, inputs.time)
    info: dict[str, Any] = {"method": spec.name, "options": opts.to_dict(), "load": wagon.load,
                            "speed_kmh": inputs.speed_ms * 3.6, "input_step_s": inputs.dt,
                            "lateral": inputs.lateral}
    if inputs.speed_info is not None:
        info["speed"] = dict(inputs.speed_info)
    if align == "measured" or registry.ALIGNMENT_KEY in signals.meta:
        info["alignment_s"] = dict(inputs.alignment or {})
    info.update(est.info)
    if inputs.alignment:          # the detrend was done before the channels were read late
        asked = spec.make_options(**options)
        info["options"] = asked.to_dict()
        if "carbody_detrend" in info:
            info["carbody_detrend"] = bool(getattr(asked, "detrend", False))
    info["warnings"] = warnings
    info["wall_s"] = _time.perf_counter() - t0
    for w in warnings:
        log.warning(w)
    data = _force_table(inputs.time, est.forces)
    meta = dict(signals.meta)
    if "sample_rate_hz" in meta:      # the forces' file states the rate of its time column
        meta["sample_rate_hz"] = 1.0 / inputs.dt
    meta.update({"inverse_method": spec.name, "load": wagon.load,
                 "speed_kmh": inputs.speed_ms * 3.6,
                 "inverse_info": {k: v for k, v in info.items() if k != "warnings"}})
    return InverseResult(Signals(data, meta), info)


def _force_table(time: np.ndarray, forces: dict[str, np.ndarray]) -> pd.DataFrame:
    """``time`` [s] and the forces [N] (then their bands ``std_force_*``) as a table, in the
    channel order of :data:`scenarios.channels.FORCES`.

    The columns are written once into the rows of one (k, n) array, which the table holds
    as its single float block without a further copy (a table built from an (n, k) array
    transposes it again)."""
    names = [n for n in ch.FORCES if n in forces]
    names += [b for b in (ch.STD_PREFIX + n for n in ch.FORCES) if b in forces]  # bands
    rows = np.empty((len(names) + 1, time.shape[0]))
    rows[0] = time
    for i, name in enumerate(names):
        rows[i + 1] = forces[name]
    return pd.DataFrame(rows.T, columns=["time"] + names, copy=False)


def options_of(method: str) -> type:
    """The option dataclass of ``method`` (its fields: type, default, unit, description)."""
    return registry.get(method).options
