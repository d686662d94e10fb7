"""Bad or awkward input at the command line: one line naming the field or path, a non-zero exit,
no traceback, and nothing on disk created or changed.

One table with cases of every class of failure (data loss, resources, interrupts, one-line
errors, commands doing what they say); every subcommand against a read-only folder, a full disk
and a folder where its output file should be; signals (Ctrl-C, SIGKILL) in their own processes.
"""
from __future__ import annotations

import errno
import hashlib
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from scenarios.signals import Signals
from validation import engine, outputs
from validation.cli import main

HERE = Path(__file__).parent
ROOT = HERE.parent
FAKE = "test_dataset:fake_simulate"


def snapshot(folder: Path) -> dict:
    """Every path under ``folder`` with its type, size, mtime and content hash."""
    out = {}
    for p in sorted(folder.rglob("*")):
        st = p.lstat()
        digest = hashlib.sha256(p.read_bytes()).hexdigest() if p.is_file() else None
        out[str(p.relative_to(folder))] = (p.is_dir(), st.st_size, st.st_mtime_ns, digest)
    return out


def run_cli(args, capsys):
    rc = main([str(a) for a in args])
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def assert_refused(rc, err, names, code=2):
    assert rc == code, err
    assert "Traceback" not in err, err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and len(lines[0]) < 400, err
    for n in names:
        assert str(n) in lines[0], (n, err)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """A short truth-model run (1.2 s: the inverse needs at least 1 s) and a prediction from it (shared, read-only for the tests)."""
    d = tmp_path_factory.mktemp("runs")
    truth, pred = d / "truth.parquet", d / "pred.parquet"
    assert main(["simulate", "case1", "--duration-s", "1.2", "--output-rate-hz", "500",
                 "--out", str(truth)]) == 0
    assert main(["invert", str(truth), "--method", "equilibrium", "--out", str(pred)]) == 0
    sig = Signals.read(truth)
    sig.write(d / "truth.csv")            # with its metadata truth.json beside it
    return {"truth": truth, "pred": pred, "csv": d / "truth.csv", "dir": d}


def tiny_sweep(path: Path, n_speeds: int = 2) -> Path:
    speeds = ", ".join(f"{40.0 + 0.01 * i:.2f}" for i in range(n_speeds))
    path.write_text(textwrap.dedent(f"""\
        [sweep]
        name = "tiny"
        seed = 1
        [base]
        name = "tiny"
        duration_s = 0.5
        output_rate_hz = 200.0
        [base.track]
        kind = "case1"
        [axes]
        speed_kmh = [{speeds}]
        """))
    return path


# --- one table: a case (at least) of every class ---------------------------------------------
def _user_folder(tmp):
    (tmp / "mine").mkdir()
    (tmp / "mine" / "thesis.tex").write_text("years of work")
    return tmp / "mine"


def _user_file(tmp):
    (tmp / "notes.txt").write_text("keep me")
    return tmp / "notes.txt"


def _copy(src, dst):
    dst.write_bytes(Path(src).read_bytes())
    return dst


def _plain_csv(tmp):
    (tmp / "plain.csv").write_text("time,acc_carbody_z_b1l\n0,1\n0.001,2\n")
    return tmp / "plain.csv"


def _user_json(tmp):
    (tmp / "notes.json").write_text('{"mine": 1}')
    return tmp / "notes.csv"


def _user_figure(tmp):
    """A PNG of the user's (a photograph, a figure from another program)."""
    (tmp / "photo.png").write_bytes(b"\x89PNG\r\n\x1a\n" + b"\x00" * 64)
    return tmp / "photo.png"


def _user_wagon(tmp):
    """A wagon parameter file of the user's, written by hand."""
    (tmp / "my_wagon.toml").write_text('load = "empty"\nprimary_roll_stiffness = 2.0e6\n')
    return tmp / "my_wagon.toml"


def _wagon_without_load(tmp):
    """A wagon file that gives a parameter alone (no load state)."""
    (tmp / "roll.toml").write_text("primary_roll_stiffness = 1.2e6\n")
    return tmp / "roll.toml"


def _run_with_wagon_file(tmp):
    """A run file naming an empty wagon's parameter file, without wagon.load."""
    (tmp / "empty_wagon.toml").write_text('load = "empty"\n')
    (tmp / "run.toml").write_text('name = "r"\nduration_s = 0.5\n[wagon]\n'
                                  'parameters = "empty_wagon.toml"\n[track]\nkind = "case1"\n')
    return tmp / "run.toml"


def _truth_with_q0(tmp, runs, q0):
    """The shared truth (CSV) with its metadata's static_wheel_load_N replaced."""
    meta = json.loads(runs["csv"].with_suffix(".json").read_text())
    return _csv_like(tmp, runs, "q0kn", meta=json.dumps(dict(meta, static_wheel_load_N=q0)))


def _symlink_to_input(tmp, runs):
    (tmp / "link.parquet").symlink_to(runs["truth"])
    return tmp / "link.parquet"


def _hardlink_to_input(tmp, runs):
    os.link(runs["pred"], tmp / "hard.parquet")
    return tmp / "hard.parquet"


def _product_sweep(tmp):
    """Three axes of 1000 values: 1e9 runs, which must be refused before any is built."""
    text = tiny_sweep(tmp / "p.toml").read_text().split("[axes]")[0]
    axis = ", ".join(str(i) for i in range(1000))
    (tmp / "p.toml").write_text(text + f'[axes]\nspeed_kmh = [{axis}]\n"sensors.noise_rms" = '
                                f'[{axis}]\n"sensors.bias" = [{axis}]\n')
    return tmp / "p.toml"


def _big_sweep(tmp):
    return tiny_sweep(tmp / "big.toml", n_speeds=2001)


