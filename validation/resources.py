"""What a run or a sweep will cost, estimated before it starts, and refused when it cannot fit.

The truth model's memory grows with the number of time steps (rail inputs precomputed on the step
grid) and with the number of stored output samples (Exudyn's sensor storage, then the signal
table). The coefficients below are upper estimates of what ``benchmarks/simulate_memory.py``
measures (peak RSS of Case 1 runs at several steps and output rates, printed beside these
values); they are meant to tell a run that fits from one that would take the machine down
(``--step-s 1e-9``), not to predict to the megabyte.
"""
from __future__ import annotations

import dataclasses
import logging
import os
import shutil
from pathlib import Path

from scenarios.errors import ScenarioError

BASE_BYTES = 300e6
"""Python, Exudyn, numpy and the model before the first step [B]."""
BYTES_PER_STEP = 256.0
"""Rail heights and alignment under every wheel, on the step grid [B per time step]."""
BYTES_PER_STORED_SAMPLE = 5e3
"""Exudyn sensor storage and the signal table, all channels [B per stored sample]."""
WALL_S_PER_STEP = 3e-4
"""Upper estimate of the truth model's wall time per step on one core [s] (for sweep
announcements; the benchmark prints the measured value)."""
FILE_BYTES_PER_VALUE = 4.2
"""A dataset file: float32 columns, Parquet, little compression of noisy signals [B]."""
log = logging.getLogger(__name__)

CHANNELS = 72
"""Columns of a truth-model run file (time and every channel)."""
MAX_STEPS = 500_000_000
"""No run takes more time steps than this (about a day of wall time)."""
MEMORY_FRACTION = 0.8
"""Share of the memory available at the start that runs may use together."""


class ResourceError(ScenarioError):
    """A run or a sweep would not fit in memory, on disk or in a sensible time."""


@dataclasses.dataclass(frozen=True)
class RunEstimate:
    """The cost of one truth-model run.

    Parameters
    ----------
    steps : int  Time steps
    stored_samples : int  Output samples the solver stores (every step if the output period
        is not a whole number of steps)
    memory_bytes : float  Peak memory of the run [B]
    wall_s : float  Wall time on one core (upper estimate) [s]
    file_bytes : float  Size of the run's measured file in a dataset [B]
    """

    steps: int
    stored_samples: int
    memory_bytes: float
    wall_s: float
    file_bytes: float


def estimate(run, duration_s: float | None = None) -> RunEstimate:
    """Estimate the cost of ``run`` (a :class:`scenarios.runs.RunConfig`)."""
    duration = float(run.resolved_duration() if duration_s is None else duration_s)
    step = float(run.solver.step_s)
    steps = int(round(duration / step))
    ratio = 1.0 / (run.output_rate_hz * step)
    every = round(ratio) if abs(ratio - round(ratio)) < 1e-9 and round(ratio) >= 1 else 1
    stored = steps // every + 1
    out_rate = run.sensors.sample_rate_hz or run.output_rate_hz
    return RunEstimate(
        steps=steps, stored_samples=stored,
        memory_bytes=BASE_BYTES + BYTES_PER_STEP * steps + BYTES_PER_STORED_SAMPLE * stored,
        wall_s=WALL_S_PER_STEP * steps,
        file_bytes=FILE_BYTES_PER_VALUE * CHANNELS * (duration * out_rate + 1))


