"""What a method is given: the measured columns it needs, extracted once into an explicit object.

:func:`inverse.invert` builds one :class:`Inputs` per call from the user's
:class:`~scenarios.signals.Signals` table (after the checks) and passes it to the method's
``estimate``; nothing about the call is kept anywhere else.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Mapping

import numpy as np

from scenarios import channels as ch
from scenarios.errors import ScenarioError, SignalError
from scenarios.signals import Signals, meta_number

from .integration import line_slope, lowpass
from .reductions import detrended


@dataclass(frozen=True)
class Inputs:
    """The measured inputs of one inversion.

    Attributes
    ----------
    time : array (n,)  [s], uniform
    dt : float  Sample step [s]
    speed_ms : float  Wagon speed [m/s]: the mean over the record when it varies
    columns : mapping  channel name -> array (n,) of every column the method may use (finite)
    lateral : bool  The lateral accelerations are present and used
    carbody_sensor_height_m : float  Height of the car-body accelerometers above rail [m]
    meta : mapping  The table's metadata (read only)
    speed_series_ms : array (n,) or None  Speed at each sample [m/s], where the table has a
        ``speed_kmh`` column (a record whose speed varies); None: ``speed_ms`` throughout
    record_slowest_ms : float or None  The whole record's slowest speed [m/s] where this table
        is a window of it (:data:`inverse.registry.RECORD_SPEED_KEY`); None: this table's own
    distance_start_m : float  Distance run from the record's first row to this table's [m]
    speed_info : mapping or None  Where the speed came from when not as told (``speed_source``
        "bogies": the factor, the told and the used speed)
    alignment : mapping or None  channel -> delay [s] its readings were taken late by (``align``
        "measured": read at t + delay), where any was
    """

    time: np.ndarray
    dt: float
    speed_ms: float
    columns: Mapping[str, np.ndarray]
    lateral: bool = False
    carbody_sensor_height_m: float = ch.CARBODY_SENSOR_HEIGHT_M
    meta: Mapping[str, Any] = field(default_factory=dict)
    speed_series_ms: np.ndarray | None = None
    record_slowest_ms: float | None = None
    distance_start_m: float = 0.0
    speed_info: Mapping[str, Any] | None = None
    alignment: Mapping[str, float] | None = None

    @property
    def n(self) -> int:
        return self.time.shape[0]

    def speed_at_samples(self) -> np.ndarray:
        """Speed at each sample [m/s] (n,): the column, else ``speed_ms`` throughout."""
        if self.speed_series_ms is None:
            return np.full(self.n, self.speed_ms)
        return self.speed_series_ms

    def distance_m(self) -> np.ndarray | None:
        """Distance run at each sample [m] (n,) from the record's first row (``distance_start_m``
        at this table's first row), where the speed varies (the speed column integrated,
        trapezoidal rule); None at constant speed."""
        if self.speed_series_ms is None:
            return None
        return trapezoid_distance(self.speed_series_ms, self.dt, self.distance_start_m)

    @property
    def slowest_speed_ms(self) -> float:
        """The lowest speed of the record [m/s] (``speed_ms`` at constant speed; the whole
        record's where this table is a window of it)."""
        if self.speed_series_ms is None:
            return self.speed_ms
        if self.record_slowest_ms is not None:
            return self.record_slowest_ms
        return float(np.min(self.speed_series_ms))

    def block(self, names) -> np.ndarray:
        """Columns ``names`` as an (n, k) array, in that order."""
        try:
            return np.column_stack([self.columns[n] for n in names])
        except KeyError as e:
            raise SignalError(f"column {e.args[0]!r} is missing") from None

    def __contains__(self, name: str) -> bool:
        return name in self.columns

    @classmethod
    def from_signals(cls, signals: Signals, names, dt: float, speed_ms: float,
                     lateral: bool = False,
                     carbody_sensor_height_m: float | None = None) -> "Inputs":
        """Take ``names`` (those present) from ``signals`` once, as read-only float64 views of
        the table's columns (no copy where a column is float64 already).

        ``carbody_sensor_height_m``: the argument, else the metadata key of the same name, else
        :data:`scenarios.channels.CARBODY_SENSOR_HEIGHT_M`."""
        cols = {n: column_view(signals, n) for n in dict.fromkeys(names) if n in signals}
        height = carbody_sensor_height_m
        where = "carbody_sensor_height_m"
        if height is None:
            height = signals.meta.get("carbody_sensor_height_m", ch.CARBODY_SENSOR_HEIGHT_M)
            where = "metadata carbody_sensor_height_m"
        height = meta_number(height, where, ScenarioError)
        if not (np.isfinite(height) and 0.0 <= height <= 5.0):
            raise ScenarioError(f"{where} = {height!r}: must be a height above rail in "
                                "[0, 5] m")
        record = record_speed(signals.meta)
        return cls(column_view(signals, "time"), float(dt), float(speed_ms), MappingProxyType(cols),
                   bool(lateral), height, MappingProxyType(dict(signals.meta)),
                   _speed_column(signals),
                   None if record is None else record["slowest_kmh"] / 3.6,
                   0.0 if record is None else record["distance_m"])


def trapezoid_distance(v: np.ndarray, dt: float, start: float = 0.0) -> np.ndarray:
    """Distance [m] at each sample of the speed ``v`` [m/s] (n,) sampled every ``dt`` [s], from
    ``start`` at the first (the trapezoidal rule)."""
    return start + np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * dt)])


