"""The manifest: one row per run of a dataset (``manifest.parquet``), and the checks that decide
at resume time whether a run's file can be trusted.

The run files are the truth and the manifest is their index. Each run's outcome is one file
written atomically by the worker that computed it (``runs/<run_id>.parquet`` for a finished run,
``runs/<run_id>.failed.json`` for a failed one), carrying its own record (status, timings,
summary figures, attempt id) in its metadata. The coordinator alone writes the manifest, by
replacing it atomically as runs finish (at most every ``MANIFEST_INTERVAL_S``, and at the end).
A kill can therefore only lose the latest manifest updates, never a result: on resume, a finished
run's file that the manifest does not list is verified and adopted instead of being computed
again.
"""
from __future__ import annotations

import hashlib
import io
import json
from pathlib import Path
from typing import Any, Iterable

import numpy as np
import pandas as pd

from scenarios.tomlio import atomic_write_bytes

MANIFEST = "manifest.parquet"
RUNS_DIR = "runs"
LOG = "log.jsonl"
META_KEY = b"wagon_inverse_dataset"

# column -> (dtype, meaning); the README is generated from this table
COLUMNS: dict[str, tuple[str, str]] = {
    "run_index": ("int64", "position of the run in the sweep (Cartesian order of the axes)"),
    "run_id": ("string", "run name: <sweep>_<index>_<axis values>; also the file stem"),
    "config_hash": ("string", "sha256 (16 hex) of the run's resolved configuration"),
    "status": ("string", "ok | failed | pending (not computed yet)"),
    "error": ("string", "for a failed run: exception type and message"),
    "file": ("string", "run file, relative to the dataset folder"),
    "size_bytes": ("Int64", "size of the run file [bytes]"),
    "sha256": ("string", "sha256 checksum of the run file (hex)"),
    "clean_file": ("string", "with --keep-clean: the truth model's clean signals (all columns "
                   "at the simulated rate, no sensor model)"),
    "clean_size_bytes": ("Int64", "size of the clean file [bytes]"),
    "clean_sha256": ("string", "sha256 checksum of the clean file (hex)"),
    "speed_kmh": ("float64", "wagon speed [km/h]"),
    "load": ("string", "load state: loaded | empty"),
    "track_kind": ("string", "case1 | case2 | fra | file"),
    "fra_class": ("Int64", "FRA track class (fra tracks only)"),
    "track_seed": ("Int64", "seed of the random track (fra tracks only)"),
    "sensor_seed": ("Int64", "seed of the sensor noise and drift"),
    "noise_rms": ("float64", "accelerometer white noise RMS [m/s²]"),
    "sample_rate_hz": ("float64", "sample rate of the run file [Hz]"),
    "n_samples": ("Int64", "rows in the run file"),
    "sim_duration_s": ("float64", "simulated time [s]"),
    "wall_s": ("float64", "wall time to compute the run (simulation, sensors, file) [s]"),
    "cpu_s": ("float64", "CPU time of the worker process for the run [s]"),
    "q0_kn": ("float64", "static wheel load Q0 of the run's wagon [kN]"),
    "q_min_kn": ("float64", "smallest true wheel load over all wheels [kN]"),
    "q_max_kn": ("float64", "largest true wheel load over all wheels [kN]"),
    "max_wu": ("float64", "maximum wheel unloading (Q0 - Q_min) / Q0 over all wheels [-]"),
    "computed_at": ("string", "UTC time the run's outcome was written (ISO 8601)"),
    "attempt": ("string", "id of the computation that wrote the file (changes if recomputed)"),
    "session": ("string", "id of the dataset command that computed it"),
    "host": ("string", "machine (and process id) that computed it"),
}
AXIS_PREFIX = "axes."


def empty_row(run_index: int, run_id: str, config_hash: str) -> dict[str, Any]:
    row = {c: None for c in COLUMNS}
    row.update(run_index=run_index, run_id=run_id, config_hash=config_hash, status="pending",
               error="")
    return row


