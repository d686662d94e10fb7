"""``reproduce``: the paper's comparisons end to end, made with our truth model.

Case 1 and Case 2 (loaded, 60 km/h) and the Table 1 sweep (Class 3, one track, 10...80 km/h), each
run through the forward model, the sensor model and every inverse method; then a robustness
section (a subset of ``validation.robustness``'s suite, or all of it, or an earlier suite's
results); then metrics.json, the figures and report.md. Everything is built in a staging folder beside ``out`` and moved into
place only when complete, so an interrupted reproduction leaves the previous results untouched.
"""
from __future__ import annotations

import json
import logging
import os
import platform
import shutil
import socket
import sys
import tempfile
import time
from pathlib import Path

from scenarios.errors import ScenarioError
from scenarios.runs import load_run, load_sweep
from scenarios.tomlio import atomic_write_bytes, make_dir_like_mkdir
from scenarios.version import code_version
from validation import engine, metrics, outputs, paper, resources
from validation.pipeline import METHODS, Job, JobResult, job_for, run_job

log = logging.getLogger(__name__)

QUICK_SPEEDS_KMH = (40.0, 50.0, 60.0, 70.0, 80.0)
"""``--quick`` runs Table 1 at these speeds only: the band the gate holds (the paper's "normal
operation speed"), on the same track, so CI gates the very numbers a full run reports. The low
speeds are the costly ones (10 km/h alone is 160 s simulated)."""


FIGURE_SPEED_KMH = 60.0
"""The Table 1 speed whose time histories the report plots (the paper's Fig. 9(b))."""


def plan(quick: bool = False, methods=METHODS, runs_dir: str | None = None,
         keep_runs: bool = False) -> list[Job]:
    """The jobs of a reproduction: case1, case2, then the Table 1 speeds.

    Run files (truth, measured inputs, predictions) are kept for the runs the figures need;
    ``keep_runs`` keeps every run's (about 1 GB for the full Table 1 sweep). :func:`reproduce`
    checks every run against its memory share (``workers`` at once, fewer where memory is
    short) before any starts.
    """
    return [job_for(run, methods, runs_dir if keep else None, label=label)
            for run, keep, label in _runs(quick, keep_runs)]


def _runs(quick: bool, keep_runs: bool):
    """(run, keep its files, label) of every job."""
    selected = [(load_run(name), True, name) for name in ("case1", "case2")]
    for point, run in load_sweep("table1").runs():
        if quick and run.speed_kmh not in QUICK_SPEEDS_KMH:
            continue
        keep = keep_runs or run.speed_kmh == FIGURE_SPEED_KMH
        selected.append((run, keep, f"table1@{run.speed_kmh:g}"))
    return selected


def _workers(quick: bool, workers: int | None) -> int:
    """Workers for the reproduction's runs: as asked (default: cores), fewer where memory is
    short, so that every run fits in its share."""
    selected = _runs(quick, False)
    w = min(workers or engine.default_workers(), len(selected))
    return resources.fitting_workers([(run, label, None) for run, _, label in selected],
                                     "reproduce", w)


ROBUSTNESS_CHOICES = ("subset", "full")
ROBUSTNESS_DIR = "robustness"
"""The robustness suite's files inside a reproduction's folder."""


