"""Datasets with a fast stand-in for the truth model: reproducibility, resume after a kill,
damaged files, failures, bad sweeps, loading, windows and the split.

The stand-in (``fake_simulate``) maps a run to signals the way the truth model would in shape:
the track under each wheel drives the wheel loads, accelerations follow from the track, so a
different track seed gives different signals. Tests with the real forward model are in
``test_dataset_forward.py``.
"""
from __future__ import annotations

import json
import logging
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
from scenarios.errors import SimulationError
from scenarios.runs import parse_sweep
from scenarios.signals import Signals
from validation import datasets
from validation.cli import main as cli_main

HERE = Path(__file__).parent
ROOT = HERE.parent
FAKE = "test_dataset:fake_simulate"


def fake_simulate(run, *, progress=False):
    """Truth-model stand-in: same interface as ``forward.simulate``. Fails (as a diverging
    simulation would) above 150 km/h, kills its own process at 140 km/h; sleeps
    ``FAKE_SIM_SLEEP_S`` seconds per run."""
    calls = os.environ.get("FAKE_SIM_CALLS")
    if calls:  # one line per call, written by the truth model itself: counts computations
        with open(calls, "a") as fh:
            fh.write(f"{run.name} {os.getpid()}\n")
    time.sleep(float(os.environ.get("FAKE_SIM_SLEEP_S", "0")))
    if run.speed_kmh == 140.0:    # as the OOM killer or a crash in compiled code would
        os.kill(os.getpid(), signal.SIGKILL)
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
        data[f"force_wr_z_{w}"] = q0 * (1 + 0.02 * np.gradient(np.gradient(z, t), t) / 9.81)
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


def manifest(folder):
    return datasets.read_manifest(folder).set_index("run_id")


# --- sweeps ----------------------------------------------------------------------------------
def test_shipped_ml_small_varies_speed_load_track_sensors_and_suspension():
    from scenarios.runs import load_sweep

    runs = [r for _, r in datasets.preflight(load_sweep("ml_small"))]
    assert 24 <= len(runs) <= 72
    assert {r.speed_kmh for r in runs} == {40.0, 70.0}
    assert {r.wagon.load for r in runs} == {"loaded", "empty"}
    assert {(r.track.kind, getattr(r.track, "fra_class", None)) for r in runs} == {
        ("case1", None), ("fra", 3), ("fra", 5)}
    assert len({r.sensors.noise_rms for r in runs}) == 2
    assert {tuple(sorted(r.wagon.scales)) for r in runs} == {
        (), ("nest_vertical_stiffness", "wedge_friction_ratio")}
    fra = [r.track.seed for r in runs if r.track.kind == "fra"]
    assert None not in fra and len(set(fra)) == len(fra)        # one track realisation per run
    assert len({r.sensors.seed for r in runs}) == len(runs)


def test_a_track_axis_replacing_the_table_still_gets_per_run_seeds():
    data = sweep_dict()
    data["axes"] = {"track": [{"kind": "case1", "start_m": 2.0}, {"kind": "fra", "length_m": 30.0}],
                    "sensors": [{"noise_rms": 0.1}, {"noise_rms": 0.2}]}
    sweep = parse_sweep(data)
    runs = [r for _, r in sweep.runs()]
    assert [r.track.kind for r in runs] == ["case1", "case1", "fra", "fra"]
    assert runs[2].track.seed is not None and runs[2].track.seed != runs[3].track.seed
    assert all(r.sensors.seed is not None for r in runs)
    assert sweep.axes["track"][1] == {"kind": "fra", "length_m": 30.0}   # axis left untouched
    assert [r.config_hash() for r in runs] == [r.config_hash() for _, r in sweep.runs()]


# --- reproducibility -------------------------------------------------------------------------
def test_same_sweep_same_seed_gives_identical_arrays_run_by_run(tmp_path):
    build(tmp_path / "a")
    build(tmp_path / "b", workers=2)
    a, b = arrays(tmp_path / "a"), arrays(tmp_path / "b")
    assert list(a) == list(b) and len(a) == 4
    for rid in a:
        assert a[rid].columns.tolist() == b[rid].columns.tolist()
        for c in a[rid].columns:
            np.testing.assert_array_equal(a[rid][c].to_numpy(), b[rid][c].to_numpy(), err_msg=c)
    ma, mb = manifest(tmp_path / "a"), manifest(tmp_path / "b")
    assert (ma["config_hash"] == mb["config_hash"]).all()


