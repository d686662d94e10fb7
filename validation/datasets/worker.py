"""One run of a dataset, as a worker computes it: truth model -> summary figures -> sensor model
-> one atomically written file. Runs the same in a local process or on a Dask worker; the only
thing that travels back to the coordinator is a small record."""
from __future__ import annotations

import dataclasses
import datetime as _dt
import importlib
import json
import os
import socket
import time
import traceback
import uuid
from pathlib import Path
from typing import Any, Callable

import numpy as np

from scenarios import channels
from scenarios.errors import SimulationError
from scenarios.runs import FraTrackSpec, RunConfig
from scenarios.version import code_version

from .. import interrupts
from . import manifest as mf

DEFAULT_SIMULATE = "forward:simulate"


@dataclasses.dataclass(frozen=True)
class Job:
    """Everything a worker needs: picklable, no open handles."""

    run_index: int
    run_id: str
    run: RunConfig
    axes: dict[str, Any]
    folder: str                 # dataset folder (shared between coordinator and workers)
    session: str
    sweep_name: str
    sweep_seed: int
    simulate: str = DEFAULT_SIMULATE   # "module:function"
    keep_clean: bool = False           # also write the truth model's clean signals


def resolve_simulate(spec: str | Callable) -> Callable:
    if callable(spec):
        return spec
    module, _, name = spec.partition(":")
    return getattr(importlib.import_module(module), name or "simulate")


def run_identity(run: RunConfig) -> dict[str, Any]:
    """The manifest columns that describe a run's configuration."""
    wagon = run.build_wagon()
    return dict(
        speed_kmh=run.speed_kmh, load=run.wagon.load, track_kind=run.track.kind,
        fra_class=run.track.fra_class if isinstance(run.track, FraTrackSpec) else None,
        track_seed=(run.track.seed or 0) if isinstance(run.track, FraTrackSpec) else None,
        sensor_seed=run.sensors.seed, noise_rms=run.sensors.noise_rms,
        q0_kn=wagon.static_wheel_load / 1e3)


def summarise(clean, q0: float) -> dict[str, Any]:
    """Summary figures from the true (noise-free) signals at the simulated rate.

    Parameters
    ----------
    clean : Signals  True signals of the truth model
    q0 : float  Static wheel load [N]
    """
    wr = [c for c in channels.FORCE_WR_Z if c in clean]
    out: dict[str, Any] = {"sim_duration_s": float(clean.time[-1] - clean.time[0])}
    if wr:
        q = np.column_stack([clean[c] for c in wr])
        out.update(q_min_kn=float(np.min(q)) / 1e3, q_max_kn=float(np.max(q)) / 1e3,
                   max_wu=float((q0 - np.min(q)) / q0))
    return out


def compute_run(job: Job) -> dict[str, Any]:
    """Compute one run and write its outcome; return the record for the manifest.

    Any exception of the run itself (divergence, bad parameters, a bug) becomes a ``failed``
    record with the error, so that the sweep goes on.
    """
    t0, c0 = time.perf_counter(), time.process_time()
    folder = Path(job.folder)
    runs_dir = folder / mf.RUNS_DIR
    data_path = runs_dir / f"{job.run_id}.parquet"
    clean_path = runs_dir / f"{job.run_id}.clean.parquet"
    failed_path = runs_dir / f"{job.run_id}.failed.json"
    rec: dict[str, Any] = dict(
        run_index=job.run_index, run_id=job.run_id, config_hash=job.run.config_hash(),
        attempt=uuid.uuid4().hex, session=job.session,
        host=f"{socket.gethostname()}:{os.getpid()}", error="")
    try:
        rec.update(run_identity(job.run))
        simulate = resolve_simulate(job.simulate)
        clean = simulate(job.run)
        if "time" not in clean or len(clean.data) < 2:
            raise SimulationError("the truth model returned no time base")
        rec.update(summarise(clean, rec["q0_kn"] * 1e3))
        measured = job.run.build_sensors().apply(clean)
        rec.update(status="ok", file=f"{mf.RUNS_DIR}/{data_path.name}",
                   sample_rate_hz=float(measured.sample_rate), n_samples=len(measured.data),
                   wall_s=time.perf_counter() - t0, cpu_s=time.process_time() - c0,
                   computed_at=_now())
        measured.meta = dict(
            measured.meta, run_id=job.run_id, run_index=job.run_index,
            config=job.run.resolved(), config_hash=rec["config_hash"],
            scenario=job.run.name, speed_kmh=job.run.speed_kmh, load=job.run.wagon.load,
            seeds={"track": rec["track_seed"], "sensors": rec["sensor_seed"]},
            sweep={"name": job.sweep_name, "seed": job.sweep_seed, "axes": job.axes},
            code_version=code_version(), measured=True,
            dataset_record={k: v for k, v in rec.items() if k not in ("sha256", "size_bytes")})
        if job.keep_clean:   # written first: the measured file is what marks a run done
            clean.meta = dict(clean.meta, run_id=job.run_id, config_hash=rec["config_hash"],
                              measured=False)
            clean.write(clean_path, float32=True)
            rec["clean_file"] = f"{mf.RUNS_DIR}/{clean_path.name}"
            rec["clean_sha256"], rec["clean_size_bytes"] = mf.sha256_file(clean_path)
            measured.meta["dataset_record"].update(
                {k: rec[k] for k in ("clean_file", "clean_sha256", "clean_size_bytes")})
        measured.write(data_path, float32=True)
        rec["sha256"], rec["size_bytes"] = mf.sha256_file(data_path)
        rec["wall_s"], rec["cpu_s"] = time.perf_counter() - t0, time.process_time() - c0
        failed_path.unlink(missing_ok=True)  # an earlier failure of this run is superseded
    except Exception as exc:  # noqa: BLE001 - recorded, the sweep goes on
        # a Ctrl-C inside the solver comes out as a solver failure: a stopped run is not a
        # failed one (a rerun computes it), so nothing is recorded
        interrupts.reraise()
        for k in ("clean_file", "clean_sha256", "clean_size_bytes", "sha256", "size_bytes"):
            rec.pop(k, None)
        rec.update(status="failed", error=f"{type(exc).__name__}: {exc}", file=None,
                   wall_s=time.perf_counter() - t0, cpu_s=time.process_time() - c0,
                   computed_at=_now(), traceback=traceback.format_exc(limit=8))
        mf.atomic_write(failed_path, json.dumps(rec, indent=1, default=str).encode())
        data_path.unlink(missing_ok=True)  # a damaged earlier file must not be taken for this run
        clean_path.unlink(missing_ok=True)
        rec.pop("traceback")
    return rec


def record_death(job: Job, error: str) -> dict[str, Any]:
    """The failed record of a run whose worker process died (written by the coordinator)."""
    rec = dict(run_index=job.run_index, run_id=job.run_id, config_hash=job.run.config_hash(),
               attempt=uuid.uuid4().hex, session=job.session, status="failed",
               error=f"WorkerDied: {error}", file=None, computed_at=_now(),
               host=f"{socket.gethostname()}:coordinator")
    rec.update(run_identity(job.run))
    mf.atomic_write(Path(job.folder) / mf.RUNS_DIR / f"{job.run_id}.failed.json",
                    json.dumps(rec, indent=1, default=str).encode())
    return rec


def _now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="milliseconds")
