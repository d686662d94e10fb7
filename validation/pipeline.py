"""scenario -> forward run -> measured signals -> inverse methods -> comparison.

The one place where forward, inverse and scenarios meet. The inverse sees only what a wagon in
service gives: the measured acceleration columns, the rail heights a track recording car
measures, the speed and the nominal wagon parameters. True forces and the truth model's metadata
are stripped before :func:`inverse.invert` is called.
"""
from __future__ import annotations

import contextlib
import logging
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from inverse import METHODS, invert
from scenarios.jsonable import jsonable
from scenarios.runs import RunConfig, parse_run
from scenarios.signals import Signals
from validation import metrics

log = logging.getLogger(__name__)


def known_methods() -> list[str]:
    """Every inverse method a comparison can run (the registry's names)."""
    return list(METHODS)


SKIP_S = 0.5
"""Seconds left out at the start of every comparison: the inverse filters' warm-up. The shipped
runs put the first irregularity 30 m ahead, so nothing of the track is lost."""

_INPUT_PREFIXES = ("acc_", "track_")
_INPUT_META = ("speed_kmh", "load", "sample_rate_hz", "scenario")


def measured_inputs(measured: Signals) -> Signals:
    """What the inverse may see: accelerations, rail heights, speed, load state."""
    cols = [c for c in measured.columns if c.startswith(_INPUT_PREFIXES)
            or c == "speed_kmh"]      # a braking run's speed per sample
    meta = {k: measured.meta[k] for k in _INPUT_META if k in measured.meta}
    return Signals(measured.data[["time", *cols]].copy(), meta)


@dataclass
class Job:
    """One run of a comparison, picklable for a process pool."""

    run: dict[str, Any]          # RunConfig.resolved() + base_dir
    methods: tuple[str, ...] = METHODS
    out_dir: str | None = None   # where truth and predictions are written (None: not written)
    skip_s: float = SKIP_S
    label: str = ""


@dataclass
class JobResult:
    name: str
    label: str
    speed_kmh: float
    metrics: dict[str, dict]                 # method -> {"channels": ..., "summary": ...}
    wheel_unloading: dict[str, float]        # "true" and each method -> max WU over wheels
    files: dict[str, str] = field(default_factory=dict)
    wall_s: dict[str, float] = field(default_factory=dict)
    simulated_s: float = 0.0
    info: dict[str, Any] = field(default_factory=dict)
    config_hash: str = ""


def run_job(job: Job) -> JobResult:
    """Simulate, measure, invert with every method, compare.

    The inverse's warnings are not logged while it runs here (a sweep would repeat them once a
    run): they are kept in the result's ``info[method]["warnings"]`` and listed in the report."""
    import forward

    run = parse_run(job.run, where=job.label or "run")
    wagon = run.build_wagon()
    nominal = nominal_wagon(run)
    t0 = time.perf_counter()
    truth = forward.simulate(run)
    wall = {"forward": time.perf_counter() - t0}
    measured = run.build_sensors().apply(truth)
    inputs = measured_inputs(measured)
    files: dict[str, str] = {}
    out = Path(job.out_dir) if job.out_dir else None
    if out is not None:
        files["truth"] = str(truth.write(out / f"{run.name}_truth.parquet"))
        files["measured"] = str(inputs.write(out / f"{run.name}_measured.parquet"))
    q0 = wagon.static_wheel_load
    result_metrics: dict[str, dict] = {}
    wu = {"true": max(metrics.wheel_unloading(truth[c], q0) for c in truth.columns
                      if c.startswith("force_wr_z_"))}
    info: dict[str, Any] = {}
    for method in job.methods:
        t1 = time.perf_counter()
        with quiet("inverse"):
            # a reproduction reports where a method fails (full2d at 10-20 km/h): kept, warned
            res = invert(inputs, method=method, wagon=nominal, diverged="warn")
        wall[method] = time.perf_counter() - t1
        pred = res.forces
        info[method] = res.info
        if out is not None:
            files[method] = str(pred.write(out / f"{run.name}_{method}.parquet"))
        rows = metrics.compare(truth, pred, skip_s=job.skip_s, q0=q0)
        result_metrics[method] = {"channels": rows, "summary": metrics.summarise(rows)}
        wu[method] = max(r["wu_pred"] for c, r in rows.items() if "wu_pred" in r)
    return JobResult(run.name, job.label, run.speed_kmh, result_metrics, wu, files, wall,
                     float(truth.time[-1] - truth.time[0]), jsonable(info, max_array=16), run.config_hash())


@contextlib.contextmanager
def quiet(logger: str):
    """Only errors from ``logger`` while the block runs; its level is restored afterwards."""
    lg = logging.getLogger(logger)
    old = lg.level
    lg.setLevel(logging.ERROR)
    try:
        yield
    finally:
        lg.setLevel(old)


def nominal_wagon(run: RunConfig):
    """The parameter set the inverse is given: the run's parameter file (or the defaults) and
    its load state, without the run's overrides and scales, which stand for the real wagon
    differing from its drawings."""
    return run.with_changes(**{"wagon.overrides": {}, "wagon.scales": {}}).build_wagon()


def job_for(run: RunConfig, methods=METHODS, out_dir: str | Path | None = None,
            label: str = "") -> Job:
    d = run.resolved()
    d["base_dir"] = run.base_dir
    return Job(d, tuple(methods), str(out_dir) if out_dir else None, SKIP_S, label or run.name)
