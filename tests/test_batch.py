"""Batch inversion: one bad file among good ones, the manifest, resuming."""
import json
import os

import numpy as np
import pytest

import inverse
from scenarios.signals import Signals
from validation import batch
from validation.cli import main
from validation.outputs import OutputError


@pytest.fixture
def folder(tmp_path, fra_run):
    src = tmp_path / "in"
    for i in range(3):
        fra_run(duration_s=3.0, seed=i).write(src / f"run{i}.parquet")
    bad = fra_run(duration_s=3.0, seed=9)
    bad.data = bad.data.drop(columns=["acc_carbody_z_b2r"])
    bad.write(src / "run_bad.parquet")
    return src


def _manifest(out):
    return json.loads((out / batch.MANIFEST).read_text())


def test_one_bad_file_never_stops_the_others(folder, tmp_path, capsys):
    out = tmp_path / "out"
    code = main(["invert", str(folder / "*.parquet"), "--out", str(out), "--method",
                 "simplified", "--workers", "2"])
    assert code == 1
    text = capsys.readouterr().out
    assert "run_bad.parquet: SignalError" in text and "acc_carbody_z_b2r" in text
    doc = _manifest(out)
    assert doc["counts"] == {"ok": 3, "failed": 1}
    by_name = {e["input"].rsplit("/", 1)[-1]: e for e in doc["files"]}
    assert "acc_carbody_z_b2r" in by_name["run_bad.parquet"]["error"]
    assert not (out / "run_bad.parquet").exists()
    for i in range(3):
        e = by_name[f"run{i}.parquet"]
        assert e["status"] == "ok"
        assert e["output_sha256"] == batch.sha256_file(out / e["output"])
        assert e["input_sha256"] == batch.sha256_file(folder / f"run{i}.parquet")
        # the batch's file is the single-file inversion's forces
        whole = inverse.invert(Signals.read(folder / f"run{i}.parquet"), method="simplified")
        got = Signals.read(out / e["output"]).data
        np.testing.assert_allclose(got.to_numpy(), whole.forces.data.to_numpy(), atol=1e-3)
        q = whole.forces.data[[c for c in got.columns if c.startswith("force_wr_z_")]]
        assert e["peak_wr_kN"] == pytest.approx(q.to_numpy().max() / 1e3)


def test_rerun_skips_finished_files_and_recomputes_damaged_ones(folder, tmp_path, fra_run):
    out = tmp_path / "out"
    first = batch.invert_batch(folder / "*.parquet", out, method="simplified", workers=1)
    assert (first["ok"], first["failed"], first["skipped"]) == (3, 1, 0)
    again = batch.invert_batch(folder / "*.parquet", out, method="simplified", workers=1)
    assert (again["ok"], again["failed"], again["skipped"]) == (3, 1, 3)
    # a damaged output and a changed input are computed again, the third file is not
    damaged = out / "run0.parquet"
    damaged.write_bytes(damaged.read_bytes()[:100])
    fra_run(duration_s=3.0, seed=5).write(folder / "run1.parquet")
    third = batch.invert_batch(folder / "*.parquet", out, method="simplified", workers=1)
    assert (third["ok"], third["skipped"]) == (3, 1)
    Signals.read(damaged)                     # readable again
    # other settings are other results: nothing is skipped
    other = batch.invert_batch(folder / "*.parquet", out, method="rigidbody", workers=1)
    assert other["skipped"] == 0


