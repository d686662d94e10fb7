"""Datasets with a fast stand-in for the truth model: reproducibility, resume after a kill,
damaged files, failures, bad sweeps, loading, windows and the split.

The stand-in (``fake_simulate``) maps a run to signals the way the truth model would in shape:
the track under each wheel drives the wheel loads, accelerations follow from the track, so a
different track seed gives different signals. Tests with the real forward model are in
``test_dataset_forward.py``.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from scenarios import channels
from scenarios.errors import ScenarioError, SimulationError
from scenarios.runs import parse_sweep
from scenarios.signals import Signals
from validation import datasets
from validation.cli import main as cli_main

HERE = Path(__file__).parent
ROOT = HERE.parent
FAKE = "test_dataset:fake_simulate"


def fake_simulate(run, *, progress=False):
    """Truth-model stand-in: same interface as ``forward.simulate``. Fails (as a diverging
    simulation would) above 150 km/h; sleeps ``FAKE_SIM_SLEEP_S`` seconds per run."""
    time.sleep(float(os.environ.get("FAKE_SIM_SLEEP_S", "0")))
    if run.speed_kmh > 150:
        raise SimulationError(f"diverged at t = 0.1 s (speed_kmh = {run.speed_kmh})")
    wagon, track = run.build_wagon(), run.build_track()
    duration = run.resolved_duration(wagon, track)
    t = np.arange(int(round(duration * run.output_rate_hz)) + 1) / run.output_rate_hz
    q0 = wagon.static_wheel_load
    data = {"time": t}
    for k, w in enumerate(channels.WHEELS):
        s = run.speed * t + wagon.axle_x[k // 2]
        left, right = track.heights(s)
        z = left if w.endswith("l") else right
        data[f"track_z_{w}"] = z
        data[f"force_wr_z_{w}"] = q0 * (1 + 2e3 * np.gradient(np.gradient(z, t), t) / 9.81 / 50)
    for i, p in enumerate(channels.BOGIE_SIDES):
        z = data[f"track_z_w{2 * (i // 2) + 1}{p[-1]}"]
        acc = np.gradient(np.gradient(z, t), t)
        data[f"acc_sideframe_z_{p}"] = acc
        data[f"acc_carbody_z_{p}"] = 0.3 * acc
    return Signals(pd.DataFrame(data), {"speed_kmh": run.speed_kmh, "model": "fake"})


def sweep_dict(seed=7, speeds=(40.0, 60.0), **base_changes):
    base = {"name": "t", "duration_s": 1.0, "output_rate_hz": 200.0,
            "track": {"kind": "fra", "fra_class": 4, "length_m": 40.0, "start_m": 2.0},
            "sensors": {"noise_rms": 0.05}}
    base.update(base_changes)
    return {"sweep": {"name": "tiny", "seed": seed}, "base": base,
            "axes": {"speed_kmh": list(speeds), "wagon.load": ["loaded", "empty"]}}


def build(tmp, data=None, **kw):
    kw.setdefault("workers", 1)
    kw.setdefault("progress", False)
    return datasets.build(parse_sweep(data or sweep_dict()), tmp, simulate=FAKE, **kw)


def arrays(folder):
    return {rid: f for rid, f in datasets.load(folder).items()}
