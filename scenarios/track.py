"""Track: left and right rail height irregularity as functions of distance.

Every track is an object with ``heights(s) -> (left, right)``, vectorised, SI (m), positive up,
left = +y. Distance s is measured along the track from the origin where the first axle stands at
t = 0. ``alignment(s)`` gives lateral irregularity where the track has it (zero otherwise).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import fra
from .errors import ScenarioError, not_a_file

SHAPES = ("cosine", "half_sine", "triangle")
BRIDGED_FRACTION = 0.01
"""Largest depth a wheel may span (concave) or rise over (convex) at a kink of a defect, as a
fraction of the defect's depth (:meth:`_IsolatedDefect.check_followable`)."""


def _bump(s: np.ndarray, start: float, length: float, shape: str) -> np.ndarray:
    """Unit-depth defect shape: 0 outside [start, start+length], 1 at its deepest."""
    u = (np.asarray(s, dtype=float) - start) / length
    inside = (u >= 0.0) & (u <= 1.0)
    if shape == "cosine":
        f = 0.5 * (1.0 - np.cos(2 * np.pi * u))
    elif shape == "half_sine":
        f = np.sin(np.pi * u)
    elif shape == "triangle":
        f = 1.0 - np.abs(2 * u - 1.0)
    else:
        raise ScenarioError(f"track.shape = {shape!r}: must be one of {SHAPES}")
    return np.where(inside, f, 0.0)


@dataclass(frozen=True)
class Track:
    """Base class. Subclasses define :meth:`heights`."""

    def heights(self, s) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover - abstract
        raise NotImplementedError

    def alignment(self, s) -> np.ndarray:
        return np.zeros_like(np.asarray(s, dtype=float))

    @property
    def extent(self) -> tuple[float, float]:
        """The stretch of track [m] where the irregularity is not zero."""
        raise NotImplementedError  # pragma: no cover

    @property
    def finest_m(self) -> float:
        """Length of the shortest feature of the irregularity [m]: a grid of :meth:`to_frame`
        samples it with at least 4 points."""
        raise NotImplementedError  # pragma: no cover

    def check_followable(self, wheel_radius: float) -> None:
        """Refuse rails that a wheel of ``wheel_radius`` [m] cannot follow with the truth's
        contact (at the rail height under the wheel centre); see the subclasses."""

    MAX_FRAME_ROWS = 20_000_000
    """Largest grid :meth:`to_frame` makes (about 1 GB as CSV)."""

    def to_frame(self, dx: float = 0.05, margin: float = 5.0):
        """Rail heights on a grid covering the irregularity: columns distance_m, left_m, right_m."""
        import pandas as pd

        a, b = self.extent
        if not dx <= self.finest_m / 4:
            raise ScenarioError(f"dx_m = {dx:g}: coarser than a quarter of the track's shortest "
                                f"feature ({self.finest_m:g} m): the grid would miss its shape; "
                                f"use at most {self.finest_m / 4:g} m")
        rows = (b - a + 2 * margin) / dx
        if not rows <= self.MAX_FRAME_ROWS:
            raise ScenarioError(f"dx_m = {dx:g}: {rows:.3g} rows over {b - a + 2 * margin:g} m, "
                                f"above the limit of {self.MAX_FRAME_ROWS:.3g}; use a larger "
                                "spacing")
        s = np.arange(a - margin, b + margin + dx / 2, dx)
        left, right = self.heights(s)
        return pd.DataFrame({"distance_m": s, "left_m": left, "right_m": right})