def test_a_batch_never_writes_over_an_input_or_a_users_file(folder, tmp_path, capsys):
    before = {f.name: batch.sha256_file(f) for f in folder.iterdir()}
    # --out the input folder: every output would replace its input
    code = main(["invert", str(folder / "*.parquet"), "--out", str(folder), "--method",
                 "simplified"])
    assert code == 2
    err = capsys.readouterr().err
    assert "is the input" in err and "Traceback" not in err
    assert {f.name: batch.sha256_file(f) for f in folder.iterdir()} == before
    # a folder holding a user's file of an output's name, or a manifest.json of their own
    for name, text in (("run1.parquet", "user data"), (batch.MANIFEST, '{"mine": 1}')):
        out = tmp_path / f"out_{name}"
        out.mkdir()
        (out / name).write_text(text)
        with pytest.raises(OutputError, match=f"{name} exists and is not"):
            batch.invert_batch(folder / "*.parquet", out, method="simplified", workers=1)
        assert [p.name for p in out.iterdir()] == [name] and (out / name).read_text() == text


def test_a_second_batch_into_a_busy_folder_is_refused(folder, tmp_path):
    from validation.outputs import FolderLock

    out = tmp_path / "out"
    out.mkdir()
    with FolderLock(out, "batch inversion"):
        with pytest.raises(OutputError, match="another batch inversion is working on this"):
            batch.invert_batch(folder / "*.parquet", out, method="simplified", workers=1)
        assert sorted(p.name for p in out.iterdir()) == [".lock"]   # the holder's, untouched
    assert list(out.iterdir()) == []      # its holder removed it; the folder was the user's


def test_the_lock_goes_and_an_empty_folder_it_made_too_however_the_block_ends(tmp_path):
    from validation.outputs import LOCK_NAME, FolderLock

    made = tmp_path / "new" / "out"
    with pytest.raises(RuntimeError):
        with FolderLock(made, "batch inversion"):
            assert (made / LOCK_NAME).is_file()
            raise RuntimeError("stopped before the first file")
    assert not (tmp_path / "new").exists()          # made here and left empty: removed
    with pytest.raises(KeyboardInterrupt):
        with FolderLock(made, "batch inversion"):
            (made / "a.parquet").write_text("an output")
            raise KeyboardInterrupt
    assert sorted(p.name for p in made.iterdir()) == ["a.parquet"]   # holds an output: kept
    mine = tmp_path / "mine"
    mine.mkdir()
    with FolderLock(mine, "batch inversion"):
        pass
    assert mine.is_dir() and list(mine.iterdir()) == []   # the user's folder stays
    # the lock removed while held: a second lock opened on the old file takes the new one
    with FolderLock(mine, "batch inversion") as first:
        old = open(first.path, "a+")
    with FolderLock(mine, "batch inversion") as second:
        assert os.path.samestat(os.fstat(second.fh.fileno()), os.stat(second.path))
        assert not os.path.samestat(os.fstat(old.fileno()), os.stat(second.path))
    old.close()


def test_a_batch_stopped_early_leaves_no_lock_and_no_empty_folder(folder, tmp_path, capsys,
                                                                    monkeypatch):
    from validation import engine

    def stopped(*args, **kwargs):
        raise KeyboardInterrupt
        yield

    monkeypatch.setattr(engine, "map_unordered", stopped)
    out = tmp_path / "out"
    code = main(["invert", str(folder / "*.parquet"), "--out", str(out), "--method",
                 "simplified", "--workers", "1"])
    assert code == 130 and "interrupted" in capsys.readouterr().err
    assert not out.exists()
    out.mkdir()                                      # a folder of the user's: kept, empty
    assert main(["invert", str(folder / "*.parquet"), "--out", str(out), "--method",
                 "simplified", "--workers", "1"]) == 130
    assert out.is_dir() and list(out.iterdir()) == []


@pytest.mark.dask
def test_an_unreachable_scheduler_leaves_no_lock_and_no_empty_folder(folder, tmp_path, capsys):
    import dask
    import dask.distributed  # noqa: F401 - its config loaded first, so that the set below
    #                          restores it and does not drop it for the tests after this one

    out = tmp_path / "out"
    with dask.config.set({"distributed.comm.timeouts.connect": "1s"}):
        code = main(["invert", str(folder / "*.parquet"), "--out", str(out), "--method",
                     "simplified", "--scheduler", "tcp://127.0.0.1:9"])
    err = capsys.readouterr().err
    assert code == 2 and "cannot connect to a Dask scheduler" in err, err
    assert not out.exists()


