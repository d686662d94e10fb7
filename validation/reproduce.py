"""``reproduce``: the paper's comparisons end to end, made with our truth model.

Case 1 and Case 2 (loaded, 60 km/h) and the Table 1 sweep (Class 3, one track, 10...80 km/h), each
run through the forward model, the sensor model and every inverse method; then metrics.json,
the figures and report.md. Everything is built in a staging folder beside ``out`` and moved into
place only when complete, so an interrupted reproduction leaves the previous results untouched.
"""
from __future__ import annotations

import json
import logging
import platform
import shutil
import tempfile
import time
from pathlib import Path

from scenarios.runs import load_run, load_sweep
from scenarios.tomlio import atomic_write_bytes, make_dir_like_mkdir
from scenarios.version import code_version
from validation import engine, metrics, paper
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
    ``keep_runs`` keeps every run's (about 1 GB for the full Table 1 sweep).
    """
    jobs = [job_for(load_run(name), methods, runs_dir, label=name) for name in ("case1", "case2")]
    sweep = load_sweep("table1")
    for point, run in sweep.runs():
        if quick and run.speed_kmh not in QUICK_SPEEDS_KMH:
            continue
        keep = keep_runs or run.speed_kmh == FIGURE_SPEED_KMH
        jobs.append(job_for(run, methods, runs_dir if keep else None,
                            label=f"table1@{run.speed_kmh:g}"))
    return jobs


def reproduce(out: str | Path, quick: bool = False, workers: int | None = None,
              methods=METHODS, progress: bool | None = None, keep_runs: bool = False) -> dict:
    """Run the reproduction into ``out``; return the metrics."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(dir=out.parent, prefix=f".{out.name}.partial-"))
    make_dir_like_mkdir(stage)
    try:
        t0 = time.perf_counter()
        jobs = plan(quick, methods, str(stage / "runs"), keep_runs)
        results: dict[str, JobResult] = {}
        for i, res in engine.map_unordered(run_job, jobs, workers=workers, desc="reproduce",
                                           progress=progress):
            results[jobs[i].label] = res
        wall = time.perf_counter() - t0
        m = assemble_metrics(results, methods, quick, wall, workers)
        atomic_write_bytes(stage / "metrics.json", json.dumps(m, indent=2).encode())
        from validation import report

        report.write_report(stage, m, results)
        if out.exists():
            old = out.with_name(f".{out.name}.old")
            shutil.rmtree(old, ignore_errors=True)
            out.rename(old)
            stage.rename(out)
            shutil.rmtree(old, ignore_errors=True)
        else:
            stage.rename(out)
        return m
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise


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
