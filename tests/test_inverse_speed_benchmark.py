"""The inverse speed benchmark's long record: ``--tile N`` tiles the record forwards and
time-reversed in turn on one uniform time base."""
import importlib.util
import os
from pathlib import Path

import numpy as np
import pandas as pd

from scenarios.signals import Signals

ROOT = Path(__file__).resolve().parents[1]


def _benchmark(monkeypatch):
    # the module sets BLAS threads in os.environ at import: keep that out of the other tests
    monkeypatch.setattr(os, "environ", dict(os.environ))
    spec = importlib.util.spec_from_file_location("inverse_speed",
                                                  ROOT / "benchmarks" / "inverse_speed.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_tiled_record_runs_forwards_then_reversed_on_one_time_base(monkeypatch):
    bench = _benchmark(monkeypatch)
    assert os.environ["OPENBLAS_NUM_THREADS"] == "1"
    n = 50
    t = 0.2 + 1e-3 * np.arange(n)
    sig = Signals(pd.DataFrame({"time": t, "acc_carbody_z_b1l": np.sin(t)}), {"speed_kmh": 60.0})
    long = bench.tiled(sig, 3)
    x = long.data["acc_carbody_z_b1l"].to_numpy()
    assert len(long.data) == 3 * n and long.meta == sig.meta
    np.testing.assert_allclose(np.diff(long.time), 1e-3, rtol=1e-9)
    assert long.time[0] == t[0]
    np.testing.assert_array_equal(x[:n], np.sin(t))
    np.testing.assert_array_equal(x[n:2 * n], np.sin(t)[::-1])      # continuous at the join
    np.testing.assert_array_equal(x[2 * n:], np.sin(t))


def test_baseline_worker_times_each_run_and_returns_its_estimates(monkeypatch, quiet_run):
    """The baseline's worker (here: this repository's own code) times one run per request by
    its process's CPU time, returns the estimates of the runs it made, and runs a
    configuration whose options its code does not know with the method's defaults."""
    import inverse

    bench = _benchmark(monkeypatch)
    sig = quiet_run(duration_s=1.5)
    configs = [("equilibrium", {}, "a"), ("equilibrium", {"no_such_option": 1}, "b")]
    base = bench.Baseline(str(ROOT), sig, sig, configs)
    times = [base.run(0), base.run(1), base.run(0)]
    out = base.close()
    assert all(t > 0 for t in times)
    assert out[0][1] is True and out[1][1] is False
    own = inverse.invert(sig, "equilibrium").forces.data
    for j in (0, 1):
        pd.testing.assert_frame_equal(out[j][0], own)
