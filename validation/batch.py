"""Batch inversion of many recordings: ``wagon-inverse invert 'DIR/*.parquet' --out OUTDIR``.

Every input file is inverted chunk by chunk (:mod:`validation.streaming`) by the same engine as
the dataset builds (:mod:`validation.engine`: a local process pool, or a Dask cluster with
``scheduler``). The output folder holds one forces file per input (same stem, Parquet) and
``manifest.json``, which lists per input: its path, size and sha256, the output's path and
sha256, the status (``ok`` or ``failed`` with a one-line error), the summary figures (max wheel
unloading, peak wheel load), the inverse's warnings, rows, windows and wall time (with
``align="measured"`` also the delays applied, ``alignment_s``).

One file failing never stops the others: its error is recorded and the batch goes on (a worker
process that dies is recorded as such). The manifest is replaced atomically after every file, so
an interrupted batch loses nothing that finished. A rerun skips a file whose manifest entry is
``ok`` for the same input checksum, method and options and whose output still has the recorded
checksum; it computes again a file that failed, changed, or whose output is missing or damaged.
Before any work, a batch that would write over one of its inputs or a user's file is refused
(:func:`check_outputs`), and so is a second batch into a folder that one is working on (a lock),
and local workers whose windows would not fit in memory together (:func:`check_memory`).
The lock file goes when the batch ends, however it ends (an unreachable scheduler, Ctrl-C,
SIGTERM), and so does an output folder the batch made and left empty.
"""
from __future__ import annotations

import glob
import hashlib
import json
import logging
import time
from pathlib import Path
from typing import Any, Iterable

from scenarios.errors import ScenarioError, WagonInverseError
from scenarios.atomic import atomic_write_bytes

from . import outputs

log = logging.getLogger(__name__)

MANIFEST = "manifest.json"
MANIFEST_VERSION = 1
WORKER_PRELOAD = ("inverse", "validation.streaming")
"""Imported once by the local pool's fork server, before it forks the workers: a worker then
starts with the inverse (and its compiled kernels that load at import) in place instead of
importing it for its first file, which dominated a batch of small files."""


def is_batch(run: str | Path) -> bool:
    """Whether an ``invert`` input names many files: a glob pattern."""
    return any(c in str(run) for c in "*?[")


def expand_inputs(pattern: str | Path) -> list[Path]:
    """Input files of a batch: the run files a glob pattern matches, sorted; an error naming the
    pattern if there are none (:func:`match_inputs`)."""
    return match_inputs(pattern)[0]


def match_inputs(pattern: str | Path) -> tuple[list[Path], list[Path]]:
    """The run files (``.parquet``, ``.csv``) a glob pattern matches, sorted, and the other
    files it matches, which are not inverted: a CSV's metadata sidecar (``run.json`` beside
    ``run.csv``, which ``'DIR/run.*'`` matches too: it was taken for a run and refused as "the
    same file name" as its CSV) is left out without a word, any other file is listed.
    An error naming the pattern if it matches no run file (and what it did match)."""
    from scenarios.signals import FILE_TYPES

    s = str(pattern)
    found = sorted(Path(p) for p in glob.glob(s, recursive=True) if Path(p).is_file())
    runs = [f for f in found if f.suffix.lower() in FILE_TYPES]
    csvs = {f.with_suffix("") for f in runs if f.suffix.lower() == ".csv"}
    others = [f for f in found if f.suffix.lower() not in FILE_TYPES
              and not (f.suffix.lower() == ".json" and f.with_suffix("") in csvs)]
    if not runs:
        if found:
            raise ScenarioError(f"{s}: matches no run file, only {_listed(found)}: a run is a "
                                f"{' or '.join(FILE_TYPES)} file (a CSV's metadata is the .json "
                                "beside it)")
        raise ScenarioError(f"{s}: no input files match")
    return runs, others


def _listed(paths: list[Path], most: int = 3) -> str:
    names = ", ".join(str(p) for p in paths[:most])
    return names + (f" and {len(paths) - most} more" if len(paths) > most else "")


