"""Chunked inversion of a long recording: memory bounded by the chunk, whatever the length.

A recording is read block by block (Parquet record batches, CSV row blocks) and inverted in
windows: a chunk of ``chunk_s`` seconds with ``lead_s`` of history before it and ``lag_s`` of
look-ahead after it; only the chunk's rows are kept and written out as they come (to a temporary
file renamed at the end). The overlaps are derived from what carries memory in the inverse
(:func:`overlaps`):

- the drift high-pass (zero phase: a second-order Butterworth forwards and backwards): its
  impulse response decays as exp(−ζ ω_c |t|), ζ = 1/√2, on both sides of a sample, and at a
  record's ends it reflects about the line fitted to the last 3 / f_c, which a window at the
  file's end must hold whole: the larger of the two;
- an optional zero-phase low-pass, likewise;
- the 28-DoF bogie model, stepped from static equilibrium at the window's start: its slowest
  mode (the wheelsets' lateral motion against the creep forces, a decay rate about proportional
  to the speed: 0.76 s⁻¹ at 10 km/h, 4.6 s⁻¹ at 60 km/h for the nominal wagon) from the model's
  own equations linearised about the static state (:func:`bogie_decay_rate`);
- the friction wedges of the warp model: a wedge's stick/slip state forgets its past once the
  wedge slides; a twist the wedges lock stays locked until then, so a window that starts inside
  such a lock sees it released. The lead covers the filters and the bogie; the wedges slide within
  it on any track with irregularities (the chunking test checks the result on Case 2, a twist
  placed on a chunk seam).

``kalman`` states its own memory (:func:`fitted_overlaps`): the decay rates of each steady-state
filter's closed loop (I − K C) A and RTS smoother gain G (spectral radius), of its zero-phase
filters and its drift high-pass, each weighted by the size of what a window start forgets (a
mode of noise alone forgets nothing that matters; the mean rail height never reaches a force,
which takes left − right differences only); stages in series add. What it fits to the whole
record (noise RMS, the jerk intensities, the sideframes' and wheelsets' RMS, the heights'
measurement variances: :class:`inverse.kalman.Levels`) is fitted once, in a first pass over the
record's calibration rows read by row index (the whole record up to 65.5 s at 1 kHz, else the
8 blocks of its likelihood search; online the first 2 s), and given to every window; the bands'
noise draws are drawn by row of the record. Its online mode (the causal filter) looks ahead
only by its zero-phase rail-band filter and the bands' window (≈ 0.25 s at 60 km/h).

Whole-record operations are replaced by their streaming equivalents, with the same result:
the straight line fitted to the whole record (``detrend``, car-body accelerations) is computed in
a first pass over the file (sums of k, k², a, k a per channel) and taken off before the windows
are inverted (the inverse is then told ``detrend=False``); a constant ``speed_kmh`` column is
taken as one speed; a varying one stays a column (the speed per sample), and each window is told
the whole record's mean and slowest speed and the distance run to its first row
(:data:`inverse.registry.RECORD_SPEED_KEY`), so that it uses them where the whole-file
inversion does. The time base is judged whole in the first pass, as a whole table's
(:class:`scenarios.signals.TimeBaseCheck`: stamps within 1 % of a step of the uniform grid
through the first and last), and every window is read at the whole record's step
(:data:`inverse.registry.RECORD_STEP_KEY`); the forces carry the input's own stamps, as the
whole-file inversion's do.

The latency of this overlap-and-discard form, for an online installation, is ``chunk_s +
lag_s``: a sample's forces are final once the look-ahead after its chunk has arrived (the
output's ``inverse_info.latency_s``). A causal
estimator that keeps its own state (a filter form of a joint input-state estimator) plugs in as
another :class:`BlockInverse`: ``feed`` a block of rows, get back the rows whose forces are
final, ``finish`` at the end; its latency is its own.
"""
from __future__ import annotations

import dataclasses
import json
import logging
import math
import os
import re
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator, Protocol

import numpy as np
import pandas as pd

from scenarios import channels as ch
from scenarios.errors import SignalError, not_a_file
from scenarios.atomic import atomic_write_bytes
from scenarios.jsonable import jsonable
from scenarios.signals import (META_KEY, Signals, TimeBaseCheck, column_names,
                               numeric_column, read_meta as _read_meta, sample_rate_warnings)
from scenarios.wagon import WagonParameters
from inverse.registry import (ALIGNMENT_KEY, FIT_PASS_KEY, RECORD_SPEED_KEY, RECORD_STEP_KEY,
                              SPEED_FACTOR_KEY, SPEED_FACTOR_SOURCE_KEY, Decimator)

log = logging.getLogger(__name__)

_FIGURES = re.compile(r"[-+~]?\d+\.\d+(?:e[-+]?\d+)?"
                      r"|[-+~]?\d+(?=\s?(?:%|s\b|km/h|m/s|kN|Hz\b| times| separate))")
"""The figures in a warning's text (a decimal, or a whole number with its unit: not a bogie's,
wheel's or channel's number), masked to tell two warnings of one kind apart."""

CHUNK_S = 120.0
"""Default chunk [s]: 120 000 rows at 1 kHz, a few hundred MB of working memory in the
inverse; the overlaps add a few per cent of computing."""

def streaming_of(method: str):
    """The method's :class:`inverse.registry.Streaming` declaration (None: inverted whole)."""
    import inverse

    return inverse.get(method).streaming


def default_chunk_s(method: str) -> float:
    """The default chunk [s] of ``method``: its own (a method whose working memory per row is
    large states one, :class:`inverse.registry.Streaming`), else :data:`CHUNK_S`."""
    spec = streaming_of(method)
    return spec.chunk_s if spec is not None and spec.chunk_s is not None else CHUNK_S


def method_chunks_s() -> dict[str, float]:
    """The methods with a default chunk of their own, and it [s]."""
    import inverse

    specs = {m: streaming_of(m) for m in inverse.METHODS}
    return {m: s.chunk_s for m, s in specs.items() if s is not None and s.chunk_s is not None}