@dataclass(frozen=True)
class _IsolatedDefect(Track):
    """A single defect of one shape between ``start`` and ``start + length``."""

    length: float = 7.0
    depth: float = 0.020
    start: float = 30.0
    shape: str = "cosine"

    def __post_init__(self):
        _check_defect(self.length, self.depth, self.shape)

    def _unit(self, s) -> np.ndarray:
        return self.depth * _bump(s, self.start, self.length, self.shape)

    @property
    def extent(self):
        return (self.start, self.start + self.length)

    @property
    def finest_m(self):
        return self.length

    def check_followable(self, wheel_radius: float) -> None:
        """Refuse a defect that the truth's contact, at the rail height under the wheel centre,
        cannot represent for a wheel of ``wheel_radius`` [m]: a curvature above 1/R, or a
        kink whose R θ²/8 (the depth a wheel spans at a concave kink, or rises over at a convex
        one) exceeds :data:`BRIDGED_FRACTION` of the depth. A short dipped weld is such a
        defect: the real wheel spans it and touches its two edges."""
        d, L, R = self.depth, self.length, wheel_radius
        # (largest curvature [1/m], largest kink angle [rad], shortest length that passes [m])
        curvature, kink, shortest = {
            "cosine": (d / 2 * (2 * math.pi / L) ** 2, 0.0,
                       2 * math.pi * math.sqrt(d * R / 2)),
            "half_sine": (d * (math.pi / L) ** 2, math.pi * d / L,
                          max(math.pi * math.sqrt(d * R),
                              math.pi * math.sqrt(R * d / (8 * BRIDGED_FRACTION)))),
            "triangle": (0.0, 4 * d / L, 4 * math.sqrt(R * d / (8 * BRIDGED_FRACTION))),
        }[self.shape]
        if curvature > 1.0 / R or R * kink ** 2 / 8 > BRIDGED_FRACTION * d:
            why = (f"bends the rail with curvature {curvature:.3g} 1/m, above the wheel's "
                   f"1/R = {1 / R:.3g} 1/m" if curvature > 1.0 / R else
                   f"has a kink of {kink * 1e3:.3g} mrad, which the wheel spans by "
                   f"{R * kink ** 2 / 8 * 1e3:.3g} mm")
            raise ScenarioError(
                f"track.length_m = {L:g}: a {d * 1e3:g} mm {self.shape} defect this short "
                f"{why} (wheel radius {R:g} m): the truth model's contact, at the rail height "
                "under the wheel centre, does not hold there (a real wheel spans or pivots "
                f"over it); use length_m >= {shortest * 1.001:.3g} for this depth and shape")


@dataclass(frozen=True)
class TopSurfaceDip(_IsolatedDefect):
    """Case 1: both rails dip by the same shape (paper Fig. 4(a)).

    Parameters
    ----------
    length : float  Defect length [m] (paper: 7)
    depth : float  Defect depth [m], > 0 (paper: 0.020)
    start : float  Distance where the defect begins [m]
    shape : str  "cosine" (1 − cos, our reading of the paper), "half_sine" or "triangle"
    """

    def heights(self, s):
        z = -self._unit(s)
        return z, z.copy()


@dataclass(frozen=True)
class CrossLevel(_IsolatedDefect):
    """Case 2: the left rail dips and the right rail rises by the same shape at the same place
    (paper Fig. 4(b)); ``depth`` is each rail's excursion (our reading: 10 mm each)."""

    length: float = 6.0
    depth: float = 0.010

    def heights(self, s):
        z = self._unit(s)
        return -z, z


def _check_defect(length, depth, shape):
    if not (math.isfinite(length) and length > 0):
        raise ScenarioError(f"track.length_m = {length!r}: must be > 0")
    if not (math.isfinite(depth) and depth > 0):
        raise ScenarioError(f"track.depth_mm = {depth * 1e3!r}: must be > 0 (the sign is set "
                            "by the case: Case 1 dips, Case 2 dips left and rises right)")
    if shape not in SHAPES:
        raise ScenarioError(f"track.shape = {shape!r}: must be one of {SHAPES}")