def sha256_file(path: str | Path, block: int = 1 << 20) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        while chunk := fh.read(block):
            h.update(chunk)
    return h.hexdigest()


def read_manifest(out_dir: Path) -> dict[str, dict]:
    """Entries of an existing manifest by input path ({} if none or unreadable: then every file
    is computed again)."""
    path = out_dir / MANIFEST
    if not path.is_file():
        return {}
    try:
        doc = json.loads(path.read_text())
        return {e["input"]: e for e in doc["files"]}
    except (ValueError, KeyError, TypeError) as exc:
        log.warning("%s: unreadable (%s): every file is inverted again", path, exc)
        return {}


def write_manifest(out_dir: Path, entries: Iterable[dict], settings: dict) -> Path:
    entries = sorted(entries, key=lambda e: e["input"])
    counts = {s: sum(e["status"] == s for e in entries) for s in ("ok", "failed")}
    doc = {"version": MANIFEST_VERSION, "settings": settings, "counts": counts,
           "files": entries}
    path = out_dir / MANIFEST
    atomic_write_bytes(path, json.dumps(doc, indent=1, default=str).encode(), fsync=True)
    return path


def check_outputs(files: list[Path], out_dir: Path) -> dict[str, dict]:
    """Refuse, before any work, a batch that would lose a file: an output (``STEM.parquet`` or
    the manifest) that is one of the inputs or a file read with one (``--out`` the input
    folder), or a file already in ``out_dir`` that is neither in the folder's manifest nor a
    prediction (a user's own).
    Returns the earlier manifest's entries by input."""
    planned = [outputs.Output("--out", out_dir / MANIFEST, (".json",))] + [
        outputs.Output("--out", out_dir / f"{f.stem}.parquet", (".parquet",)) for f in files]
    outputs.check([outputs.Output("--out", out_dir, folder=True)] + planned, inputs=files)
    if _foreign_json(out_dir / MANIFEST):
        raise outputs.OutputError(f"--out {out_dir}: {MANIFEST} exists and is not a batch "
                                  "manifest of wagon-inverse: it would be replaced; choose "
                                  "another folder or remove it yourself")
    old = read_manifest(out_dir) if out_dir.is_dir() else {}
    ours = {MANIFEST} | {e.get("output") for e in old.values()}
    for out in planned:
        p = Path(out.path)
        if p.exists() and p.name not in ours and not _is_prediction(p):
            raise outputs.OutputError(f"--out {out_dir}: {p.name} exists and is not a "
                                      "prediction of wagon-inverse: it would be replaced; "
                                      "choose another folder or remove it yourself")
    return old


def _is_prediction(path: Path) -> bool:
    """A forces file that ``invert`` wrote (its metadata names the inverse method): a batch
    interrupted before its manifest recorded it leaves such a file, which a rerun replaces."""
    from scenarios.signals import read_meta

    try:
        return "inverse_method" in read_meta(path)
    except WagonInverseError:
        return False


def _foreign_json(path: Path) -> bool:
    """A readable JSON file that is not a batch manifest (a user's own ``manifest.json``)."""
    try:
        doc = json.loads(path.read_text())
    except (OSError, ValueError):
        return False               # missing, or a damaged manifest of ours: rewritten
    return not (isinstance(doc, dict) and "files" in doc and "version" in doc)


def _finished(entry: dict | None, input_sha: str, settings: dict, out_dir: Path) -> bool:
    if not entry or entry.get("status") != "ok" or entry.get("input_sha256") != input_sha:
        return False
    if entry.get("settings") != settings:
        return False
    out = out_dir / entry["output"]
    return out.is_file() and sha256_file(out) == entry.get("output_sha256")


