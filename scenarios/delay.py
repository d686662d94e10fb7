"""Reading a uniformly sampled channel late or early by any number of samples, integer or not:
the fractional part by a windowed-sinc interpolator, exact to 1e-4 of a sine's amplitude up to
0.4 of the sample rate (``tests/test_delay.py``): a wheelset's ring on its contact, ~190 Hz at
1 kHz, keeps its amplitude and phase, where a straight line between samples is off by 11 % of
it."""
from __future__ import annotations

import math

import numpy as np

TAPS = 32
"""Length of the fractional-delay filter (samples): 16 each side of the point read."""

KAISER_BETA = 8.0
"""Shape of the filter's Kaiser window (sine error 7e-5 at 0.4 of the rate, 4e-2 at 0.45)."""


def fractional_kernel(frac: float) -> np.ndarray:
    """The filter reading a signal ``frac`` (0 ≤ frac < 1) samples after each sample: taps for
    samples −TAPS/2 + 1 … TAPS/2 about it, summing to one (a constant passes unchanged)."""
    k = np.arange(-TAPS // 2 + 1, TAPS // 2 + 1, dtype=float)
    h = np.sinc(k - frac) * np.kaiser(TAPS, KAISER_BETA)
    return h / h.sum()


def read_late(x: np.ndarray, shift: float) -> np.ndarray:
    """``x`` read ``shift`` samples later (y[i] = x(i + shift); negative: earlier), its first and
    last values held beyond its ends. An integer shift moves the samples exactly."""
    x = np.asarray(x, dtype=float)
    n = x.size
    whole = math.floor(shift)
    frac = float(shift - whole)
    if frac < 1e-9 or frac > 1.0 - 1e-9:
        whole += round(frac)
        idx = np.clip(np.arange(n) + whole, 0, n - 1)
        return x[idx]
    half = TAPS // 2
    # every sample the filter reads for y[0 … n-1], ends held
    idx = np.clip(np.arange(-half + 1, n + half) + whole, 0, n - 1)
    h = fractional_kernel(frac)
    return np.convolve(x[idx], h[::-1], mode="valid")
