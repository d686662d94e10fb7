"""Building a dataset from a sweep: plan (what is done, what is damaged, what is missing), run the
missing runs through :mod:`validation.engine`, keep the manifest current after every run.

Resume is the normal path: a first build is a resume with nothing done. Only one build may work
on a folder at a time (a lock file); a second one stops with a clear error.
"""
from __future__ import annotations

import dataclasses
import datetime as _dt
import hashlib
import json
import logging
import os
import time
import uuid
from pathlib import Path
from typing import Any, Callable

import numpy as np
import pandas as pd

from scenarios.errors import ScenarioError, WagonInverseError
from scenarios.signals import Signals
from scenarios.runs import SweepConfig, load_sweep

from .. import engine, outputs, resources
from . import manifest as mf
from . import readme
from .worker import DEFAULT_SIMULATE, Job, compute_run, record_death

log = logging.getLogger(__name__)

MANIFEST_INTERVAL_S = 0.5
"""Shortest time between two rewrites of the manifest while runs finish [s]."""


class DatasetError(WagonInverseError):
    """A dataset folder cannot be used (another build holds it, it holds another sweep)."""


@dataclasses.dataclass
class BuildSummary:
    """What a build did. ``skipped``: already done and intact; ``adopted``: finished by an
    earlier, interrupted build but missing from its manifest; ``damaged``: recomputed because the
    file was missing, truncated or changed; ``failed_earlier``: skipped runs that are recorded
    failures (not retried without ``retry_failed``)."""

    folder: Path
    total: int
    computed: int = 0
    failed: int = 0
    skipped: int = 0
    adopted: int = 0
    damaged: int = 0
    failed_earlier: int = 0
    wall_s: float = 0.0
    interrupted: bool = False
    session: str = ""

    @property
    def complete(self) -> bool:
        return self.done == self.total

    def line(self, name: str = "dataset") -> str:
        m, s = divmod(self.wall_s, 60)
        earlier = f" (+{self.failed_earlier} earlier)" if self.failed_earlier else ""
        return (f"{name}: {self.total} runs: {self.computed} computed, {self.failed} failed"
                f"{earlier}, {self.skipped + self.adopted} skipped (already done), "
                f"{self.damaged} damaged and recomputed, in {int(m)}m{s:04.1f}s -> {self.folder}"
                + (f"; interrupted: {self.total - self.done} to do (run the same command again)"
                   if self.interrupted else ""))

    @property
    def done(self) -> int:
        return self.computed + self.failed + self.skipped + self.adopted


def sweep_hash(pairs) -> str:
    blob = json.dumps([run.config_hash() for _, run in pairs]).encode()
    return hashlib.sha256(blob).hexdigest()[:16]


def preflight(sweep: SweepConfig, workers: int = 1) -> list:
    """Expand the sweep and check every run far enough that a bad value fails now, naming the
    field, and not hours later in a worker (also its memory, ``workers`` runs at once)."""
    pairs, durations = _preflight(sweep)
    fitting_workers(sweep, pairs, durations, workers)
    return pairs


def _preflight(sweep: SweepConfig) -> tuple[list, dict[str, float]]:
    pairs = sweep.runs()
    durations: dict[str, float] = {}
    for i, (pt, run) in enumerate(pairs):
        try:
            wagon = run.build_wagon()
            track = run.build_track()
            duration = run.resolved_duration(wagon, track)
            if run.sensors.sample_rate_hz is not None:
                # the sensor model itself, on a few samples at the simulated rate
                t = np.arange(32) / run.output_rate_hz
                run.build_sensors().apply(Signals(pd.DataFrame(
                    {"time": t, "acc_carbody_z_b1l": np.zeros_like(t)})))
            if duration * run.output_rate_hz < 3:
                raise ScenarioError(f"duration_s = {duration:g} at output_rate_hz = "
                                    f"{run.output_rate_hz:g}: fewer than 3 samples")
            resources.check_run(run, "run", duration)
            durations[run.name] = duration
        except ScenarioError as exc:
            raise ScenarioError(f"{sweep.where}: run {i} ({pt}): {exc}") from None
    return pairs, durations


