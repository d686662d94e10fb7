"""Dataset throughput: a fixed small sweep built with 1 and with 2 local workers.

Prints, for each: runs per hour, simulated seconds per wall second, and the dataset size per
simulated hour; then the parallel speed-up (2 workers against 1; target >= 1.7 on 2 cores).
Wall times include everything a user waits for: worker start-up, sensor model, files, manifest.
"Workers busy" is the time spent inside runs over workers x wall time: what the engine loses to
start-up and scheduling, whatever else the machine is doing.

    python benchmarks/dataset_throughput.py [--runs 16] [--duration-s 8] [--simulate MOD:FUNC]
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from scenarios.runs import parse_sweep  # noqa: E402
from validation import datasets  # noqa: E402


def fixed_sweep(runs: int, duration_s: float):
    """``runs`` runs of the loaded and empty wagon on FRA class 4 track (one realisation per
    run) at 40..80 km/h."""
    speeds = [40.0 + 40.0 * i / max(1, runs // 2 - 1) for i in range(max(1, runs // 2))]
    return parse_sweep({
        "sweep": {"name": "throughput", "seed": 1},
        "base": {"name": "throughput", "duration_s": duration_s, "output_rate_hz": 500.0,
                 "track": {"kind": "fra", "fra_class": 4, "length_m": 200.0, "start_m": 2.0},
                 "sensors": {"noise_rms": 0.02}},
        "axes": {"speed_kmh": speeds, "wagon.load": ["loaded", "empty"]}})


def measure(sweep, workers: int, simulate: str) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        s = datasets.build(sweep, tmp, workers=workers, simulate=simulate, progress=False)
        wall = time.perf_counter() - t0
        m = datasets.read_manifest(tmp)
        ok = m[m["status"] == "ok"]
        sim_s = float(ok["sim_duration_s"].sum())
        size = float(ok["size_bytes"].sum())
    if s.failed:
        print(f"  warning: {s.failed} runs failed", file=sys.stderr)
    return dict(workers=workers, runs=len(ok), wall_s=wall, runs_per_hour=len(ok) / wall * 3600,
                sim_per_wall=sim_s / wall, mb_per_sim_hour=size / sim_s * 3600 / 1e6,
                cpu_s_per_run=float(ok["wall_s"].mean()),
                cpu_per_wall=float(ok["cpu_s"].sum() / ok["wall_s"].sum()),
                busy=float(ok["wall_s"].sum()) / (workers * wall))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=16)
    ap.add_argument("--duration-s", type=float, default=8.0)
    ap.add_argument("--simulate", default="forward:simulate")
    args = ap.parse_args(argv)
    sweep = fixed_sweep(args.runs, args.duration_s)
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    print(f"sweep: {len(sweep)} runs x {args.duration_s:g} s simulated, 500 Hz, FRA class 4, "
          f"40-80 km/h, loaded and empty; {cores} cores; truth model {args.simulate}")
    if hasattr(os, "getloadavg"):   # other work on the machine skews the 2-worker figure
        print("load average before: " + " ".join(f"{x:.2f}" for x in os.getloadavg()))
    results = []
    for w in (1, 2):
        r = measure(sweep, w, args.simulate)
        results.append(r)
        print(f"workers={w}: {r['runs']} runs in {r['wall_s']:.1f} s wall: "
              f"{r['runs_per_hour']:.0f} runs/h, {r['sim_per_wall']:.2f} simulated s per wall s, "
              f"{r['cpu_s_per_run']:.2f} s per run in its worker, workers busy "
              f"{r['busy']:.0%} of the time, {r['mb_per_sim_hour']:.1f} MB per simulated hour")
    ratio = results[1]["sim_per_wall"] / results[0]["sim_per_wall"]
    print(f"parallel speed-up, 2 workers / 1: {ratio:.2f}x (efficiency {ratio / 2:.0%}; "
          f"target >= 1.7x on 2 cores)")
    per_run = results[1]["cpu_s_per_run"] / results[0]["cpu_s_per_run"]
    if per_run > 1.1:
        # a run's CPU time does not depend on how many processes share the cores; the share of
        # worker time spent in runs is what the engine loses. On free cores the speed-up is then
        # about 2 x busy(2) / busy(1).
        est = 2 * results[1]["busy"] / results[0]["busy"]
        print(f"note: a run took {per_run:.2f}x longer with 2 workers than with 1 (runs got "
              f"{results[0]['cpu_per_wall']:.0%} / {results[1]['cpu_per_wall']:.0%} of a core): "
              "the cores were not free (other processes), which the speed-up above includes; "
              f"on free cores the engine's overheads allow about {est:.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
