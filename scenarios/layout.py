"""Sensor layout: where the accelerometers of a real installation sit and how to read them.

A layout TOML lists the physical accelerometers. For each: the rigid ``body`` it is fixed to
(``carbody``, ``sideframe_b1l`` … ``sideframe_b2r``, ``axlebox_w1l`` … ``axlebox_w4r``), its
``position_m = [x, y, z]`` in the wagon frame (x forward, y left, z up, origin at the first
axle's centre at rail level), its ``units`` ("m/s2" or "g"), its ``noise_rms`` and, if known,
its slow ``drift_rms`` (both in those units), its ``delay_s`` (how late its readings are
stamped in the file's time column, a logger whose clock runs behind the others': the reading
stamped t is taken as the motion at t − delay_s; the inverse's input checks measure such a
delay, ``inverse.checks.channel_delays``), and its measuring ``axes``: for each the
``column`` of the user's file and the
``direction`` the positive reading points to in the wagon frame ("+z", "-y", … or a vector
[x, y, z], normalised). The ``[speed]`` table names the speed source: a ``column`` (with
``units`` "km/h" or "m/s") or a constant ``value_kmh``; without it, the file's metadata.

:func:`apply` turns a user's table into the channels the inverse methods read
(``channels.md``): per body, the rigid body's acceleration (a₀ at a reference point and the
angular acceleration α, small rotations) is fitted to its sensors by least squares, each axis
measuring n · (a₀ + α × (p − p₀)); the channels are then that acceleration at their nominal
spots and directions (car body: vertical above each nest, lateral over each bogie centre at the
centre-bowl height 0.70 m; sideframes: at the nest; axleboxes: at the axle). A channel that the
body's sensors do not determine is left out (a method that needs it names it); a body whose
sensors measure a channel's direction but cannot give it at its nominal spot (one vertical
sensor on a sideframe, away from the nest) is an error that says what to add. The rail heights
``track_z_w1l`` … ``track_z_w4r`` that the paper's methods and ``rigidbody`` need are read from
the file's columns of those names, unchanged, and so is its ``speed_kmh`` column where the
layout names no speed source (a ``speed_kmh`` column beside a layout's own speed source is an
error naming both). An acceleration column of the file under its channels.md name that no
sensor of the layout reads is left out (a layout reads what it lists; ``layout_minimal`` on a
file with every channel is the minimal installation), named in the methods' warnings
(:func:`unread_warning`); one that the layout also gives from its own sensors' columns is an
error naming both, and so is a layout axis on a column whose channels.md name is not an
acceleration's (a rail height read as one). The noise and drift of
each channel follow from the sensors' through the same fit (``meta["channel_noise_rms"]``,
``meta["channel_drift_rms"]``).
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from . import channels as ch
from . import wiring
from .delay import read_late
from .errors import ScenarioError, SignalError, not_a_file
from .signals import Signals, numeric_column
from .tomlio import read_toml
from .wagon import WagonParameters

STANDARD_GRAVITY = 9.80665
"""1 g [m/s²] (the unit's definition)."""

UNITS = {"m/s2": 1.0, "m/s²": 1.0, "g": STANDARD_GRAVITY}

MAX_DELAY_S = 1.0
"""Largest |delay_s| of a sensor [s]: a logger's clock offset, not a different recording."""
CARBODY_SENSOR_HEIGHT_M = 0.70
"""Height of the nominal car-body channels [m] (``inverse.secondary.CARBODY_SENSOR_HEIGHT_M``):
the lateral ones refer to it."""

UNREAD_KEY = "layout_unread_channels"
"""Metadata key of a table read through a layout: the acceleration channels the file had under
their channels.md names that the layout does not read (:func:`unread_warning`)."""
NOT_ACCELERATIONS = ("time",) + tuple(c for c in ch.EXTRA_COLUMNS if c != "time") + \
    ch.TRACK_Z + tuple(ch.FORCES)
"""Columns whose channels.md names say they hold something other than a sensor's acceleration."""


def unread_warning(meta: dict, read: tuple[str, ...] | None = None) -> list[str]:
    """The warning that a table read through a layout left out channels of the file
    (:data:`UNREAD_KEY`): those of them in ``read`` (the channels a method reads; None: all)."""
    names = [n for n in meta.get(UNREAD_KEY) or () if read is None or n in read]
    if not names:
        return []
    listed = ", ".join(names[:6]) + (f" and {len(names) - 6} more" if len(names) > 6 else "")
    return [f"{listed}: in the file under {'its' if len(names) == 1 else 'their'} channels.md "
            f"name{'s' if len(names) > 1 else ''} but not in the sensor layout "
            f"{meta.get('layout', '')!r}: left out (a layout reads only the sensors it lists; "
            "to read one, list it as an [[accelerometer]] with that column at its nominal "
            "spot)"]


_DIRECTIONS = {"+x": (1, 0, 0), "-x": (-1, 0, 0), "+y": (0, 1, 0), "-y": (0, -1, 0),
               "+z": (0, 0, 1), "-z": (0, 0, -1)}
_BODIES = ("carbody",) + tuple(f"sideframe_{p}" for p in ch.BOGIE_SIDES) + \
    tuple(f"axlebox_{w}" for w in ch.WHEELS)


@dataclass(frozen=True)
class Axis:
    column: str
    direction: tuple[float, float, float]


@dataclass(frozen=True)
class Accelerometer:
    body: str
    position_m: tuple[float, float, float]
    axes: tuple[Axis, ...]
    units: str = "m/s2"
    noise_rms: float = 0.0
    drift_rms: float = 0.0
    delay_s: float = 0.0

    @property
    def scale(self) -> float:
        return UNITS[self.units]


@dataclass(frozen=True)
class SensorLayout:
    accelerometers: tuple[Accelerometer, ...]
    speed_column: str | None = None
    speed_units: str = "km/h"
    speed_value_kmh: float | None = None
    name: str = "layout"

    # --- reading ------------------------------------------------------------------------------
    @classmethod
    def from_dict(cls, data: dict[str, Any], where: str = "layout") -> "SensorLayout":
        unknown = set(data) - {"name", "speed", "accelerometer"}
        if unknown:
            raise ScenarioError(f"{where}: {sorted(unknown)[0]}: unknown key (a layout has "
                                "name, [speed] and [[accelerometer]] tables)")
        accs = data.get("accelerometer")
        if not isinstance(accs, list) or not accs:
            raise ScenarioError(f"{where}: needs at least one [[accelerometer]] table")
        out, columns = [], set()
        for i, a in enumerate(accs):
            w = f"{where}: accelerometer[{i}]"
            keys = ("body", "position_m", "axes", "units", "noise_rms", "drift_rms", "delay_s",
                    "name")
            extra = set(a) - set(keys)
            if extra:
                import difflib

                bad = sorted(extra)[0]
                near = difflib.get_close_matches(bad, keys, n=1)
                raise ScenarioError(f"{w}.{bad}: unknown key"
                                    + (f" (did you mean {near[0]}?)" if near else "")
                                    + f"; an accelerometer has {', '.join(keys)}")
            body = a.get("body")
            if body not in _BODIES:
                raise ScenarioError(f"{w}.body = {body!r}: must be one of carbody, "
                                    "sideframe_b1l … sideframe_b2r, axlebox_w1l … axlebox_w4r")
            pos = a.get("position_m")
            if not (isinstance(pos, list) and len(pos) == 3 and all(
                    isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                    for v in pos)):
                raise ScenarioError(f"{w}.position_m = {pos!r}: must be [x, y, z] in metres")
            off = [f"{n} = {v:g}" for n, v, lim in zip("xyz", pos, POSITION_LIMITS_M)
                   if not lim[0] <= v <= lim[1]]
            if off:
                raise ScenarioError(
                    f"{w}.position_m = {pos!r}: {off[0]} m is outside any wagon (x "
                    f"{POSITION_LIMITS_M[0][0]:g} … {POSITION_LIMITS_M[0][1]:g}, y ±"
                    f"{POSITION_LIMITS_M[1][1]:g}, z {POSITION_LIMITS_M[2][0]:g} … "
                    f"{POSITION_LIMITS_M[2][1]:g} m from the first axle at rail level): metres, "
                    "not millimetres?")
            units = a.get("units", "m/s2")
            if units not in UNITS:
                raise ScenarioError(f"{w}.units = {units!r}: must be 'm/s2' or 'g'")
            levels = {}
            for key in ("noise_rms", "drift_rms"):
                value = a.get(key, 0.0)
                if isinstance(value, bool) or not (isinstance(value, (int, float))
                                                   and math.isfinite(value) and value >= 0):
                    raise ScenarioError(f"{w}.{key} = {value!r}: must be a number >= 0 "
                                        f"(in {units})")
                levels[key] = float(value)
            delay = a.get("delay_s", 0.0)
            if isinstance(delay, bool) or not (isinstance(delay, (int, float))
                                               and math.isfinite(delay)
                                               and abs(delay) <= MAX_DELAY_S):
                raise ScenarioError(f"{w}.delay_s = {delay!r}: must be a number of seconds "
                                    f"within ±{MAX_DELAY_S:g} (how late the sensor's readings "
                                    "are stamped)")
            axes = a.get("axes")
            if not isinstance(axes, list) or not axes:
                raise ScenarioError(f"{w}.axes: needs a list of {{column, direction}} tables")
            parsed = []
            for j, ax in enumerate(axes):
                wa = f"{w}.axes[{j}]"
                if not isinstance(ax, dict) or set(ax) - {"column", "direction"}:
                    raise ScenarioError(f"{wa}: must be a table with column and direction")
                col = ax.get("column")
                if not isinstance(col, str) or not col:
                    raise ScenarioError(f"{wa}.column: missing (the column in the data file)")
                if col in columns:
                    raise ScenarioError(f"{wa}.column = {col!r}: used twice")
                if col in NOT_ACCELERATIONS:
                    # a rail height read as an acceleration (and passed on as a rail height)
                    raise ScenarioError(f"{wa}.column = {col!r}: the channels.md name of "
                                        f"{_what(col)}, not of an accelerometer's reading")
                columns.add(col)
                d = _direction(ax.get("direction"), f"{wa}.direction")
                for k, other in enumerate(parsed):
                    if abs(float(np.dot(d, other.direction))) > 0.9:
                        raise ScenarioError(
                            f"{wa}.direction = {ax.get('direction')!r}: the same axis as "
                            f"axes[{k}] ({other.column!r}): one accelerometer measures "
                            "each direction once")
                parsed.append(Axis(col, d))
            out.append(Accelerometer(body, tuple(float(v) for v in pos), tuple(parsed), units,
                                     levels["noise_rms"], levels["drift_rms"], float(delay)))
        speed = data.get("speed", {})
        if not isinstance(speed, dict) or set(speed) - {"column", "units", "value_kmh"}:
            raise ScenarioError(f"{where}: speed: a table with column (+ units) or value_kmh")
        s_units = speed.get("units", "km/h")
        if s_units not in ("km/h", "m/s"):
            raise ScenarioError(f"{where}: speed.units = {s_units!r}: must be 'km/h' or 'm/s'")
        value = speed.get("value_kmh")
        if value is not None and (isinstance(value, bool) or not (
                isinstance(value, (int, float)) and math.isfinite(value) and value > 0)):
            # true was read as 1 km/h (a sixtieth of a usual speed)
            raise ScenarioError(f"{where}: speed.value_kmh = {value!r}: must be a number "
                                "> 0 [km/h]" + (", not true/false" if isinstance(value, bool)
                                               else ""))
        if value is not None and ("column" in speed or "units" in speed):
            # value_kmh won without a word: the column the user meant was never read
            other = "column" if "column" in speed else "units"
            raise ScenarioError(f"{where}: speed.value_kmh = {value!r} and speed.{other} = "
                                f"{speed[other]!r}: give one speed source, a constant "
                                "value_kmh or a column (with its units), not both")
        if "units" in speed and "column" not in speed:
            raise ScenarioError(f"{where}: speed.units = {s_units!r} without speed.column: the "
                                "units of which column? (without a [speed] source the file's "
                                "metadata speed_kmh is read)")
        return cls(tuple(out), speed.get("column"), s_units,
                   None if value is None else float(value), str(data.get("name", "layout")))

    @classmethod
    def load_toml(cls, path: str | Path) -> "SensorLayout":
        p = resolve_layout(path)
        return cls.from_dict(read_toml(p), where=str(p))

    # --- transfer -----------------------------------------------------------------------------
    def apply(self, df: pd.DataFrame, meta: dict | None = None,
              wagon: WagonParameters | None = None, where: str = "data") -> Signals:
        """The user's table (their column names) as a :class:`Signals` table of standard
        channels; ``time`` must be a column."""
        wagon = wagon or WagonParameters()
        meta = dict(meta or {})
        if "time" not in df.columns:
            raise SignalError(f"{where}: column 'time' is missing")
        for a in self.accelerometers:
            for ax in a.axes:
                if ax.column not in df.columns:
                    raise SignalError(f"{where}: column {ax.column!r} (layout: {a.body} "
                                      f"accelerometer at {list(a.position_m)}) is missing")
        read = {ax.column for a in self.accelerometers for ax in a.axes}
        out = {"time": numeric_column(df["time"], "time", where).to_numpy(float)}
        made: dict[str, list[str]] = {}       # a channel the layout gives: the columns it is from
        noise: dict[str, float] = {}
        drift: dict[str, float] = {}
        for body in dict.fromkeys(a.body for a in self.accelerometers):
            sensors = [a for a in self.accelerometers if a.body == body]
            rows, cols, sig, sig_d = [], [], [], []
            for a in sensors:
                for ax in a.axes:
                    rows.append(_row(np.array(ax.direction), np.array(a.position_m)))
                    y = numeric_column(df[ax.column], ax.column, where,
                                       unit="m/s²" if a.scale == 1.0 else a.units
                                       ).to_numpy(float) * a.scale
                    if a.delay_s:      # stamped delay_s late: the motion at t is read at t + d
                        t = out["time"]
                        step = float(t[-1] - t[0]) / max(len(t) - 1, 1)
                        y = read_late(y, a.delay_s / step) if step > 0 else y
                    cols.append(y)
                    sig.append(a.noise_rms * a.scale)
                    sig_d.append(a.drift_rms * a.scale)
            S = np.array(rows)
            Y = np.column_stack(cols)
            _refuse_miswired(Y, S, [ax.column for a in sensors for ax in a.axes], out["time"],
                             f"{where}: layout body {body!r}")
            S_pinv = np.linalg.pinv(S, rcond=1e-9)
            for name, direction, pos in _targets(body, wagon):
                t = _row(np.array(direction), np.array(pos))
                if np.linalg.norm(t @ S_pinv @ S - t) > 1e-6 * max(1.0, np.linalg.norm(t)):
                    _refuse_undetermined(name, direction, pos, sensors, f"{where}: layout "
                                         f"body {body!r}")
                    continue   # a direction this body's sensors do not measure: left out
                w = t @ S_pinv
                out[name] = Y @ w
                made[name] = [ax.column for a in sensors for ax in a.axes]
                noise[name] = float(math.sqrt(np.sum((w * np.array(sig)) ** 2)))
                drift[name] = float(math.sqrt(np.sum((w * np.array(sig_d)) ** 2)))
        # a channel the file has under its channels.md name, unread by the layout: the layout's
        # own is one more source of it (which is right no one can tell), else it is left out
        # (warned of: the layout reads what it lists) where it was left out in silence
        own = [c for c in ch.ACCELERATIONS if c in df.columns and c not in read]
        both = [c for c in own if c in made]
        if both:
            c = both[0]
            raise SignalError(
                f"{where}: column {c!r} and the layout's {c} (from its columns "
                f"{', '.join(map(repr, made[c]))}): two sources of one channel"
                + (f" ({len(both) - 1} more: {', '.join(both[1:4])}"
                   f"{' …' if len(both) > 4 else ''})" if len(both) > 1 else "")
                + "; remove the column from the file or its sensors from the layout")
        meta.pop(UNREAD_KEY, None)
        if any(c not in made for c in own):
            meta[UNREAD_KEY] = [c for c in own if c not in made]
        # rail heights (a track recording car's) and measured forces (load-cell wheelsets: what
        # calibrate identifies the wagon by) pass unchanged, under their channels.md names
        for c in ch.TRACK_Z + tuple(ch.FORCES):
            if c in df.columns and c not in out:
                out[c] = numeric_column(df[c], c, where).to_numpy(float)
        if "speed_kmh" in df.columns and (self.speed_value_kmh is not None or (
                self.speed_column is not None and self.speed_column != "speed_kmh")):
            # the layout's source won without a word (a braking run's column for a constant)
            source = (f"speed.value_kmh = {self.speed_value_kmh:g}"
                      if self.speed_value_kmh is not None
                      else f"speed.column = {self.speed_column!r}")
            raise SignalError(f"{where}: column 'speed_kmh' and the layout's {source}: two "
                              "sources of the speed; remove the layout's [speed] table (the "
                              "column is read) or the column from the file")
        if self.speed_value_kmh is not None:
            meta["speed_kmh"] = self.speed_value_kmh
        elif self.speed_column is not None:
            if self.speed_column not in df.columns:
                raise SignalError(f"{where}: speed column {self.speed_column!r} (layout) is "
                                  "missing")
            v = numeric_column(df[self.speed_column], self.speed_column, where,
                               unit=self.speed_units).to_numpy(float)
            out["speed_kmh"] = v * (3.6 if self.speed_units == "m/s" else 1.0)
        elif "speed_kmh" in df.columns:
            # no [speed] source: the file's speed per sample under its channels.md name (a
            # braking run's), as the rail heights; dropped before, the metadata's mean was used
            out["speed_kmh"] = numeric_column(df["speed_kmh"], "speed_kmh", where,
                                              unit="km/h").to_numpy(float)
        meta["channel_noise_rms"] = noise
        meta["channel_drift_rms"] = drift
        meta["layout"] = self.name
        return Signals(pd.DataFrame(out), meta)

    def required_channels(self, wagon: WagonParameters | None = None) -> list[str]:
        """The standard channels this layout determines."""
        df = pd.DataFrame({"time": [0.0, 1.0], **{ax.column: [0.0, 0.0] for a in
                                                   self.accelerometers for ax in a.axes}})
        return [c for c in self.apply(df, wagon=wagon).columns if c.startswith("acc_")]


def _what(column: str) -> str:
    """What a column of a channels.md name other than an acceleration holds."""
    if column in ch.TRACK_Z:
        return "a rail height"
    if column in ch.FORCES:
        return "a measured force"
    return {"time": "the time", "speed_kmh": "the speed"}.get(column, "a distance")


def _refuse_undetermined(name: str, direction, pos, sensors, where: str) -> None:
    """A body's accelerometers measure a direction (an axis within 25° of it) but cannot give it
    at the nominal spot ``pos``: they leave the body's rotation unknown (one vertical sensor on
    a sideframe, away from the nest). An error that says so, rather than a channel that is
    silently missing."""
    d = np.array(direction)
    near = [(ax.column, a.position_m) for a in sensors for ax in a.axes
            if abs(float(np.dot(ax.direction, d))) > 0.9]
    if not near:
        return
    at = ", ".join(f"{c} at {list(p)}" for c, p in near)
    raise SignalError(
        f"{where}: {at} cannot give {name} at its nominal spot {[round(v, 4) for v in pos]} "
        "by rigid-body kinematics: the body's rotation is not measured. Mount the sensor "
        "there, add accelerometers on that body that fix its rotation (three non-collinear "
        "vertical axes), or give the nominal spot as position_m if the offset is small "
        "(the error is the body's angular acceleration times the offset)")


def _refuse_miswired(Y: np.ndarray, S: np.ndarray, columns: list[str], time: np.ndarray,
                     where: str) -> None:
    """Refuse a body's sensors if one reads inverted (a wrong ``direction`` or polarity) or two
    swapped, where the body carries more axes than its rigid motion needs
    (:mod:`scenarios.wiring`); records whose time or readings are not finite are left to the
    later checks."""
    dt = np.diff(time)
    if Y.shape[0] < 16 or not (np.all(np.isfinite(Y)) and np.all(dt > 0)):
        return
    found = wiring.find_fault(dict(zip(columns, Y.T)),
                              [wiring.Relation("its accelerometers", tuple(columns), S)],
                              float(np.median(dt)))
    if found is not None:
        raise SignalError(f"{where}: " + found.describe())


POSITION_LIMITS_M = ((-40.0, 20.0), (-3.0, 3.0), (-1.0, 6.0))
"""The range of x, y, z [m] an accelerometer of any wagon can sit in (wagon frame: origin at the
first axle's centre at rail level): a position beyond it is a unit or sign slip."""


def _direction(value, where: str) -> tuple[float, float, float]:
    if isinstance(value, str):
        if value not in _DIRECTIONS:
            raise ScenarioError(f"{where} = {value!r}: must be one of {', '.join(_DIRECTIONS)} "
                                "or a vector [x, y, z]")
        return tuple(float(v) for v in _DIRECTIONS[value])
    if isinstance(value, list) and len(value) == 3 and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
        n = math.sqrt(sum(v * v for v in value))
        if not (n > 0 and math.isfinite(n)):
            raise ScenarioError(f"{where} = {value!r}: must not be zero")
        return tuple(float(v) / n for v in value)
    raise ScenarioError(f"{where} = {value!r}: must be one of {', '.join(_DIRECTIONS)} or a "
                        "vector [x, y, z]")


def _row(n: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Reading of an axis n at point p of a rigid body with acceleration a₀ (at the origin) and
    angular acceleration α: n · (a₀ + α × p) = [n, p × n] · [a₀, α]."""
    return np.concatenate([n, np.cross(p, n)])


def _targets(body: str, wagon: WagonParameters):
    """(channel, direction, nominal position) of the standard channels on ``body``."""
    ys = {"l": wagon.sideframe_y, "r": -wagon.sideframe_y}
    z_up, y_left = (0.0, 0.0, 1.0), (0.0, 1.0, 0.0)
    out = []
    if body == "carbody":
        for i, b in enumerate(ch.BOGIES):
            for s in "lr":
                out.append((f"acc_carbody_z_{b}{s}", z_up,
                            (wagon.bogie_x[i], ys[s], CARBODY_SENSOR_HEIGHT_M)))
        for i, b in enumerate(ch.BOGIES):
            out.append((f"acc_carbody_y_{b}", y_left,
                        (wagon.bogie_x[i], 0.0, CARBODY_SENSOR_HEIGHT_M)))
    elif body.startswith("sideframe_"):
        pos = body.split("_")[1]
        i = int(pos[1]) - 1
        p = (wagon.bogie_x[i], ys[pos[2]], wagon.sideframe.z)
        out += [(f"acc_sideframe_z_{pos}", z_up, p), (f"acc_sideframe_y_{pos}", y_left, p)]
    else:
        w = body.split("_")[1]
        k = int(w[1]) - 1
        out.append((f"acc_axlebox_z_{w}", z_up, (wagon.axle_x[k], ys[w[2]],
                                                 wagon.wheel_radius)))
    return out


DATA_DIR = Path(__file__).parent / "data"


def resolve_layout(name: str | Path) -> Path:
    """A layout file, or the name of a shipped one (``layout_paper``, ``layout_minimal``)."""
    p = Path(name)
    if p.is_file():
        return p
    for cand in (DATA_DIR / p.name, DATA_DIR / f"{p.name}.toml"):
        if cand.is_file() and cand.name.startswith("layout_"):
            return cand
    shipped = sorted(x.stem for x in DATA_DIR.glob("layout_*.toml"))
    raise ScenarioError(f"{name}: no such layout file (shipped: {', '.join(shipped)})")


def read_with_layout(path: str | Path, layout: SensorLayout,
                     wagon: WagonParameters | None = None) -> Signals:
    """Read a user's Parquet/CSV file whose columns the layout names."""
    path = Path(path)
    if not path.is_file():
        raise SignalError(f"{path}: {not_a_file(path)}")
    meta: dict[str, Any] = {}
    try:
        if path.suffix.lower() == ".parquet":
            import pyarrow.parquet as pq

            table = pq.read_table(path)
            raw = (table.schema.metadata or {}).get(b"wagon_inverse")
            if raw:
                meta = json.loads(raw)
            df = table.to_pandas()
        elif path.suffix.lower() == ".csv":
            df = pd.read_csv(path, skipinitialspace=True)
            side = path.with_suffix(".json")
            if side.is_file():
                meta = json.loads(side.read_text())
        else:
            raise SignalError(f"{path}: unknown file type (use .parquet or .csv)")
    except SignalError:
        raise
    except Exception as exc:
        raise SignalError(f"{path}: cannot read: {exc}") from None
    return layout.apply(df, meta, wagon, where=str(path))
