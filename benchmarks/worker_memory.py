"""Memory of one dataset worker over many runs: the worker's resident set size (RSS) at the
start and at the end of ``--runs`` short runs computed one after the other in ONE worker
process, through the same code as ``wagon-inverse dataset`` (truth model, sensor model, one
Parquet file per run).

    python benchmarks/worker_memory.py [--runs 300] [--duration-s 0.3] [--keep-models] [--json]

``--keep-models`` restores the old behaviour (each run's Exudyn model is never freed) for a
before/after comparison in one sitting. The first run is a warm-up (imports, library pools):
the growth that matters is from the end of the warm-up run to the end. Goal: flat within 50 MB.
"""
from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

GOAL_MB = 50.0


def rss_mb() -> float:
    """Resident set size of this process [MB]."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:  # not Linux: peak RSS is the best the standard library offers
        pass
    import resource

    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / (1024.0 * 1024.0) if sys.platform == "darwin" else peak / 1024.0


def _start(keep_models: bool) -> None:
    """Worker initialiser: import what a dataset worker imports; optionally make
    ``WagonModel.close`` a no-op (the old path)."""
    import forward.model
    import validation.datasets.worker  # noqa: F401

    if keep_models:
        forward.model.WagonModel.close = lambda self: None


def _worker_rss() -> tuple[int, float, str]:
    import forward

    return os.getpid(), rss_mb(), str(Path(forward.__file__).parents[1])


def _one(job) -> tuple[int, str, float]:
    from validation.datasets.worker import compute_run

    rec = compute_run(job)
    return os.getpid(), f"{rec['status']} {rec.get('error', '')}".strip(), rss_mb()


def jobs(runs: int, duration_s: float, folder: str) -> list:
    """``runs`` different short runs: loaded and empty, 40..80 km/h, FRA class 4 track (one
    realisation per run), sensor noise on."""
    from scenarios.runs import parse_run
    from validation.datasets.worker import Job

    out = []
    for i in range(runs):
        speed = 40.0 + 40.0 * (i % 17) / 16
        run = parse_run({
            "name": f"mem{i:04d}", "speed_kmh": speed, "duration_s": duration_s,
            "output_rate_hz": 500.0, "wagon": {"load": ("loaded", "empty")[i % 2]},
            "track": {"kind": "fra", "fra_class": 4, "length_m": 60.0, "start_m": 1.0,
                      "seed": i + 1},
            "sensors": {"noise_rms": 0.02, "seed": i + 1}})
        out.append(Job(i, f"mem{i:04d}", run, {"i": i}, folder, "memory", "memory", 1))
    return out


def measure(runs: int, duration_s: float, keep_models: bool = False, progress=None) -> dict:
    """Compute ``runs`` runs in one worker process; return the worker's RSS figures [MB]."""
    ctx = multiprocessing.get_context("spawn")
    with tempfile.TemporaryDirectory() as tmp:
        (Path(tmp) / "runs").mkdir()
        todo = jobs(runs, duration_s, tmp)
        t0 = time.perf_counter()
        with ProcessPoolExecutor(max_workers=1, mp_context=ctx, initializer=_start,
                                 initargs=(keep_models,)) as pool:
            pid, start, code = pool.submit(_worker_rss).result()
            rss, failed = [], 0
            for k, job in enumerate(todo):
                p, status, r = pool.submit(_one, job).result()
                if p != pid:
                    raise RuntimeError("the runs did not all run in one worker process")
                failed += not status.startswith("ok")
                rss.append(r)
                if progress and (k + 1) % 50 == 0:
                    print(f"  {k + 1} runs: worker RSS {r:.0f} MB", file=progress, flush=True)
        wall = time.perf_counter() - t0
    return dict(runs=runs, duration_s=duration_s, keep_models=keep_models, failed=failed,
                code=code,
                rss_start_mb=start, rss_after_first_mb=rss[0], rss_end_mb=rss[-1],
                rss_max_mb=max(rss), growth_mb=rss[-1] - rss[0],
                growth_per_run_kb=(rss[-1] - rss[0]) / max(1, runs - 1) * 1024.0,
                wall_s=wall)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=300)
    ap.add_argument("--duration-s", type=float, default=0.3, help="simulated time per run")
    ap.add_argument("--keep-models", action="store_true",
                    help="old behaviour: never free a run's Exudyn model")
    ap.add_argument("--json", action="store_true", help="print the figures as one JSON line")
    args = ap.parse_args(argv)
    if args.runs < 2:
        ap.error("--runs must be at least 2")
    r = measure(args.runs, args.duration_s, args.keep_models,
                progress=None if args.json else sys.stderr)
    if args.json:
        print(json.dumps(r))
        return 0
    print(f"{r['runs']} runs of {r['duration_s']:g} s in one worker process"
          f"{' (models kept: old behaviour)' if r['keep_models'] else ''}, {r['wall_s']:.0f} s "
          f"wall, {r['failed']} failed")
    print(f"worker RSS: start {r['rss_start_mb']:.1f} MB, after the first run "
          f"{r['rss_after_first_mb']:.1f} MB, end {r['rss_end_mb']:.1f} MB (max "
          f"{r['rss_max_mb']:.1f} MB)")
    ok = r["growth_mb"] <= GOAL_MB
    print(f"growth after the first run: {r['growth_mb']:+.1f} MB "
          f"({r['growth_per_run_kb']:+.1f} kB per run); goal: within {GOAL_MB:g} MB: "
          f"{'met' if ok else 'NOT met'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
