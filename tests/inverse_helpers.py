"""Synthetic signal tables for the inverse tests (no truth model needed)."""
import numpy as np
import pandas as pd

from scenarios import channels as ch
from scenarios.signals import Signals


def quiet_run(duration_s=2.0, rate_hz=1000.0, speed_kmh=60.0, load="loaded", columns=None):
    """Every acceleration and rail height zero: the wagon standing still in its static state."""
    n = int(round(duration_s * rate_hz)) + 1
    data = {"time": np.arange(n) / rate_hz}
    for c in columns or (ch.ACCELERATIONS + ch.TRACK_Z):
        data[c] = np.zeros(n)
    meta = {"load": load}
    if speed_kmh is not None:
        meta["speed_kmh"] = speed_kmh
    return Signals(pd.DataFrame(data), meta)
