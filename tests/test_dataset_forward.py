"""Datasets with the real truth model (Exudyn), on short runs: what the stand-in tests cannot
show, that the forward model's signals go through the pipeline, that a Dask cluster and the
process pool give the same arrays, and that a killed build resumes."""
from __future__ import annotations

import os
import signal
import time

import numpy as np
import pandas as pd
import pytest

from scenarios import channels
from scenarios.runs import parse_sweep
from scenarios.signals import Signals
from validation import datasets

from test_dataset import _wait_for_files, cli, write_sweep


def short_sweep(seed=3):
    """Four 1 s runs: the Case 1 dip (starting 2 m ahead) and a short FRA class 4 track."""
    return {"sweep": {"name": "fwd", "seed": seed},
            "base": {"name": "fwd", "duration_s": 1.0, "output_rate_hz": 200.0,
                     "sensors": {"noise_rms": 0.05}},
            "axes": {"speed_kmh": [40.0, 80.0],
                     "track": [{"kind": "case1", "start_m": 2.0},
                               {"kind": "fra", "fra_class": 4, "length_m": 30.0,
                                "start_m": 2.0}]}}


@pytest.fixture(scope="module")
def pool_dataset(tmp_path_factory):
    folder = tmp_path_factory.mktemp("pool")
    summary = datasets.build(parse_sweep(short_sweep()), folder, workers=2, progress=False)
    return folder, summary


def test_real_runs_hold_measured_accelerations_and_true_forces(pool_dataset):
    folder, summary = pool_dataset
    assert (summary.computed, summary.failed) == (4, 0)
    m = datasets.read_manifest(folder)
    assert (m["status"] == "ok").all() and (m["n_samples"] == 201).all()
    for _, row in m.iterrows():
        sig = Signals.read(folder / row["file"])
        sig.require(channels.ACC_CARBODY_Z + channels.ACC_SIDEFRAME_Z + channels.FORCE_WR_Z
                    + channels.FORCE_SS_Z + channels.TRACK_Z)
        q0 = row["q0_kn"] * 1e3
        wr = np.column_stack([sig[c] for c in channels.FORCE_WR_Z])
        assert np.median(wr) == pytest.approx(q0, rel=0.05)     # wheels carry the static load
        assert 0.0 <= row["max_wu"] < 1.0 and row["q_min_kn"] * 1e3 == pytest.approx(
            q0 * (1 - row["max_wu"]))
        assert sig.meta["forward_model"].startswith("exudyn")
        assert sig.meta["config_hash"] == row["config_hash"]
    # the dip excites the wagon more at 80 km/h than at 40
    case1 = m[m["track_kind"] == "case1"].set_index("speed_kmh")
    assert case1.loc[80.0, "max_wu"] > case1.loc[40.0, "max_wu"]


@pytest.mark.dask
def test_real_dask_cluster_gives_the_process_pool_arrays(pool_dataset, tmp_path):
    from dask.distributed import LocalCluster

    folder, _ = pool_dataset
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        s = datasets.build(parse_sweep(short_sweep()), tmp_path, progress=False,
                           scheduler=cluster.scheduler_address)
    assert (s.computed, s.failed) == (4, 0)
    a, b = datasets.load(folder), datasets.load(tmp_path)
    assert list(a) == list(b)
    for rid in a:
        pd.testing.assert_frame_equal(a[rid], b[rid], check_exact=True)


def test_real_same_seed_same_arrays_other_seed_other_track(pool_dataset, tmp_path):
    folder, _ = pool_dataset
    same = datasets.build(parse_sweep(short_sweep()), tmp_path / "same", workers=1,
                          progress=False)
    other = datasets.build(parse_sweep(short_sweep(seed=4)), tmp_path / "other", workers=1,
                           progress=False)
    assert same.computed == other.computed == 4
    a, b, c = (datasets.load(f) for f in (folder, tmp_path / "same", tmp_path / "other"))
    for rid in a:
        pd.testing.assert_frame_equal(a[rid], b[rid], check_exact=True)
    for (ra, fa), fc in zip(a.items(), c.values()):
        if "fra" in ra:      # another track realisation, so other rail heights and forces
            assert not np.allclose(fa["track_z_w1l"], fc["track_z_w1l"])
            assert not np.allclose(fa["force_wr_z_w1l"], fc["force_wr_z_w1l"])
        else:                # the same dip; only the sensor noise differs
            np.testing.assert_array_equal(fa["force_wr_z_w1l"], fc["force_wr_z_w1l"])
            assert not np.allclose(fa["acc_carbody_z_b1l"], fc["acc_carbody_z_b1l"])


def test_real_killed_build_resumes_without_computing_a_run_twice(tmp_path):
    data = short_sweep()
    data["axes"]["speed_kmh"] = [30.0, 40.0, 50.0, 60.0]             # 8 runs
    path = write_sweep(tmp_path / "s.toml", data)
    out = tmp_path / "out"
    p = cli(path, "--out", out, "--workers", "2", simulate="forward:simulate")
    _wait_for_files(out, 1, p, timeout=120)
    os.killpg(p.pid, signal.SIGKILL)
    p.communicate(timeout=30)
    time.sleep(0.5)
    done = {f.stem: Signals.read(f).meta["dataset_record"]["attempt"]
            for f in (out / "runs").glob("*.parquet")}
    assert 1 <= len(done) < 8
    p = cli(path, "--out", out, simulate="forward:simulate")
    stdout, err = p.communicate(timeout=300)
    assert p.returncode == 0, err
    assert f"{8 - len(done)} computed" in stdout, stdout
    m = datasets.read_manifest(out).set_index("run_id")
    assert len(m) == 8 and (m["status"] == "ok").all()
    for rid, attempt in done.items():
        assert m.loc[rid, "attempt"] == attempt


@pytest.mark.slow
def test_example_trains_ridge_on_ml_small_and_compares_with_full2d(tmp_path):
    """The shipped example end to end: 48 real runs (about 2 minutes on 2 cores)."""
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    p = subprocess.run([sys.executable, str(root / "examples" / "train_ridge.py"), "--data",
                        str(tmp_path / "ml_small")], cwd=root, capture_output=True, text=True,
                       timeout=1800, env=dict(os.environ, PYTHONPATH=str(root)))
    assert p.returncode == 0, p.stderr[-3000:]
    assert "48 runs: 48 computed, 0 failed" in p.stdout
    rmse = {line.split(",")[1].split(":")[0].strip(): float(line.split(":")[1].split()[0])
            for line in p.stdout.splitlines() if line.startswith("test RMSE")}
    assert set(rmse) == {"ridge", "full2d"}
    q0_loaded = 127.4
    assert all(0 < v < 0.2 * q0_loaded for v in rmse.values()), rmse