CASES = [
    # 1. data loss
    ("reproduce into a folder of the user's", "loss",
     lambda t, r: ["reproduce", "--quick", "--out", _user_folder(t)], ["mine", "not written"]),
    ("study into a folder of the user's", "loss",
     lambda t, r: ["study", "--quick", "--only", "twist", "--out", _user_folder(t)],
     ["mine", "not written"]),
    ("robustness into a folder of the user's", "loss",
     lambda t, r: ["robustness", "--quick", "--out", _user_folder(t)],
     ["--out", "mine", "not a folder this command wrote"]),
    ("reproduce onto a file", "loss",
     lambda t, r: ["reproduce", "--quick", "--out", _user_file(t)], ["notes.txt", "not a folder"]),
    ("robustness onto a file (it ran for minutes, then failed)", "loss",
     lambda t, r: ["robustness", "--quick", "--out", _user_file(t)],
     ["notes.txt", "not a folder"]),
    ("reproduce into the current folder", "loss",
     lambda t, r: ["reproduce", "--quick", "--out", "."], ["--out .", "current folder"]),
    ("simulate onto a name typed as a folder (trailing slash)", "loss",
     lambda t, r: ["simulate", "case1", "--duration-s", "0.5", "--out", f"{t}/x.parquet/"],
     ["x.parquet/", "names a folder"]),
    ("invert onto its own input", "loss",
     lambda t, r: ["invert", r["truth"], "--out", r["truth"]], ["truth.parquet", "input"]),
    ("invert onto its input through a symlink", "loss",
     lambda t, r: ["invert", r["truth"], "--out", _symlink_to_input(t, r)],
     ["link.parquet", "through a link"]),
    ("invert onto its input through a hard link", "loss",
     lambda t, r: ["invert", r["pred"], "--out", _hardlink_to_input(t, r)],
     ["hard.parquet", "through a link"]),
    ("invert onto a recording of the user's", "loss",
     lambda t, r: ["invert", r["truth"], "--method", "equilibrium", "--out",
                   _copy(r["truth"], t / "mine.parquet")],
     ["--out", "mine.parquet", "not an earlier output of wagon-inverse invert"]),
    ("invert onto a CSV without metadata of the user's", "loss",
     lambda t, r: ["invert", r["truth"], "--method", "equilibrium", "--out", _plain_csv(t)],
     ["--out", "plain.csv", "not an earlier output"]),
    ("invert onto a CSV name whose metadata file is the user's", "loss",
     lambda t, r: ["invert", r["truth"], "--method", "equilibrium", "--out", _user_json(t)],
     ["--out", "notes.json", "not an earlier output"]),
    ("invert --info onto a JSON file of the user's", "loss",
     lambda t, r: ["invert", r["truth"], "--method", "equilibrium", "--out", t / "p.parquet",
                   "--info", _user_json(t).with_suffix(".json")],
     ["--info", "notes.json", "not an earlier output"]),
    ("simulate onto a prediction", "loss",
     lambda t, r: ["simulate", "case1", "--duration-s", "0.5", "--out",
                   _copy(r["pred"], t / "p.parquet")],
     ["--out", "p.parquet", "not an earlier output of wagon-inverse simulate"]),
    ("simulate onto a CSV of the user's", "loss",
     lambda t, r: ["simulate", "case1", "--duration-s", "0.5", "--out", _plain_csv(t)],
     ["--out", "plain.csv", "not an earlier output"]),
    ("track onto a CSV of the user's", "loss",
     lambda t, r: ["track", "case1", "--out", _plain_csv(t)],
     ["--out", "plain.csv", "not an earlier output of wagon-inverse track"]),
    ("track --plot onto a figure of the user's", "loss",
     lambda t, r: ["track", "case1", "--out", t / "t.csv", "--plot", _user_figure(t)],
     ["--plot", "photo.png", "not an earlier output of wagon-inverse track"]),
    ("compare --json onto a JSON file of the user's", "loss",
     lambda t, r: ["compare", r["truth"], r["pred"], "--json",
                   _user_json(t).with_suffix(".json")],
     ["--json", "notes.json", "not an earlier output of wagon-inverse compare"]),
    ("calibrate onto a wagon file of the user's", "loss",
     lambda t, r: ["calibrate", r["truth"], "--out", _user_wagon(t)],
     ["--out", "my_wagon.toml", "not an earlier output of wagon-inverse calibrate"]),
    ("compare --json with a suffix it does not write", "loss",
     lambda t, r: ["compare", r["truth"], r["pred"], "--json", t / "c.parquet"],
     ["--json", "unknown file type"]),
    ("compare --json onto the CSV input's metadata file", "loss",
     lambda t, r: ["compare", r["csv"], r["pred"], "--json", r["csv"].with_suffix(".json")],
     ["truth.json", "input"]),
    ("invert --info onto the metadata file of its own CSV output", "loss",
     lambda t, r: ["invert", r["truth"], "--out", t / "p.csv", "--info", t / "p.json"],
     ["--info", "p.json", "writes"]),
    ("track --out with a suffix it does not write", "loss",
     lambda t, r: ["track", "case1", "--out", t / "t.txt"], ["t.txt", ".txt"]),
    ("track --plot with a suffix it does not write", "loss",
     lambda t, r: ["track", "case1", "--out", t / "t.csv", "--plot", t / "t.gif"],
     ["--plot", ".gif"]),
    ("dataset into a folder of the user's (its README.md, sweep.toml would be replaced)",
     "loss", lambda t, r: ["dataset", tiny_sweep(t / "s.toml"), "--out", _user_folder(t),
                           "--simulate", FAKE], ["--out", "mine", "not a folder this command"]),
    ("dataset into its own sweep file", "loss",
     lambda t, r: ["dataset", tiny_sweep(t / "s.toml"), "--out", t / "s.toml"],
     ["s.toml", "not a folder"]),
    # 2. resources
    ("simulate with a 1 ns step", "resources",
     lambda t, r: ["simulate", "case1", "--step-s", "1e-9", "--out", t / "s.parquet"],
     ["case1", "limit", "step"]),
    ("simulate with a fine step and a long duration", "resources",
     lambda t, r: ["simulate", "case1", "--step-s", "1e-6", "--duration-s", "400",
                   "--out", t / "s.parquet"], ["memory", "limit"]),
    ("a sweep of 2001 runs without --yes", "resources",
     lambda t, r: ["dataset", _big_sweep(t), "--out", t / "ds", "--simulate", FAKE],
     ["2001 runs", "--yes"]),
    ("a sweep of 1e9 runs, even with --yes", "resources",
     lambda t, r: ["dataset", _product_sweep(t), "--out", t / "ds", "--yes"],
     ["p.toml", "1000 x 1000 x 1000", "limit"]),
    ("invert --chunk-s shorter than any record a method inverts", "errors",
     lambda t, r: ["invert", r["truth"], "--method", "rigidbody", "--chunk-s", "0.5", "--out",
                   t / "p.parquet"],
     ["chunk_s = 0.5", "at least 1 s"]),
    ("robustness --methods with no method named", "errors",
     lambda t, r: ["robustness", "--quick", "--out", t / "rb", "--methods", ""],
     ["--methods ''", "names no method"]),
    ("robustness --ensemble of a million wagons", "resources",
     lambda t, r: ["robustness", "--quick", "--out", t / "rb", "--ensemble", "1000000"],
     ["--ensemble 1000000", "at most 500"]),
    ("invert --band-draws 100000", "resources",
     lambda t, r: ["invert", r["truth"], "--method", "kalman", "--band-draws", "100000",
                   "--out", t / "p.parquet"], ["--band-draws", "100000", "<= 400", "1/sqrt(2N)"]),
    # 4. one-line errors
    ("track class3 of length 0", "errors",
     lambda t, r: ["track", "class3", "--length-m", "0", "--out", t / "t.csv"], ["--length-m"]),
    ("track class3 of length nan", "errors",
     lambda t, r: ["track", "class3", "--length-m", "nan", "--out", t / "t.csv"],
     ["--length-m", "nan"]),
    ("track class3 with a negative seed", "errors",
     lambda t, r: ["track", "class3", "--seed", "-1", "--out", t / "t.csv"], ["seed", "-1"]),
    ("text in a numeric CSV column", "errors",
     lambda t, r: ["invert", _text_csv(t), "--out", t / "p.parquet"], ["acc_carbody_z_b1l",
                                                                        "'abc'", "row 1"]),
    ("invert with a drift high-pass far outside its range", "errors",
     lambda t, r: ["invert", r["truth"], "--longest-wavelength-m", "1e9", "--out",
                   t / "p.parquet"], ["longest", "wavelength"]),
    ("invert with a low-pass below the suspension's modes", "errors",
     lambda t, r: ["invert", r["truth"], "--method", "rigidbody", "--lowpass-hz", "2",
                   "--out", t / "p.parquet"], ["--lowpass-hz = 2.0", ">= 20", "suspension"]),
    ("invert with --layout and --carbody-sensor-height-m", "errors",
     lambda t, r: ["invert", r["truth"], "--method", "rigidbody", "--layout", "layout_paper",
                   "--carbody-sensor-height-m", "2.0", "--out", t / "p.parquet"],
     ["--carbody-sensor-height-m", "--layout"]),
    ("invert reading a folder", "errors",
     lambda t, r: ["invert", t, "--out", t / "p.parquet"], ["is a folder"]),
    ("dataset --scheduler without dask", "errors",
     lambda t, r: ["dataset", tiny_sweep(t / "s.toml"), "--out", t / "ds", "--scheduler",
                   "tcp://localhost:1"], ["--scheduler", "pip install"]),
    ("check on the output of compare --json", "errors",
     lambda t, r: ["check", _compare_json(t)], ["c.json", "compare --json"]),
    ("invert with a step of 1 ns", "resources",
     lambda t, r: ["invert", r["truth"], "--integrator", "newmark", "--step-s", "1e-9",
                   "--out", t / "p.parquet"], ["--step-s", "1e-09", "limit", "per sample"]),
    # 4. one-line errors: numbers, counts and paths of any command
    ("invert with an infinite step", "errors",
     lambda t, r: ["invert", r["truth"], "--step-s", "inf", "--out", t / "p.parquet"],
     ["--step-s", "inf", "finite"]),
    ("compare --skip-s nan", "errors",
     lambda t, r: ["compare", r["truth"], r["pred"], "--skip-s", "nan"], ["--skip-s", "nan"]),
    ("study with 0 workers", "errors",
     lambda t, r: ["study", "--quick", "--only", "twist", "--workers", "0", "--out", t / "st"],
     ["--workers", "0", ">= 1"]),
    ("an output in the home folder of a user who does not exist", "errors",
     lambda t, r: ["track", "case1", "--out", "~nosuchuser4711/t.csv"],
     ["--out", "~nosuchuser4711", "home folder"]),
    ("a CSV separated by semicolons", "errors",
     lambda t, r: ["invert", _csv_like(t, r, "semi", sep=";"), "--out", t / "p.parquet"],
     ["semi.csv", "semicolons"]),
    ("a CSV with a column named twice", "errors",
     lambda t, r: ["invert", _csv_like(t, r, "dup", dup=True), "--out", t / "p.parquet"],
     ["dup.csv", "'acc_carbody_z_b1l'", "more than once"]),
    ("a CSV with a channel name in upper case", "errors",
     lambda t, r: ["invert", _csv_like(t, r, "upper", upper=True), "--out", t / "p.parquet"],
     ["upper.csv", "'ACC_CARBODY_Z_B1L'", "lower case", "'acc_carbody_z_b1l'"]),
    ("a batch --out given a file name", "errors",
     lambda t, r: ["invert", str(r["truth"].parent / "*.parquet"), "--out", t / "out.parquet"],
     ["--out", "out.parquet", "folder"]),
    ("simulate an unknown run", "errors",
     lambda t, r: ["simulate", "nosuchrun4711", "--out", t / "s.parquet"],
     ["nosuchrun4711", "shipped runs: case1", "sensor layouts: layout_minimal"]),
    ("invert a CSV whose metadata speed is true (1 km/h to Python)", "silently-wrong",
     lambda t, r: ["invert", _csv_like(t, r, "sbool", meta='{"speed_kmh": true, "load": '
                                                          '"loaded"}'),
                   "--method", "rigidbody", "--out", t / "p.parquet"],
     ["sbool.csv", "metadata speed_kmh = true", "must be a number"]),
    ("invert a CSV whose metadata car-body height is false", "silently-wrong",
     lambda t, r: ["invert", _csv_like(t, r, "hbool", meta='{"speed_kmh": 60, "load": "loaded", '
                                                          '"carbody_sensor_height_m": false}'),
                   "--method", "rigidbody", "--out", t / "p.parquet"],
     ["carbody_sensor_height_m = false", "must be a number"]),
    ("invert a CSV without a load state", "silently-wrong",
     lambda t, r: ["invert", _csv_like(t, r, "noload", meta='{"speed_kmh": 60.0}'), "--out",
                   t / "p.parquet"], ["noload.csv", "load state unknown", "--load"]),
    ("calibrate records that carry no load state", "silently-wrong",
     lambda t, r: ["calibrate", _csv_like(t, r, "noload4", meta='{"speed_kmh": 60.0}'),
                   "--out", t / "w.toml"], ["noload4.csv", "load state unknown", "--load"]),
    ("invert with a wagon file that states no load, of a record that carries none",
     "silently-wrong",
     lambda t, r: ["invert", _csv_like(t, r, "noload5", meta='{"speed_kmh": 60.0}'),
                   "--method", "equilibrium", "--wagon", _wagon_without_load(t), "--out",
                   t / "p.parquet"], ["noload5.csv", "load state unknown", "--wagon", "--load"]),
    ("calibrate with a wagon file that states no load, of records that carry none",
     "silently-wrong",
     lambda t, r: ["calibrate", _csv_like(t, r, "noload6", meta='{"speed_kmh": 60.0}'),
                   "--wagon", _wagon_without_load(t), "--out", t / "w.toml"],
     ["noload6.csv", "load state unknown", "--wagon", "--load"]),
    ("simulate a run whose wagon file's load the run's default replaces", "silently-wrong",
     lambda t, r: ["simulate", _run_with_wagon_file(t), "--out", t / "s.parquet"],
     ["wagon.parameters", "empty", "give wagon.load"]),
    ("compare with a truth whose metadata Q0 is in kN", "silently-wrong",
     lambda t, r: ["compare", _truth_with_q0(t, r, 127.4), r["pred"]],
     ["q0kn.csv", "static_wheel_load_N = 127.4", "127.4 kN", "in kN"]),
    ("compare files that carry no load state", "silently-wrong",
     lambda t, r: ["compare", _csv_like(t, r, "noload2", meta='{"speed_kmh": 60.0}'),
                   _csv_like(t, r, "noload3", meta='{"speed_kmh": 60.0}')],
     ["noload2.csv", "load state unknown", "--load"]),
    ("a CSV whose metadata file is null", "errors",
     lambda t, r: ["invert", _csv_like(t, r, "nul", meta="null"), "--out", t / "p.parquet"],
     ["nul.json", "JSON object"]),
    ("a CSV whose metadata file is a list (compare)", "errors",
     lambda t, r: ["compare", _csv_like(t, r, "lst", meta="[1, 2]"), r["pred"]],
     ["lst.json", "JSON object"]),
    ("a CSV whose metadata file is broken JSON", "errors",
     lambda t, r: ["invert", _csv_like(t, r, "brk", meta="{speed"), "--out", t / "p.parquet"],
     ["brk.json", "cannot read"]),
    ("dataset with a truth model that does not import", "errors",
     lambda t, r: ["dataset", tiny_sweep(t / "s.toml"), "--out", t / "ds", "--simulate",
                   "nosuchmodule4711:simulate"], ["--simulate", "nosuchmodule4711"]),
    ("simulate reading a folder", "errors",
     lambda t, r: ["simulate", t, "--out", t / "s.parquet"], ["is a folder", "TOML"]),
    ("invert reading a broken link", "errors",
     lambda t, r: ["invert", _broken_link(t), "--out", t / "p.parquet"],
     ["gone.parquet", "broken link"]),
    ("invert reading a named pipe", "errors",
     lambda t, r: ["invert", _fifo(t), "--out", t / "p.parquet"], ["f.csv", "not a regular"]),
    ("check on a folder", "errors",
     lambda t, r: ["check", t], ["is a folder"]),
    # 5. silently wrong output
    ("track on a grid coarser than its defect", "silently-wrong",
     lambda t, r: ["track", "case1", "--dx-m", "1e308", "--out", t / "t.csv"],
     ["dx_m", "shortest feature"]),
    # 6. commands doing what they say
    ("track case1 with --length-m", "does-what-it-says",
     lambda t, r: ["track", "case1", "--length-m", "100", "--out", t / "t.csv"],
     ["--length-m", "classN"]),
    ("compare --skip-s negative", "does-what-it-says",
     lambda t, r: ["compare", r["truth"], r["pred"], "--skip-s=-5"], ["--skip-s", "-5"]),
    ("compare --skip-s beyond the record", "does-what-it-says",
     lambda t, r: ["compare", r["truth"], r["pred"], "--skip-s", "100"], ["--skip-s", "100"]),
]