def test_different_seed_gives_a_different_track(tmp_path):
    build(tmp_path / "a", sweep_dict(seed=7))
    build(tmp_path / "b", sweep_dict(seed=8))
    ma, mb = manifest(tmp_path / "a"), manifest(tmp_path / "b")
    assert set(ma["track_seed"]).isdisjoint(set(mb["track_seed"]))
    a, b = arrays(tmp_path / "a"), arrays(tmp_path / "b")
    for (ra, fa), (rb, fb) in zip(a.items(), b.items()):
        assert ra == rb
        assert not np.allclose(fa["track_z_w1l"], fb["track_z_w1l"])
        assert not np.allclose(fa["acc_carbody_z_b1l"], fb["acc_carbody_z_b1l"])


def test_run_file_holds_float32_channels_measured_accelerations_and_its_config(tmp_path):
    from scenarios.runs import RunConfig

    build(tmp_path)
    m = manifest(tmp_path)
    sweep_runs = dict((r.name, r) for _, r in parse_sweep(sweep_dict()).runs())
    for rid, row in m.iterrows():
        sig = Signals.read(tmp_path / row["file"])
        assert all(channels.is_channel(c) for c in sig.columns)
        assert sig.data["time"].dtype == np.float64
        assert all(sig.data[c].dtype == np.float32 for c in sig.columns if c != "time")
        run = sweep_runs[rid]
        assert sig.meta["config_hash"] == run.config_hash() == row["config_hash"]
        assert RunConfig.model_validate(sig.meta["config"]).config_hash() == run.config_hash()
        clean = fake_simulate(run)
        noise = sig["acc_sideframe_z_b1l"] - clean["acc_sideframe_z_b1l"]
        assert np.std(noise) == pytest.approx(0.05, rel=0.3)          # the sensor model
        np.testing.assert_allclose(sig["force_wr_z_w1l"], clean["force_wr_z_w1l"], rtol=1e-6)
        q0 = run.build_wagon().static_wheel_load
        q_min = min(clean[c].min() for c in channels.FORCE_WR_Z)
        assert row["max_wu"] == pytest.approx((q0 - q_min) / q0)
        assert row["q0_kn"] == pytest.approx(q0 / 1e3)


def test_manifest_lists_every_run_with_its_checksum_and_size(tmp_path):
    import hashlib

    build(tmp_path)
    m = manifest(tmp_path)
    assert len(m) == 4 and (m["status"] == "ok").all()
    assert m["run_index"].tolist() == [0, 1, 2, 3]
    assert m["axes.speed_kmh"].tolist() == [40.0, 40.0, 60.0, 60.0]
    assert m["axes.wagon.load"].tolist() == ["loaded", "empty", "loaded", "empty"]
    for _, row in m.iterrows():
        data = (tmp_path / row["file"]).read_bytes()
        assert row["size_bytes"] == len(data)
        assert row["sha256"] == hashlib.sha256(data).hexdigest()
    readme = (tmp_path / "README.md").read_text()
    assert "max_wu" in readme and "not kept" in readme and "sha256(run_id)" in readme


# --- resume ----------------------------------------------------------------------------------
def test_rerun_computes_nothing(tmp_path):
    first = build(tmp_path)
    before = manifest(tmp_path)["attempt"]
    again = build(tmp_path)
    assert (first.computed, again.computed, again.skipped) == (4, 0, 4)
    assert (manifest(tmp_path)["attempt"] == before).all()


