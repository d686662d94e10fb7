"""Measurement model: what an accelerometer chain does to a clean kinematic acceleration.

Applied to the ``acc_*`` columns of a :class:`~scenarios.signals.Signals` table, in this order:
anti-alias filtering and resampling to the sensor rate, slow drift, bias, white noise,
quantisation. Seeded, so the same model and seed give the same signals.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction

import numpy as np
import pandas as pd
from scipy import signal as sps

from .errors import ScenarioError
from .signals import Signals


@dataclass(frozen=True)
class SensorModel:
    """Parameters of the accelerometer chain.

    Parameters
    ----------
    noise_rms : float  White noise RMS [m/s²]
    bias : float  Constant offset [m/s²]
    drift_rms : float  RMS of a slow random drift [m/s²]
    drift_cutoff_hz : float  Bandwidth of the drift (first-order low-pass of white noise) [Hz]
    quantisation : float  LSB of the converter [m/s²] (0: none)
    sample_rate_hz : float or None  Output rate [Hz]; None keeps the input rate
    anti_alias : bool  Filter before resampling (polyphase FIR, zero phase)
    seed : int or None  Random seed
    """

    noise_rms: float = 0.0
    bias: float = 0.0
    drift_rms: float = 0.0
    drift_cutoff_hz: float = 0.05
    quantisation: float = 0.0
    sample_rate_hz: float | None = None
    anti_alias: bool = True
    seed: int | None = 0

    def __post_init__(self):
        for name in ("noise_rms", "drift_rms", "quantisation"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ScenarioError(f"sensors.{name} = {v!r}: must be a finite number >= 0")
        if not math.isfinite(self.bias):
            raise ScenarioError(f"sensors.bias = {self.bias!r}: must be finite")
        if not (math.isfinite(self.drift_cutoff_hz) and self.drift_cutoff_hz > 0):
            raise ScenarioError(f"sensors.drift_cutoff_hz = {self.drift_cutoff_hz!r}: must be > 0")
        if self.sample_rate_hz is not None and not (math.isfinite(self.sample_rate_hz)
                                                    and self.sample_rate_hz > 0):
            raise ScenarioError(f"sensors.sample_rate_hz = {self.sample_rate_hz!r}: must be > 0")

    @property
    def is_ideal(self) -> bool:
        return (self.noise_rms == 0 and self.bias == 0 and self.drift_rms == 0
                and self.quantisation == 0 and self.sample_rate_hz is None)

    def apply(self, signals: Signals) -> Signals:
        """Measured signals: accelerations through the sensor chain; other columns resampled
        alike (without noise) so that the table keeps one time base."""
        fs_in = signals.sample_rate
        data = signals.data
        if self.sample_rate_hz is not None and abs(self.sample_rate_hz - fs_in) > 1e-9 * fs_in:
            data = _resample(data, fs_in, self.sample_rate_hz, self.anti_alias)
        data = data.copy()
        rng = np.random.default_rng(self.seed)
        n = len(data)
        fs = self.sample_rate_hz or fs_in
        for col in [c for c in data.columns if c.startswith("acc_")]:
            x = data[col].to_numpy(float).copy()
            if self.drift_rms > 0:
                x += self.drift_rms * _coloured(rng, n, fs, self.drift_cutoff_hz)
            x += self.bias
            if self.noise_rms > 0:
                x += rng.normal(0.0, self.noise_rms, n)
            if self.quantisation > 0:
                x = self.quantisation * np.round(x / self.quantisation)
            data[col] = x
        meta = dict(signals.meta)
        meta["sensors"] = {k: getattr(self, k) for k in self.__dataclass_fields__}
        meta["sample_rate_hz"] = fs
        return Signals(data, meta)


def _coloured(rng: np.random.Generator, n: int, fs: float, fc: float) -> np.ndarray:
    """Unit-RMS first-order low-pass noise (stationary from the first sample)."""
    a = math.exp(-2 * math.pi * fc / fs)
    w = rng.normal(0.0, math.sqrt(1 - a * a), n)
    w[0] = rng.normal()
    return sps.lfilter([1.0], [1.0, -a], w, zi=[a * w[0]])[0] if n else w


def _resample(df: pd.DataFrame, fs_in: float, fs_out: float, anti_alias: bool) -> pd.DataFrame:
    ratio = Fraction(fs_out / fs_in).limit_denominator(1000)
    up, down = ratio.numerator, ratio.denominator
    if abs(up / down - fs_out / fs_in) > 1e-6 * fs_out / fs_in:
        raise ScenarioError(f"sensors.sample_rate_hz = {fs_out}: not a simple ratio of the "
                            f"simulated rate {fs_in} Hz")
    t0 = float(df["time"].iloc[0])
    out = {}
    for c in df.columns:
        if c == "time":
            continue
        x = df[c].to_numpy(float)
        if anti_alias:
            y = sps.resample_poly(x - x[0], up, down, padtype="line") + x[0]
        else:
            idx = np.arange(0, len(x) * up, down) // up
            y = x[idx[idx < len(x)]]
        out[c] = y
    n = min(len(v) for v in out.values())
    res = pd.DataFrame({"time": t0 + np.arange(n) / fs_out})
    for c, v in out.items():
        res[c] = v[:n]
    return res