def fitting_workers(sweep: SweepConfig, pairs, durations, workers: int) -> int:
    """``workers``, or fewer where memory is short (every run checked against its share)."""
    runs = [(run, f"run {i} ({pt})", durations[run.name]) for i, (pt, run) in enumerate(pairs)]
    return resources.fitting_workers(runs, sweep.where, min(workers, max(1, len(pairs))))


def build(sweep: SweepConfig | str | Path, folder: str | Path, *, workers: int | None = None,
          scheduler: str | None = None, simulate: str | Callable = DEFAULT_SIMULATE,
          retry_failed: bool = False, keep_clean: bool = False, progress: bool | None = None,
          on_result: Callable[[dict], None] | None = None, yes: bool = False,
          announce: Callable[[str], None] | None = None) -> BuildSummary:
    """Compute every run of ``sweep`` that ``folder`` does not hold yet.

    Parameters
    ----------
    sweep : SweepConfig, or a sweep file path or shipped name (``ml_small``)
    folder : path  Dataset folder; created if needed. On a cluster, a folder every worker sees.
    workers : int  Local worker processes (default: one per core); ignored with ``scheduler``
    scheduler : str  Address of a Dask scheduler (``tcp://host:8786``)
    simulate : ``"module:function"`` or callable  Truth model, ``forward:simulate`` by default.
        With more than one worker it must be a ``module:function`` string or a module-level
        function, so that workers can import it.
    retry_failed : bool  Compute failed runs again (by default a failure is an outcome)
    keep_clean : bool  Also keep the truth model's clean signals (``runs/<id>.clean.parquet``);
        finished runs without one are computed again
    progress : bool  Progress bar; default: only on a terminal
    on_result : callable, optional  Called with each run's record as it finishes
    yes : bool  Start even above the limits of :func:`validation.resources.check_sweep` on the
        number of runs and the estimated time (never above the free disk)
    announce : callable, optional  Called with one line (runs, time and disk estimates)
        before anything is computed

    Returns
    -------
    BuildSummary
    """
    t_start = time.perf_counter()
    source_text = None
    if not isinstance(sweep, SweepConfig):
        from scenarios.runs import resolve_path

        path = resolve_path(sweep)
        sweep = load_sweep(path)
        source_text = path.read_text()
    if workers is not None and workers < 1:
        raise ScenarioError(f"--workers = {workers}: must be >= 1")
    folder = Path(folder)
    outputs.check([outputs.Output("--out", folder, folder=True)],
                  inputs=[path] if source_text is not None else [])
    outputs.check_resumable("--out", folder,
                            (mf.MANIFEST, mf.LOG, outputs.LOCK_NAME, outputs.STAMP))
    if scheduler:
        try:
            import dask.distributed  # noqa: F401
        except ImportError:
            raise DatasetError(f"--scheduler {scheduler}: needs Dask, which is not installed: "
                               "pip install 'wagon-inverse[dask]'") from None
        engine.check_scheduler(scheduler)      # before the folder's files are written
    n_workers = 1 if scheduler else (workers or engine.default_workers())
    pairs, durations = _preflight(sweep)   # every error before anything is written
    if not scheduler:                      # fewer workers where memory is short
        n_workers = workers = fitting_workers(sweep, pairs, durations, n_workers)
    estimates = [resources.estimate(run, durations[run.name]) for _, run in pairs]
    # a resumed sweep needs the disk of its runs not yet on it only
    runs_dir = Path(folder) / mf.RUNS_DIR
    on_disk = sum(e.file_bytes for (_, run), e in zip(pairs, estimates)
                  if (runs_dir / f"{run.name}.parquet").is_file())
    size = resources.check_sweep(estimates, n_workers, folder, f"sweep {sweep.name}", yes=yes,
                                 keep_clean=keep_clean, on_disk_bytes=on_disk)
    if announce:
        announce(size.line(f"sweep {sweep.name}"))
    s_hash = sweep_hash(pairs)
    session = uuid.uuid4().hex[:12]

    with outputs.FolderLock(folder, "dataset build", DatasetError):
        old_rows, old_meta = _existing(folder)
        keep_clean = keep_clean or bool(old_meta.get("keep_clean"))   # once kept, always kept
        meta = dict(_dataset_meta(sweep, s_hash, len(pairs)), keep_clean=keep_clean)
        if old_meta and old_meta.get("sweep_hash") != s_hash:
            raise DatasetError(
                f"{folder} holds the dataset of another sweep ({old_meta.get('sweep_name')!r}, "
                f"hash {old_meta.get('sweep_hash')}; this one is {sweep.name!r}, hash {s_hash}): "
                "choose another --out")
        (folder / mf.RUNS_DIR).mkdir(exist_ok=True)
        _remove_temporaries(folder)
        if source_text is not None:
            mf.atomic_write(folder / "sweep.toml", source_text.encode())
        journal = _Journal(folder / mf.LOG, session)
        journal.write(event="start", runs=len(pairs), sweep=sweep.name, sweep_hash=s_hash)

        summary = BuildSummary(folder=folder, total=len(pairs), session=session)
        axis_keys = list(sweep.axes)
        rows: list[dict[str, Any]] = []
        jobs: list[Job] = []
        for i, (pt, run) in enumerate(pairs):
            rid, chash = run.name, run.config_hash()
            row = mf.empty_row(i, rid, chash)
            row.update({mf.AXIS_PREFIX + k: mf.axis_value(v) for k, v in pt.items()})
            prev = old_rows.get(rid)
            state = _state_of(folder, prev, chash, rid, retry_failed, keep_clean)
            if state[0] in ("skipped", "adopted"):
                row.update({k: v for k, v in state[1].items() if k in mf.COLUMNS})
                setattr(summary, state[0], getattr(summary, state[0]) + 1)
                summary.failed_earlier += row["status"] == "failed"
                if state[0] == "adopted":
                    journal.write(event="adopted", run=rid, attempt=row.get("attempt"))
            else:
                if state[0] == "damaged":
                    summary.damaged += 1
                    journal.write(event="damaged", run=rid, reason=state[1])
                    log.warning("%s: %s: computing it again", rid, state[1])
                jobs.append(Job(i, rid, run, dict(pt), str(folder.resolve()), session,
                                sweep.name, sweep.seed, simulate, keep_clean))
            rows.append(row)

        # longest simulated runs first, so that the last to finish are short ones
        jobs.sort(key=lambda j: (-durations[j.run_id], j.run_index))
        last_flush = [0.0]

        def flush(force: bool = True) -> None:
            # atomic replace; at most every MANIFEST_INTERVAL_S while runs finish, so that a
            # big cluster does not spend its coordinator rewriting the manifest; a result not
            # yet listed when a kill comes is adopted from its file at resume
            now = time.monotonic()
            if force or now - last_flush[0] >= MANIFEST_INTERVAL_S:
                mf.write(folder / mf.MANIFEST, mf.to_frame(rows, axis_keys), meta)
                last_flush[0] = now
                unflushed[0] = 0

        unflushed = [0]
        flush()
        readme.write(folder, sweep, meta, axis_keys, keep_clean)
        bar = engine.progress_bar(len(jobs), f"{sweep.name}", progress)
        try:
            preload = [simulate.partition(":")[0]] if isinstance(simulate, str) else []
            for k, rec in engine.map_unordered(compute_run, jobs, workers=workers,
                                               scheduler=scheduler, bar=bar, preload=preload,
                                               worker_died="yield"):
                job = jobs[k]
                if isinstance(rec, engine.WorkerDied):
                    rec = record_death(job, str(rec))
                # the log first: a stop between the two can only leave a run logged but not
                # listed, and a listed run is never unlogged (an unlisted one is adopted later)
                journal.write(event="computed" if rec["status"] == "ok" else "failed",
                              run=job.run_id, attempt=rec.get("attempt"),
                              wall_s=round(rec.get("wall_s") or 0.0, 3),
                              **({"error": rec["error"]} if rec["status"] != "ok" else {}))
                rows[job.run_index].update({c: v for c, v in rec.items() if c in mf.COLUMNS})
                unflushed[0] += 1
                flush(force=False)
                if rec["status"] == "ok":
                    summary.computed += 1
                else:
                    summary.failed += 1
                    if bar.disable:
                        log.warning("%s failed: %s", job.run_id, rec["error"])
                    else:  # above the bar, not through it
                        bar.write(f"failed: {rec['error']}")
                bar.set_postfix(failed=summary.failed, refresh=False)
                if on_result:
                    on_result(rec)
        except KeyboardInterrupt as exc:
            summary.interrupted = True
            exc.summary = summary       # the command prints it
            raise
        finally:
            if unflushed[0]:
                flush()
            bar.close()
            summary.wall_s = time.perf_counter() - t_start
            journal.write(event="end", complete=summary.complete, computed=summary.computed,
                          failed=summary.failed, skipped=summary.skipped + summary.adopted,
                          interrupted=summary.interrupted, wall_s=round(summary.wall_s, 3))
    return summary


