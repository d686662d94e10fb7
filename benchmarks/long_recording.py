"""Peak memory of ``wagon-inverse invert`` on a long recording (chunked: bounded by the chunk).

Builds a synthetic recording of ``--hours`` at 1 kHz: one truth-model run on an FRA class 3 track
(``--track-m`` at 60 km/h), as measured, tiled forwards and time-reversed in turn (so that every
signal is continuous at the joins) and written in row groups of one minute, never held whole in
memory. Then runs ``invert`` on it in a child process under ``/usr/bin/time -v`` (or
``resource.getrusage`` of the child where that is missing) and prints the child's peak RSS, the
wall time and the rate against real time.

Usage: ``python benchmarks/long_recording.py [--hours 2] [--method rigidbody] [--dir DIR]``.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from scenarios.signals import META_KEY, read_meta

RATE_HZ = 1000.0


def base_run(track_m: float):
    import forward
    from scenarios.runs import parse_run
    from validation.pipeline import measured_inputs

    run = parse_run({"name": "long", "speed_kmh": 60.0, "output_rate_hz": RATE_HZ,
                     "track": {"kind": "fra", "fra_class": 3, "length_m": track_m,
                               "seed": 7}}, where="benchmark")
    return measured_inputs(run.build_sensors().apply(forward.simulate(run)))


def build(path: Path, hours: float, track_m: float) -> int:
    """Write the tiled recording; return its rows."""
    base = base_run(track_m)
    cols = [c for c in base.columns if c != "time"]
    block = base.data[cols].to_numpy()
    rows_total = int(hours * 3600 * RATE_HZ)
    group = int(60 * RATE_HZ)
    schema = pa.schema([("time", pa.float64())] + [(c, pa.float64()) for c in cols],
                       metadata={META_KEY: json.dumps(base.meta, default=str).encode()})
    tile = np.concatenate([block, block[::-1]])          # forwards, then backwards
    with pq.ParquetWriter(path, schema) as writer:
        for start in range(0, rows_total, group):
            k = np.arange(start, min(start + group, rows_total))
            values = tile[k % tile.shape[0]]
            arrays = [pa.array(k / RATE_HZ)] + [pa.array(values[:, j]) for j in range(len(cols))]
            writer.write_table(pa.Table.from_arrays(arrays, schema=schema))
    return rows_total


def run_child(args: list[str]) -> tuple[float, float, str]:
    """(peak RSS [MB], wall [s], output) of a child process."""
    t0 = time.perf_counter()
    if shutil.which("time") or os.path.exists("/usr/bin/time"):
        proc = subprocess.run(["/usr/bin/time", "-v", *args], capture_output=True, text=True)
        wall = time.perf_counter() - t0
        m = re.search(r"Maximum resident set size \(kbytes\): (\d+)", proc.stderr)
        if proc.returncode != 0 or not m:
            sys.exit(f"invert failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr[-2000:]}")
        return int(m.group(1)) / 1024.0, wall, proc.stdout
    proc = subprocess.run(args, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        sys.exit(f"invert failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr[-2000:]}")
    return resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0, wall, proc.stdout


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--hours", type=float, default=2.0, help="recording length [h]")
    ap.add_argument("--method", default="rigidbody", help="inverse method")
    ap.add_argument("--chunk-s", type=float, help="invert's --chunk-s (default its own)")
    ap.add_argument("--track-m", type=float, default=600.0, help="simulated track length [m]")
    ap.add_argument("--dir", type=Path, help="working folder, kept; a recording of the same "
                    "length there is reused (default a temporary folder, removed)")
    args = ap.parse_args()
    work = args.dir or Path(tempfile.mkdtemp(prefix="long_recording_"))
    work.mkdir(parents=True, exist_ok=True)
    try:
        src = work / "recording.parquet"
        t0 = time.perf_counter()
        rows = int(args.hours * 3600 * RATE_HZ)
        if src.is_file() and pq.ParquetFile(src).metadata.num_rows == rows:
            how = "reused"
        else:
            rows = build(src, args.hours, args.track_m)
            how = f"built in {time.perf_counter() - t0:.0f} s"
        print(f"recording: {args.hours:g} h at {RATE_HZ:.0f} Hz = {rows} rows, "
              f"{src.stat().st_size / 2**20:.0f} MB on disk, {how}")
        cmd = [sys.executable, "-m", "validation", "invert", str(src), "--out",
               str(work / "forces.parquet"), "--method", args.method]
        if args.chunk_s:
            cmd += ["--chunk-s", str(args.chunk_s)]
        rss_mb, wall, out = run_child(cmd)
        print(out.strip().splitlines()[-1])
        info = read_meta(work / "forces.parquet").get("inverse_info", {})
        step = info.get("input_step_s", 1.0 / RATE_HZ)
        lead, lag = (info.get(k, 0) * step for k in ("lead_rows", "lag_rows"))
        print(f"chunk {info.get('chunk_s', 0):g} s, overlaps: lead {lead:.1f} s, "
              f"lag {lag:.1f} s")
        duration = rows / RATE_HZ
        print(f"invert --method {args.method}: peak RSS {rss_mb:.0f} MB, wall {wall:.0f} s, "
              f"{duration / wall:.0f}x real time")
    finally:
        if args.dir is None:
            shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