def reproduce(out: str | Path, quick: bool = False, workers: int | None = None,
              methods=METHODS, progress: bool | None = None, keep_runs: bool = False,
              robustness: str = "subset", robustness_from: str | Path | None = None,
              studies_from: str | Path | None = None) -> dict:
    """Run the reproduction into ``out``; return the metrics.

    The cheap studies of :mod:`validation.studies` (paper-assumption truth, a quick wedge
    sweep, the twist response) run too, under ``studies`` in the metrics; the Table 1 study is
    read from ``studies_from`` (a folder ``wagon-inverse study`` wrote) or, in a full
    reproduction, run in its quick form (a quick reproduction leaves it out).

    Its robustness section (:mod:`validation.robustness`, under ``robustness`` in the
    metrics, files in ``OUT/robustness``): ``robustness="subset"`` runs the rows of
    :data:`validation.robustness.REPORT_ROWS` on the quick suite's cases, ``"full"`` the whole
    suite; ``robustness_from``: the ``--out`` folder of an earlier ``robustness`` run, read
    instead of running one.

    ``out`` must be missing, empty, or a folder an earlier reproduction wrote (it carries the
    stamp :data:`validation.outputs.STAMP`): anything else is refused before any work, so that
    no user file is ever replaced. The results are built in ``.NAME.partial-*`` beside ``out``
    and swapped in when complete; partial folders left by a killed reproduction (owner process
    gone) are removed at the next start.
    """
    from validation import studies
    from validation import robustness as suite

    out = Path(out)
    if robustness not in ROBUSTNESS_CHOICES:
        raise ScenarioError(f"--robustness = {robustness!r}: choose from "
                            f"{', '.join(ROBUSTNESS_CHOICES)}")
    earlier = suite.read_suite(Path(robustness_from)) if robustness_from is not None else None
    outputs.check([outputs.Output("--out", out, folder=True)])
    outputs.check_replaceable("--out", out)
    if studies_from is not None:
        studies.load_table1(studies_from)      # refused before any work
    out = Path(os.path.abspath(out))
    _recover(out)
    workers = _workers(quick, workers)       # every run checked against its memory share
    jobs_plan = dict(quick=quick, methods=methods, keep_runs=keep_runs)
    # every run checked before the folder is made; the figures, report and kept runs must fit
    need = REPORT_BYTES + sum(2 * resources.estimate(run).file_bytes * (2 + len(methods))
                              for run, keep, _ in _runs(quick, keep_runs) if keep)
    outputs.check_free_space("--out", out, need)
    out.parent.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(dir=out.parent, prefix=f".{out.name}.partial-"))
    try:
        make_dir_like_mkdir(stage)
        (stage / OWNER).write_text(f"{os.getpid()} {socket.gethostname()}\n")
        t0 = time.perf_counter()
        jobs = plan(runs_dir=str(stage / "runs"), **jobs_plan)
        results: dict[str, JobResult] = {}
        lines = progress is False or (progress is None and not sys.stderr.isatty())
        for i, res in engine.map_unordered(run_job, jobs, workers=workers, desc="reproduce",
                                           progress=progress):
            results[jobs[i].label] = res
            if lines:   # no bar without a terminal: one line per finished job
                print(f"reproduce: {len(results)}/{len(jobs)} {jobs[i].label} done "
                      f"({time.perf_counter() - t0:.0f} s)", file=sys.stderr, flush=True)
        t_studies = time.perf_counter()
        study = studies.for_reproduce(workers, studies_from, table1_quick=not quick)
        if lines:
            print(f"reproduce: studies done ({time.perf_counter() - t_studies:.0f} s)",
                  file=sys.stderr, flush=True)
        wall = time.perf_counter() - t0
        m = assemble_metrics(results, methods, quick, wall, workers)
        m["studies"] = study
        if lines and earlier is None:
            print(f"reproduce: robustness section ({robustness}) started", file=sys.stderr,
                  flush=True)
        m["robustness"] = _robustness(stage / ROBUSTNESS_DIR, robustness, robustness_from,
                                      earlier, workers, progress)
        if lines and earlier is None:
            print(f"reproduce: robustness section done ({m['robustness']['wall_s']:.0f} s)",
                  file=sys.stderr, flush=True)
        m["meta"]["wall_time_s"] = time.perf_counter() - t0
        atomic_write_bytes(stage / "metrics.json", json.dumps(m, indent=2).encode())
        from validation import report

        report.write_report(stage, m, results)
        outputs.stamp(stage, "reproduce")
        if out.exists():
            old = out.with_name(f".{out.name}.old")
            shutil.rmtree(old, ignore_errors=True)
            out.rename(old)
            stage.rename(out)
            shutil.rmtree(old, ignore_errors=True)
        else:
            stage.rename(out)
        (out / OWNER).unlink(missing_ok=True)   # kept until here: a kill before leaves it stale
        return m
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise


def _robustness(folder: Path, which: str, source, earlier: dict | None, workers,
                progress) -> dict:
    """The robustness section's metrics, its files in ``folder``: copied from ``source`` (an
    earlier suite's folder), or the suite run here (``which``: subset or full)."""
    from validation import robustness as suite

    folder.mkdir(parents=True, exist_ok=True)
    if earlier is not None:
        for name in suite.SUITE_FILES:
            if (Path(source) / name).is_file():
                shutil.copyfile(Path(source) / name, folder / name)
        return {**earlier, "source": "read from an earlier robustness run"}
    t0 = time.perf_counter()
    rows = suite.REPORT_ROWS if which == "subset" else None
    m = suite.run_suite(folder, quick=which == "subset", workers=workers, progress=progress,
                        rows=rows)
    m["source"] = (f"run here: {which}" + (" (rows of validation.robustness.REPORT_ROWS on the "
                                           "quick suite's cases)" if rows else ""))
    m["wall_s"] = time.perf_counter() - t0
    return m


REPORT_BYTES = 20e6
"""Room for report.md, metrics.json and the figures [B]."""
OWNER = ".owner"
"""In a partial folder: ``PID HOST`` of the reproduction building it."""


def _recover(out: Path) -> None:
    """Tidy what a killed reproduction into ``out`` left: its partial folders (owner gone) and a
    swap cut between its two renames (the previous results, put back)."""
    host = socket.gethostname()
    for stage in out.parent.glob(f".{out.name}.partial-*"):
        try:
            pid, owner_host = (stage / OWNER).read_text().split()
            pid = int(pid)
        except (OSError, ValueError):
            continue              # not ours, or still being created: leave it
        if owner_host == host and not engine.process_alive(pid):
            log.info("removing %s, left by a stopped reproduction (pid %d)", stage, pid)
            shutil.rmtree(stage, ignore_errors=True)
    old = out.with_name(f".{out.name}.old")
    if old.is_dir() and (old / outputs.STAMP).is_file():
        if out.exists():
            shutil.rmtree(old, ignore_errors=True)
        else:
            old.rename(out)


def assemble_metrics(results: dict[str, JobResult], methods, quick: bool, wall: float,
                     workers) -> dict:
    cases = {}
    for name in ("case1", "case2"):
        r = results[name]
        cases[name] = {"speed_kmh": r.speed_kmh, "wall_s": r.wall_s, "simulated_s": r.simulated_s,
                       "wheel_unloading": r.wheel_unloading,
                       "methods": {k: v for k, v in r.metrics.items()}, "info": r.info}
    t1_runs = sorted((r for k, r in results.items() if k.startswith("table1@")),
                     key=lambda r: r.speed_kmh)
    table = {"methods": {}, "speeds_kmh": [r.speed_kmh for r in t1_runs],
             "sim_wu": [r.wheel_unloading["true"] for r in t1_runs]}
    for m in methods:
        table["methods"][m] = metrics.table1(
            {r.speed_kmh: (r.wheel_unloading["true"], r.wheel_unloading[m]) for r in t1_runs})
        table["methods"][m]["wr_th_error"] = {
            f"{r.speed_kmh:g}": r.metrics[m]["summary"].get("wr_th_error_max") for r in t1_runs}
    table["wall_s"] = {f"{r.speed_kmh:g}": r.wall_s for r in t1_runs}
    table["info"] = {m: sorted({w for r in t1_runs for w in (r.info.get(m) or {}).get("warnings", [])})
                     for m in methods}
    table["track_length_m"] = load_sweep("table1").base.track.length_m
    return {
        "meta": {"code_version": code_version(), "quick": quick, "methods": list(methods),
                 "wagon": load_run("case1").build_wagon().to_dict(),
                 "run_config_hashes": {k: r.config_hash for k, r in results.items()},
                 "wall_time_s": wall, "workers": workers or engine.default_workers(),
                 "python": platform.python_version(), "machine": platform.machine(),
                 "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())},
        "paper": {"case1": paper.CASE1, "case2": paper.CASE2, "table1": paper.TABLE1},
        "cases": cases,
        "table1": table,
    }