def _text_csv(tmp):
    p = tmp / "text.csv"
    p.write_text("time,acc_carbody_z_b1l\n0,1\n0.001,abc\n0.002,1\n")
    return p


def _csv_like(tmp, runs, name, sep=",", dup=False, meta=None, upper=False):
    """The shared CSV run rewritten: another separator, a column twice, other metadata, a
    channel name in upper case."""
    lines = runs["csv"].read_text().splitlines()
    if dup:
        head = lines[0].split(",")
        head[2] = head[1]
        lines[0] = ",".join(head)
    if upper:
        lines[0] = lines[0].replace("acc_carbody_z_b1l", "ACC_CARBODY_Z_B1L")
    p = tmp / f"{name}.csv"
    p.write_text("\n".join(line.replace(",", sep) for line in lines) + "\n")
    side = runs["csv"].with_suffix(".json").read_text()
    p.with_suffix(".json").write_text(side if meta is None else meta)
    return p


def _broken_link(tmp):
    (tmp / "gone.parquet").symlink_to(tmp / "deleted.parquet")
    return tmp / "gone.parquet"


def _fifo(tmp):
    os.mkfifo(tmp / "f.csv")
    return tmp / "f.csv"


def _compare_json(tmp):
    p = tmp / "c.json"
    p.write_text(json.dumps({"kind": "compare", "channels": {}, "summary": {}}))
    return p