@pytest.mark.parametrize("damage", ["truncate", "flip_byte", "delete"])
def test_damaged_file_is_detected_and_recomputed(tmp_path, damage):
    build(tmp_path)
    before = arrays(tmp_path)
    m = manifest(tmp_path)
    victim = m.index[1]
    path = tmp_path / m.loc[victim, "file"]
    data = path.read_bytes()
    if damage == "truncate":
        path.write_bytes(data[: len(data) // 2])
    elif damage == "flip_byte":
        i = len(data) // 3
        path.write_bytes(data[:i] + bytes([data[i] ^ 0xFF]) + data[i + 1:])
    else:
        path.unlink()
    s = build(tmp_path)
    assert (s.damaged, s.computed, s.skipped) == (1, 1, 3)
    after_m = manifest(tmp_path)
    assert after_m.loc[victim, "attempt"] != m.loc[victim, "attempt"]
    assert (after_m.drop(index=victim)["attempt"] == m.drop(index=victim)["attempt"]).all()
    after = arrays(tmp_path)
    for c in before[victim].columns:
        np.testing.assert_array_equal(before[victim][c].to_numpy(), after[victim][c].to_numpy())


def test_finished_run_missing_from_the_manifest_is_adopted_not_recomputed(tmp_path):
    build(tmp_path)
    m = manifest(tmp_path)
    (tmp_path / "manifest.parquet").unlink()   # as if killed before its first update landed
    (tmp_path / "runs" / f"{m.index[2]}.parquet").unlink()   # and this one was in flight
    cut = tmp_path / "runs" / f"{m.index[3]}.parquet"           # and this one is unreadable
    cut.write_bytes(cut.read_bytes()[:-500])
    s = build(tmp_path)
    assert (s.adopted, s.computed) == (2, 2)
    after = manifest(tmp_path)
    assert (after["status"] == "ok").all()
    assert after.loc[m.index[3], "attempt"] != m.loc[m.index[3], "attempt"]
    keep = list(m.index[:2])
    assert (after.loc[keep, "attempt"] == m.loc[keep, "attempt"]).all()
    assert (after.loc[keep, "sha256"] == m.loc[keep, "sha256"]).all()


def test_keep_clean_keeps_the_truth_model_signals_and_checks_them_too(tmp_path):
    build(tmp_path)
    s = build(tmp_path, keep_clean=True)          # finished runs lack their clean file
    assert (s.damaged, s.computed) == (4, 4)
    m = manifest(tmp_path)
    assert m["clean_file"].str.endswith(".clean.parquet").all()
    runs = dict((r.name, r) for _, r in parse_sweep(sweep_dict()).runs())
    clean, measured = datasets.load(tmp_path, clean=True), datasets.load(tmp_path)
    for rid, frame in clean.items():
        truth = fake_simulate(runs[rid])
        np.testing.assert_array_equal(frame["acc_carbody_z_b1l"].to_numpy(),
                                      truth["acc_carbody_z_b1l"].astype(np.float32))
        assert not np.allclose(frame["acc_carbody_z_b1l"], measured[rid]["acc_carbody_z_b1l"])
    path = tmp_path / m["clean_file"].iloc[0]
    path.write_bytes(path.read_bytes()[:100])
    again = build(tmp_path)                       # kept from now on, without asking again
    assert (again.damaged, again.computed, again.skipped) == (1, 1, 3)
    assert "**are kept**" in (tmp_path / "README.md").read_text()
    with pytest.raises(Exception, match="keep-clean"):
        other = tmp_path / "other"
        build(other)
        datasets.load(other, clean=True)


def test_half_written_temporary_files_are_never_taken_for_runs(tmp_path):
    build(tmp_path)
    m = manifest(tmp_path)
    rid = m.index[0]
    (tmp_path / "runs" / f"{rid}.parquet").unlink()
    (tmp_path / "runs" / f".{rid}.parquet.abc123.tmp").write_bytes(b"PAR1 half")
    s = build(tmp_path)
    assert (s.damaged, s.computed) == (1, 1)
    assert not list((tmp_path / "runs").glob(".*.tmp"))


def test_failed_run_is_recorded_with_its_error_and_the_sweep_goes_on(tmp_path):
    data = sweep_dict(speeds=(40.0, 160.0))
    s = build(tmp_path, data)
    assert (s.computed, s.failed) == (2, 2)
    m = manifest(tmp_path)
    bad = m[m["speed_kmh"] == 160.0]
    assert (bad["status"] == "failed").all() and bad["file"].isna().all()
    assert bad["error"].str.contains("SimulationError: diverged").all()
    note = json.loads((tmp_path / "runs" / f"{bad.index[0]}.failed.json").read_text())
    assert "diverged" in note["traceback"]
    assert (m[m["speed_kmh"] == 40.0]["status"] == "ok").all()
    again = build(tmp_path, data)          # a failure is an outcome: not retried
    assert (again.computed, again.failed, again.failed_earlier) == (0, 0, 2)
    retry = build(tmp_path, data, retry_failed=True)
    assert (retry.computed, retry.failed, retry.skipped) == (0, 2, 2)
    assert len(datasets.load(tmp_path)) == 2     # load returns the finished runs only


def test_a_run_that_kills_its_worker_is_recorded_and_the_sweep_goes_on(tmp_path):
    data = sweep_dict(speeds=(40.0, 140.0, 60.0, 80.0))
    s = build(tmp_path, data, workers=2)
    assert (s.computed, s.failed) == (6, 2)
    m = manifest(tmp_path)
    dead = m[m["speed_kmh"] == 140.0]
    assert (dead["status"] == "failed").all()
    assert dead["error"].str.contains("WorkerDied: the worker process died").all()
    assert (m[m["speed_kmh"] != 140.0]["status"] == "ok").all()
    assert (tmp_path / "runs" / f"{dead.index[0]}.failed.json").is_file()
    assert build(tmp_path, data, workers=2).failed_earlier == 2


def test_another_sweep_in_the_same_folder_is_refused(tmp_path):
    build(tmp_path)
    with pytest.raises(datasets.DatasetError, match="another sweep"):
        build(tmp_path, sweep_dict(seed=99))


def test_a_second_build_on_a_busy_folder_is_refused(tmp_path):
    import fcntl

    build(tmp_path)
    assert not (tmp_path / ".lock").exists()        # a finished build leaves no lock behind
    with open(tmp_path / ".lock", "a+") as fh:
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX)
        with pytest.raises(datasets.DatasetError, match="another dataset build"):
            build(tmp_path)
        assert (tmp_path / ".lock").is_file()       # the holder's lock: left to it


# --- the command line ------------------------------------------------------------------------
def write_sweep(path, data):
    import tomli_w

    path.write_text(tomli_w.dumps(data))
    return path


def cli(*args, env=None, simulate=FAKE, **kw):
    """The dataset command in its own process group (so a test can kill all of it)."""
    e = dict(os.environ, PYTHONPATH=f"{ROOT}{os.pathsep}{HERE}", **(env or {}))
    return subprocess.Popen([sys.executable, "-m", "validation", "dataset", *map(str, args),
                             "--simulate", simulate], cwd=ROOT, env=e, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True, **kw)


@pytest.mark.parametrize("change, field", [
    ({"base": {"speed": 60.0}}, "speed_kmh"),
    ({"axes": {"speed_kmh": [40.0, -5.0]}}, "speed_kmh = -5.0"),
    ({"axes": {"wagon": {"scales": {"nest_vertical_stiffness": [1.1, 0.0]}}}},
     "wagon.scales.nest_vertical_stiffness"),
    ({"axes": {"wagon": {"overrides": {"nest_stifness": [1e6]}}}}, "nest_stifness"),
    ({"axes": {"track": [{"kind": "fra", "fra_class": 9}]}}, "fra_class = 9"),
    ({"axes": {"sensors": {"sample_rate_hz": [200.0, 77.7]}}}, "sensors.sample_rate_hz = 77.7"),
    ({"axes": {"duration_s": [1.0, 0.001]}}, "fewer than 3 samples"),
    ({"sweep": {"seed": -1}}, "seed"),
    ({"axes": {"speed_kmh": 40.0}}, "axes.speed_kmh"),
])
def test_bad_sweep_file_names_the_field_and_writes_nothing(tmp_path, capsys, change, field):
    data = sweep_dict()
    for k, v in change.items():
        data[k] = {**data[k], **v} if k != "axes" else v
    path = write_sweep(tmp_path / "bad.toml", data)
    rc = cli_main(["dataset", str(path), "--out", str(tmp_path / "out"), "--simulate", FAKE])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert field in err and "ScenarioError" in err, err
    assert not (tmp_path / "out").exists()


def test_cli_builds_resumes_and_summarises(tmp_path):
    path = write_sweep(tmp_path / "s.toml", sweep_dict(speeds=(40.0, 160.0)))
    p = cli(path, "--out", tmp_path / "out", "--workers", "2")
    out, err = p.communicate(timeout=120)
    assert p.returncode == 1, err          # some runs failed: they are in the manifest
    assert "4 runs: 2 computed, 2 failed" in out
    assert (tmp_path / "out" / "sweep.toml").read_text() == path.read_text()
    p = cli(path, "--out", tmp_path / "out")
    out, err = p.communicate(timeout=120)
    assert "0 computed, 0 failed (+2 earlier), 4 skipped" in out, out + err


def _wait_for_files(folder, n, proc, timeout=60):
    t0 = time.time()
    while time.time() - t0 < timeout:
        if len(list((folder / "runs").glob("*.parquet"))) >= n:
            return
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.02)
    raise AssertionError("no run file appeared")


