"""The ``Signals`` table: one run's time base, named channels and metadata.

It is what forward/ writes, inverse/ reads and validation/ compares. Files are Parquet (default)
or CSV, chosen by extension; metadata travels as Parquet key-value metadata or a JSON file of the
same name beside a CSV. Writes are atomic (temporary file, then rename).
"""
from __future__ import annotations

import io
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable

import numpy as np
import pandas as pd

from . import channels
from .errors import SignalError, not_a_file
from .atomic import atomic_write_bytes, atomic_write_files
from .jsonable import jsonable

META_KEY = b"wagon_inverse"
FILE_TYPES = (".parquet", ".csv")


@dataclass
class Signals:
    """A run as a table.

    Parameters
    ----------
    data : pandas.DataFrame  Column ``time`` [s] plus channels named as in ``scenarios/channels.md``
    meta : dict  JSON-serialisable metadata (scenario, speed_kmh, load, seed, sample_rate_hz,
        wagon parameter set, code version, config hash, ...)
    """

    data: pd.DataFrame
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self):
        if "time" not in self.data.columns:
            raise SignalError("column 'time' is missing")
        unknown = [c for c in self.data.columns if not channels.is_channel(c)]
        if unknown:
            raise SignalError(f"unknown column name {unknown[0]!r}: names follow "
                              "<quantity>_<where>_<direction>_<position> (scenarios/channels.md)"
                              + channels.spelling_hint(unknown[0]))

    # --- access ----------------------------------------------------------------------------
    @property
    def time(self) -> np.ndarray:
        return self.data["time"].to_numpy(float)

    @property
    def columns(self) -> list[str]:
        return list(self.data.columns)

    def __getitem__(self, name: str) -> np.ndarray:
        if name not in self.data.columns:
            raise SignalError(f"column {name!r} is missing")
        return self.data[name].to_numpy(float)

    def __contains__(self, name: str) -> bool:
        return name in self.data.columns

    @property
    def dt(self) -> float:
        t = self.time
        if t.size < 2:
            raise SignalError(f"column 'time' has {t.size} samples: need at least 2")
        return float((t[-1] - t[0]) / (t.size - 1))

    @property
    def sample_rate(self) -> float:
        return 1.0 / self.dt

    @property
    def speed_kmh(self) -> float:
        """Speed from the metadata or a ``speed_kmh`` column; a clear error if neither."""
        if "speed_kmh" in self.data.columns:
            v = float(np.nanmean(self.data["speed_kmh"].to_numpy(float)))
        elif "speed_kmh" in self.meta:
            v = meta_number(self.meta["speed_kmh"], "speed_kmh")
        else:
            raise SignalError("speed_kmh is missing: give it as metadata or as a column")
        if not np.isfinite(v) or v <= 0:
            raise SignalError(f"speed_kmh = {v!r}: must be a finite number > 0")
        return v

    def select(self, names: Iterable[str]) -> "Signals":
        names = list(names)
        self.require(names)
        keep = ["time"] + [n for n in names if n != "time"]
        return Signals(self.data[keep].copy(), dict(self.meta))

    # --- checks ----------------------------------------------------------------------------
    def require(self, names: Iterable[str]) -> None:
        """Raise :class:`SignalError` naming the first missing or non-finite column."""
        for n in names:
            if n not in self.data.columns:
                raise SignalError(f"column {n!r} is missing")
            x = self.data[n].to_numpy(float)
            bad = np.flatnonzero(~np.isfinite(x))
            if bad.size:
                raise SignalError(f"column {n!r} has a non-finite value at row {bad[0]} "
                                  f"(time {self.time[bad[0]]:.6g} s)")

    def check_time_base(self, min_rate_hz: float | None = None,
                        step: float | None = None) -> float:
        """Check that ``time`` is seconds as numbers, finite, increasing and uniform within
        :data:`MAX_TIME_JITTER` (:class:`TimeBaseCheck`), and, if given, sampled at least at
        ``min_rate_hz``; return the step [s] of its uniform grid.

        ``step``: the step of the record this table is a part of (a window of a chunked
        inversion, its first rows), whose whole time base was judged already: the part's stamps
        are not judged against their own grid again (they lie up to twice as far from it as
        from the record's), only that they increase; the record's step is returned."""
        numeric_column(self.data["time"], "time", None)   # a date-time column, named
        self.require(["time"])
        if step is not None:      # the record's rate first: a window of a record stamped in
            _check_rate(step, min_rate_hz)     # microseconds holds a sample or two
        check = TimeBaseCheck()
        check.add(self.time)
        h = check.finish() if step is None else check.finish_part(step)
        _check_rate(h, min_rate_hz)
        return h

    # --- files -----------------------------------------------------------------------------
    @staticmethod
    def check_path(path: str | Path) -> Path:
        """The file type follows the extension: raise before any work if it is neither
        .parquet nor .csv."""
        path = Path(path)
        if path.suffix.lower() not in FILE_TYPES:
            raise SignalError(f"{path}: unknown file type {path.suffix.lower()!r}: use .parquet "
                              "or .csv")
        return path

    def write(self, path: str | Path, float32: bool = False) -> Path:
        """Write to Parquet or CSV (by extension), atomically."""
        path = self.check_path(path)
        suffix = path.suffix.lower()
        df = self.data
        if float32:
            df = df.astype({c: np.float32 for c in df.columns if c != "time"})
        meta_json = json.dumps(jsonable(self.meta, strict=True), sort_keys=True)
        if suffix == ".parquet":
            import pyarrow as pa
            import pyarrow.parquet as pq

            table = pa.Table.from_pandas(df, preserve_index=False)
            table = table.replace_schema_metadata({**(table.schema.metadata or {}),
                                                   META_KEY: meta_json.encode()})
            buf = io.BytesIO()
            pq.write_table(table, buf)
            atomic_write_bytes(path, buf.getvalue())
        elif suffix == ".csv":
            atomic_write_files([(path, df.to_csv(index=False).encode()),
                                (path.with_suffix(".json"), meta_json.encode())])
        return path

    @classmethod
    def read(cls, path: str | Path) -> "Signals":
        """Read a run written by :meth:`write` or a user's own CSV/Parquet."""
        path = Path(path)
        if not path.is_file():
            raise SignalError(f"{path}: {not_a_file(path)}")
        suffix = cls.check_path(path).suffix.lower()
        column_names(path)        # a repeated name, another separator: said before reading
        meta = read_meta(path)
        try:
            if suffix == ".parquet":
                import pyarrow.parquet as pq

                df = pq.read_table(path).to_pandas()
            else:
                df = pd.read_csv(path, skipinitialspace=True)
        except Exception as exc:
            raise SignalError(f"{path}: cannot read: {_first_line(exc)}") from None
        for c in df.columns:
            num = numeric_column(df[c], c, path)
            if num is not df[c]:
                df[c] = num
        try:
            return cls(df, meta)
        except SignalError as exc:
            raise SignalError(f"{path}: {exc}") from None


    @staticmethod
    def time_extent(path: str | Path) -> tuple[int, float]:
        """Rows of a run file and its first time step [s], without reading its channels (the
        rows of a CSV counted line by line)."""
        path = Path(path)
        column_names(path)
        try:
            if path.suffix.lower() == ".parquet":
                import pyarrow.parquet as pq

                with pq.ParquetFile(path) as pf:
                    rows = pf.metadata.num_rows
                    first = next(pf.iter_batches(batch_size=2, columns=["time"]), None)
                    head = first.column(0).to_pandas() if first is not None else pd.Series([])
            else:
                head = pd.read_csv(path, usecols=["time"], nrows=2, skipinitialspace=True)["time"]
                with open(path, "rb") as fh:
                    rows = sum(1 for _ in fh) - 1
        except Exception as exc:
            raise SignalError(f"{path}: cannot read: {_first_line(exc)}") from None
        head = numeric_column(head, "time", path).to_numpy(float)
        if len(head) < 2 or not head[1] > head[0]:
            raise SignalError(f"{path}: column 'time' must increase from its first row")
        return rows, float(head[1] - head[0])