@pytest.mark.parametrize("what, klass, make, names", CASES, ids=[c[0] for c in CASES])
def test_bad_input_is_one_line_and_changes_nothing(tmp_path, monkeypatch, capsys, runs, what,
                                                   klass, make, names):
    monkeypatch.chdir(tmp_path)
    if "dask" in what:
        monkeypatch.setitem(sys.modules, "dask.distributed", None)   # as if not installed
    args = make(tmp_path, runs)
    before, before_runs = snapshot(tmp_path), snapshot(runs["dir"])
    rc, _, err = run_cli(args, capsys)
    assert_refused(rc, err, names)
    assert snapshot(tmp_path) == before
    assert snapshot(runs["dir"]) == before_runs


def test_invert_and_simulate_rerun_onto_their_own_outputs(tmp_path, capsys, runs):
    """A rerun replaces the command's own earlier output (a CSV with its metadata file too)."""
    for _ in range(2):
        rc, _, err = run_cli(["invert", runs["truth"], "--method", "equilibrium",
                              "--out", tmp_path / "p.csv", "--info", tmp_path / "i.json"], capsys)
        assert rc == 0, err
        rc, _, err = run_cli(["simulate", "case1", "--duration-s", "0.5", "--output-rate-hz",
                              "200", "--out", tmp_path / "s.parquet"], capsys)
        assert rc == 0, err


def test_a_wagon_file_without_load_takes_the_records_load(tmp_path, capsys, runs):
    """invert --wagon with a file that states no load state inverted an empty record as loaded
    (the dataclass's default, "differs from wagon.load 'loaded': using the wagon's"): the
    record's load is taken; a load the file states, or --load, still wins."""
    from scenarios.signals import read_meta

    sig = Signals.read(runs["truth"])
    sig.meta = dict(sig.meta, load="empty")
    src = tmp_path / "empty.parquet"
    sig.write(src)
    wagon = _wagon_without_load(tmp_path)
    for extra, load in (([], "empty"), (["--load", "loaded"], "loaded")):
        rc, out, err = run_cli(["invert", src, "--method", "equilibrium", "--wagon", wagon,
                                "--out", tmp_path / "p.parquet", *extra], capsys)
        assert rc == 0, err
        assert read_meta(tmp_path / "p.parquet")["load"] == load
        assert ("differs from wagon.load" in out) == (load == "loaded"), out
    (tmp_path / "stated.toml").write_text('load = "loaded"\n')
    rc, out, err = run_cli(["invert", src, "--method", "equilibrium", "--wagon",
                            tmp_path / "stated.toml", "--out", tmp_path / "p.parquet"], capsys)
    assert rc == 0 and read_meta(tmp_path / "p.parquet")["load"] == "loaded", err
    assert "differs from wagon.load 'loaded'" in out


def test_compare_takes_load_over_the_truths_q0_and_warns_where_its_wheels_disagree(
        tmp_path, capsys, runs):
    """--load was ignored where the truth's metadata states its Q0, and the truth's Q0 printed
    as the given load state's ("Q0 = 127.41 kN (empty)"); now --load's Q0 is used and, far
    from the truth's own mean wheel load, warned of. The truth's own Q0 agrees: no warning."""
    rc, out, err = run_cli(["compare", runs["truth"], runs["pred"], "--load", "empty"], capsys)
    assert rc == 0, err
    assert "Q0 = 24.59 kN (empty)" in out
    assert "warning: the nominal empty wagon's Q0 = 24.59 kN against the true wheel loads' " \
           "mean of 127.4 kN" in out
    rc, out, err = run_cli(["compare", runs["truth"], runs["pred"]], capsys)
    assert rc == 0 and "Q0 = 127.41 kN (loaded)" in out and "warning: the nominal" not in out


def test_track_and_compare_rerun_onto_their_own_outputs(tmp_path, capsys, runs):
    """track's table and figure and compare's JSON are replaced by a rerun, in every figure
    type; before, a user's file of that name was replaced too."""
    for _ in range(2):
        for suffix in (".png", ".jpg", ".pdf", ".svg"):
            rc, _, err = run_cli(["track", "case1", "--out", tmp_path / "t.parquet",
                                  "--plot", tmp_path / f"t{suffix}"], capsys)
            assert rc == 0, err
        rc, _, err = run_cli(["track", "case1", "--out", tmp_path / "t.csv"], capsys)
        assert rc == 0, err
        rc, _, err = run_cli(["compare", runs["truth"], runs["pred"], "--json",
                              tmp_path / "c.json"], capsys)
        assert rc == 0, err


def test_a_quoted_tilde_is_the_home_folder(tmp_path, monkeypatch, capsys):
    home = tmp_path / "home"
    home.mkdir()
    monkeypatch.setenv("HOME", str(home))
    monkeypatch.chdir(tmp_path)
    rc, _, err = run_cli(["track", "case1", "--out", "~/t.csv"], capsys)
    assert rc == 0, err
    assert (home / "t.csv").is_file() and not (tmp_path / "~").exists()


# --- every subcommand against a read-only folder, a full disk, a folder in place of the file -
def _commands(d: Path, runs, sweep: Path):
    """(name, argv, output path) of every subcommand writing into ``d``."""
    return [
        ("track", ["track", "case1", "--out", d / "t.csv"], d / "t.csv"),
        ("simulate", ["simulate", "case1", "--duration-s", "0.3", "--out", d / "s.parquet"],
         d / "s.parquet"),
        ("invert", ["invert", runs["truth"], "--method", "equilibrium", "--out",
                    d / "p.parquet"], d / "p.parquet"),
        ("compare", ["compare", runs["truth"], runs["pred"], "--json", d / "c.json"],
         d / "c.json"),
        ("reproduce", ["reproduce", "--quick", "--out", d / "r.csv"], None),
        ("dataset", ["dataset", sweep, "--out", d / "ds", "--workers", "1", "--simulate", FAKE],
         None),
    ]


def _mount(target: Path, options: str) -> bool:
    if os.geteuid() != 0:
        return False
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(target)],
                       capture_output=True)
    return r.returncode == 0


@pytest.fixture
def read_only(tmp_path):
    """A folder nobody may write into: a read-only tmpfs (as root), else mode 0555."""
    d = tmp_path / "ro"
    d.mkdir()
    mounted = _mount(d, "ro,size=64k")
    if not mounted:
        d.chmod(0o555)
    yield d
    if mounted:
        subprocess.run(["umount", str(d)], check=True)
    else:
        d.chmod(0o755)


@pytest.fixture
def full_disk(tmp_path, monkeypatch):
    """A folder on a full disk: a tiny tmpfs filled up (as root), else every write into it
    fails with ENOSPC (mocked in this process)."""
    d = tmp_path / "full"
    d.mkdir()
    mounted = _mount(d, "size=64k")
    if mounted:
        with open(d / ".filler", "wb") as fh:
            try:
                fh.write(b"\0" * (1 << 20))
            except OSError as exc:
                assert exc.errno == errno.ENOSPC
    else:
        _mock_full(monkeypatch, d)
    yield d
    if mounted:
        subprocess.run(["umount", str(d)], check=True)


def _mock_full(monkeypatch, d: Path):
    import shutil
    import tempfile

    def inside(p):
        return str(os.path.abspath(p)).startswith(str(d))

    def refuse(p):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(p))

    real_mkstemp, real_mkdtemp, real_open = tempfile.mkstemp, tempfile.mkdtemp, open
    real_mkdir, real_usage = Path.mkdir, shutil.disk_usage
    monkeypatch.setattr(tempfile, "mkstemp", lambda *a, dir=None, **k: refuse(dir)
                        if dir is not None and inside(dir) else real_mkstemp(*a, dir=dir, **k))
    monkeypatch.setattr(tempfile, "mkdtemp", lambda *a, dir=None, **k: refuse(dir)
                        if dir is not None and inside(dir) else real_mkdtemp(*a, dir=dir, **k))
    monkeypatch.setattr(Path, "mkdir", lambda self, *a, **k: refuse(self) if inside(self)
                        else real_mkdir(self, *a, **k))
    monkeypatch.setattr(shutil, "disk_usage", lambda p: real_usage(p)._replace(free=0)
                        if inside(p) else real_usage(p))

    def fake_open(file, mode="r", *a, **k):
        if isinstance(file, (str, Path)) and any(c in mode for c in "wax+") and inside(file):
            refuse(file)
        return real_open(file, mode, *a, **k)

    monkeypatch.setattr("builtins.open", fake_open)