def _calls(path):
    return [line.split()[0] for line in path.read_text().splitlines()] if path.exists() else []


@pytest.mark.parametrize("how", [signal.SIGKILL, signal.SIGTERM], ids=["SIGKILL", "SIGTERM"])
def test_killed_sweep_resumes_complete_with_no_run_computed_twice(tmp_path, how):
    data = sweep_dict(speeds=(20.0, 30.0, 40.0, 50.0, 60.0))          # 10 runs
    path = write_sweep(tmp_path / "s.toml", data)
    out, calls = tmp_path / "out", tmp_path / "calls.txt"
    env = {"FAKE_SIM_SLEEP_S": "0.4", "FAKE_SIM_CALLS": str(calls)}
    p = cli(path, "--out", out, "--workers", "2", env=env)
    _wait_for_files(out, 2, p)
    if how == signal.SIGKILL:      # a hard kill of the whole job (batch system, OOM killer)
        os.killpg(p.pid, signal.SIGKILL)
    else:                          # a polite stop of the command only: it ends its workers
        os.kill(p.pid, signal.SIGTERM)
    stdout, _ = p.communicate(timeout=30)
    assert p.returncode != 0
    time.sleep(1.0)                # any worker left behind would write now
    done_at_kill = {f.stem: Signals.read(f).meta["dataset_record"]["attempt"]
                    for f in (out / "runs").glob("*.parquet")}
    assert 2 <= len(done_at_kill) < 10
    first_calls = _calls(calls)
    if how == signal.SIGTERM:
        m = manifest(out)          # the manifest of a stopped build is whole and says so
        assert set(m["status"]) <= {"ok", "pending"} and (m["status"] == "pending").any()
        assert len(first_calls) < 10   # queued runs were not started behind our back
        assert "interrupted:" in stdout and "to do (run the same command again)" in stdout
    p = cli(path, "--out", out, env={"FAKE_SIM_CALLS": str(calls)})
    stdout, err = p.communicate(timeout=120)
    assert p.returncode == 0, err
    m = manifest(out)
    assert len(m) == 10 and (m["status"] == "ok").all()            # none lost
    for rid, attempt in done_at_kill.items():                        # none computed twice
        assert m.loc[rid, "attempt"] == attempt
    all_calls = _calls(calls)
    second_calls = all_calls[len(first_calls):]
    assert set(second_calls).isdisjoint(done_at_kill)
    assert sorted(second_calls) == sorted(set(m.index) - set(done_at_kill))
    assert len(second_calls) == len(set(second_calls))
    for rid, row in m.iterrows():
        assert Signals.read(out / row["file"]).meta["dataset_record"]["attempt"] == row["attempt"]
    events = datasets.read_log(out)                  # the build log agrees
    computed = [e["run"] for e in events if e["event"] == "computed"]
    adopted = [e["run"] for e in events if e["event"] == "adopted"]
    assert len(computed) == len(set(computed)) and set(computed) | set(adopted) == set(m.index)
    assert [e["event"] for e in events].count("start") == 2


