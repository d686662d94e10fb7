"""What the wheels see of a track: rail heights and alignment as smooth functions of distance.

Closed-form tracks (Case 1, Case 2) are used as they are. A tabulated track (measured, or an FRA
random track synthesised on a 0.25 m grid) is a polygon under ``np.interp``: its slope jumps at
every row, and on a rigid rail with Hertz contact each kink is a small impact that excites the
wheelset's 200 Hz contact mode. The wheel-rail peaks then depend on the time step (FRA Class 3 at
60 km/h: maximum wheel load 196 / 213 / 220 kN at h = 5e-4 / 2.5e-4 / 1.25e-4 s). The forward
model therefore passes a table through a C² cubic spline (not-a-knot ends, zero outside the
table as the track defines), which keeps every row's value and removes the kinks.
"""
from __future__ import annotations

import numpy as np

from scenarios.track import TabulatedTrack, Track


class RailInput:
    """``heights(s) -> (left, right)`` and ``alignment(s)`` [m] for the forward model."""

    def __init__(self, track: Track):
        self.track = track
        self._splines = None
        if isinstance(track, TabulatedTrack) and len(track.distance) >= 4:
            from scipy.interpolate import CubicSpline

            d = np.asarray(track.distance, float)
            cols = [track.left, track.right,
                    track.lateral if track.lateral is not None else np.zeros_like(d)]
            self._splines = [CubicSpline(d, np.asarray(c, float)) for c in cols]
            self._range = (d[0], d[-1])

    def _eval(self, i: int, s) -> np.ndarray:
        s = np.asarray(s, float)
        a, b = self._range
        inside = (s >= a) & (s <= b)
        return np.where(inside, self._splines[i](np.clip(s, a, b)), 0.0)

    def heights(self, s):
        if self._splines is None:
            return self.track.heights(s)
        return self._eval(0, s), self._eval(1, s)

    def alignment(self, s):
        if self._splines is None:
            return self.track.alignment(s)
        return self._eval(2, s)