MAX_TIME_JITTER = 0.01
"""The farthest a time stamp may lie from the record's uniform grid, as a fraction of its step
[-]. The grid runs through the first and last stamps (t0 + i dt, dt = (t[-1] - t[0]) / (n - 1)),
and the methods read sample i as taken at t0 + i dt: a logger's stamps jitter (±1 µs at 1 kHz
is 0.1 % of the step, and was refused before as "not uniform: step 0.000998019 s"), which
moves no sample. At 1 % of a 1 ms step a 20 Hz signal's phase error is 2π 20 Hz 1e-5 s =
1.3e-3 rad (a wheelset's 190 Hz ring's 0.012 rad), far below what a sensor's own phase does.
Stamps within ±0.5 % of a step of any uniform grid always pass (the grid's ends are stamps
too). A sample missing (a gap), a stamp repeated or out of order, or a rate that changes
puts stamps a good part of a step off: refused, with what to do (resample)."""

MAX_GAP_STEPS = 1.5
"""A step this many times the grid's or longer is named as a gap (samples missing) [-]."""


def _check_rate(h: float, min_rate_hz: float | None) -> None:
    """Refuse a time step ``h`` [s] below ``min_rate_hz``, naming a time column that looks
    like milliseconds or microseconds (1 Hz or 0.001 Hz of a 1 kHz record)."""
    if min_rate_hz is None or 1.0 / h >= min_rate_hz * (1 - 1e-6):
        return
    units = next((f" (column 'time' in {name}? it must be seconds)"
                  for name, f in (("milliseconds", 1e3), ("microseconds", 1e6))
                  if 1.0 / h < 0.1 * min_rate_hz and min_rate_hz <= f / h <= 20_000), "")
    raise SignalError(f"sample rate {1.0 / h:.6g} Hz is too low: this method needs at least "
                      f"{min_rate_hz:g} Hz{units}")