# --- loading ---------------------------------------------------------------------------------
def test_split_is_by_run_reproducible_and_follows_the_fractions():
    ids = [f"s_{i:05d}" for i in range(4000)]
    splits = [datasets.split_of(r) for r in ids]
    assert splits == [datasets.split_of(r) for r in ids]
    share = pd.Series(splits).value_counts(normalize=True)
    assert share["train"] == pytest.approx(0.7, abs=0.03)
    assert share["val"] == pytest.approx(0.15, abs=0.03)
    assert share["test"] == pytest.approx(0.15, abs=0.03)
    assert {datasets.split_of(r, (0, 0, 1)) for r in ids} == {"test"}
    with pytest.raises(Exception, match="fractions"):
        datasets.split_of("x", (0.5, 0.5, 0.5))


def test_load_partitions_the_runs_and_group_by_keeps_groups_together(tmp_path):
    data = sweep_dict(speeds=(20.0, 30.0, 40.0, 50.0, 60.0, 70.0))
    data["axes"]["track.seed"] = [1, 2, 3]
    build(tmp_path, data)
    parts = {s: datasets.load(tmp_path, s) for s in datasets.SPLITS}
    ids = [set(p) for p in parts.values()]
    assert sum(map(len, ids)) == 36 and set.union(*ids) == set(datasets.load(tmp_path))
    assert all(len(p) > 0 for p in parts.values())
    m = datasets.read_manifest(tmp_path, group_by="track_seed")
    assert (m.groupby("track_seed")["split"].nunique() == 1).all()
    frame = next(iter(parts["train"].values()))
    assert frame.attrs["run"]["split"] == "train" and "config" in frame.attrs["meta"]
    cols = datasets.load(tmp_path, "test", columns=["acc_carbody_z_b1l"])
    assert all(f.columns.tolist() == ["time", "acc_carbody_z_b1l"] for f in cols.values())