def _state_of(folder: Path, prev: dict | None, chash: str, rid: str, retry_failed: bool,
              keep_clean: bool = False):
    """("skipped", row) | ("adopted", record) | ("damaged", reason) | ("todo", None)."""
    if prev is not None and prev.get("config_hash") == chash:
        if prev.get("status") == "ok":
            ok, why = mf.file_is_intact(folder, prev, keep_clean)
            if ok:
                return "skipped", prev
            return "damaged", why
        if prev.get("status") == "failed" and not retry_failed:
            return "skipped", prev
    rec = mf.read_outcome(folder, rid, chash, keep_clean)
    if rec is not None and not (rec["status"] == "failed" and retry_failed):
        return "adopted", rec
    return "todo", None


def _existing(folder: Path) -> tuple[dict[str, dict], dict]:
    path = folder / mf.MANIFEST
    if not path.is_file():
        return {}, {}
    try:
        df, meta = mf.read(path)
    except Exception as exc:  # noqa: BLE001 - rebuilt from the run files
        log.warning("%s unreadable (%s): rebuilding it from the run files", path, exc)
        return {}, {}
    rows = {}
    for r in df.to_dict("records"):
        rows[r["run_id"]] = {k: (None if _isna(v) else v) for k, v in r.items()}
    return rows, meta


