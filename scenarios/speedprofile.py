"""The wagon's speed along a run: constant, or braking at a constant deceleration.

A run starts at ``speed_kmh``; with ``final_speed_kmh`` (lower) and ``deceleration_ms2`` it
keeps its speed up to ``braking_start_m``, brakes uniformly down to the final speed and runs on
at it. Times [s], distances [m] from the run's start (the wagon's reference point, x = 0 of the
wagon frame) and speeds [m/s], vectorised, closed form.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SpeedProfile:
    """Speed against time.

    Attributes
    ----------
    initial : float  Speed at the start [m/s]
    final : float  Speed after braking [m/s] (= ``initial``: constant speed)
    deceleration : float  Braking deceleration [m/s²] (> 0 unless constant)
    braking_start : float  Distance travelled when braking starts [m]
    """

    initial: float
    final: float | None = None
    deceleration: float = 0.0
    braking_start: float = 0.0

    def __post_init__(self):
        if self.final is None:
            object.__setattr__(self, "final", self.initial)

    @property
    def constant(self) -> bool:
        return self.final == self.initial

    @property
    def braking_time(self) -> float:
        """Time the braking starts [s]."""
        return self.braking_start / self.initial

    @property
    def braking_duration(self) -> float:
        """Time from the initial to the final speed [s]."""
        return 0.0 if self.constant else (self.initial - self.final) / self.deceleration

    @property
    def braking_distance(self) -> float:
        """Distance from the initial to the final speed [m]."""
        return 0.5 * (self.initial + self.final) * self.braking_duration

    def speed(self, t) -> np.ndarray:
        """Speed [m/s] at times t [s]."""
        t = np.asarray(t, float)
        if self.constant:
            return np.full(t.shape, self.initial)
        tau = np.clip(t - self.braking_time, 0.0, self.braking_duration)
        return self.initial - self.deceleration * tau

    def distance(self, t) -> np.ndarray:
        """Distance travelled [m] at times t [s]; exactly ``initial * t`` at constant speed."""
        t = np.asarray(t, float)
        if self.constant:
            return self.initial * t
        tb, T, v0, a = self.braking_time, self.braking_duration, self.initial, self.deceleration
        tau = np.clip(t - tb, 0.0, T)
        after = np.maximum(t - tb - T, 0.0)
        return v0 * np.minimum(t, tb) + v0 * tau - 0.5 * a * tau * tau + self.final * after

    def time_at(self, s: float) -> float:
        """Time [s] at which the wagon has travelled ``s`` [m] (s >= 0)."""
        if self.constant or s <= self.braking_start:
            return s / self.initial
        d = s - self.braking_start
        if d >= self.braking_distance:
            return (self.braking_time + self.braking_duration
                    + (d - self.braking_distance) / self.final)
        v0 = self.initial
        # v0 tau - a tau^2 / 2 = d, the smaller root, written without cancellation
        return self.braking_time + 2.0 * d / (v0 + math.sqrt(v0 * v0 - 2.0 * self.deceleration
                                                              * d))

    def to_dict(self) -> dict:
        """The profile in the run file's units (km/h, m/s², m)."""
        return {"speed_kmh": self.initial * 3.6, "final_speed_kmh": self.final * 3.6,
                "deceleration_ms2": self.deceleration, "braking_start_m": self.braking_start}