def test_windows_stack_runs_without_crossing_them(tmp_path):
    build(tmp_path)
    frames = datasets.load(tmp_path)
    w = datasets.windows(frames, length=20, step=10)
    n_per_run = (201 - 20) // 10 + 1
    assert w.inputs.shape == (4 * n_per_run, 20, 8) and w.targets.shape == (4 * n_per_run, 8)
    assert w.inputs.dtype == np.float32 and w.target_names == channels.FORCE_WR_Z
    k = n_per_run + 3                        # 4th window of the second run
    rid = list(frames)[1]
    assert w.run_ids[k] == rid and w.start[k] == 30
    f = frames[rid]
    np.testing.assert_array_equal(w.inputs[k, :, 0], f[w.input_names[0]].to_numpy()[30:50])
    assert w.targets[k, 2] == f[w.target_names[2]].to_numpy()[40]
    assert w.speed_kmh[k] == f.attrs["meta"]["speed_kmh"]
    end = datasets.windows(frames, length=20, step=10, target_at="end")
    assert end.targets[k, 2] == f[w.target_names[2]].to_numpy()[49]
    whole = datasets.windows(tmp_path, "train", length=20, target_at="window")
    assert whole.targets.shape[1:] == (20, 8)
    assert set(whole.run_ids) <= set(datasets.load(tmp_path, "train"))


def test_windows_of_a_braking_run_carry_the_speed_at_their_target_sample(tmp_path):
    build(tmp_path)
    frames = datasets.load(tmp_path)
    rid, f = next(iter(frames.items()))
    f = f.copy()
    f.attrs = frames[rid].attrs
    v = np.linspace(80.0, 40.0, len(f))          # a braking run's per-sample speed column
    f["speed_kmh"] = v
    centre = datasets.windows({rid: f}, length=20, step=10)
    np.testing.assert_allclose(centre.speed_kmh, v[centre.start + 10])
    end = datasets.windows({rid: f}, length=20, step=10, target_at="end")
    np.testing.assert_allclose(end.speed_kmh, v[end.start + 19])
    whole = datasets.windows({rid: f}, length=20, step=10, target_at="window")
    np.testing.assert_allclose(whole.speed_kmh, [v[s:s + 20].mean() for s in whole.start])