class TimeBaseCheck:
    """The time base's check, fed a record's ``time`` column whole or block by block (a chunked
    inversion's first pass), with the same verdict and message either way: finite and
    increasing, and every stamp within :data:`MAX_TIME_JITTER` of a step of the uniform grid
    through the first and last stamps.

    Block by block without holding the column: stamp i (i >= 1) lies within J dt of t0 + i dt
    exactly when (t_i - t0) / (i + J) <= dt <= (t_i - t0) / (i - J); the largest lower bound
    and the smallest upper bound (and their rows) are kept, and dt is known at the end."""

    def __init__(self, where: Any = None):
        self.where = f"{where}: " if where else ""
        self.n = 0
        self.t0 = self.last = None
        self.lo, self.lo_row, self.lo_t = -math.inf, 0, 0.0
        self.hi, self.hi_row, self.hi_t = math.inf, 0, 0.0
        self.step_max, self.step_row = 0.0, 0

    def add(self, t: np.ndarray) -> None:
        """The next rows' stamps [s]."""
        t = np.asarray(t, dtype=float)
        if t.size == 0:
            return
        bad = np.flatnonzero(~np.isfinite(t))
        if bad.size:
            raise SignalError(f"{self.where}column 'time' has a non-finite value at row "
                              f"{self.n + bad[0]}")
        full = t if self.last is None else np.concatenate([[self.last], t])
        step = np.diff(full)
        bad = np.flatnonzero(~(step > 0))
        if bad.size:
            i = int(bad[0])
            row = self.n + i + (0 if self.last is not None else 1)
            raise SignalError(f"{self.where}column 'time' does not increase at row {row} "
                              f"({full[i]:.6g} s, then {full[i + 1]:.6g} s): time must "
                              "increase sample by sample")
        if step.size:
            j = int(np.argmax(step))
            if step[j] > self.step_max:
                self.step_max = float(step[j])
                self.step_row = self.n + j + (0 if self.last is not None else 1)
        if self.t0 is None:
            self.t0 = float(t[0])
        i = np.arange(self.n, self.n + t.size, dtype=float)
        k = i >= 1
        if k.any():
            rise, ik, tk = t[k] - self.t0, i[k], t[k]
            lo = rise / (ik + MAX_TIME_JITTER)
            hi = rise / (ik - MAX_TIME_JITTER)
            a, b = int(np.argmax(lo)), int(np.argmin(hi))
            if lo[a] > self.lo:
                self.lo, self.lo_row, self.lo_t = float(lo[a]), int(ik[a]), float(tk[a])
            if hi[b] < self.hi:
                self.hi, self.hi_row, self.hi_t = float(hi[b]), int(ik[b]), float(tk[b])
        self.last = float(t[-1])
        self.n += t.size

    def _enough(self) -> None:
        if self.n < 3:
            raise SignalError(f"{self.where}column 'time' has {self.n} samples: need at "
                              "least 3")

    def finish(self) -> float:
        """The grid's step dt [s]; an error naming the first stamp found off the grid."""
        self._enough()
        dt = (self.last - self.t0) / (self.n - 1)
        if self.lo <= dt <= self.hi:
            return dt
        row, t = (self.lo_row, self.lo_t) if dt < self.lo else (self.hi_row, self.hi_t)
        off = (t - self.t0 - row * dt) / dt
        tol = (f"a stamp may lie at most {MAX_TIME_JITTER:g} of a step "
               f"({100 * MAX_TIME_JITTER:g} %) off the grid (logger jitter)")
        if self.step_max >= MAX_GAP_STEPS * dt:
            raise SignalError(
                f"{self.where}column 'time' is not uniform: a gap of {self.step_max:.6g} s "
                f"({self.step_max / dt:.3g} steps of the grid's {dt:.6g} s) before row "
                f"{self.step_row}: samples missing? The record must be sampled uniformly; "
                f"{tol}: resample first")
        raise SignalError(
            f"{self.where}column 'time' is not uniform: row {row} ({t:.6g} s) lies "
            f"{abs(off):.3g} of a step {'late' if off > 0 else 'early'} on the uniform grid "
            f"through the first and last stamps (step {dt:.6g} s); {tol}: resample first")

    def finish_part(self, step: float) -> float:
        """``step``, the record's [s], for a part of a record judged whole already."""
        self._enough()
        return float(step)