SETTLING = 1e-4
"""Fraction to which every memory of the inverse (filter, bogie transient) has decayed at the
edge of the kept chunk: exp(−σ t) = 1e-4 at t = ln(1e4) / σ."""

RAMP_S = 1.0
"""Length of the quasi-static ramp [s] that takes the bogie model from level rails to a window's
first rail heights (slow against its vertical modes, 30-100 Hz and more)."""

READ_ROWS = 65536
"""Rows per block read from the file."""

_INPUT_PREFIXES = ("acc_", "track_")


def chunked(method: str) -> bool:
    """Whether ``method`` is inverted chunk by chunk: it declares how
    (:class:`inverse.registry.Streaming`: its memory is what :func:`overlaps` derives, or it
    states its own, :func:`fitted_overlaps`). Any other is inverted in one window, the whole
    file."""
    return streaming_of(method) is not None


def bogie_decay_rate(wagon: WagonParameters, speed_ms: float) -> float:
    """Slowest decay rate σ [1/s] of the inverse's 28-DoF bogie model about its static state.

    The equations of motion (:func:`inverse.bogie.accelerations`) are linearised by central
    differences at the static state (static nest loads, level rails) and σ is the smallest −Re λ
    of the state matrix over the modes that decay; modes with λ = 0 (a free lateral drift of the
    bogie with its wheelsets: no force) carry no memory into the forces."""
    from inverse import bogie

    p = bogie.parameters(wagon, speed_ms)
    n = bogie.NDOF
    u = np.zeros(bogie.N_IN)
    u[:4] = wagon.static_nest_load
    acc, rec = np.zeros(n), np.zeros(bogie.N_REC)

    def f(q, qd):
        bogie.accelerations(q, qd, u, p, acc, rec)
        return acc.copy()

    a = np.zeros((2 * n, 2 * n))
    a[:n, n:] = np.eye(n)
    zero = np.zeros(n)
    for j in range(n):
        e = np.zeros(n)
        e[j] = 1e-7
        a[n:, j] = (f(e, zero) - f(-e, zero)) / 2e-7
        a[n:, n + j] = (f(zero, e) - f(zero, -e)) / 2e-7
    rates = -np.linalg.eigvals(a).real
    decaying = rates[rates > 1e-6 * max(rates.max(), 1.0)]
    return float(decaying.min())


@dataclass(frozen=True)
class Overlaps:
    """History before (``lead_s``) and look-ahead after (``lag_s``) each chunk [s], and what
    set them; ``align_rows``: a window starts on a multiple of it (a model run at a reduced
    rate samples the rows the whole record's run samples)."""

    lead_s: float
    lag_s: float
    ramp_s: float = 0.0
    sources: dict[str, float] = field(default_factory=dict)
    align_rows: int = 1


def fitted_overlaps(info: dict, options: dict) -> Overlaps:
    """The overlaps of an estimator that states its own memory (``kalman``: ``info`` of its
    inversion of the record's calibration rows, with the record's levels): each model's decay
    rates of its past (causal) and, offline, its future (the RTS smoother's), 1/s, taken to
    :data:`SETTLING`; models in series (step 1's smoothers, the rails' delay line and its
    anti-alias filter, the rail band, the heights' smoothers) add their memories, the slowest
    of each stage; the drift high-pass of heights integrated twice as for the other methods
    (:func:`overlaps`); the bands' moving window, half on each side. The friction wedges of
    the warp: as for ``rigidbody``, they slide within the lead on a track with irregularities
    (the chunking test checks Case 2, a twist on a seam)."""
    from inverse.integration import HIGHPASS_PAD_PERIODS

    ln = math.log(1.0 / SETTLING)
    stages: dict[str, list[float]] = {}
    for name, (causal, anticausal, amplitude) in info["memory_rates_per_s"].items():
        # what is forgotten is as large as the state (relative to its group's largest)
        forget = max(math.log(amplitude / SETTLING), 0.0) if amplitude > 0 else 0.0
        stage = stages.setdefault(name.split("/")[0], [0.0, 0.0])
        stage[0] = max(stage[0], forget / causal)
        stage[1] = max(stage[1], 0.0 if anticausal is None else forget / anticausal)
    both = {"interpolation": 0.01, "band_window": 0.5 * float(info.get("band_window_s", 0.0))}
    zeta = 1.0 / math.sqrt(2.0)
    causal = {}
    for key, fc in info.get("drift_cutoff_hz", {}).items():
        # online: causal, integrated from the window's start
        (causal if options.get("online") else both)[f"drift_highpass/{key}"] = max(
            ln / (zeta * 2 * math.pi * fc), HIGHPASS_PAD_PERIODS / fc)
    if options.get("lowpass_hz") is not None:
        both["lowpass"] = ln / (zeta * 2 * math.pi * float(options["lowpass_hz"]))
    lead = sum(v[0] for v in stages.values()) + max([*both.values(), *causal.values()])
    lag = sum(v[1] for v in stages.values()) + max(both.values())
    sources = {**both, **causal, **{f"{k} (past)": v[0] for k, v in stages.items()},
               **{f"{k} (future)": v[1] for k, v in stages.items() if v[1] > 0}}
    return Overlaps(lead, lag, 0.0, sources,
                    math.lcm(*[int(d) for d in info.get("rail_decimations", [])] or [1]))


