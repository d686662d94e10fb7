"""Fixtures and helpers shared by the test files (pytest finds them here; no test imports a
helper module)."""
import importlib.util

import numpy as np
import pandas as pd
import pytest

from scenarios import channels as ch
from scenarios.signals import Signals
from scenarios.wagon import WagonParameters


def pytest_configure(config):
    config.addinivalue_line("markers", "dask: needs the optional dask extra (skipped without it; "
                                       "the CI installs .[test,dask])")


def pytest_collection_modifyitems(config, items):
    if importlib.util.find_spec("dask") is not None and \
            importlib.util.find_spec("distributed") is not None:
        return
    skip = pytest.mark.skip(reason="the dask extra is not installed (pip install -e '.[dask]')")
    for item in items:
        if item.get_closest_marker("dask") is not None:
            item.add_marker(skip)


@pytest.fixture
def wagon():
    return WagonParameters()


@pytest.fixture
def empty_wagon():
    return WagonParameters(load="empty")


def _quiet_run(duration_s=2.0, rate_hz=1000.0, speed_kmh=60.0, load="loaded", columns=None):
    """Every acceleration and rail height zero: the wagon standing still in its static state."""
    n = int(round(duration_s * rate_hz)) + 1
    data = {"time": np.arange(n) / rate_hz}
    for c in columns or (ch.ACCELERATIONS + ch.TRACK_Z):
        data[c] = np.zeros(n)
    meta = {"load": load} if load is not None else {}
    if speed_kmh is not None:
        meta["speed_kmh"] = speed_kmh
    return Signals(pd.DataFrame(data), meta)


@pytest.fixture
def quiet_run():
    """A maker of synthetic tables of a wagon at rest (no truth model needed):
    ``quiet_run(duration_s=2.0, rate_hz=1000.0, speed_kmh=60.0, load="loaded", columns=None)``."""
    return _quiet_run


def _simulated(name, **changes):
    from forward.simulation import simulate_model
    from scenarios.runs import load_run

    run = load_run(name)
    return simulate_model(run.with_changes(**changes) if changes else run)


@pytest.fixture(scope="session")
def joint():
    """The robustness suite's dipped joint at its speed (Case 1's dip made a 5 m, 15 mm
    triangle, 30 km/h: its kinks ring the wheelsets on their Hertz contacts), simulated."""
    from validation.robustness import Case

    from forward.simulation import simulate_model

    return simulate_model(Case("joint", speed_kmh=30.0).run())[1]


@pytest.fixture(scope="session")
def kink():
    """Case 2's cross level made a triangle, 8 m long and 12 mm high, at 40 km/h: its kinks
    roll each wheelset abruptly (its roll rings at ~250 Hz on the Hertz contacts), simulated."""
    from scenarios.runs import load_run

    from forward.simulation import simulate_model

    run = load_run("case2").with_changes(**{"track.length_m": 8.0, "track.depth_mm": 12.0,
                                            "track.shape": "triangle", "speed_kmh": 40.0,
                                            "name": "kink"})
    return simulate_model(run)[1]


@pytest.fixture(scope="session")
def joint_stiff_pads():
    """The same with the primary pads twice as stiff as the nominal wagon's."""
    from validation.robustness import Case

    from forward.simulation import simulate_model

    run = Case("joint", speed_kmh=30.0).run()
    return simulate_model(run.with_changes(**{
        "wagon.overrides": {"primary_vertical_stiffness": 2.0e8}}))[1]


@pytest.fixture(scope="session")
def case1_model():
    """(WagonModel, Signals) of Case 1 of the paper (isolated dip, loaded, 60 km/h), simulated
    once per test session for every test file."""
    return _simulated("case1")


@pytest.fixture(scope="session")
def case2_model():
    """(WagonModel, Signals) of Case 2 (cross level, loaded, 60 km/h), once per session."""
    return _simulated("case2")


@pytest.fixture(scope="session")
def case2_empty_model():
    return _simulated("case2", **{"wagon.load": "empty"})


@pytest.fixture(scope="session")
def case1(case1_model):
    """The true signals of Case 1 (see ``case1_model``)."""
    return case1_model[1]


@pytest.fixture(scope="session")
def case2(case2_model):
    return case2_model[1]


@pytest.fixture(scope="session")
def case2_empty(case2_empty_model):
    return case2_empty_model[1]


def _fra_run(duration_s=24.0, speed_kmh=60.0, seed=1):
    """Measured-like signals of a wagon running over an FRA class 4 track (no truth model):
    the rail heights under each wheel, the axleboxes and sideframes following them (the
    sideframe at the mean of its two axles), the rigid car body bouncing, pitching and rolling on
    a 2 Hz, 20 % damped suspension, lateral accelerations from band-limited noise (the
    same for both sideframes of a bogie)."""
    from scipy import signal as sps

    from scenarios.track import fra_track

    w = WagonParameters()
    rate = 1000.0
    t = np.arange(int(duration_s * rate) + 1) / rate
    v = speed_kmh / 3.6
    track = fra_track(4, length=v * duration_s + 20.0, seed=seed, start=20.0)
    data = {"time": t}
    rails = {}
    for j, x in enumerate(w.axle_x):
        left, right = track.heights(v * t + x)
        rails[f"w{j + 1}l"], rails[f"w{j + 1}r"] = left, right

    def acc(z):
        return np.gradient(np.gradient(z, t), t)

    for name in ch.WHEELS:
        data[f"track_z_{name}"] = rails[name]
        data[f"acc_axlebox_z_{name}"] = acc(rails[name])
    wn = 2 * np.pi * 2.0
    body = sps.bilinear([wn * wn], [1.0, 2 * 0.2 * wn, wn * wn], fs=rate)
    z_sf = {f"b{b}{s}": 0.5 * (rails[f"w{2 * b - 1}{s}"] + rails[f"w{2 * b}{s}"])
            for b in (1, 2) for s in "lr"}
    roll = sps.lfilter(*body, 0.25 * (z_sf["b1l"] - z_sf["b1r"] + z_sf["b2l"] - z_sf["b2r"]))
    for b in (1, 2):
        bounce = sps.lfilter(*body, 0.5 * (z_sf[f"b{b}l"] + z_sf[f"b{b}r"]))
        for s, sign in (("l", 1.0), ("r", -1.0)):
            data[f"acc_sideframe_z_b{b}{s}"] = acc(z_sf[f"b{b}{s}"])
            data[f"acc_carbody_z_b{b}{s}"] = acc(bounce + sign * roll)
    rng = np.random.default_rng(seed)
    sos = sps.butter(2, 5.0 / (rate / 2), output="sos")
    for b in ch.BOGIES:
        # the two sideframes of a bogie move sideways together (their wheelsets join them)
        data[f"acc_carbody_y_{b}"] = 0.5 * sps.sosfilt(sos, rng.standard_normal(t.size))
        data[f"acc_sideframe_y_{b}l"] = data[f"acc_sideframe_y_{b}r"] = 0.5 * sps.sosfilt(
            sos, rng.standard_normal(t.size))
    return Signals(pd.DataFrame(data), {"speed_kmh": speed_kmh, "load": "loaded"})


@pytest.fixture(scope="session")
def fra_run():
    """A maker of measured-like tables on an FRA class 4 track (no truth model needed):
    ``fra_run(duration_s=24.0, speed_kmh=60.0, seed=1)``."""
    return _fra_run