@pytest.mark.parametrize("condition", ["read_only", "full_disk", "folder_in_place"])
def test_every_command_against_an_unwritable_output(request, tmp_path, monkeypatch, capsys,
                                                     runs, condition):
    monkeypatch.chdir(tmp_path)
    sweep = tiny_sweep(tmp_path / "s.toml")
    if condition == "folder_in_place":
        d = tmp_path / "place"
        d.mkdir()
    else:
        d = request.getfixturevalue(condition)
    for name, args, out_file in _commands(d, runs, sweep):
        if condition == "folder_in_place":
            if out_file is None:       # folder outputs: a file where the folder should be
                target = Path(args[args.index("--out") + 1])
                target.write_text("a file")
            else:
                out_file.mkdir()
        before = snapshot(d)
        rc, _, err = run_cli(args, capsys)
        assert_refused(rc, err, [d], code=2)
        assert snapshot(d) == before, name
    # check writes nothing: it works from a read-only folder or a full disk alike
    metrics = runs["dir"] / "m.json"
    metrics.write_text(json.dumps({"cases": {}}))
    rc, out, err = run_cli(["check", metrics], capsys)   # none of the limits' metrics in it
    assert rc == 2 and "Traceback" not in err and "no limit's metric" in err


# --- what the commands write --------------------------------------------------------------
def test_track_writes_what_the_suffix_says(tmp_path):
    for name in ("t.parquet", "t.csv"):
        assert main(["track", "case2", "--out", str(tmp_path / name)]) == 0
    a = pd.read_parquet(tmp_path / "t.parquet")
    b = pd.read_csv(tmp_path / "t.csv")
    assert (tmp_path / "t.parquet").read_bytes()[:4] == b"PAR1"
    np.testing.assert_allclose(a.to_numpy(), b.to_numpy(), rtol=1e-12, atol=1e-15)
    magic = {"png": b"\x89PNG", "jpg": b"\xff\xd8\xff", "pdf": b"%PDF", "svg": b"<?xml"}
    for suffix, head in magic.items():
        p = tmp_path / f"x.{suffix}"
        assert main(["track", "case1", "--out", str(tmp_path / "t.csv"), "--plot", str(p)]) == 0
        assert p.read_bytes()[:len(head)] == head, suffix


def test_simulate_applies_the_sensor_model_and_says_so(tmp_path):
    run = tmp_path / "noisy.toml"
    run.write_text('[track]\nkind = "case1"\n[sensors]\nnoise_rms = 0.05\nseed = 3\n')
    common = ["--duration-s", "0.4", "--output-rate-hz", "500"]
    assert main(["simulate", str(run), *common, "--out", str(tmp_path / "m.parquet")]) == 0
    assert main(["simulate", str(run), *common, "--no-sensors",
                 "--out", str(tmp_path / "c.parquet")]) == 0
    m, c = Signals.read(tmp_path / "m.parquet"), Signals.read(tmp_path / "c.parquet")
    assert m.meta["measured"] is True and m.meta["sensor_model"]["noise_rms"] == 0.05
    assert c.meta["measured"] is False
    noise = m["acc_carbody_z_b1l"] - c["acc_carbody_z_b1l"]
    assert np.std(noise) == pytest.approx(0.05, rel=0.15)         # the model's RMS
    for col in ("force_wr_z_w1l", "force_ss_z_b1l", "track_z_w1l"):
        np.testing.assert_array_equal(m[col], c[col])              # true forces: noise-free


def test_compare_gives_near_zero_peaks_relative_to_the_channel_scale(tmp_path, capsys):
    t = np.arange(0, 1, 1e-3)
    q = 50e3 + 5e3 * np.sin(2 * np.pi * 3 * t)
    y = 4e3 * np.sin(2 * np.pi * 2 * t)           # a lateral force: min and max far from 0
    y_true = y.copy()
    y_true[y_true > 0] *= 0.002                   # true max ~8 N: near zero
    truth = Signals(pd.DataFrame({"time": t, "force_wr_z_w1l": q, "force_wr_y_w1l": y_true}),
                    {"load": "loaded", "static_wheel_load_N": 50e3})
    pred = Signals(pd.DataFrame({"time": t, "force_wr_z_w1l": q * 0.99,
                                 "force_wr_y_w1l": y_true + 16.0}))
    truth.write(tmp_path / "t.parquet")
    pred.write(tmp_path / "p.parquet")
    rc, out, _ = run_cli(["compare", tmp_path / "t.parquet", tmp_path / "p.parquet", "--json",
                          tmp_path / "c.json"], capsys)
    assert rc == 0
    row = json.loads((tmp_path / "c.json").read_text())["channels"]["force_wr_y_w1l"]
    e = row["display_errors"]
    # the true max is 8 N: against itself a 16 N offset is 200 %; against the channel's scale
    # (max - min = 4008 N) 0.4 %
    assert e["basis_max"] == "scale" and e["err_max"] == pytest.approx(16.0 / 4008.0, rel=1e-6)
    assert abs(row["err_max"]) > 1.5
    assert e["basis_min"] == "true" and e["err_min"] == pytest.approx(row["err_min"])
    # wheel unloading is shown, as the help says: (Q0 - Qmin)/Q0 = 5/50 true, 1 - 0.99*0.9 pred
    assert "wheel unloading" in out and "true   10.0 %" in out and "pred   10.9 %" in out


@pytest.mark.parametrize("command", ["track", "simulate", "invert", "compare", "reproduce",
                                     "check", "dataset"])