def overlaps(method: str, wagon: WagonParameters, speed_ms: float, options: dict,
             slowest_ms: float | None = None) -> Overlaps:
    """The overlaps the inverse ``method`` needs so that a chunk's forces equal the whole-file
    ones (every memory decayed to :data:`SETTLING`), see the module's docstring. What the
    method has is read from its option set (a drift high-pass, a low-pass) and its inputs
    (rail heights: a model stepped in time from level rails). ``speed_ms``: the record's mean
    speed (the bogie model's creepages); ``slowest_ms``: its slowest (the drift high-pass's
    corner), default ``speed_ms``."""
    import inverse
    from inverse.integration import HIGHPASS_PAD_PERIODS, drift_cutoff_hz

    opt = _options(method, options)
    ln = math.log(1.0 / SETTLING)
    zeta = 1.0 / math.sqrt(2.0)
    both: dict[str, float] = {"interpolation": 0.01}   # cubic interpolation, np.gradient
    causal: dict[str, float] = {}
    if opt.get("drift") == "highpass":
        fc = drift_cutoff_hz(speed_ms if slowest_ms is None else slowest_ms,
                             wagon.bounce_frequency, opt["longest_wavelength_m"])
        # settling of the filter, and the stretch at a record's end whose line it reflects
        # about (a window at the file's end must hold all of it)
        both["drift_highpass"] = max(ln / (zeta * 2 * math.pi * fc), HIGHPASS_PAD_PERIODS / fc)
    if opt.get("lowpass_hz") is not None:
        both["lowpass"] = ln / (zeta * 2 * math.pi * float(opt["lowpass_hz"]))
    stepped = any(c in ch.TRACK_Z for c in inverse.get(method).required)
    if stepped:
        causal["bogie_model"] = ln / bogie_decay_rate(wagon, speed_ms)
    if any(c in ch.ACC_AXLEBOX_Z for c in inverse.get(method).required):
        # the sideframes' pitch on their pads (inverse.equilibrium.sideframe_pitch) and the
        # wheelsets' lateral motion on their rails (wheelset_lateral), slowest at the highest
        # speed
        from inverse.equilibrium import lateral_decay_rate, pitch_decay_rate

        causal["sideframe_pitch"] = ln / pitch_decay_rate(wagon)
        causal["wheelset_lateral"] = ln / lateral_decay_rate(wagon, speed_ms)
    sources = {**both, **causal}
    return Overlaps(max(sources.values()), max(both.values()), RAMP_S if stepped else 0.0,
                    sources)


def _options(method: str, options: dict) -> dict:
    """The method's options with their defaults (unknown names are left for the inverse to
    refuse)."""
    import dataclasses

    import inverse

    defaults = {f.name: f.default for f in dataclasses.fields(inverse.options_of(method))}
    return {**defaults, **options}


class BlockInverse(Protocol):
    """What :func:`invert_file` drives: rows in, final forces out, in order."""

    latency_s: float

    def feed(self, block: pd.DataFrame) -> list[pd.DataFrame]: ...

    def finish(self) -> list[pd.DataFrame]: ...