def _isna(v) -> bool:
    try:
        import pandas as pd

        return bool(pd.isna(v))
    except (TypeError, ValueError):
        return False


def _dataset_meta(sweep: SweepConfig, s_hash: str, n: int) -> dict[str, Any]:
    from .worker import code_version

    return {"sweep_name": sweep.name, "sweep_seed": sweep.seed, "sweep_hash": s_hash,
            "runs": n, "axes": list(sweep.axes), "source": sweep.where,
            "base": sweep.base.resolved(), "code_version": code_version(),
            "format": 1}


def _remove_temporaries(folder: Path) -> None:
    """Half-written files of a killed build (``.NAME.XXXX.tmp``): never taken for results."""
    for d in (folder, folder / mf.RUNS_DIR):
        for p in d.glob(".*.tmp"):
            p.unlink(missing_ok=True)


class _Journal:
    """``log.jsonl``: one JSON line per event, appended by the coordinator only. A line cut by a
    kill is skipped by readers."""

    def __init__(self, path: Path, session: str):
        self.path, self.session = path, session

    def write(self, **fields) -> None:
        fields = {"time": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="milliseconds"),
                  "session": self.session, **fields}
        with open(self.path, "a", encoding="utf-8") as fh:
            fh.write(json.dumps(fields, default=str) + "\n")
            fh.flush()


def read_log(folder: str | Path) -> list[dict[str, Any]]:
    """Events of every build of a dataset folder, oldest first."""
    path = Path(folder) / mf.LOG
    out = []
    if path.is_file():
        for line in path.read_text(encoding="utf-8").splitlines():
            try:
                out.append(json.loads(line))
            except json.JSONDecodeError:
                continue
    return out
