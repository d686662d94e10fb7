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