# --- engines ---------------------------------------------------------------------------------
@pytest.mark.dask
def test_dask_cluster_gives_the_process_pool_result(tmp_path):
    from dask.distributed import LocalCluster

    build(tmp_path / "pool", workers=2)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                      dashboard_address=None) as cluster:
        s = build(tmp_path / "dask", scheduler=cluster.scheduler_address)
    assert s.computed == 4
    a, b = arrays(tmp_path / "pool"), arrays(tmp_path / "dask")
    assert list(a) == list(b)
    for rid in a:
        pd.testing.assert_frame_equal(a[rid], b[rid])


@pytest.mark.dask
def test_cli_sends_the_runs_to_a_dask_scheduler(tmp_path):
    from dask.distributed import LocalCluster

    path = write_sweep(tmp_path / "s.toml", sweep_dict())
    build(tmp_path / "pool")
    with LocalCluster(n_workers=1, threads_per_worker=2, processes=False, protocol="tcp",
                      dashboard_address=None) as cluster:      # workers in this process
        p = cli(path, "--out", tmp_path / "dask", "--scheduler", cluster.scheduler_address)
        out, err = p.communicate(timeout=120)
    assert p.returncode == 0, err
    assert "4 runs: 4 computed" in out
    m = manifest(tmp_path / "dask")
    assert m["host"].str.startswith(f"{os.uname().nodename}:{os.getpid()}").all()  # in-cluster
    a, b = arrays(tmp_path / "pool"), arrays(tmp_path / "dask")
    for rid in a:
        pd.testing.assert_frame_equal(a[rid], b[rid])


@pytest.mark.dask
def test_unreachable_scheduler_is_a_clear_error(tmp_path, capsys):
    import dask

    path = write_sweep(tmp_path / "s.toml", sweep_dict())
    with dask.config.set({"distributed.comm.timeouts.connect": "1s"}):
        rc = cli_main(["dataset", str(path), "--out", str(tmp_path / "out"), "--simulate", FAKE,
                       "--scheduler", "tcp://127.0.0.1:1"])
    err = capsys.readouterr().err
    assert rc == 2 and "cannot connect to a Dask scheduler" in err, err
    assert not (tmp_path / "out").exists()     # its manifest, README, sweep and log were left


def test_bad_sweep_exit_status_of_the_command(tmp_path):
    data = sweep_dict()
    data["axes"]["wagon.load"] = ["loaded", "half"]
    p = cli(write_sweep(tmp_path / "bad.toml", data), "--out", tmp_path / "out")
    out, err = p.communicate(timeout=60)
    assert p.returncode == 2 and "wagon.load" in err and "'half'" in err, err
    assert not (tmp_path / "out").exists()


def _square_or_die(x):
    if x == 2:
        os.kill(os.getpid(), signal.SIGKILL)
    return x * x


def test_engine_worker_death_raises_by_default_and_is_isolated_on_request():
    from validation import engine

    with pytest.raises(engine.WorkerDied, match="worker process died"):
        list(engine.map_unordered(_square_or_die, range(6), workers=2, progress=False))
    out = dict(engine.map_unordered(_square_or_die, range(6), workers=2, progress=False,
                                    worker_died="yield"))
    assert isinstance(out.pop(2), engine.WorkerDied)
    assert out == {0: 0, 1: 1, 3: 9, 4: 16, 5: 25}


def _pid(_):
    time.sleep(0.05)
    return os.getpid()


def test_engine_starts_no_more_local_workers_than_cores(caplog, monkeypatch):
    """--workers 500 on a small machine would start 500 processes of a few hundred MB each."""
    from validation import engine

    monkeypatch.setattr(engine, "default_workers", lambda: 2)
    with caplog.at_level(logging.WARNING, logger="validation.engine"):
        pids = {p for _, p in engine.map_unordered(_pid, range(12), workers=500,
                                                   progress=False)}
    assert len(pids) <= 2 and os.getpid() not in pids
    assert "--workers 500: this machine has 2 cores; using 2" in caplog.text