def record_speed(meta: Mapping[str, Any]) -> dict[str, float] | None:
    """The whole record's speed given to a window (:data:`inverse.registry.RECORD_SPEED_KEY`),
    checked: ``mean_kmh`` and ``slowest_kmh`` in (0, 200], ``distance_m`` finite; None if the
    metadata has none."""
    from .registry import RECORD_SPEED_KEY

    record = meta.get(RECORD_SPEED_KEY)
    if record is None:
        return None
    try:
        out = {k: meta_number(record[k], k) for k in ("mean_kmh", "slowest_kmh", "distance_m")}
    except (TypeError, KeyError, ValueError, SignalError):
        raise SignalError(f"metadata {RECORD_SPEED_KEY} = {record!r}: must give mean_kmh, "
                          "slowest_kmh [km/h] and distance_m [m] as numbers") from None
    if not (0 < out["slowest_kmh"] <= out["mean_kmh"] <= 200 and np.isfinite(out["distance_m"])):
        raise SignalError(f"metadata {RECORD_SPEED_KEY} = {record!r}: needs 0 < slowest_kmh <= "
                          "mean_kmh <= 200 and a finite distance_m")
    return out


def column_view(signals: Signals, name: str) -> np.ndarray:
    """Column ``name`` of ``signals`` as a read-only float64 array (n,): a view of the table's
    own memory where it is float64 already (contiguous or not), a converted copy otherwise.
    Read only, so that no step of a method can write into the user's table."""
    values = signals.data[name].to_numpy(dtype=np.float64, copy=False).view()
    values.flags.writeable = False
    return values


MAX_SPEED_CHANGE_MS2 = 5.0
"""The fastest a ``speed_kmh`` column may change [m/s²], over :data:`SPEED_CHANGE_WINDOW_S`.
A freight train's emergency braking decelerates it by about 1-1.5 m/s² and no traction
accelerates it faster; 5 m/s² (a run file's largest ``deceleration_ms2`` too) leaves a wide
margin for an odometer's noise and steps. A
column that changes faster is not the wagon's speed (a unit or logging fault, or two
records joined), and every force that depends on the speed would follow it."""

SPEED_CHANGE_WINDOW_S = 0.5
"""The speed column's change is that of its means over two adjacent windows this long [s]:
an odometer's quantisation and noise average out, a step does not."""


def _speed_column(signals: Signals) -> np.ndarray | None:
    """The ``speed_kmh`` column in m/s (None if the table has none or it is constant); every
    sample finite and > 0, and changing no faster than :data:`MAX_SPEED_CHANGE_MS2`, or an
    error naming the first sample that is not."""
    if "speed_kmh" not in signals:
        return None
    v = signals.data["speed_kmh"].to_numpy(dtype=float)
    bad = np.flatnonzero(~(np.isfinite(v) & (v > 0)))
    if bad.size:
        i = int(bad[0])
        raise SignalError(f"column 'speed_kmh' = {float(v[i])!r} at t = {signals.time[i]:.4g} s: "
                          "must be a finite speed > 0 [km/h]")
    if np.all(v == v[0]):
        return None             # constant: as a speed given once
    _check_speed_change(v / 3.6, signals.time)
    return np.ascontiguousarray(v / 3.6)


