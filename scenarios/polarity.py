"""Inverted accelerometers found from the redundancy of rigid-body motion.

An accelerometer mounted upside down, or wired with its polarity reversed, reads −a where a is
the motion: every force computed from it is wrong, and no single-channel check (mean, RMS,
clipping) can tell. Where a body carries more readings than its rigid motion has degrees of
freedom, the readings must agree with one rigid motion: readings Y = S q (rows of S: what each
axis measures of the motion q), so the residual Y (I − S S⁺)ᵀ is zero up to noise and flexure.
An inverted axis j breaks that: its own reading is off by −2 a_j. Reversing axis j back brings
the residual down to noise; reversing any correct axis adds 2 a_j to it. So an axis is called
inverted when the readings with its sign reversed fit a rigid motion :data:`FLIP_GAIN` times
better than as given, and the residual as given is at least :data:`MIN_RESIDUAL_FRACTION` of the
readings: a comparison of the data with themselves, not a threshold on any one run.

The test runs below :data:`BAND_HZ` (block means over :data:`BLOCK_S`, a cheap low-pass), where
a freight car body is rigid (its first flexural and torsional modes lie above about 8 Hz and
are lightly excited), and a sideframe moves with its two axleboxes (the primary pads and Hertz
contacts put the wheelset–sideframe modes near 100 Hz). Two axes whose reversals explain the
residual equally well (a symmetric excitation: Case 1's left and right readings are equal) are
named together.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

BLOCK_S = 0.02
"""Length of the block means the test runs on [s]: a boxcar low-pass, −3 dB near 22 Hz, first
null at 50 Hz."""

BAND_HZ = 0.443 / BLOCK_S
"""The boxcar's −3 dB frequency [Hz], quoted in messages."""

FLIP_GAIN = 4.0
"""An axis is inverted when reversing its sign divides the rigid-motion residual's RMS by at
least this (a correct axis reversed multiplies it instead)."""

MIN_RESIDUAL_FRACTION = 0.25
"""... and the residual as given is at least this fraction of the readings' RMS (below, the
readings agree with a rigid motion well enough; noise alone never reaches it in this band)."""

MIN_REDUNDANCY = 0.05
"""An axis whose residual-space weight (I − S S⁺)_jj is below this is not checked by the
others (the body's other readings do not determine what it should read)."""

AMBIGUITY = 1.5
"""Reversals whose residuals are within this factor of the best are named together."""


@dataclass(frozen=True)
class Inversion:
    """An inverted axis (or a set of equally likely ones) and the figures that show it."""

    columns: tuple[str, ...]
    residual_as_given: float      # RMS of the rigid-motion residual / RMS of the readings
    residual_reversed: float      # the same with the named axis reversed (the best one)

    def describe(self, body: str) -> str:
        which = (repr(self.columns[0]) if len(self.columns) == 1 else
                 "one of " + ", ".join(repr(c) for c in self.columns))
        return (f"{which} reads inverted: below {BAND_HZ:.0f} Hz the readings of {body} fit "
                f"one rigid motion within {100 * self.residual_reversed:.1f} % with its sign "
                f"reversed, against {100 * self.residual_as_given:.1f} % as given (a sensor "
                "mounted upside down or wired with reversed polarity: correct the column, or "
                "give its direction as '-z' in a sensor layout)")


def block_means(y: np.ndarray, dt: float) -> np.ndarray:
    """Means of consecutive blocks of :data:`BLOCK_S` of each column, about their mean."""
    y = np.asarray(y, dtype=float)
    m = max(1, int(round(BLOCK_S / dt)))
    n = (y.shape[0] // m) * m
    b = y[:n].reshape(n // m, m, -1).mean(axis=1)
    return b - b.mean(axis=0)


def find_inversion(y: np.ndarray, design: np.ndarray, columns, dt: float) -> Inversion | None:
    """The inverted axis among readings ``y`` (n, m) [m/s²] of one rigid motion, ``design`` (m,
    k) what each axis measures of it; None if every axis agrees or the test cannot tell."""
    S = np.asarray(design, dtype=float)
    P = np.eye(S.shape[0]) - S @ np.linalg.pinv(S, rcond=1e-9)
    checked = [j for j in range(S.shape[0]) if P[j, j] > MIN_REDUNDANCY]
    b = block_means(y, dt)
    if not checked or b.shape[0] < 8:
        return None
    scale = float(np.sqrt(np.mean(b ** 2)))
    if not scale > 0:
        return None
    r = b @ P.T
    e0 = float(np.sqrt(np.mean(r ** 2)))
    if e0 < MIN_RESIDUAL_FRACTION * scale:
        return None
    # reversing axis j changes the residual by −2 b_j P_j (P's column j)
    e = {j: float(np.sqrt(np.mean((r - 2.0 * np.outer(b[:, j], P[:, j])) ** 2)))
         for j in checked}
    best = min(e.values())
    if best * FLIP_GAIN > e0:
        return None
    names = tuple(columns[j] for j in checked if e[j] <= AMBIGUITY * max(best, 1e-3 * e0))
    return Inversion(names, e0 / scale, best / scale)


def rectangle_design() -> np.ndarray:
    """Vertical readings at the four corners b1l, b1r, b2l, b2r of a rectangle of a rigid body:
    bounce, pitch, roll (corner (±1, ±1); the residual space, (1, −1, −1, 1), is the same for
    any rectangle)."""
    return np.array([[1.0, 1.0, 1.0], [1.0, 1.0, -1.0], [1.0, -1.0, 1.0], [1.0, -1.0, -1.0]])


def sideframe_axlebox_design() -> np.ndarray:
    """Vertical readings of a sideframe at its centre and of its two axleboxes, one axle
    spacing apart: heave and pitch of the sideframe with its axleboxes (residual space
    (2, −1, −1), whatever the spacing)."""
    return np.array([[1.0, 0.0], [1.0, 1.0], [1.0, -1.0]])