@dataclass(frozen=True)
class TabulatedTrack(Track):
    """Rail heights given at distances, linearly interpolated, zero outside the table."""

    distance: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(2))
    left: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(2))
    right: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(2))
    lateral: np.ndarray | None = field(repr=False, default=None)
    name: str = "tabulated"
    interpolation: str = "cubic"
    """"cubic": a C2 spline through every row (not-a-knot ends), for tables of 4 rows or more;
    "linear": straight lines. A polygon's slope jumps at every row, and on a rigid rail with
    Hertz contact each kink is a small impact that excites the wheelset's ~200 Hz contact mode
    (FRA Class 3 at 60 km/h: maximum wheel load 196 / 213 / 220 kN at h = 5e-4 / 2.5e-4 /
    1.25e-4 s with linear interpolation; 160.7 kN at all three with the spline)."""

    def __post_init__(self):
        if self.interpolation not in ("linear", "cubic"):
            raise ScenarioError(f"track.interpolation = {self.interpolation!r}: must be "
                                "'linear' or 'cubic'")
        d = np.asarray(self.distance, dtype=float)
        for nm, arr in (("distance", d), ("left", self.left), ("right", self.right)):
            arr = np.asarray(arr, dtype=float)
            if arr.ndim != 1 or arr.size != d.size:
                raise ScenarioError(f"{self.name}: column {nm} must have {d.size} values")
            bad = np.flatnonzero(~np.isfinite(arr))
            if bad.size:
                raise ScenarioError(f"{self.name}: column {nm} has a non-finite value at row "
                                    f"{bad[0]}")
        if d.size < 2:
            raise ScenarioError(f"{self.name}: needs at least 2 rows")
        step = np.diff(d)
        if np.any(step <= 0):
            i = int(np.flatnonzero(step <= 0)[0])
            raise ScenarioError(f"{self.name}: distance must increase strictly; row {i + 1} "
                                f"({d[i + 1]} m) follows {d[i]} m")

    def _interp(self, s, values: np.ndarray) -> np.ndarray:
        s = np.asarray(s, dtype=float)
        if self.interpolation == "linear" or len(self.distance) < 4:
            return np.interp(s, self.distance, values, left=0.0, right=0.0)
        from scipy.interpolate import CubicSpline

        key = id(values)
        cache = self.__dict__.setdefault("_splines", {})
        if key not in cache:
            cache[key] = CubicSpline(np.asarray(self.distance, float), np.asarray(values, float))
        inside = (s >= self.distance[0]) & (s <= self.distance[-1])
        return np.where(inside, cache[key](np.clip(s, self.distance[0], self.distance[-1])), 0.0)

    def heights(self, s):
        return self._interp(s, self.left), self._interp(s, self.right)

    def alignment(self, s):
        if self.lateral is None:
            return super().alignment(s)
        return self._interp(s, self.lateral)

    @property
    def extent(self):
        return (float(self.distance[0]), float(self.distance[-1]))

    def check_followable(self, wheel_radius: float) -> None:
        """Refuse a table whose rails bend more sharply than 1/R (curvature of the C2 spline
        through the rows, whatever the interpolation): FRA Class 1 track reaches 0.05 1/m, a
        wheel 1/R ≈ 2 1/m; heights written in millimetres give hundreds."""
        d = np.asarray(self.distance, float)
        if d.size < 4:
            return
        from scipy.interpolate import CubicSpline

        for rail, z in (("left", self.left), ("right", self.right)):
            k = np.abs(CubicSpline(d, np.asarray(z, float))(d, 2))
            i = int(np.argmax(k))
            if k[i] > 1.0 / wheel_radius:
                raise ScenarioError(
                    f"{self.name}: the {rail} rail bends with curvature {k[i]:.3g} 1/m at "
                    f"{d[i]:g} m, above the wheel's 1/R = {1 / wheel_radius:.3g} 1/m (radius "
                    f"{wheel_radius:g} m): no wheel follows it; are the heights in metres "
                    "(a table in millimetres is 1000 times too sharp)?")

    @property
    def finest_m(self):
        """Four table rows: the shortest wavelength the table holds at 4 points per wave."""
        return 4.0 * float(np.max(np.diff(self.distance)))