SAMPLE_RATE_RTOL = 0.01
"""Largest relative difference between a file's metadata ``sample_rate_hz`` and the rate of its
time column before a warning [-]: a logger's clock may run a little off its nominal rate (the
time column is what the methods use), a rate of another setting (500 Hz stated, 1 kHz stamps)
or a time column in other units is not."""


def sample_rate_warnings(meta: dict, dt: float) -> list[str]:
    """A warning where the metadata's ``sample_rate_hz`` disagrees with the time column's step
    ``dt`` [s] by more than :data:`SAMPLE_RATE_RTOL` (or is not a number): nothing reads it, so
    it was ignored in silence; one of the two is wrong."""
    if "sample_rate_hz" not in meta:
        return []
    rate = 1.0 / dt
    try:
        stated = meta_number(meta["sample_rate_hz"], "sample_rate_hz")
    except SignalError as exc:
        return [f"metadata {exc}: ignored (the time column's {rate:.6g} Hz is used)"]
    if math.isfinite(stated) and abs(stated - rate) <= SAMPLE_RATE_RTOL * rate:
        return []
    return [f"metadata sample_rate_hz = {stated:g} disagrees with the time column's "
            f"{rate:.6g} Hz (step {dt:.6g} s): the time column is used; one of the two is wrong "
            "(a logger's other setting, or a time column not in seconds?)"]