def available_memory() -> float:
    """Memory available to new processes now [B] (``MemAvailable``; total memory elsewhere)."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024
    except OSError:  # pragma: no cover - not Linux
        pass
    try:
        return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):  # pragma: no cover
        return float("inf")


def check_run(run, where: str, duration_s: float | None = None, workers: int = 1,
              memory_bytes: float | None = None) -> RunEstimate:
    """Refuse a run that cannot fit: more than :data:`MAX_STEPS` steps, or more memory than its
    share (``workers`` runs at once) of :data:`MEMORY_FRACTION` of the available memory."""
    est = estimate(run, duration_s)
    if est.steps > MAX_STEPS:
        raise ResourceError(
            f"{where}: {est.steps:.3g} time steps (duration {est.steps * run.solver.step_s:g} s "
            f"at solver.step_s = {run.solver.step_s:g} s): above the limit of {MAX_STEPS:.3g} "
            f"steps (about {MAX_STEPS * WALL_S_PER_STEP / 3600:.0f} h); use a larger step")
    avail = available_memory() if memory_bytes is None else memory_bytes
    limit = MEMORY_FRACTION * avail / max(1, workers)
    if est.memory_bytes > limit:
        share = f" per run with {workers} workers" if workers > 1 else ""
        raise ResourceError(
            f"{where}: needs about {_size(est.memory_bytes)} of memory ({est.steps:.3g} steps "
            f"of {run.solver.step_s:g} s, {est.stored_samples:.3g} stored samples at "
            f"output_rate_hz = {run.output_rate_hz:g}): above the limit of {_size(limit)}"
            f"{share} ({MEMORY_FRACTION:.0%} of {_size(avail)} available); use a larger "
            "solver.step_s, a shorter duration_s or a lower output_rate_hz")
    return est


def fitting_workers(runs, where: str, workers: int) -> int:
    """The most workers, up to ``workers``, whose runs fit in memory together.

    ``runs``: ``(run, label, duration_s)`` triples (``duration_s`` None: the run's own). Each run
    is checked against its share; a machine short of memory runs fewer at once (with a warning)
    instead of refusing; a run that does not fit even alone is refused by :func:`check_run`."""
    avail = available_memory()
    need = max((estimate(run, d).memory_bytes for run, _, d in runs), default=0.0)
    w = max(1, int(workers))
    while w > 1 and need > MEMORY_FRACTION * avail / w:
        w -= 1
    if w < workers:
        log.warning("%s: %d workers instead of %d: the largest run needs about %s and %s "
                    "is available", where, w, workers, _size(need), _size(avail))
    for run, label, d in runs:
        check_run(run, f"{where} {label}".strip(), d, workers=w, memory_bytes=avail)
    return w


@dataclasses.dataclass(frozen=True)
class SweepEstimate:
    runs: int
    wall_s: float
    disk_bytes: float
    workers: int

    def line(self, name: str) -> str:
        return (f"{name}: {self.runs} runs, about {_duration(self.wall_s)} on {self.workers} "
                f"worker{'s' if self.workers != 1 else ''} and {_size(self.disk_bytes)} on disk "
                "(upper estimates)")


MAX_STEPS_PER_SAMPLE = 10_000
"""An inverse method's internal step is at least this fraction of the sample period: the
default steps take 1..150 per sample (3.5e-5 s at 200 Hz..20 kHz) and converge; 10 000 per
sample is a step typed with a wrong exponent (``--step-s 1e-9``), hours of work for nothing."""


def check_inverse_step(option: str, step_s: float, duration_s: float, dt_s: float) -> None:
    """Refuse an inverse method's internal step that makes more than :data:`MAX_STEPS` steps
    over the record, or more than :data:`MAX_STEPS_PER_SAMPLE` per sample."""
    steps = duration_s / step_s
    per_sample = dt_s / step_s
    if steps > MAX_STEPS or per_sample > MAX_STEPS_PER_SAMPLE:
        raise ResourceError(
            f"{option} = {step_s:g} s: {steps:.3g} steps over the {duration_s:g} s record, "
            f"{per_sample:.3g} per sample: above the limit of {MAX_STEPS:.3g} steps or "
            f"{MAX_STEPS_PER_SAMPLE} per sample; use a larger step")


INVERSE_BYTES_PER_ROW = {"kalman": 6.0e3}
"""Working memory of an inverse method holding a whole record [bytes per input row], measured
(``/usr/bin/time -v wagon-inverse invert`` on a 0.1 h, 1 kHz recording read whole: kalman
2.23 GB, rigidbody 0.96 GB, equilibrium 0.95 GB, of which :data:`BASE_BYTES` is the process);
:data:`INVERSE_BYTES_PER_ROW_DEFAULT` for the others."""
INVERSE_BYTES_PER_ROW_DEFAULT = 2.0e3


INVERSE_OUTPUT_COLUMNS = {"kalman": 81}
"""Columns of an inverse method's forces file, at most (``time``, 40 force channels, and for
``kalman`` a ``std_*`` band beside each): :func:`inverse_output_bytes`."""
INVERSE_OUTPUT_COLUMNS_DEFAULT = 41
OUTPUT_BYTES_PER_VALUE = {".parquet": 9.0, ".csv": 25.0}
"""Bytes one float64 value takes in a forces file, an upper estimate: Parquet stores the
forces' doubles uncompressed in effect (measured 8.4), a CSV's text up to some 20 digits
and a comma (measured 19)."""


def inverse_output_bytes(method: str, rows: int, suffix: str = ".parquet") -> float:
    """What an inversion of ``rows`` input rows writes [bytes], an upper estimate."""
    per_value = OUTPUT_BYTES_PER_VALUE.get(suffix.lower(), max(OUTPUT_BYTES_PER_VALUE.values()))
    return rows * INVERSE_OUTPUT_COLUMNS.get(method, INVERSE_OUTPUT_COLUMNS_DEFAULT) * per_value


def check_inverse_memory(where: str, method: str, rows: int, how: str) -> None:
    """Refuse, before reading it, a record that ``method`` must hold whole (``how`` says why)
    when it would need more than :data:`MEMORY_FRACTION` of the available memory."""
    _refuse_beyond_memory(
        where, BASE_BYTES + rows * INVERSE_BYTES_PER_ROW.get(method, INVERSE_BYTES_PER_ROW_DEFAULT),
        f"{rows:.3g} rows inverted whole ({how})", f" with method {method}",
        "split the recording into shorter files")


def check_window_memory(where: str, method: str, rows: int, dt: float, chunk_s: float,
                        overlap_s: float = 0.0) -> None:
    """Refuse, before the first window is inverted, a chunked inversion whose windows (``chunk_s``
    kept [s] and ``overlap_s`` of overlaps, at most the record's ``rows`` at step ``dt`` [s])
    would need more than :data:`MEMORY_FRACTION` of the available memory: a window is held
    whole as a record is (``invert --chunk-s 7200`` on a 2-hour kalman record asked for some
    40 GB). The advice names the longest chunk that fits."""
    per_row = INVERSE_BYTES_PER_ROW.get(method, INVERSE_BYTES_PER_ROW_DEFAULT)
    window = min(rows, int(round((chunk_s + overlap_s) / dt)))
    need = BASE_BYTES + window * per_row
    limit = MEMORY_FRACTION * available_memory()
    if need <= limit:
        return
    longest = ((limit - BASE_BYTES) / per_row) * dt - overlap_s
    advice = (f"give a chunk_s of at most {longest:.0f} s" if longest >= 1.0 else
              f"its overlaps alone ({overlap_s:.3g} s) do not fit: split the recording into "
              "shorter files")
    raise ResourceError(
        f"{where}: chunk_s = {chunk_s:g} s: windows of {window:.3g} rows"
        + (f" ({overlap_s:.3g} s of overlaps included)" if overlap_s > 0 else "")
        + f" need about {_size(need)} of memory with method {method}: above the limit of "
        f"{_size(limit)} ({MEMORY_FRACTION:.0%} of {_size(limit / MEMORY_FRACTION)} available); "
        + advice)


@dataclasses.dataclass(frozen=True)
class Record:
    """A record a worker will invert: ``label`` (its path), ``rows`` and time step ``dt`` [s]."""

    label: str
    rows: int
    dt: float


def check_workers_memory(records: list[Record], method: str, workers: int,
                         chunk_s: float | None, chunk_flag: str = "--chunk-s",
                         workers_flag: str = "--workers") -> None:
    """Refuse, before any record is inverted, ``workers`` processes that would together need
    more than :data:`MEMORY_FRACTION` of the available memory: each holds the toolkit
    (:data:`BASE_BYTES`) and a window of its record, ``chunk_s`` [s] of it (None: the record
    whole, a method without chunk overlaps), so ``workers`` windows are held at once where
    :func:`check_window_memory` checked one (``invert 'DIR/*.parquet' --workers 8 --chunk-s
    600`` on kalman records: eight 4 GB windows, refused by none). The processes at once are
    taken to hold the largest of the windows. The advice names the longest chunk that fits for
    that many workers and the most workers that fit with this chunk. A window's overlaps are
    not known before its record's first pass: :func:`check_window_memory` checks them as each
    record starts."""
    if not records:
        return
    workers = max(1, min(int(workers), len(records)))
    per_row = INVERSE_BYTES_PER_ROW.get(method, INVERSE_BYTES_PER_ROW_DEFAULT)

    def window(r: Record) -> int:
        return r.rows if chunk_s is None else min(r.rows, int(round(chunk_s / r.dt)))

    needs = sorted((BASE_BYTES + window(r) * per_row for r in records), reverse=True)
    need = sum(needs[:workers])
    avail = available_memory()
    limit = MEMORY_FRACTION * avail
    if need <= limit:
        return
    fit = 0
    while fit < workers and sum(needs[:fit + 1]) <= limit:
        fit += 1
    fewer = (f"{workers_flag} {fit}" if fit >= 1 else None)
    share = limit / workers
    largest = max(window(r) for r in records)
    held = (f"{workers} windows of up to {largest:.3g} rows ({chunk_flag} {chunk_s:g} s)"
            if chunk_s is not None else
            f"{workers} records held whole (up to {largest:.3g} rows: no chunk overlap is "
            "derived for the method)")
    if chunk_s is not None:
        # the longest chunk whose windows fit in a share: a record that fits whole in it
        # sets no bound
        bounds = [((share - BASE_BYTES) / per_row) * r.dt for r in records
                  if BASE_BYTES + r.rows * per_row > share]
        longest = min(bounds, default=chunk_s)
        advice = (f"give {chunk_flag} of at most {longest:.0f} s for {workers_flag} {workers}"
                  if longest >= 1.0 else f"no chunk fits {workers} workers at once")
        if fewer:
            advice += f", or {fewer} with {chunk_flag} {chunk_s:g}"
    else:
        advice = (f"give {fewer}" if fewer else "split the recordings into shorter files")
    raise ResourceError(
        f"{workers_flag} {workers}: {held} at once need about {_size(need)} of memory with "
        f"method {method} ({workers} worker processes of up to {_size(needs[0])}): above the "
        f"limit of {_size(limit)} ({MEMORY_FRACTION:.0%} of {_size(avail)} available); "
        + advice)


def _refuse_beyond_memory(where: str, need: float, what: str, detail: str, advice: str) -> None:
    """A :class:`ResourceError` where ``need`` [bytes] is above :data:`MEMORY_FRACTION` of the
    available memory: "``where``: ``what`` need about N of memory``detail``: above the limit
    …; ``advice``"."""
    avail = available_memory()
    if need > MEMORY_FRACTION * avail:
        raise ResourceError(
            f"{where}: {what} need about {_size(need)} of memory{detail}: above the limit of "
            f"{_size(MEMORY_FRACTION * avail)} ({MEMORY_FRACTION:.0%} of {_size(avail)} "
            f"available); {advice}")


COMPARE_COPIES = 4.0
"""Working copies of each column ``compare`` holds of a truth and a prediction read whole (the
table, its float arrays, the interpolated prediction, the metrics' differences)."""


def check_read_memory(where: str, rows: int, bytes_per_row: float, how: str) -> None:
    """Refuse, before reading them, records held whole (``how`` says by what) that would need
    more than :data:`MEMORY_FRACTION` of the available memory at ``bytes_per_row``."""
    _refuse_beyond_memory(where, BASE_BYTES + rows * bytes_per_row,
                          f"{rows:.3g} rows read whole ({how})", "",
                          "give a shorter stretch of the recording")


MAX_SWEEP_RUNS = 2000
"""A sweep with more runs than this starts only when asked to (``--yes``)."""
MAX_SWEEP_WALL_S = 24 * 3600.0
"""A sweep estimated to take longer than this starts only when asked to (``--yes``)."""


def check_sweep(estimates: list[RunEstimate], workers: int, folder: str | Path, name: str,
                yes: bool = False, keep_clean: bool = False,
                on_disk_bytes: float = 0.0) -> SweepEstimate:
    """Sum the runs' estimates; refuse a sweep whose runs not yet on the disk (their estimates
    less ``on_disk_bytes``, those of the runs whose files a resumed sweep finds) exceed the
    free space of ``folder``'s disk, and (unless ``yes``) one above :data:`MAX_SWEEP_RUNS` or
    :data:`MAX_SWEEP_WALL_S`."""
    factor = 2 if keep_clean else 1
    disk = sum(e.file_bytes for e in estimates) * factor
    total = SweepEstimate(len(estimates), sum(e.wall_s for e in estimates) / max(1, workers),
                          disk, workers)
    free = _free_space(folder)
    if total.disk_bytes - on_disk_bytes * factor > free:
        # not lifted by --yes: a sweep that fills the disk fails every run after the disk is
        # full (each recorded as failed) and starves whatever else writes to that disk
        raise ResourceError(f"{total.line(name)}: more than the {_size(free)} free on the disk "
                            f"of {folder}; free space or choose another --out (--yes lifts the "
                            "limits on runs and time, not this one)")
    if yes:
        return total
    why = []
    if total.runs > MAX_SWEEP_RUNS:
        why.append(f"more than {MAX_SWEEP_RUNS} runs")
    if total.wall_s > MAX_SWEEP_WALL_S:
        why.append(f"longer than {_duration(MAX_SWEEP_WALL_S)}")
    if why:
        raise ResourceError(f"{total.line(name)}: {', '.join(why)}; give --yes to start anyway")
    return total


def _free_space(folder: str | Path) -> float:
    p = Path(os.path.abspath(folder))
    while not p.exists():
        p = p.parent
    try:
        return float(shutil.disk_usage(p).free)
    except OSError:  # pragma: no cover
        return float("inf")


def _size(b: float) -> str:
    for unit, f in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if b >= f:
            return f"{b / f:.3g} {unit}"
    return f"{b:.0f} B"


def _duration(s: float) -> str:
    if s >= 3600:
        return f"{s / 3600:.3g} h"
    if s >= 60:
        return f"{s / 60:.3g} min"
    return f"{max(s, 1.0):.0f} s"