def read_track_csv(path: str | Path, max_gap: float = 1.0) -> TabulatedTrack:
    """A measured track from CSV with columns distance_m, left_m, right_m (optional lateral_m).

    ``max_gap`` [m]: a larger step between rows is an error (a gap in the recording).
    """
    import pandas as pd

    path = Path(path)
    if not path.is_file():
        raise ScenarioError(f"{path}: {not_a_file(path)}")
    try:
        df = pd.read_csv(path, skipinitialspace=True)
    except Exception as exc:  # pandas raises many types for bad CSV
        raise ScenarioError(f"{path}: cannot read as CSV: {exc}") from None
    for col in ("distance_m", "left_m", "right_m"):
        if col not in df.columns:
            raise ScenarioError(f"{path}: missing column {col!r} (have {list(df.columns)})")
        df[col] = pd.to_numeric(df[col], errors="coerce")
    d = df["distance_m"].to_numpy(float)
    track = TabulatedTrack(distance=d, left=df["left_m"].to_numpy(float),
                           right=df["right_m"].to_numpy(float),
                           lateral=(pd.to_numeric(df["lateral_m"], errors="coerce").to_numpy(float)
                                    if "lateral_m" in df.columns else None),
                           name=str(path))
    gaps = np.flatnonzero(np.diff(d) > max_gap)
    if gaps.size:
        i = int(gaps[0])
        raise ScenarioError(f"{path}: gap of {d[i + 1] - d[i]:.3g} m after {d[i]} m "
                            f"(more than max_gap = {max_gap} m)")
    return track


@dataclass(frozen=True)
class RandomTrack(TabulatedTrack):
    """Random track from an FRA class spectrum, reproducible from a seed (interpolated by the
    C2 spline of :class:`TabulatedTrack`)."""

    fra_class: int = 3
    seed: int = 0


def fra_track(fra_class: int = 3, length: float = 500.0, seed: int = 0, start: float = 30.0,
              wavelength_min: float = fra.WAVELENGTH_VALID[0],
              wavelength_max: float = fra.WAVELENGTH_VALID[1], dx: float = 0.25,
              include_alignment: bool = False, taper: float = 10.0,
              crosslevel_scale: float = 1.0) -> RandomTrack:
    """Random track of FRA class ``fra_class`` beginning at ``start`` [m], ``length`` [m] long.

    Vertical profile and cross level have independent phases; left = profile + cross/2,
    right = profile − cross/2, the cross level multiplied by ``crosslevel_scale`` (1: as the
    spectrum gives it; 0: no cross level; the random numbers, hence the profile, stay the
    same). The first and last ``taper`` metres are faded in and out with a cosine ramp so that
    the wagon enters from level track.
    """
    if not (math.isfinite(crosslevel_scale) and crosslevel_scale >= 0):
        raise ScenarioError(f"track.crosslevel_scale = {crosslevel_scale!r}: must be >= 0")
    if not (math.isfinite(length) and length > 0):
        raise ScenarioError(f"track.length_m = {length!r}: must be > 0")
    if not (0 < wavelength_min < wavelength_max):
        raise ScenarioError(f"track.wavelength_min_m = {wavelength_min!r}, wavelength_max_m = "
                            f"{wavelength_max!r}: need 0 < min < max")
    if not (0 < dx <= wavelength_min / 4):
        raise ScenarioError(f"track.dx_m = {dx!r}: must be in (0, wavelength_min/4 = "
                            f"{wavelength_min / 4}]")
    fra._constants(fra_class)
    rng = np.random.default_rng(seed)
    x, prof = fra.synthesise(length, dx, fra_class, "vertical", wavelength_min, wavelength_max, rng)
    _, cross = fra.synthesise(length, dx, fra_class, "crosslevel", wavelength_min,
                              wavelength_max, rng)
    cross = cross * crosslevel_scale
    lateral = None
    if include_alignment:
        _, lateral = fra.synthesise(length, dx, fra_class, "alignment", wavelength_min,
                                    wavelength_max, rng)
    ramp = np.ones_like(x)
    if taper > 0:
        r = np.clip(np.minimum(x, x[-1] - x) / taper, 0.0, 1.0)
        ramp = 0.5 * (1 - np.cos(np.pi * r))
    left, right = (prof + cross / 2) * ramp, (prof - cross / 2) * ramp
    return RandomTrack(distance=x + start, left=left, right=right,
                       lateral=None if lateral is None else lateral * ramp,
                       name=f"FRA class {fra_class} (seed {seed})", fra_class=fra_class,
                       seed=seed)