def test_a_method_option_out_of_its_range_is_refused_before_any_file(folder, tmp_path, capsys):
    """--band-wedge-friction 15 (15 % given as a number) was passed to every file's inversion,
    and the batch recorded each file as failed with the library's name for the option."""
    out = tmp_path / "out"
    code = main(["invert", str(folder / "*.parquet"), "--out", str(out), "--method", "kalman",
                 "--band-wedge-friction", "15", "--workers", "1"])
    err = capsys.readouterr().err
    assert code == 2 and "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    assert "--band-wedge-friction = 15.0: must be <= 2.0" in err, err
    assert not out.exists()


def _tight_memory(monkeypatch, method, per_row, processes, rows):
    """Room for ``processes`` workers holding ``rows`` each, at ``per_row`` bytes; 4 cores."""
    from validation import engine, resources

    monkeypatch.setattr(resources, "INVERSE_BYTES_PER_ROW", {method: per_row})
    avail = processes * (resources.BASE_BYTES + rows * per_row) / resources.MEMORY_FRACTION
    monkeypatch.setattr(resources, "available_memory", lambda: avail)
    monkeypatch.setattr(engine, "default_workers", lambda: 4)


def test_workers_whose_windows_do_not_fit_together_are_refused_before_any_work(
        folder, tmp_path, capsys, monkeypatch):
    """--chunk-s was checked against the memory for one window, in each worker as its file
    started: --workers 4 held four windows at once, each of which fitted alone. Refused before
    any file is inverted, naming --chunk-s, --workers, the memory needed and there, the longest
    chunk that fits four workers and the most workers that fit this chunk."""
    from validation import engine

    # four workers fit with 1 s windows (1000 rows), two with 3 s ones (the whole 3 s files)
    _tight_memory(monkeypatch, "simplified", 1e5, 4, 1000)
    started = []
    monkeypatch.setattr(engine, "map_unordered", lambda *a, **k: started.append(1) or iter(()))
    out = tmp_path / "out"
    code = main(["invert", str(folder / "*.parquet"), "--out", str(out), "--method",
                 "simplified", "--workers", "4", "--chunk-s", "3"])
    err = capsys.readouterr().err
    assert code == 2 and "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    for part in ("--workers 4", "--chunk-s 3 s", "above the limit of 1.6 GB",
                 "need about 2.4 GB", "--chunk-s of at most 1 s for --workers 4",
                 "or --workers 2 with --chunk-s 3"):
        assert part in err, (part, err)
    assert not started and not out.exists()
    # as many as fit: the batch runs (one worker here, in this process, with the same memory)
    monkeypatch.undo()
    _tight_memory(monkeypatch, "simplified", 1e5, 4, 1000)
    assert main(["invert", str(folder / "*.parquet"), "--out", str(out), "--method",
                 "simplified", "--workers", "1", "--chunk-s", "3"]) == 1     # run_bad fails
    assert _manifest(out)["counts"] == {"ok": 3, "failed": 1}


def test_workers_holding_whole_records_are_refused_when_they_do_not_fit_together(
        folder, tmp_path, monkeypatch):
    """A method without chunk overlaps holds each record whole: --workers N, N records."""
    from validation import resources, streaming

    _tight_memory(monkeypatch, "simplified", 1e5, 2, 3001)
    monkeypatch.setattr(streaming, "chunked", lambda method: False)
    with pytest.raises(resources.ResourceError) as err:
        batch.invert_batch(folder / "*.parquet", tmp_path / "out", method="simplified",
                           workers=3)
    msg = str(err.value)
    assert "--workers 3: 3 records held whole" in msg and "give --workers 2" in msg, msg
    assert not (tmp_path / "out").exists()