def to_frame(rows: Iterable[dict[str, Any]], axis_keys: Iterable[str]) -> pd.DataFrame:
    rows = list(rows)
    cols = list(COLUMNS) + [AXIS_PREFIX + k for k in axis_keys]
    df = pd.DataFrame([{c: r.get(c) for c in cols} for r in rows], columns=cols)
    for c, (dtype, _) in COLUMNS.items():
        if dtype == "string":
            df[c] = df[c].astype("string")
        elif dtype == "Int64":
            df[c] = pd.array([None if v is None or (isinstance(v, float) and np.isnan(v))
                              else int(v) for v in df[c]], dtype="Int64")
        else:
            df[c] = pd.to_numeric(df[c], errors="coerce").astype(dtype)
    return df


def axis_value(v: Any) -> Any:
    """Axis values as manifest cells: numbers and strings as they are, tables as JSON."""
    if isinstance(v, (dict, list)):
        return json.dumps(v, sort_keys=True)
    return v


def write(path: Path, df: pd.DataFrame, meta: dict[str, Any]) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pandas(df, preserve_index=False)
    table = table.replace_schema_metadata({**(table.schema.metadata or {}),
                                           META_KEY: json.dumps(meta, sort_keys=True).encode()})
    buf = io.BytesIO()
    pq.write_table(table, buf)
    atomic_write(path, buf.getvalue())


def read(path: Path) -> tuple[pd.DataFrame, dict[str, Any]]:
    import pyarrow.parquet as pq

    table = pq.read_table(path)
    meta = json.loads((table.schema.metadata or {}).get(META_KEY, b"{}"))
    return table.to_pandas(), meta


def atomic_write(path: Path, data: bytes) -> None:
    """Temporary file in the same folder, flushed to disk, then renamed over ``path``."""
    atomic_write_bytes(path, data, fsync=True)


def sha256_file(path: Path) -> tuple[str, int]:
    h = hashlib.sha256()
    size = 0
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
            size += len(block)
    return h.hexdigest(), size


def file_is_intact(folder: Path, row: dict[str, Any], keep_clean: bool = False
                   ) -> tuple[bool, str]:
    """Whether a finished run's file (and, if wanted, its clean file) is present with the
    manifest's size and checksum."""
    ok, why = _intact(folder, row.get("file"), row.get("size_bytes"), row.get("sha256"))
    if ok and keep_clean:
        ok, why = _intact(folder, row.get("clean_file"), row.get("clean_size_bytes"),
                          row.get("clean_sha256"))
        why = why and f"clean file: {why}"
    return ok, why


def _intact(folder: Path, file: str | None, size_bytes, sha256: str | None) -> tuple[bool, str]:
    if not file:
        return False, "no file recorded"
    path = folder / file
    if not path.is_file():
        return False, "file missing"
    size = path.stat().st_size
    if size_bytes is not None and size != int(size_bytes):
        return False, f"size {size} bytes, manifest says {int(size_bytes)}"
    digest, _ = sha256_file(path)
    if digest != sha256:
        return False, "checksum mismatch"
    return True, ""


def read_outcome(folder: Path, run_id: str, config_hash: str, keep_clean: bool = False
                 ) -> dict[str, Any] | None:
    """The record a worker left for ``run_id`` (file metadata or failure note), if it is whole,
    readable and of this configuration; ``None`` otherwise."""
    runs = folder / RUNS_DIR
    candidates = []
    data = runs / f"{run_id}.parquet"
    if data.is_file():
        try:
            import pyarrow.parquet as pq

            table = pq.read_table(data)  # reads every page: a truncated file fails here
            raw = (table.schema.metadata or {}).get(b"wagon_inverse")
            rec = json.loads(raw)["dataset_record"] if raw else None
        except Exception:  # noqa: BLE001 - any unreadable file is simply not adopted
            rec = None
        if rec and rec.get("config_hash") == config_hash and rec.get("status") == "ok":
            digest, size = sha256_file(data)
            rec = dict(rec, sha256=digest, size_bytes=size)
            if not keep_clean or _intact(folder, rec.get("clean_file"),
                                         rec.get("clean_size_bytes"),
                                         rec.get("clean_sha256"))[0]:
                candidates.append(rec)
    failed = runs / f"{run_id}.failed.json"
    if failed.is_file():
        try:
            rec = json.loads(failed.read_text())
        except Exception:  # noqa: BLE001
            rec = None
        if rec and rec.get("config_hash") == config_hash and rec.get("status") == "failed":
            candidates.append(rec)
    if not candidates:
        return None
    return max(candidates, key=lambda r: r.get("computed_at") or "")
