"""Batch inversion throughput: ``invert 'DIR/*.parquet'`` with 1 worker, then with N.

Writes ``--files`` recordings (one truth-model Case 2 run, as measured, each file with its own
white noise so that no two are alike), inverts the folder once with one worker and once with
``--workers`` (fresh output folders, so nothing is skipped) and prints both wall times and the
speed-up from the same run.

Usage: ``python benchmarks/batch_throughput.py [--files 8] [--workers 2] [--method rigidbody]``.
"""
from __future__ import annotations

import argparse
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

from scenarios.signals import Signals
from validation import batch


def recordings(folder: Path, files: int, repeats: int) -> float:
    """Write the files; return the recorded seconds per file."""
    import forward
    from scenarios.runs import load_run
    from validation.pipeline import measured_inputs

    base = measured_inputs(load_run("case2").build_sensors().apply(
        forward.simulate(load_run("case2"))))
    data = base.data
    n = len(data)
    cols = [c for c in data.columns if c.startswith("acc_")]
    for i in range(files):
        rng = np.random.default_rng(i)
        big = data.iloc[np.arange(n * repeats) % n].reset_index(drop=True)
        big["time"] = np.arange(len(big)) / base.sample_rate
        big[cols] = big[cols].to_numpy() + 0.01 * rng.standard_normal((len(big), len(cols)))
        Signals(big, dict(base.meta)).write(folder / f"run{i:03d}.parquet")
    return n * repeats / base.sample_rate


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--files", type=int, default=8)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--method", default="rigidbody")
    ap.add_argument("--repeats", type=int, default=12,
                    help="copies of the Case 2 run per file (about 4.6 s each)")
    args = ap.parse_args()
    work = Path(tempfile.mkdtemp(prefix="batch_throughput_"))
    try:
        src = work / "in"
        src.mkdir()
        seconds = recordings(src, args.files, args.repeats)
        print(f"{args.files} files of {seconds:.1f} s at 1 kHz, method {args.method}")
        # compile (numba caches on disk) outside the timing; so is the start of the pool's
        # fork server, which imports the toolkit once per process (printed)
        batch.invert_batch(src / "run000.parquet", work / "warm", args.method, workers=1,
                           progress=False)
        first = sorted(src.glob("*.parquet"))[:args.workers]
        warm = work / "warm_pool"
        warm.mkdir()
        for f in first:
            (warm / f.name).symlink_to(f)
        t0 = time.perf_counter()
        batch.invert_batch(warm / "*.parquet", work / "warm_out", args.method,
                           workers=args.workers, progress=False)
        print(f"warm-up pass, {args.workers} workers on {len(first)} files (starts the pool's "
              f"fork server, which imports the toolkit once per process; not timed below): "
              f"{time.perf_counter() - t0:.1f} s")
        walls = {}
        for workers in (1, args.workers):
            t0 = time.perf_counter()
            res = batch.invert_batch(src / "*.parquet", work / f"out{workers}", args.method,
                                     workers=workers, progress=False)
            walls[workers] = time.perf_counter() - t0
            assert res["ok"] == args.files, res
            total = args.files * seconds
            print(f"workers {workers}: {walls[workers]:.1f} s wall, "
                  f"{total / walls[workers]:.0f}x real time")
        print(f"speed-up {args.workers} workers vs 1: {walls[1] / walls[args.workers]:.2f}x")
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