def test_help_shows_no_doubled_percent(capsys, command):
    with pytest.raises(SystemExit):
        main([command, "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "%%" not in text and len(text) > 200
    if command == "check":
        assert "'reproduce' writes" in text


# --- interrupts, kills, stale folders -----------------------------------------------------
def _default_sigint():
    """Children get the default Ctrl-C handling whatever the runner's: a shell that starts the
    suite in the background (no job control) makes its children ignore SIGINT, and Python then
    installs no KeyboardInterrupt handler."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _popen(args, **kw):
    env = dict(os.environ, PYTHONPATH=f"{ROOT}{os.pathsep}{HERE}")
    return subprocess.Popen([sys.executable, "-m", "validation", *map(str, args)], cwd=ROOT,
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, preexec_fn=_default_sigint, **kw)


def _wait_cpu_seconds(p, seconds, timeout=180.0):
    """Wait until process ``p`` has used ``seconds`` of CPU (Linux /proc; elsewhere wall time):
    on a loaded machine the imports alone can take longer than any fixed wall-clock wait."""
    stat = Path(f"/proc/{p.pid}/stat")
    if not stat.exists():
        time.sleep(seconds)
        return
    tick = os.sysconf("SC_CLK_TCK")
    t0 = time.time()
    while time.time() - t0 < timeout and p.poll() is None:
        fields = stat.read_text().rsplit(")", 1)[1].split()
        if (int(fields[11]) + int(fields[12])) / tick >= seconds:     # utime + stime
            return
        time.sleep(0.1)


def test_ctrl_c_while_the_command_line_starts_is_an_interrupt_too(tmp_path):
    out = tmp_path / "s.parquet"
    p = _popen(["simulate", "case1", "--out", out])
    # past the interpreter's start (a SIGINT before it installs its handler kills it, as any
    # program) and still importing numpy, scipy, pandas (about 2.5 s of CPU)
    _wait_cpu_seconds(p, 0.4)
    os.killpg(p.pid, signal.SIGINT)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 130, err
    assert "interrupted" in err and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []


def test_ctrl_c_in_simulate_is_an_interrupt_and_keeps_the_old_output(tmp_path):
    out = tmp_path / "s.parquet"          # an earlier run's output, which a rerun may replace
    Signals(pd.DataFrame({"time": [0.0, 0.001]}), {"forward_model": "earlier"}).write(out)
    previous = out.read_bytes()
    p = _popen(["simulate", "case1", "--step-s", "5e-5", "--out", out])
    _wait_cpu_seconds(p, 8.0)          # past the imports and the build: inside the integration
    assert p.poll() is None
    os.killpg(p.pid, signal.SIGINT)    # Ctrl-C reaches the whole process group
    _, err = p.communicate(timeout=30)
    assert p.returncode == 130, err
    assert "interrupted" in err and "Traceback" not in err and "failed" not in err
    assert out.read_bytes() == previous
    assert sorted(x.name for x in tmp_path.iterdir()) == ["s.parquet"]


def test_sigterm_in_a_chunked_invert_leaves_no_partial_output(tmp_path, fra_run):
    """SIGTERM (a batch system's stop, ``timeout``) killed a single invert outright and left
    its hidden temporary output, the windows written so far, beside --out for good; it stops
    as Ctrl-C does now (exit 130), removing it, and an earlier output stays as it was."""
    src = tmp_path / "long.parquet"
    fra_run(duration_s=300.0).write(src)
    out = tmp_path / "out" / "f.parquet"
    out.parent.mkdir()
    p = _popen(["invert", src, "--method", "kalman", "--out", out])
    t0 = time.time()
    while not list(out.parent.glob(".*.tmp")) and p.poll() is None and time.time() - t0 < 300:
        time.sleep(0.05)
    assert p.poll() is None, p.communicate()
    os.kill(p.pid, signal.SIGTERM)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 130, err
    assert "interrupted" in err and "Traceback" not in err
    assert list(out.parent.iterdir()) == []


def test_ctrl_c_in_dataset_records_no_failure_and_a_rerun_computes_the_rest(tmp_path):
    # 10 runs of 1.5 s on 2 workers: at least 7.5 s of work, so that the interrupt (sent once
    # the first run is written) always arrives before the end, however loaded the machine
    sweep = tiny_sweep(tmp_path / "s.toml", n_speeds=10)
    out = tmp_path / "ds"
    env = dict(os.environ, PYTHONPATH=f"{ROOT}{os.pathsep}{HERE}", FAKE_SIM_SLEEP_S="1.5")
    p = subprocess.Popen([sys.executable, "-m", "validation", "dataset", str(sweep),
                          "--out", str(out), "--workers", "2", "--simulate", FAKE], cwd=ROOT,
                         env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         start_new_session=True, preexec_fn=_default_sigint)
    t0 = time.time()
    while not list((out / "runs").glob("*.parquet")) and time.time() - t0 < 60:
        time.sleep(0.05)
    os.killpg(p.pid, signal.SIGINT)
    t_stop = time.time()
    stdout, err = p.communicate(timeout=30)
    assert time.time() - t_stop < 10, "stopping took too long"
    assert p.returncode == 130, err
    assert not list((out / "runs").glob("*.failed.json")), "an interrupted run became a failure"
    assert "Traceback" not in err
    rc = main(["dataset", str(sweep), "--out", str(out), "--simulate", FAKE, "--workers", "1"])
    assert rc == 0
    m = pd.read_parquet(out / "manifest.parquet")
    assert len(m) == 10 and (m["status"] == "ok").all()


_STOP_SCRIPT = """
import os, sys, time
sys.path[:0] = [{root!r}, {here!r}]
from validation import engine
import test_bad_input_cli as t
pids = os.path.join({tmp!r}, "pids")
for _ in engine.map_unordered(t.sleeper, [pids] * {n}, workers=2, progress=False):
    pass
"""


def sleeper(pids_file):
    """A job that records its worker's pid, then sleeps."""
    with open(pids_file, "a") as fh:
        fh.write(f"{os.getpid()}\n")
    time.sleep(30)


def _worker_pids(tmp_path, timeout=60):
    t0 = time.time()
    while time.time() - t0 < timeout:
        f = tmp_path / "pids"
        if f.exists() and len(set(f.read_text().split())) >= 2:
            return {int(x) for x in f.read_text().split()}
        time.sleep(0.05)
    raise AssertionError("the workers did not start")


def _wait_gone(pids, timeout):
    t0 = time.time()
    while time.time() - t0 < timeout:
        if not any(engine.process_alive(pid) for pid in pids):
            return time.time() - t0
        time.sleep(0.05)
    raise AssertionError(f"workers {[p for p in pids if engine.process_alive(p)]} outlived "
                         "the stop")


@pytest.mark.parametrize("how", ["SIGINT to a sweep of 20000 jobs", "SIGKILL"])
def test_stopping_a_sweep_is_prompt_and_leaves_no_worker(tmp_path, how):
    n = 20000 if how.startswith("SIGINT") else 4
    code = _STOP_SCRIPT.format(root=str(ROOT), here=str(HERE), tmp=str(tmp_path), n=n)
    p = subprocess.Popen([sys.executable, "-c", code], stderr=subprocess.PIPE, text=True,
                         start_new_session=True, preexec_fn=_default_sigint)
    pids = _worker_pids(tmp_path)
    if how == "SIGKILL":
        p.kill()                      # the coordinator alone: its workers must follow it
    else:
        os.killpg(p.pid, signal.SIGINT)
    p.communicate(timeout=30)
    took = _wait_gone(pids, timeout=10)
    assert took < 5.0


def test_a_later_reproduction_removes_only_stale_partial_folders(tmp_path):
    from validation import reproduce as rep

    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    out = tmp_path / "results"
    host = os.uname().nodename
    stale, live, foreign = (tmp_path / f".results.partial-{k}" for k in ("a", "b", "c"))
    for d, owner in ((stale, f"{dead.pid} {host}"), (live, f"{os.getpid()} {host}"),
                     (foreign, None)):
        d.mkdir()
        (d / "runs").mkdir()
        if owner:
            (d / rep.OWNER).write_text(owner + "\n")
    rep._recover(out)
    assert not stale.exists() and live.exists() and foreign.exists()


def test_a_swap_cut_between_its_renames_is_undone(tmp_path):
    from validation import reproduce as rep

    old = tmp_path / ".results.old"
    old.mkdir()
    (old / outputs.STAMP).write_text("")
    (old / "report.md").write_text("previous")
    rep._recover(tmp_path / "results")
    assert (tmp_path / "results" / "report.md").read_text() == "previous" and not old.exists()


def test_an_internal_error_says_so_without_a_traceback(monkeypatch, capsys, tmp_path):
    import validation.commands.track as track

    def bug(*a, **k):
        raise ZeroDivisionError("division by zero")

    monkeypatch.setattr(track, "resolve_track", bug)
    rc, _, err = run_cli(["track", "case1", "--out", tmp_path / "t.csv"], capsys)
    assert rc == 3 and "internal error" in err and "ZeroDivisionError" in err
    assert "Traceback" not in err and "--debug" in err
    rc, _, err = run_cli(["--debug", "track", "case1", "--out", tmp_path / "t.csv"], capsys)
    assert rc == 3 and "Traceback" in err
    # after the subcommand, as a user types it ("unrecognized arguments: --debug" before)
    rc, _, err = run_cli(["track", "case1", "--out", tmp_path / "t.csv", "--debug"], capsys)
    assert rc == 3 and "Traceback" in err


@pytest.mark.parametrize("command", [
    ["track", "case1", "--out", "t.csv"], ["simulate", "case1", "--out", "r.parquet"],
    ["invert", "r.parquet", "--out", "p.parquet"], ["compare", "r.parquet", "p.parquet"],
    ["reproduce", "--out", "results"], ["check", "metrics.json"],
    ["dataset", "ml_small", "--out", "data"], ["study", "--out", "studies"],
    ["robustness", "--out", "rob"], ["calibrate", "rec.parquet", "--out", "wagon.toml"],
], ids=lambda c: c[0])
def test_the_global_flags_are_taken_after_every_subcommand(command):
    from validation.cli import COMMANDS, build_parser

    parser = build_parser()
    assert command[0] in COMMANDS
    for flags in ([], ["--debug"], ["-v"], ["--verbose", "--debug"]):
        for args in (flags + command, command + flags, command[:1] + flags + command[1:]):
            ns = parser.parse_args(args)
            assert ns.command == command[0]
            assert ns.debug == ("--debug" in flags), args
            assert ns.verbose == any(f in ("-v", "--verbose") for f in flags), args


def test_a_negative_number_in_e_notation_is_an_options_value(tmp_path, capsys, runs):
    """``--c-eq -1e5`` gave argparse's "expected one argument" (``-100`` and ``--c-eq=-1e5``
    were read); now it reaches the option's own check."""
    out = tmp_path / "p.parquet"
    for value in ("-1e5", "-1.5E+5", "-.5e1"):
        rc, _, err = run_cli(["invert", runs["truth"], "--method", "full2d", "--out", out,
                              "--c-eq", value], capsys)
        assert_refused(rc, err, ["--c-eq", f"= {float(value)}", "must be >= 0"])
    rc, _, err = run_cli(["compare", runs["truth"], runs["pred"], "--skip-s", "-5e0"], capsys)
    assert_refused(rc, err, ["--skip-s", "-5"])
    rc, _, err = run_cli(["invert", runs["truth"], "--method", "full2d", "--out", out,
                          "--c-eq", "-inf"], capsys)
    assert_refused(rc, err, ["--c-eq", "must be a finite number"])
    assert not out.exists()


# --- the size estimates, by hand ------------------------------------------------------------
def test_run_estimate_counts_steps_and_stored_samples_by_hand():
    from scenarios.runs import load_run
    from validation import resources as rs

    run = load_run("case1").with_changes(**{"solver.step_s": 1e-4, "duration_s": 2.0,
                                            "output_rate_hz": 1000.0})
    e = rs.estimate(run)
    assert e.steps == 20000 and e.stored_samples == 2001        # every 10th step stored
    assert e.memory_bytes == pytest.approx(rs.BASE_BYTES + 20000 * rs.BYTES_PER_STEP
                                           + 2001 * rs.BYTES_PER_STORED_SAMPLE)
    odd = rs.estimate(run.with_changes(**{"solver.step_s": 3e-4}))
    assert odd.stored_samples == odd.steps + 1                 # 1 ms is no whole number of steps
    with pytest.raises(rs.ResourceError, match=r"memory.*limit of .*1 GB available"):
        rs.check_run(run.with_changes(**{"solver.step_s": 1e-6}), "r", memory_bytes=1e9)
    with pytest.raises(rs.ResourceError, match="per run with 4 workers"):
        rs.check_run(run, "r", workers=4, memory_bytes=4 * rs.estimate(run).memory_bytes)
    rs.check_run(run, "r", workers=1, memory_bytes=2 * rs.estimate(run).memory_bytes)


def test_sweep_above_the_limits_needs_yes(tmp_path):
    from validation import resources as rs

    one = rs.RunEstimate(steps=1000, stored_samples=1001, memory_bytes=3e8, wall_s=10.0,
                         file_bytes=1e6)
    ok = rs.check_sweep([one] * 10, 2, tmp_path, "s")
    assert ok.wall_s == pytest.approx(50.0) and ok.disk_bytes == pytest.approx(1e7)
    assert "10 runs" in ok.line("s") and "10 MB" in ok.line("s")
    many = [one] * (rs.MAX_SWEEP_RUNS + 1)
    with pytest.raises(rs.ResourceError, match=f"more than {rs.MAX_SWEEP_RUNS} runs.*--yes"):
        rs.check_sweep(many, 2, tmp_path, "s")
    assert rs.check_sweep(many, 2, tmp_path, "s", yes=True).runs == rs.MAX_SWEEP_RUNS + 1
    huge = rs.RunEstimate(1, 1, 1.0, 1.0, file_bytes=1e18)     # more than any disk holds
    with pytest.raises(rs.ResourceError, match="free on the disk"):
        rs.check_sweep([huge], 1, tmp_path, "s")
    # --yes lifts the runs and time limits, not the disk's: the sweep went on until the disk
    # was full, every run after that recorded as failed
    with pytest.raises(rs.ResourceError, match="free on the disk.*not this one"):
        rs.check_sweep([huge], 1, tmp_path, "s", yes=True)
    # a resumed sweep needs the disk of the runs not yet on it only (its finished runs' files
    # already take their space): with them on disk it starts, the announced size the whole
    assert rs.check_sweep([huge], 1, tmp_path, "s", on_disk_bytes=1e18).disk_bytes == 1e18


def _little_free_space(monkeypatch, d: Path, free: int) -> None:
    """The disk of ``d`` reports ``free`` bytes free (writes still succeed)."""
    import shutil

    real = shutil.disk_usage
    monkeypatch.setattr(shutil, "disk_usage", lambda p: real(p)._replace(free=free)
                        if str(os.path.abspath(p)).startswith(str(d)) else real(p))


def test_outputs_larger_than_the_free_disk_are_refused_before_any_work(tmp_path, monkeypatch,
                                                                       capsys, runs):
    """invert (one file, a batch) and dataset --yes checked no free space: they wrote until
    the disk was full, starving everything else that writes to it (a batch and a dataset then
    recorded every later file or run as failed). Now refused up front, nothing written."""
    d = tmp_path / "disk"
    d.mkdir()
    _little_free_space(monkeypatch, d, 10_000)      # a few kB: less than any output here
    src = tmp_path / "in"
    src.mkdir()
    for name in ("a", "b"):
        (src / f"{name}.parquet").write_bytes(runs["truth"].read_bytes())
    cases = [
        (["invert", runs["truth"], "--method", "equilibrium", "--out", d / "p.parquet"],
         ["--out", "MB needed"]),
        (["invert", runs["truth"], "--method", "kalman", "--out", d / "p.csv"],
         ["--out", "MB needed"]),
        (["invert", str(src / "*.parquet"), "--method", "equilibrium", "--out", d / "batch"],
         ["--out", "MB needed"]),
        (["dataset", tiny_sweep(tmp_path / "s.toml"), "--out", d / "ds", "--yes",
          "--simulate", FAKE], ["free on the disk", "not this one"]),
    ]
    for args, names in cases:
        rc, _, err = run_cli(args, capsys)
        assert_refused(rc, err, names)
        assert list(d.iterdir()) == [], (args, list(d.iterdir()))
    # with the space there, the same inversion writes its file
    _little_free_space(monkeypatch, d, 10 ** 12)
    rc, _, err = run_cli(cases[0][0], capsys)
    assert rc == 0, err
    assert (d / "p.parquet").is_file()


def test_invert_prints_each_warning_once(tmp_path, runs):
    import subprocess
    import sys

    # a chunked kalman inversion inverts the fit record first: each warning (here: no lateral
    # excitation in Case 1) was logged by both passes and printed by the command, three times.
    # The command's own process: in pytest the logging handlers are pytest's
    for method in ("kalman", "equilibrium"):
        done = subprocess.run([sys.executable, "-m", "validation", "invert", str(runs["truth"]),
                               "--method", method, "--out", str(tmp_path / f"{method}.parquet")],
                              capture_output=True, text=True, timeout=600)
        assert done.returncode == 0, done.stderr
        text = done.stdout + done.stderr
        assert text.count("every lateral acceleration is constant") == 1, text


@pytest.mark.parametrize("edit, names", [
    ("speed_zero", ["speed_kmh", "0.0", "row 100"]),
    ("speed_spike", ["speed_kmh", "6000", "row 500"]),
    ("speed_nan", ["speed_kmh", "nan", "row 0"]),
    ("speed_step", ["speed_kmh", "60 to 30 km/h", "row 300", "deceleration of 16.7 m/s²"]),
    ("time_backwards", ["time", "does not increase", "row 1"]),
    ("text_cell", ["acc_carbody_z_b1l", "row 300", "'abc'"]),
    ("nan_cell", ["acc_carbody_z_b1l", "non-finite", "row 300"]),
    ("time_datetime", ["column 'time'", "date-time", "seconds as numbers"]),
    ("time_duration", ["column 'time'", "duration", "seconds as numbers"]),
    ("bool_channel", ["acc_carbody_z_b1l", "booleans", "numbers in m/s²"]),
])
def test_invert_refuses_a_broken_speed_column_time_base_or_text_cell(tmp_path, capsys, runs,
                                                                       edit, names):
    # a chunked inversion read the speed column's mean, a backwards time base and a Parquet
    # text column before anything checked them: a plausible mean speed of a broken column,
    # or an internal error
    sig = Signals.read(runs["truth"])
    d = sig.data.copy()
    if edit.startswith("speed"):
        v = np.full(len(d), 60.0)
        if edit == "speed_step":    # 60 -> 30 km/h from one sample to the next
            v[300:] = 30.0
        else:
            v[{"speed_zero": 100, "speed_spike": 500, "speed_nan": 0}[edit]] = {
                "speed_zero": 0.0, "speed_spike": 6000.0, "speed_nan": np.nan}[edit]
        d["speed_kmh"] = v
    elif edit == "time_backwards":
        d["time"] = d["time"].to_numpy()[::-1]
    elif edit == "time_datetime":    # Parquet timestamp[ns]: "has 2 samples: need at least 3"
        d["time"] = pd.Timestamp("2026-01-01") + pd.to_timedelta(d["time"], unit="s")
    elif edit == "time_duration":    # Parquet duration[ns]
        d["time"] = pd.to_timedelta(d["time"], unit="s")
    elif edit == "bool_channel":     # read as 0 and 1 before ("looks clipped" at most)
        d["acc_carbody_z_b1l"] = d["acc_carbody_z_b1l"] > 0
    elif edit == "nan_cell":         # a detrended channel: its line was NaN at every row
        d.loc[300, "acc_carbody_z_b1l"] = np.nan
    else:
        d["acc_carbody_z_b1l"] = d["acc_carbody_z_b1l"].astype(object)
        d.loc[300, "acc_carbody_z_b1l"] = "abc"
        d["acc_carbody_z_b1l"] = d["acc_carbody_z_b1l"].astype(str)
    src = tmp_path / "in.parquet"
    d.to_parquet(src)
    out = tmp_path / "out.parquet"
    rc, _, err = run_cli(["invert", src, "--method", "rigidbody", "--out", out], capsys)
    assert_refused(rc, err, names)
    assert not out.exists()


def test_an_output_file_that_is_a_folder_is_named_so(tmp_path, capsys, runs):
    folder = tmp_path / "results"
    folder.mkdir()
    rc, _, err = run_cli(["invert", runs["truth"], "--method", "equilibrium", "--out", folder],
                         capsys)
    assert_refused(rc, err, ["--out", "is a folder", ".parquet"])
    assert list(folder.iterdir()) == []


def test_kalman_warns_of_a_clipped_channel_it_reads_detrended(tmp_path, runs):
    import subprocess
    import sys

    # the chunked inversion takes a straight line off the channels kalman detrends before
    # the windows see them, on which a clipped value is no longer flat: the first pass
    # counts the plateaus on the raw column
    sig = Signals.read(runs["truth"])
    d = sig.data.copy()
    t = d["time"].to_numpy()
    for c in [c for c in d.columns if c.startswith("acc_") and "_z_" in c]:
        d[c] = d[c] + 0.5 * np.sin(2 * np.pi * 3.0 * t)      # a bounce every channel shares
    d["acc_sideframe_z_b1l"] = np.clip(d["acc_sideframe_z_b1l"], -0.3, 0.3)
    src = tmp_path / "clipped.parquet"
    Signals(d, sig.meta).write(src)
    done = subprocess.run([sys.executable, "-m", "validation", "invert", str(src), "--method",
                           "kalman", "--out", str(tmp_path / "k.parquet")],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    assert (done.stdout + done.stderr).count("'acc_sideframe_z_b1l' looks clipped") == 1, \
        done.stdout + done.stderr


def test_a_csv_separated_by_comma_and_space_reads_as_with_commas(tmp_path, capsys, runs):
    """``numpy.savetxt(..., delimiter=", ")`` writes names and values after a space: read as
    the plain CSV (it was a list of 'missing' columns)."""
    p = _csv_like(tmp_path, runs, "spaced", sep=", ")
    plain = Signals.read(runs["csv"])
    spaced = Signals.read(p)
    assert list(spaced.columns) == list(plain.columns)
    np.testing.assert_array_equal(spaced.data.to_numpy(), plain.data.to_numpy())
    rc, out, err = run_cli(["invert", str(p), "--method", "equilibrium", "--out",
                            str(tmp_path / "a.parquet")], capsys)
    assert rc == 0, err
    rc, out, err = run_cli(["invert", str(runs["csv"]), "--method", "equilibrium", "--out",
                            str(tmp_path / "b.parquet")], capsys)
    assert rc == 0, err
    a, b = Signals.read(tmp_path / "a.parquet").data, Signals.read(tmp_path / "b.parquet").data
    np.testing.assert_array_equal(a.to_numpy(), b.to_numpy())


def test_a_time_index_or_a_name_with_a_trailing_space_is_named_by_every_reader(tmp_path,
                                                                               capsys, runs):
    """A Parquet file of a frame indexed by time (df.set_index("time").to_parquet) ended
    invert in an internal KeyError and compare and a layout read in "column 'time' is
    missing"; a CSV column "acc_carbody_z_b1l " (a space before the comma) passed the name
    checks stripped and failed in pandas ("Usecols do not match columns"). Each is now one
    line naming the file and the column, whichever command reads it."""
    truth = Signals.read(runs["truth"])
    df = truth.data.assign(speed_kmh=truth.speed_kmh)     # files without metadata
    indexed = tmp_path / "indexed.parquet"
    df.set_index("time").to_parquet(indexed)
    spaced = tmp_path / "spaced.csv"
    df.rename(columns={"acc_carbody_z_b1l": "acc_carbody_z_b1l "}).to_csv(spaced, index=False)
    for src, names in ((indexed, ["indexed.parquet", "column 'time'", "pandas index"]),
                       (spaced, ["spaced.csv", "unknown column name 'acc_carbody_z_b1l '"])):
        for args in (["invert", src, "--method", "equilibrium", "--load", "loaded",
                      "--out", tmp_path / "p.parquet"],
                     ["compare", src, runs["pred"], "--load", "loaded"]):
            rc, _, err = run_cli(args, capsys)
            assert_refused(rc, err, names)
    assert not (tmp_path / "p.parquet").exists()
    # a frame written with its default index, an index of its own (a sample counter), or
    # with a space after each comma: read as before
    df.to_parquet(tmp_path / "plain.parquet")
    df.set_axis(pd.Index(2 * np.arange(len(df)), name="sample")).to_parquet(
        tmp_path / "own_index.parquet")
    (tmp_path / "comma_space.csv").write_text(
        df.to_csv(index=False).replace(",", ", "))
    for src in (tmp_path / "plain.parquet", tmp_path / "own_index.parquet",
                tmp_path / "comma_space.csv"):
        rc, _, err = run_cli(["invert", src, "--method", "equilibrium", "--load", "loaded",
                              "--out", tmp_path / "p.parquet"], capsys)
        assert rc == 0, err


def test_a_time_column_in_milliseconds_or_microseconds_is_named_so(tmp_path, capsys, runs):
    """A record stamped in microseconds said "column 'time' has 2 samples: need at least 3"
    (a chunk's window held a sample or two), calibrate of one in milliseconds "low-pass
    cut-off 5.0 Hz: must be in (0, 0.5) Hz", and invert of one in milliseconds "sample rate
    1 Hz is too low" only. Each now says the rate and that the time column looks like
    milliseconds or microseconds; a record truly sampled too slowly gets no such hint."""
    truth = Signals.read(runs["truth"])
    files = {}
    for name, factor in (("ms", 1e3), ("us", 1e6)):
        s = Signals(truth.data.assign(time=truth.data["time"] * factor), dict(truth.meta))
        files[name] = s.write(tmp_path / f"{name}.parquet")
    slow = Signals(truth.data.iloc[::5].reset_index(drop=True), dict(truth.meta))  # 100 Hz
    slow.meta.pop("sample_rate_hz", None)
    files["slow"] = slow.write(tmp_path / "slow.parquet")
    out = tmp_path / "p.parquet"
    for name, unit in (("ms", "milliseconds"), ("us", "microseconds")):
        for args in (["invert", files[name], "--method", "equilibrium", "--out", out],
                     ["invert", files[name], "--method", "kalman", "--layout", "layout_minimal",
                      "--out", out],
                     ["calibrate", files[name], "--out", tmp_path / "w.toml"]):
            rc, _, err = run_cli(args, capsys)
            assert_refused(rc, err, ["is too low", f"column 'time' in {unit}? it must be "
                                                   "seconds"])
    rc, _, err = run_cli(["invert", files["slow"], "--method", "equilibrium", "--out", out],
                         capsys)
    assert_refused(rc, err, ["sample rate 100 Hz is too low"])
    assert "milliseconds" not in err
    assert not out.exists() and not (tmp_path / "w.toml").exists()