def _check_speed_change(v: np.ndarray, t: np.ndarray) -> None:
    """Refuse a speed [m/s] that changes faster than :data:`MAX_SPEED_CHANGE_MS2`
    (:class:`SpeedChangeCheck` over the whole column)."""
    check = SpeedChangeCheck()
    check.add(v, t)
    check.finish()


class SpeedChangeCheck:
    """The speed column's rate of change, fed block by block (a file read in chunks): the mean
    over one window of :data:`SPEED_CHANGE_WINDOW_S` against the next window's, the record's
    halves if it is shorter; a :class:`SignalError` naming the row, the time and the implied
    deceleration where it exceeds :data:`MAX_SPEED_CHANGE_MS2`. Holds two windows of samples."""

    def __init__(self):
        self.v = np.empty(0)
        self.t = np.empty(0)
        self.row0 = 0            # the row of self.v[0]
        self.w = None            # window [samples], from the first two time stamps
        self.checked = False

    def add(self, v_ms: np.ndarray, t: np.ndarray) -> None:
        self.v = np.concatenate([self.v, np.asarray(v_ms, dtype=float)])
        self.t = np.concatenate([self.t, np.asarray(t, dtype=float)])
        if self.w is None and self.t.size >= 2:
            dt = float(self.t[1] - self.t[0])
            self.w = max(int(round(SPEED_CHANGE_WINDOW_S / dt)), 1) if dt > 0 else None
        if self.w is not None and self.v.size >= 2 * self.w:
            self._scan(self.w)
            self.checked = True
            keep = 2 * self.w - 1
            self.row0 += self.v.size - keep
            self.v, self.t = self.v[-keep:], self.t[-keep:]

    def finish(self) -> None:
        """A record shorter than two windows: its two halves."""
        if not self.checked and self.v.size >= 4:
            self._scan(self.v.size // 2)

    def _scan(self, w: int) -> None:
        v, t = self.v, self.t
        dt = float(t[-1] - t[0]) / (t.size - 1)
        c = np.concatenate(([0.0], np.cumsum(v)))
        mean = (c[w:] - c[:-w]) / w                  # mean[i]: samples i .. i+w-1
        rate = (mean[w:] - mean[:-w]) / (w * dt)     # window i+w against window i
        i = int(np.argmax(np.abs(rate)))
        if abs(rate[i]) > MAX_SPEED_CHANGE_MS2 * (1 + 1e-9):   # a run's own limit passes
            k = i + w                                # the first sample of the later window
            raise SignalError(
                f"column 'speed_kmh' changes from {mean[i] * 3.6:.4g} to {mean[k] * 3.6:.4g} "
                f"km/h within {w * dt:.3g} s at t = {t[k]:.4g} s (row {self.row0 + k}): a "
                f"{'deceleration' if rate[i] < 0 else 'acceleration'} of {abs(rate[i]):.3g} "
                f"m/s², above the {MAX_SPEED_CHANGE_MS2:g} m/s² no train reaches (emergency "
                "braking is about 1.5): not the wagon's speed")


def accelerations(inputs: Inputs, names, lowpass_hz: float | None = None,
                  detrend: bool = False) -> np.ndarray:
    """Accelerations ``names`` (n, k) as a method uses them: low-passed (zero phase) if
    ``lowpass_hz``, and with the straight line fitted to the record taken off if ``detrend``.

    Detrending is for the car-body accelerations where they enter a force directly (rigid body,
    eq. (13)): an accelerometer bias or slow drift would otherwise become a force error, while a
    kinematic acceleration averages to zero over a record that starts and ends at the same
    speed (the static part of the forces comes from gravity)."""
    a = inputs.block(names)
    if lowpass_hz is not None:
        a = lowpass(a, inputs.dt, lowpass_hz)
    if detrend:
        a = detrend_linear(a)
    return a


def detrend_linear(a: np.ndarray) -> np.ndarray:
    """``a`` (n, k) less the straight line fitted to each column by least squares (as
    ``scipy.signal.detrend(a, axis=0)``, in closed form: the mean and the slope about the
    record's middle) [same units as a]."""
    a = np.asarray(a, dtype=float)
    return detrended(a, line_slope(a))