UNIT_WORDS = {"time": "seconds", "speed_kmh": "km/h", "distance": "m", "acc_": "m/s²",
              "track_": "m", "force_": "N", "std_force_": "N"}
"""What a column's numbers are, by its name (or its name's prefix), for the messages that
refuse a column of another type."""


def unit_of(name: str) -> str:
    """The unit a column's numbers are in (:data:`UNIT_WORDS`), "" where the name gives none."""
    for key, unit in sorted(UNIT_WORDS.items(), key=lambda kv: -len(kv[0])):
        if name == key or (key.endswith("_") and name.startswith(key)):
            return unit
    return ""


def numeric_column(values: pd.Series, name: str, where: Any, start: int = 0,
                   unit: str | None = None) -> pd.Series:
    """One column of a file as numbers, or a :class:`SignalError` naming ``where`` (the
    file; None: a table made in code), the column and the problem; ``start`` is the row number of ``values``' first row
    (a block of a file read block by block). Numbers are returned as they are (the same
    object); text of numbers (a CSV) converted.

    Refused: text that is not a number (its row and value named), a boolean column (read as
    0 and 1 before: a car-body lateral channel of booleans passed as "clipped" and took the
    forces 13.5 % of Q0 off), and a date-time or duration column (Parquet ``timestamp``/``duration``, pandas ``datetime64``/``timedelta64``, or the
    text of a date in a CSV's ``time`` column): ``time`` is seconds as numbers. Read as
    numbers before, such a column was its nanoseconds, or ended as a time base "of 2 samples" on
    a 4486-row file, which named nothing of the cause.
    """
    unit = unit_of(name) if unit is None else unit
    at = f"{where}: " if where else ""
    what = "seconds as numbers (float, e.g. 0.001, 0.002, ...)" if unit == "seconds" else \
        f"numbers{' in ' + unit if unit else ''}"
    dtype = values.dtype
    if pd.api.types.is_datetime64_any_dtype(dtype) or pd.api.types.is_timedelta64_dtype(dtype) \
            or isinstance(dtype, pd.PeriodDtype):
        kind = "a duration" if pd.api.types.is_timedelta64_dtype(dtype) else "a date-time"
        raise SignalError(f"{at}column {_short(name)!r} is {kind} column ({dtype}): must "
                          f"be {what}, not {kind} type"
                          + (": write the seconds from the record's start" if unit == "seconds"
                             else ""))
    if pd.api.types.is_bool_dtype(dtype):
        raise SignalError(f"{at}column {_short(name)!r} holds booleans (true/false): "
                          f"must be {what}, not booleans")
    if pd.api.types.is_numeric_dtype(dtype):
        return values
    num = pd.to_numeric(values, errors="coerce")          # text (object or str dtype)
    bad = np.flatnonzero(num.isna().to_numpy() & values.notna().to_numpy())
    if bad.size:
        value = values.iloc[bad[0]]
        if unit == "seconds" and _is_date_text(value):
            raise SignalError(f"{at}column {_short(name)!r}, row {start + bad[0]}: "
                              f"{_short(value)!r} is a date-time: must be {what}, not "
                              "date-time text: write the seconds from the record's start")
        raise SignalError(f"{at}column {_short(name)!r}, row {start + bad[0]}: "
                          f"{_short(value)!r} is not a number")
    return num


def _is_date_text(value: Any) -> bool:
    """Whether a text cell reads as a date-time or a duration ("2026-01-01 00:00:00.001",
    "00:00:00.001", "0 days 00:00:00.001")."""
    import warnings

    if not isinstance(value, str):
        return False
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for convert in (pd.to_datetime, pd.to_timedelta):
            try:
                convert(value)
                return True
            except (ValueError, TypeError, OverflowError):
                pass
    return False