def test_a_prediction_the_manifest_missed_is_replaced(folder, tmp_path):
    """A batch interrupted after a file's output but before its manifest entry: the rerun
    takes the output for its own."""
    out = tmp_path / "out"
    batch.invert_batch(folder / "run0.parquet", out, method="simplified", workers=1)
    (out / batch.MANIFEST).unlink()
    again = batch.invert_batch(folder / "*.parquet", out, method="simplified", workers=1)
    assert (again["ok"], again["failed"], again["skipped"]) == (3, 1, 0)


def test_a_csvs_metadata_sidecar_matched_by_the_glob_is_not_a_run(tmp_path, capsys, fra_run):
    """``'DIR/run.*'`` matches run.csv and its run.json: the batch took the sidecar for a run
    and refused the two as "the same file name"."""
    src = tmp_path / "in"
    fra_run(duration_s=3.0).write(src / "run.csv")          # and run.json beside it
    (src / "notes.txt").write_text("a user's notes")
    out = tmp_path / "out"
    code = main(["invert", str(src / "run.*"), "--out", str(out), "--method", "simplified",
                 "--workers", "1"])
    text = capsys.readouterr()
    assert code == 0, text.err
    assert "left out" not in text.out                        # the sidecar: without a word
    assert [e["input"] for e in _manifest(out)["files"]] == [str(src / "run.csv")]
    got = batch.invert_batch(src / "*", tmp_path / "out2", method="simplified", workers=1)
    assert got["ok"] == 1 and got["not_runs"] == [src / "notes.txt"]
    code = main(["invert", str(src / "*"), "--out", str(tmp_path / "out3"), "--method",
                 "simplified", "--workers", "1"])
    assert code == 0 and f"left out (not run files: a run is .parquet or .csv): {src / 'notes.txt'}" \
        in capsys.readouterr().out
    # a pattern that matches only other files: the extensions of a run named
    code = main(["invert", str(src / "*.j*"), "--out", str(tmp_path / "out4")])
    err = capsys.readouterr().err
    assert code == 2 and "matches no run file, only" in err and "run.json" in err
    assert ".parquet or .csv" in err and "Traceback" not in err
    assert not (tmp_path / "out4").exists()


def test_no_matching_file_is_a_one_line_error(tmp_path, capsys):
    code = main(["invert", str(tmp_path / "*.parquet"), "--out", str(tmp_path / "o")])
    assert code != 0
    err = capsys.readouterr().err
    assert "no input files match" in err and "Traceback" not in err


@pytest.mark.dask
def test_a_dask_cluster_gives_the_process_pool_result(folder, tmp_path):
    from dask.distributed import LocalCluster

    pool = batch.invert_batch(folder / "run*.parquet", tmp_path / "pool", method="simplified",
                              workers=1)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                      dashboard_address=None) as cluster:
        dask = batch.invert_batch(folder / "run*.parquet", tmp_path / "dask",
                                  method="simplified", scheduler=cluster.scheduler_address)
    assert (dask["ok"], dask["failed"]) == (pool["ok"], pool["failed"]) == (3, 1)
    for a, b in zip(pool["entries"], dask["entries"]):
        assert a["status"] == b["status"]
        if a["status"] == "ok":
            assert a["output_sha256"] == b["output_sha256"]


def thread_settings(_):
    """A job that reports its worker's numerical-library thread settings."""
    import os

    from validation.engine import THREAD_VARIABLES

    return {name: os.environ.get(name) for name in THREAD_VARIABLES}


def test_local_workers_start_with_one_library_thread_each():
    """Two workers with a BLAS pool of two threads each oversubscribe two cores."""
    import os

    from validation import engine

    before = {name: os.environ.get(name) for name in engine.THREAD_VARIABLES}
    got = [r for _, r in engine.map_unordered(thread_settings, [0, 1], workers=2,
                                              progress=False)]
    for settings in got:
        for name, value in settings.items():
            assert value == (before[name] or "1"), (name, value)
    assert {name: os.environ.get(name) for name in engine.THREAD_VARIABLES} == before