def invert_one(job: dict) -> dict:
    """Invert one file (a pool job): the manifest entry, ``failed`` with a one-line error if it
    cannot be inverted."""
    from scenarios.wagon import WagonParameters

    from . import streaming

    logging.getLogger("inverse").setLevel(logging.ERROR)
    entry = {k: job[k] for k in ("input", "input_sha256", "input_size_bytes", "output",
                                 "settings")}
    t0 = time.perf_counter()
    s = job["settings"]
    try:
        wagon = WagonParameters(load=s["load"]) if s.get("load") else None
        res = streaming.invert_file(job["input_path"], job["output_path"], method=s["method"],
                                    wagon=wagon, chunk_s=s["chunk_s"], **s["options"])
    except (WagonInverseError, OSError, ValueError, MemoryError) as exc:
        entry.update(status="failed", error=f"{type(exc).__name__}: {exc}".splitlines()[0],
                     wall_s=time.perf_counter() - t0)
        return entry
    entry.update(status="ok", error=None, output_sha256=sha256_file(res.path), rows=res.rows,
                 windows=res.windows, wall_s=res.wall_s, warnings=res.warnings,
                 **res.summary)
    if "alignment_s" in res.info:       # align="measured": the channels read late, and by how much
        entry["alignment_s"] = res.info["alignment_s"]
    return entry


def invert_batch(pattern: str | Path, out_dir: str | Path, method: str = "full2d",
                 options: dict | None = None, load: str | None = None,
                 chunk_s: float | None = None, workers: int | None = None,
                 scheduler: str | None = None, progress: bool | None = None) -> dict[str, Any]:
    """Invert every file ``pattern`` names into ``out_dir``; see the module's docstring.

    Returns
    -------
    dict with ``manifest`` (path), ``ok``, ``failed``, ``skipped`` (counts), ``entries``,
    ``not_runs`` (files the pattern matched that are not run files, left out; a CSV's
    metadata sidecar is not one of them)
    """
    files, others = match_inputs(pattern)
    if others:
        log.info("%s: not run files (a run is .parquet or .csv), left out: %s", pattern,
                 _listed(others))
    out_dir = Path(out_dir)
    if out_dir.suffix.lower() in outputs.SIGNAL_SUFFIXES + outputs.JSON_SUFFIXES \
            and not out_dir.is_dir():
        raise ScenarioError(f"--out {out_dir}: a batch writes one output per input into a "
                            "folder (and its manifest): give a folder, not a file name")
    stems: dict[str, Path] = {}
    for f in files:
        if f.stem in stems:
            raise ScenarioError(f"{f} and {stems[f.stem]}: the same file name; the outputs "
                                "would overwrite each other")
        stems[f.stem] = f
    check_outputs(files, out_dir)
    with outputs.FolderLock(out_dir, "batch inversion"):     # checked again, now alone in it
        done = _invert_files(files, out_dir, method, options, load, chunk_s, workers,
                             scheduler, progress, check_outputs(files, out_dir))
    return {**done, "not_runs": others}


def _invert_files(files, out_dir, method, options, load, chunk_s, workers, scheduler, progress,
                  old) -> dict[str, Any]:
    from . import engine, streaming

    settings = {"method": method, "options": dict(options or {}), "load": load,
                "chunk_s": float(streaming.default_chunk_s(method) if chunk_s is None
                                 else chunk_s)}
    entries: dict[str, dict] = {}
    jobs = []
    skipped = 0
    for f in files:
        key = str(f)
        sha = sha256_file(f)
        if _finished(old.get(key), sha, settings, out_dir):
            entries[key] = old[key]
            skipped += 1
            continue
        jobs.append({"input": key, "input_path": str(f.resolve()), "input_sha256": sha,
                     "input_size_bytes": f.stat().st_size, "output": f"{f.stem}.parquet",
                     "output_path": str((out_dir / f"{f.stem}.parquet").resolve()),
                     "settings": settings})
    for key, e in old.items():          # inputs of earlier batches into the same folder
        entries.setdefault(key, e)
    records = _records(jobs)            # each file's rows and step, read once for both checks
    check_disk(records, method, out_dir)
    if not scheduler:       # a cluster's workers have memory of their own, not this machine's
        check_memory(records, len(jobs), method, settings["chunk_s"], workers)
    for i, rec in engine.map_unordered(invert_one, jobs, workers=workers, scheduler=scheduler,
                                       desc="files", progress=progress, preload=WORKER_PRELOAD,
                                       worker_died="yield"):
        if isinstance(rec, engine.WorkerDied):
            rec = {**{k: jobs[i][k] for k in ("input", "input_sha256", "input_size_bytes",
                                              "output", "settings")},
                   "status": "failed", "error": f"WorkerDied: {rec}"}
        entries[rec["input"]] = rec
        write_manifest(out_dir, entries.values(), settings)
        if rec["status"] == "ok":
            log.info("%s: ok (%d rows, max WU %.1f %%, %.1f s)", rec["input"], rec["rows"],
                     rec["max_wu_percent"], rec["wall_s"])
        else:
            log.info("%s: failed: %s", rec["input"], rec["error"])
    path = write_manifest(out_dir, entries.values(), settings)
    this = [entries[str(f)] for f in files]
    return {"manifest": path, "ok": sum(e["status"] == "ok" for e in this),
            "failed": sum(e["status"] == "failed" for e in this), "skipped": skipped,
            "entries": this}