def meta_number(value: Any, where: str, error: type[Exception] = SignalError) -> float:
    """A number read from a run's metadata or a JSON sidecar (``speed_kmh``,
    ``carbody_sensor_height_m`` ...): a JSON number, or a string of one as a spreadsheet writes
    it; a JSON boolean (``true`` is 1 to Python) or anything else is an ``error`` naming
    ``where``."""
    if isinstance(value, bool):
        raise error(f"{where} = {json.dumps(value)}: must be a number, not true/false")
    try:
        return float(value)
    except (TypeError, ValueError):
        raise error(f"{where} = {value!r}: must be a number") from None


def read_meta(path: str | Path) -> dict[str, Any]:
    """A run file's metadata (Parquet key-value metadata, or ``NAME.json`` beside a CSV),
    without reading its rows: a JSON object, else an error naming the file that holds it."""
    path = Path(path)
    where = path
    try:
        if path.suffix.lower() == ".parquet":
            import pyarrow.parquet as pq

            raw = (pq.read_schema(path).metadata or {}).get(META_KEY)
            meta = json.loads(raw) if raw else {}
        else:
            side = path.with_suffix(".json")
            meta = {}
            if side.is_file():
                where = side
                meta = json.loads(side.read_text())
    except Exception as exc:
        raise SignalError(f"{where}: cannot read: {_first_line(exc)}") from None
    if not isinstance(meta, dict):
        raise SignalError(f"{where}: the metadata must be a JSON object "
                          f"({{\"speed_kmh\": ...}}), not {json.dumps(meta)[:40]}")
    return meta


def column_names(path: str | Path) -> list[str]:
    """A run file's column names as written, without reading its rows; a name given twice or a
    CSV separated by anything but commas is an error naming the file."""
    path = Path(path)
    try:
        if path.suffix.lower() == ".parquet":
            import pyarrow.parquet as pq

            schema = pq.read_schema(path)
            names = schema.names
            _check_pandas_index(path, schema)
        else:
            names = _csv_header(path)
    except SignalError:
        raise
    except Exception as exc:
        raise SignalError(f"{path}: cannot read: {_first_line(exc)}") from None
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise SignalError(f"{path}: column {dup[0]!r} appears more than once")
    return names


def _csv_header(path: Path) -> list[str]:
    """The column names of a CSV's first line, as written (pandas renames a repeated name
    ``x.1``); a file separated by ``;`` or tabs is refused, naming the separator."""
    import csv

    with open(path, newline="", encoding="utf-8-sig", errors="replace") as fh:
        first = fh.readline()
    names = next(csv.reader([first]), [])
    if len(names) <= 1:
        for sep, word in ((";", "semicolons"), ("\t", "tabs"), ("|", "bars")):
            if sep in first:
                raise SignalError(f"{path}: columns separated by {word}: write the CSV with "
                                  "commas (a dot as the decimal mark)")
    # the space after a comma is skipped as the readers skip it (", " between fields); one
    # before a comma stays part of the name, as it does for them, and is named as such (the
    # name was stripped here, passed every check, and the readers then failed in pandas)
    return [n.lstrip() for n in names]


def _check_pandas_index(path: Path, schema) -> None:
    """Refuse a Parquet file whose ``time`` (or another column of the channel scheme) pandas
    stores as the frame's index (``df.set_index("time").to_parquet(...)``): its readers restore it as the
    index, not a column, and every reader then missed it (an internal KeyError)."""
    meta = schema.pandas_metadata or {}
    # a name of the channel scheme only: a user's own index (a sample counter) is not read
    named = [c for c in meta.get("index_columns", []) if isinstance(c, str)
             and (c in channels.EXTRA_COLUMNS or channels.is_channel(c))]
    if named:
        raise SignalError(f"{path}: column {named[0]!r} is stored as the table's pandas index "
                          "(a frame indexed by it, written with to_parquet): write it as a "
                          "column, df.reset_index().to_parquet(...)")


def _short(value, width: int = 40) -> str:
    text = str(value)
    return text if len(text) <= width else text[:width] + "..."


def _first_line(exc: Exception) -> str:
    text = str(exc).strip()
    return _short(text.splitlines()[0], 200) if text else type(exc).__name__