class OverlapInverse:
    """Overlap-and-discard around :func:`inverse.invert`: windows of lead + chunk + lag rows,
    the chunk kept.

    Parameters
    ----------
    method : str  Inverse method
    wagon : WagonParameters  Nominal wagon
    options : dict  Inverse options (``detrend`` is handled here, see ``trend``)
    meta : dict  Metadata of the recording (speed_kmh, load)
    dt : float  Sample step [s]
    chunk_s : float  Kept rows per window [s]
    overlap : Overlaps
    trend : dict or None  Column -> (intercept, slope per row) of the whole-record line, taken
        off those columns before the inverse sees them
    """

    def __init__(self, method: str, wagon: WagonParameters, options: dict, meta: dict,
                 dt: float, chunk_s: float, overlap: Overlaps,
                 trend: dict[str, tuple[float, float]] | None = None):
        self.method, self.wagon, self.meta = method, wagon, dict(meta)
        self.options = dict(options)
        if trend is not None:
            self.options["detrend"] = False
        self.trend = trend or {}
        self.chunk = max(1, int(round(chunk_s / dt))) if math.isfinite(chunk_s) else sys.maxsize
        self.lead = int(math.ceil(overlap.lead_s / dt))
        self.lag = int(math.ceil(overlap.lag_s / dt))
        self.ramp = int(math.ceil(overlap.ramp_s / dt))
        self.align = max(1, int(overlap.align_rows))
        self.dt = dt
        self.latency_s = (self.chunk + self.lag) * dt
        self.buffer: pd.DataFrame | None = None
        self.buffer_start = 0            # file row of buffer's first row
        # a varying speed column: the distance run from the record's first row to each row of
        # the buffer (the speed integrated as the inverse integrates a whole record's)
        self.distance: np.ndarray | None = None
        self.varying_speed = RECORD_SPEED_KEY in self.meta
        self.next_row = 0                # file row of the first row not yet given out
        self.windows = 0
        self.warnings: list[str] = []
        self._kinds: dict[str, int] = {}
        self._repeats: dict[str, int] = {}
        self.info: dict[str, Any] | None = None
        self.result_meta: dict[str, Any] | None = None

    def add_warnings(self, warnings: list[str]) -> None:
        """Keep each kind of warning once: one that differs from a kept one only in its
        figures (a check judged again on the next window: its percentages, times, factors)
        is counted against it (:meth:`final_warnings`), so a day-long record does not print
        a warning per window."""
        for w in warnings:
            key = _FIGURES.sub("#", w)
            if key in self._kinds:
                self._repeats[key] += 1
            else:
                self._kinds[key] = len(self.warnings)
                self._repeats[key] = 0
                self.warnings.append(w)

    def final_warnings(self) -> list[str]:
        """The warnings kept, each that recurred with other figures in more windows saying
        so."""
        out = list(self.warnings)
        for key, i in self._kinds.items():
            if self._repeats[key]:
                out[i] += (f" (first window with it; the same with other figures in "
                           f"{self._repeats[key]} more)")
        return out

    def feed(self, block: pd.DataFrame) -> list[pd.DataFrame]:
        if self.varying_speed and len(block):
            from inverse.inputs import trapezoid_distance

            v = block["speed_kmh"].to_numpy(float) / 3.6
            if self.distance is None:       # the record's first row: distance 0
                self.distance = trapezoid_distance(v, self.dt)
            else:                           # on from the buffer's last row
                v_prev = float(self.buffer["speed_kmh"].iloc[-1]) / 3.6
                more = trapezoid_distance(np.concatenate([[v_prev], v]), self.dt,
                                          float(self.distance[-1]))[1:]
                self.distance = np.concatenate([self.distance, more])
        self.buffer = block if self.buffer is None else pd.concat([self.buffer, block],
                                                                  ignore_index=True)
        out = []
        while self.buffer_start + len(self.buffer) - self.next_row >= self.chunk + self.lag + 1:
            out.append(self._window(self.next_row + self.chunk))
        return out

    def finish(self) -> list[pd.DataFrame]:
        if self.buffer is None or self.buffer_start + len(self.buffer) <= self.next_row:
            return []
        return [self._window(self.buffer_start + len(self.buffer))]

    def _start(self) -> int:
        """First file row of the next window: ``lead`` rows before the chunk, on a multiple
        of the alignment."""
        return max(0, (self.next_row - self.lead) // self.align * self.align)

    def _window(self, stop: int) -> pd.DataFrame:
        lo = max(self.buffer_start, self._start())
        hi = min(self.buffer_start + len(self.buffer), stop + self.lag)
        rows = self.buffer.iloc[lo - self.buffer_start:hi - self.buffer_start]
        data = rows.reset_index(drop=True).copy()
        k = np.arange(lo, hi, dtype=float)
        for name, (a0, slope) in self.trend.items():
            data[name] = data[name].to_numpy(float) - (a0 + slope * k)
        ramp = self.ramp if lo > 0 else 0
        if ramp:
            data = pd.concat([_static_ramp(data.iloc[0], ramp, self.dt), data],
                             ignore_index=True)
        from inverse.registry import FIRST_ROW_KEY

        meta = {**self.meta, FIRST_ROW_KEY: lo - ramp}
        if self.varying_speed:      # the ramp runs at the window's first speed
            v_lo = float(data["speed_kmh"].iloc[ramp]) / 3.6
            meta[RECORD_SPEED_KEY] = {**self.meta[RECORD_SPEED_KEY], "distance_m": float(
                self.distance[lo - self.buffer_start]) - ramp * self.dt * v_lo}
        res = _invert(Signals(data, meta), self.method, self.wagon, self.options)
        if self.info is None:
            self.info, self.result_meta = res.info, res.forces.meta
        self.add_warnings(res.warnings)
        first = ramp + self.next_row - lo
        kept = res.forces.data.iloc[first:first + stop - self.next_row].reset_index(drop=True)
        self.windows += 1
        self.next_row = stop
        drop = max(0, self._start() - self.buffer_start)
        if drop:
            self.buffer = self.buffer.iloc[drop:].reset_index(drop=True)
            if self.distance is not None:
                self.distance = self.distance[drop:]
            self.buffer_start += drop
        return kept


def _static_ramp(first: pd.Series, rows: int, dt: float) -> pd.DataFrame:
    """Rows before a window that bring the inverse from its starting state (the wagon at rest
    in static equilibrium on level rails) to the window's first rail heights: accelerations
    zero, rail heights rising smoothly (half cosine) from zero to the first row's, the speed
    (a ``speed_kmh`` column) the first row's."""
    i = np.arange(rows, dtype=float)
    s = 0.5 * (1.0 - np.cos(np.pi * (i + 1) / (rows + 1)))
    cols = {"time": first["time"] - (rows - i) * dt}
    for name in first.index:
        if name != "time":
            cols[name] = (s * first[name] if name.startswith("track_") else
                          np.full(rows, float(first[name])) if name == "speed_kmh" else
                          np.zeros(rows))
    return pd.DataFrame(cols)[list(first.index)]


def _invert(signals: Signals, method: str, wagon: WagonParameters, options: dict):
    import inverse

    return inverse.invert(signals, method=method, wagon=wagon, **options)


# --- reading -----------------------------------------------------------------------------------

def read_meta(path: Path) -> dict[str, Any]:
    """Metadata of a run file without reading its rows (checked as by :meth:`Signals.read`)."""
    return _read_meta(path)


def input_columns(path: Path) -> list[str]:
    """The columns of a run file the inverse may use (time, accelerations, rail heights,
    speed)."""
    names = column_names(path)
    for c in names:
        hint = ch.spelling_hint(c)
        if hint:   # read whole, Signals refuses the name; the columns kept here would drop it
            raise SignalError(f"{path}: unknown column name {c!r}{hint}")
    if "time" not in names:
        raise SignalError(f"{path}: column 'time' is missing")
    return ["time"] + [c for c in names if c.startswith(_INPUT_PREFIXES) or c == "speed_kmh"]


def iter_blocks(path: Path, columns: list[str], rows: int = READ_ROWS) -> Iterator[pd.DataFrame]:
    """Blocks of rows of a run file (Parquet record batches or CSV blocks), numeric."""
    try:
        if path.suffix.lower() == ".parquet":
            import pyarrow.parquet as pq

            # no pre-buffering: with it, the reader keeps every column chunk it has read
            # (memory grows with the file, pyarrow 26)
            with pq.ParquetFile(path, pre_buffer=False, buffer_size=1 << 20) as pf:
                start = 0
                for batch in pf.iter_batches(batch_size=rows, columns=columns):
                    # a text column (a string the writer kept) is named as in a CSV
                    block = _numeric(batch.to_pandas(), path, start)
                    start += len(block)
                    yield block
        else:
            with pd.read_csv(path, usecols=columns, chunksize=rows, skipinitialspace=True) as reader:
                start = 0
                for block in reader:
                    yield _numeric(block[columns], path, start)
                    start += len(block)
    except SignalError:
        raise
    except (OSError, ValueError) as exc:
        raise SignalError(f"{path}: cannot read: {exc}") from None


def _numeric(block: pd.DataFrame, path: Path, start: int) -> pd.DataFrame:
    """A block as numbers; text in a column, or a date-time or duration column, is an error
    naming the column (and the row and value), as :meth:`Signals.read` gives it
    (:func:`scenarios.signals.numeric_column`)."""
    for c in block.columns:
        num = numeric_column(block[c], c, path, start)
        if num is not block[c]:
            block = block.assign(**{c: num})
    return block


@dataclass
class FirstPass:
    """What the whole record gives before the windows: rows, mean speed, detrend lines."""

    rows: int
    dt: float
    speed_kmh: float | None
    trend: dict[str, tuple[float, float]]
    warnings: list[str] = field(default_factory=list)
    slowest_kmh: float | None = None
    speed_varies: bool = False


class _Plateaus:
    """Runs (>= 2 samples) at a column's extreme values, counted block by block as the first
    pass reads it raw (the windows see the detrended column, on which a clipped value is no
    longer flat); a run across two blocks counts once per block."""

    def __init__(self):
        self.top = self.bottom = None
        self.n_top = self.n_bottom = 0

    def add(self, x: np.ndarray) -> None:
        from inverse.checks import runs_at

        hi, lo = float(x.max()), float(x.min())
        if self.top is None or hi > self.top:
            self.top, self.n_top = hi, 0
        if hi == self.top:
            self.n_top += runs_at(x, hi)
        if self.bottom is None or lo < self.bottom:
            self.bottom, self.n_bottom = lo, 0
        if lo == self.bottom:
            self.n_bottom += runs_at(x, lo)

    def count(self) -> int:
        return max(self.n_top, self.n_bottom)


def first_pass(path: Path, trend_columns: list[str]) -> FirstPass:
    """One pass over ``time``, ``speed_kmh`` and ``trend_columns``: the straight line fitted to
    each of those by least squares over the row number (as ``scipy.signal.detrend``), from
    running sums."""
    cols = input_columns(path)
    if path.suffix.lower() == ".csv":      # every column read once, so text is found first
        names = cols
    else:
        names = list(dict.fromkeys(["time", *trend_columns]))
        if "speed_kmh" in cols:
            names.append("speed_kmh")
    n, sk, skk = 0, 0.0, 0.0
    sa = {c: 0.0 for c in trend_columns}
    ska = {c: 0.0 for c in trend_columns}
    speed_sum, speed_n = 0.0, 0
    speed_lo, speed_hi = math.inf, -math.inf
    from inverse.inputs import SpeedChangeCheck

    speed_change = SpeedChangeCheck()
    plateaus: dict[str, _Plateaus] = {}
    # the whole record's time base, judged here as Signals.check_time_base judges a whole
    # table (the windows are told its step and do not judge their own stamps again)
    time_base = TimeBaseCheck(path)
    for block in iter_blocks(path, names):
        t = block["time"].to_numpy(float)
        if t.size == 0:
            continue
        time_base.add(t)
        k = np.arange(n, n + t.size, dtype=float)
        for c in trend_columns:
            a = block[c].to_numpy(float)
            bad = np.flatnonzero(~np.isfinite(a))
            if bad.size:
                # named here: the detrend line through it would make every row non-finite
                i = int(bad[0])
                raise SignalError(f"{path}: column {c!r} has a non-finite value at row {n + i} "
                                  f"(time {float(t[i]):.6g} s)")
            plateaus.setdefault(c, _Plateaus()).add(a)
            sa[c] += float(a.sum())
            ska[c] += float(k @ a)
        sk += float(k.sum())
        skk += float(k @ k)
        if "speed_kmh" in block:
            v = block["speed_kmh"].to_numpy(float)
            from inverse.checks import MAX_SPEED_KMH

            bad = np.flatnonzero(~(np.isfinite(v) & (v > 0) & (v <= MAX_SPEED_KMH)))
            if bad.size:
                # as the inverse checks a whole table's column (channels.md: each sample
                # finite and > 0); averaging past it gave a plausible mean of a broken column
                i = int(bad[0])
                raise SignalError(f"{path}: column 'speed_kmh' = {float(v[i])!r} at row "
                                  f"{n + i} (t = {float(t[i]):.4g} s): must be a finite speed "
                                  f"> 0 and <= {MAX_SPEED_KMH:g} [km/h]")
            try:
                speed_change.add(v / 3.6, t)
            except SignalError as exc:
                raise SignalError(f"{path}: {exc}") from None
            speed_sum += float(v.sum())
            speed_n += int(v.size)
            speed_lo, speed_hi = min(speed_lo, float(v.min())), max(speed_hi, float(v.max()))
        n += t.size
    dt = time_base.finish()
    if speed_lo < speed_hi:      # a varying column (a constant one is a speed given once)
        try:
            speed_change.finish()
        except SignalError as exc:
            raise SignalError(f"{path}: {exc}") from None
    trend = {}
    det = n * skk - sk * sk
    for c in trend_columns:
        slope = (n * ska[c] - sk * sa[c]) / det
        trend[c] = ((sa[c] - slope * sk) / n, slope)
    speed = speed_sum / speed_n if speed_n else None
    from inverse.checks import CLIP_MIN_PLATEAUS, DEAD_STD_MS2

    warnings = [f"column {c!r} looks clipped: its extreme value is held flat in {p.count()} "
                "separate runs; forces near those peaks are too small"
                for c, p in plateaus.items() if p.count() >= CLIP_MIN_PLATEAUS
                and p.top - p.bottom > DEAD_STD_MS2]
    return FirstPass(n, float(dt), speed, trend, warnings,
                     speed_lo if speed_n else None, bool(speed_n and speed_hi > speed_lo))


def fit_pass(path: Path, cols: list[str], meta: dict, first: FirstPass, method: str,
             wagon: WagonParameters, options: dict,
             detrend: bool) -> tuple[dict, dict[str, tuple[float, float]]]:
    """What ``method`` fits to the whole record, as its whole-file inversion fits it (its
    :class:`inverse.registry.RecordFit`; ``kalman``: :class:`inverse.kalman.Levels`): the rows
    it names read by row index, less the whole record's detrend line (or, where the method
    takes the bias from the record's first rows, their mean), and inverted with the fit's
    options. Returns that inversion's info (``fit``: what is given to every window; the
    models' decay rates for :func:`fitted_overlaps`) and the detrend lines."""
    fit = streaming_of(method).fit
    opts = _options(method, options)
    rows, stitched = fit.rows(first.rows, first.dt, opts)
    bias_rows = fit.bias_rows(first.rows, first.dt, opts)
    low_cols, m = fit.low_rate(first.dt, opts) if fit.low_rate is not None else ((), 1)
    low_cols = [c for c in low_cols if c in cols]
    low_rate = Decimator(m, len(low_cols))
    parts, start = [], 0
    for block in iter_blocks(path, cols):
        stop = start + len(block)
        if rows is None:
            parts.append(block)
        else:
            lo, hi = np.searchsorted(rows, [start, stop])
            parts.append(block.iloc[rows[lo:hi] - start])
        if low_cols:
            k_block = np.arange(start, stop, dtype=float)
            x = np.column_stack([block[c].to_numpy(float) for c in low_cols])
            if detrend and bias_rows is None:
                x = x - np.column_stack([first.trend[c][0] + first.trend[c][1] * k_block
                                         if c in first.trend else np.zeros(len(block))
                                         for c in low_cols])
            low_rate.add(x)
        start = stop
    data = pd.concat(parts, ignore_index=True)
    k = np.arange(first.rows, dtype=float) if rows is None else rows.astype(float)
    trend = ({c: (float(data[c].iloc[:bias_rows].mean()), 0.0) for c in first.trend}
             if bias_rows is not None else first.trend)
    for name, (a0, slope) in (trend if detrend else {}).items():
        data[name] = data[name].to_numpy(float) - (a0 + slope * k)
    data["time"] = data["time"].iloc[0] + np.arange(len(data)) * first.dt
    fit_meta = {**meta, fit.stitched_key: bool(stitched), FIT_PASS_KEY: True}
    if low_cols:
        table = low_rate.result()
        fit_meta[fit.low_rate_key] = {"dt": first.dt * m,
                                      **{c: table[:, j] for j, c in enumerate(low_cols)}}
    fit_options = {**options, **fit.fit_options}
    if detrend:
        fit_options["detrend"] = False
    return _invert(Signals(data, fit_meta), method, wagon, fit_options).info, trend


# --- writing -----------------------------------------------------------------------------------

class _StreamWriter:
    """Rows appended to a temporary file beside ``path``, renamed onto it by ``close``."""

    def __init__(self, path: Path, meta: dict[str, Any]):
        self.path = Signals.check_path(path)
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OSError(exc.errno, exc.strerror or str(exc), str(self.path)) from None
        self.meta_json = json.dumps(jsonable(meta, max_array=16), sort_keys=True)
        try:
            fd, tmp = tempfile.mkstemp(dir=self.path.parent, prefix=f".{self.path.name}.",
                                       suffix=".tmp")
        except OSError as exc:
            raise OSError(exc.errno, exc.strerror or str(exc), str(self.path)) from None
        os.close(fd)
        self.tmp = Path(tmp)
        self.parquet = self.path.suffix.lower() == ".parquet"
        self.writer = None
        self.rows = 0

    def write(self, df: pd.DataFrame) -> None:
        try:
            self._write(df)
        except OSError as exc:       # name the file asked for, not the temporary one
            raise OSError(exc.errno, exc.strerror or str(exc), str(self.path)) from None

    def _write(self, df: pd.DataFrame) -> None:
        if self.parquet:
            import pyarrow as pa
            import pyarrow.parquet as pq

            table = pa.Table.from_pandas(df, preserve_index=False)
            if self.writer is None:
                schema = table.schema.with_metadata({META_KEY: self.meta_json.encode()})
                self.writer = pq.ParquetWriter(self.tmp, schema)
            self.writer.write_table(table.replace_schema_metadata(self.writer.schema.metadata))
        else:
            df.to_csv(self.tmp, mode="a", header=self.rows == 0, index=False)
        self.rows += len(df)

    def close(self) -> Path:
        try:
            return self._close()
        except OSError as exc:
            raise OSError(exc.errno, exc.strerror or str(exc), str(self.path)) from None

    def _close(self) -> Path:
        if self.writer is not None:
            self.writer.close()
        with open(self.tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.chmod(self.tmp, 0o644)
        if not self.parquet:
            atomic_write_bytes(self.path.with_suffix(".json"), self.meta_json.encode())
        os.replace(self.tmp, self.path)
        return self.path

    def abort(self) -> None:
        if self.writer is not None:
            try:
                self.writer.close()
            except Exception:  # the temporary file goes anyway
                pass
        self.tmp.unlink(missing_ok=True)


@dataclass
class StreamResult:
    """What :func:`invert_file` did."""

    path: Path
    rows: int
    windows: int
    chunk_s: float
    overlap: Overlaps
    latency_s: float
    wall_s: float
    warnings: list[str]
    info: dict[str, Any]
    summary: dict[str, float]


def invert_file(src: str | Path, dst: str | Path, method: str = "full2d",
                wagon: WagonParameters | None = None, chunk_s: float | None = None,
                read_rows: int = READ_ROWS, **options) -> StreamResult:
    """Invert the run file ``src`` chunk by chunk into ``dst`` (Parquet or CSV by extension).

    The forces equal those of ``inverse.invert`` on the whole file (see the module's docstring
    for how and where not exactly); memory is bounded by ``chunk_s`` + the overlaps, not by the
    file's length.

    Parameters
    ----------
    src, dst : path  Input run file, output file
    method : str  Inverse method
    wagon : WagonParameters or None  Nominal wagon; default from the file's ``load`` metadata
    chunk_s : float or None  Rows kept per window [s]; default :func:`default_chunk_s`
    read_rows : int  Rows per block read from the file
    **options : inverse options

    Returns
    -------
    StreamResult
    """
    t0 = time.perf_counter()
    src, dst = Path(src), Signals.check_path(dst)
    if not src.is_file():
        raise SignalError(f"{src}: {not_a_file(src)}")
    Signals.check_path(src)
    chunk_s = default_chunk_s(method) if chunk_s is None else chunk_s
    if not (isinstance(chunk_s, (int, float)) and chunk_s > 0):
        raise SignalError(f"chunk_s = {chunk_s!r}: must be a number > 0 [s]")
    from inverse.checks import MIN_RECORD_S

    if chunk_s < MIN_RECORD_S:
        # a record's last window may be a chunk alone: each window must be a record the
        # methods invert
        raise SignalError(f"chunk_s = {chunk_s!r}: must be at least {MIN_RECORD_S:g} s, "
                          "the shortest record a method inverts [s]")
    meta = read_meta(src)
    cols = input_columns(src)
    opts = _options(method, options)
    spec = streaming_of(method)
    whole = not chunked(method)
    detrend = not whole and bool(opts.get("detrend", False))
    trend_cols = [c for c in spec.detrended if c in cols] if detrend else []
    first = first_pass(src, trend_cols)     # the file's contents are checked first
    first.warnings += sample_rate_warnings(meta, first.dt)   # as a whole table's, said once
    meta[RECORD_STEP_KEY] = first.dt        # its parts read at the whole record's step
    if wagon is None:
        from scenarios.wagon import LOAD_STATES

        load = meta.get("load")
        if load is None:     # as inverse.invert: an empty wagon inverted as loaded is 4x off
            raise SignalError(f"{src}: load state unknown: the file has no 'load' metadata; "
                              f"give --load ({', '.join(LOAD_STATES)}) or --wagon")
        if load not in LOAD_STATES:
            raise SignalError(f"{src}: metadata load = {load!r}: must be one of {LOAD_STATES}")
        wagon = WagonParameters(load=load)
    if first.speed_kmh is not None:
        meta["speed_kmh"] = first.speed_kmh
        if first.speed_varies:
            # the column stays (the methods read the speed per sample); each window is told
            # the whole record's mean, slowest speed and its distance from the record's start
            meta[RECORD_SPEED_KEY] = {"mean_kmh": first.speed_kmh,
                                      "slowest_kmh": first.slowest_kmh, "distance_m": 0.0}
        else:
            cols = [c for c in cols if c != "speed_kmh"]
    try:
        speed_kmh = Signals(pd.DataFrame({"time": [0.0]}), meta).speed_kmh
    except SignalError as exc:      # a metadata speed that is no number: its file named
        raise SignalError(f"{src}: metadata {exc}") from None
    options = dict(options)
    speed_source = options.pop("speed_source", "told")
    align = options.pop("align", "none")
    delays: dict[str, float] = {}
    if align != "none":
        # one set of delays for the whole record, from its first rows (every window reads
        # the same channels late alike)
        delays = alignment_of(src, cols, meta, wagon, first.dt, method, options, align,
                              speed_source)
        meta[ALIGNMENT_KEY] = delays
    if speed_source != "told":
        # one factor for the whole record, from its first rows (every window scales alike)
        meta[SPEED_FACTOR_KEY] = speed_factor_of(src, cols, meta, wagon, first.dt,
                                                 speed_source)
        meta[SPEED_FACTOR_SOURCE_KEY] = speed_source
    from validation.resources import check_window_memory

    if not whole:      # a chunk far longer than the default: refused before the fit's pass
        check_window_memory(str(src), method, first.rows, first.dt, chunk_s)
    if detrend:
        # what the windows are given taken off (the line, or online the first rows' mean):
        # a method's noise draws by row of the record take off theirs alike
        from inverse.registry import RECORD_DETREND_KEY

        bias = (spec.fit.bias_rows(first.rows, first.dt, opts) if spec.fit is not None
                else None)
        meta[RECORD_DETREND_KEY] = ({"bias_rows": int(bias)} if bias is not None
                                    else {"rows": int(first.rows)})
    if not whole and spec.fit is not None:
        info, trend = fit_pass(src, cols, meta, first, method, wagon, options, detrend)
        first.trend = trend
        meta[spec.fit.meta_key] = info["fit"]
        overlap = fitted_overlaps(info, opts)
    else:
        overlap = overlaps(method, wagon, speed_kmh / 3.6, options,
                           slowest_ms=(first.slowest_kmh or speed_kmh) / 3.6)
    if delays:
        # a channel read at t + d needs d more rows after a window (d < 0: before it), and
        # the interpolator's half-length
        from scenarios.delay import TAPS

        late, early = max(0.0, *delays.values()), max(0.0, *(-d for d in delays.values()))
        reach = (TAPS // 2 + 1) * first.dt
        overlap = dataclasses.replace(
            overlap, lead_s=overlap.lead_s + early + reach, lag_s=overlap.lag_s + late + reach,
            sources={**overlap.sources, "alignment": max(late, early)})
    if not whole:      # the overlaps too (a slow record's drift high-pass settles long)
        check_window_memory(str(src), method, first.rows, first.dt, chunk_s,
                            overlap.lead_s + overlap.lag_s)
    stream = OverlapInverse(method, wagon, options, meta, first.dt,
                            math.inf if whole else chunk_s, overlap,
                            first.trend if detrend else None)
    stream.add_warnings(first.warnings)   # the windows' check sees those columns detrended
    if whole:
        from validation.resources import check_inverse_memory

        check_inverse_memory(str(src), method, first.rows,
                             "no chunk overlap is derived for this method yet")
        stream.warnings.append(f"method {method}: no chunk overlap derived for it; the file is "
                               "inverted whole (memory grows with its length)")
    writer = None
    summary = _Summary(wagon.static_wheel_load)
    try:
        for block in iter_blocks(src, cols, read_rows):
            for out in stream.feed(block):
                writer = _emit(writer, dst, out, stream, summary, detrend)
        for out in stream.finish():
            writer = _emit(writer, dst, out, stream, summary, detrend)
        if writer is None:
            raise SignalError(f"{src}: no rows")
        path = writer.close()
    except BaseException:
        if writer is not None:
            writer.abort()
        raise
    from inverse.checks import LIFT_WARNING

    # the wheels that lift, over the record (the windows' own warnings see their own rows)
    warnings = [w for w in stream.final_warnings() if not w.startswith(LIFT_WARNING)]
    warnings += summary.lift_warnings()
    return StreamResult(path, writer.rows, stream.windows, chunk_s, overlap, stream.latency_s,
                        time.perf_counter() - t0, warnings, stream.info or {},
                        summary.figures())


SPEED_FACTOR_S = 120.0
"""Rows a chunked ``speed_source="bogies"`` (or "axles") inversion reads from the record's start
to find its speed factor [s] (the bogies' delay: ~1 s at 40 km/h, found within 0.5 % on the
truth's 4.5 s Case 1 and Case 2)."""


def _head(src: Path, need: list[str], rows: int) -> pd.DataFrame:
    """The record's first ``rows`` rows of the columns ``need``."""
    parts, got = [], 0
    for block in iter_blocks(src, need):
        parts.append(block)
        got += len(block)
        if got >= rows:
            break
    return pd.concat(parts, ignore_index=True).iloc[:rows]


def alignment_of(src: Path, cols: list[str], meta: dict, wagon: WagonParameters, dt: float,
                 method: str, options: dict, align: str, speed_source: str) -> dict[str, float]:
    """The delays [s] :func:`inverse.invert` with ``align`` finds on the record's first rows (what
    its sync check reads: :data:`inverse.checks.SYNC_CHECK_S`), on the channels the method
    reads, as it finds them on a whole record."""
    from inverse.api import prepare
    from inverse.checks import SYNC_CHECK_S, SYNC_MAX_LAG_S

    rows = max(3, int((SYNC_CHECK_S + SYNC_MAX_LAG_S) / dt) + 1)
    head = {k: v for k, v in meta.items() if k not in (RECORD_SPEED_KEY, ALIGNMENT_KEY)}
    sig = Signals(_head(src, cols, rows), head)
    *_, inputs, _, _ = prepare(sig, method, wagon, speed_source=speed_source, align=align,
                               **options)
    return dict(inputs.alignment or {})


def speed_factor_of(src: Path, cols: list[str], meta: dict, wagon: WagonParameters,
                    dt: float, source: str = "bogies") -> float:
    """The speed factor (:func:`inverse.checks.speed_from_bogie_delay`) of the record's first
    :data:`SPEED_FACTOR_S`, as :func:`inverse.invert` with ``speed_source="bogies"`` finds it on
    a whole record."""
    from inverse.api import _speed_factor

    group = "acc_axlebox_z_" if source == "axles" else "acc_sideframe_z_"
    need = ["time"] + [c for c in cols if c.startswith(group) or c == "speed_kmh"]
    data = _head(src, need, max(3, int(SPEED_FACTOR_S / dt)))
    head = {k: v for k, v in meta.items() if k not in (RECORD_SPEED_KEY, ALIGNMENT_KEY)}
    sig = Signals(data, head)
    factor, _ = _speed_factor(sig, wagon, dt, sig.speed_kmh / 3.6, source,
                              meta.get(ALIGNMENT_KEY))
    return factor


def _emit(writer, dst, out, stream, summary, detrend):
    if writer is None:
        if detrend and stream.info.get("carbody_detrend"):
            raise SignalError("the inverse still detrends a window: cannot chunk it exactly")
        meta = dict(stream.result_meta)
        info = dict(meta.get("inverse_info", {}))
        info.pop("wall_s", None)
        from inverse.registry import FIRST_ROW_KEY, RECORD_DETREND_KEY

        meta.pop(FIRST_ROW_KEY, None)
        meta.pop(RECORD_DETREND_KEY, None)
        meta.pop(RECORD_SPEED_KEY, None)
        meta.pop(SPEED_FACTOR_KEY, None)
        meta.pop(SPEED_FACTOR_SOURCE_KEY, None)
        meta.pop(ALIGNMENT_KEY, None)
        meta.pop(RECORD_STEP_KEY, None)
        info.update(carbody_detrend=detrend, chunk_s=stream.chunk * info["input_step_s"],
                    lead_rows=stream.lead, lag_rows=stream.lag, latency_s=stream.latency_s)
        meta["inverse_info"] = info
        writer = _StreamWriter(dst, meta)
        try:
            writer.write(out)
        except BaseException:
            writer.abort()
            raise
        summary.add(out)
        return writer
    writer.write(out)
    summary.add(out)
    return writer


class _Summary:
    """Running figures of the predicted forces: max wheel unloading, peak wheel load."""

    def __init__(self, q0: float):
        self.q0 = q0
        self.wr_max = -math.inf
        self.wr_min = math.inf
        self.lifted: dict[str, list] = {}     # wheel load -> [first time, samples, minimum]
        self.dt: float | None = None

    def add(self, df: pd.DataFrame) -> None:
        wr = df[[c for c in ch.FORCE_WR_Z if c in df]].to_numpy(float)
        if wr.size:
            self.wr_max = max(self.wr_max, float(wr.max()))
            self.wr_min = min(self.wr_min, float(wr.min()))
        from inverse.checks import lifted_wheels

        t = df["time"].to_numpy(float)
        if self.dt is None and t.size > 1:
            self.dt = float(t[1] - t[0])
        for c, first_s, count, q_min in lifted_wheels(df, t):
            got = self.lifted.setdefault(c, [first_s, 0, math.inf])
            got[1] += count
            got[2] = min(got[2], q_min)

    def lift_warnings(self) -> list[str]:
        """The wheel-lift warning over the whole record (each window's saw its own rows)."""
        from inverse.checks import lift_warning

        return lift_warning([(c, *self.lifted[c]) for c in ch.FORCE_WR_Z if c in self.lifted],
                            self.dt)

    def figures(self) -> dict[str, float]:
        return {"peak_wr_kN": self.wr_max / 1e3,
                "max_wu_percent": 100.0 * (1.0 - self.wr_min / self.q0)}