def _records(jobs: list[dict]) -> list:
    """Each file's rows and first step (:class:`validation.resources.Record`), its header read
    once for the checks before the batch; a file that cannot be read is left out, to fail on
    its own."""
    from scenarios.signals import Signals

    from . import resources

    records = []
    for job in jobs:
        try:
            rows, dt = Signals.time_extent(job["input_path"])
        except WagonInverseError:
            continue
        records.append(resources.Record(job["input"], rows, dt))
    return records


def check_memory(records: list, files: int, method: str, chunk_s: float,
                 workers: int | None) -> None:
    """Refuse, before any file is inverted, local workers whose windows would not fit in memory
    together (:func:`validation.resources.check_workers_memory`): each file's own check saw
    the memory there was as it started, before the other workers had taken theirs.
    ``records``: the readable files' (:func:`_records`), of ``files`` in the batch."""
    from . import engine, resources, streaming

    cores = engine.default_workers()
    at_once = min(cores, workers or cores, files)
    resources.check_workers_memory(records, method, at_once,
                                   chunk_s if streaming.chunked(method) else None)


def check_disk(records: list, method: str, out_dir: Path) -> None:
    """Refuse, before any file is inverted, a batch whose outputs would not fit on the disk of
    ``out_dir``: it went on until the disk was full, each file after that failing.
    ``records``: the readable files' (:func:`_records`)."""
    from . import resources

    need = sum(resources.inverse_output_bytes(method, r.rows) for r in records)
    outputs.check_free_space("--out", out_dir, need)


# --- the command-line hook (``wagon-inverse invert``) -------------------------------------------

def add_arguments(p) -> None:
    """The chunking and batch flags of ``invert``."""
    from .streaming import CHUNK_S, method_chunks_s

    own = ", ".join(f"{m} {s:g}" for m, s in method_chunks_s().items())
    p.add_argument("--chunk-s", type=float,
                   help=f"seconds inverted per window (memory bound; default {CHUNK_S:g}, "
                        f"{own}); the overlaps follow from the method's filters")
    p.add_argument("--workers", type=int,
                   help="batch: parallel worker processes (default: one per core)")
    p.add_argument("--scheduler",
                   help="batch: address of a Dask distributed scheduler (tcp://HOST:PORT)")


def run_command(args, options: dict) -> int:
    """``invert PATTERN --out DIR``: print one line per failed file and the counts; exit 1 if
    any file failed."""
    if args.info:
        raise ScenarioError("--info: not for a batch (the manifest holds what each file did)")
    if args.workers is not None and args.workers < 1:
        raise ScenarioError(f"--workers {args.workers}: must be >= 1")
    from . import interrupts

    with interrupts.sigterm_stops():   # workers ended, manifest current, the lock removed
        out = invert_batch(args.run, args.out, args.method, options, args.load, args.chunk_s,
                           args.workers, args.scheduler)
    if out["not_runs"]:
        print(f"left out (not run files: a run is .parquet or .csv): {_listed(out['not_runs'])}")
    for e in out["entries"]:
        if e["status"] == "failed":
            print(f"failed: {e['input']}: {e['error']}")
    print(f"{out['ok']} ok ({out['skipped']} already done), {out['failed']} failed; "
          f"manifest {out['manifest']}")
    return 1 if out["failed"] else 0
