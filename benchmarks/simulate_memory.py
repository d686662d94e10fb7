"""Memory and time of one truth-model run against its number of steps and stored samples: the
figures behind the up-front estimate that ``simulate``, ``reproduce`` and ``dataset`` use to
refuse runs that cannot fit (validation/resources.py).

    python benchmarks/simulate_memory.py

Each configuration (Case 1, 1 s simulated) runs in a fresh process that reports its peak RSS.
Bytes per step come from runs that store the same 1001 samples at finer and finer steps; bytes
per stored sample from runs at the same step that store more samples (higher output rate).
Printed beside the coefficients the estimate uses, which must not be below the measured ones.
"""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

CHILD = """
import json, resource, sys, time
sys.path.insert(0, {root!r})
from scenarios import runs
from forward import simulate
cfg = runs.load_run("case1").with_changes(**{{"solver.step_s": {step}, "duration_s": 1.0,
                                             "output_rate_hz": {rate}}})
t = time.perf_counter()
s = simulate(cfg)
print(json.dumps({{"peak_B": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024,
                  "wall_s": time.perf_counter() - t, "samples": len(s.data)}}))
"""


def measure(step: float, rate: float) -> dict:
    out = subprocess.run([sys.executable, "-c", CHILD.format(root=str(ROOT), step=step,
                                                             rate=rate)],
                         capture_output=True, text=True, check=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def main() -> int:
    from validation import resources

    coarse, fine = measure(5e-4, 1000.0), measure(2e-5, 1000.0)       # 2000 / 50000 steps
    few, many = measure(5e-5, 1000.0), measure(5e-5, 20000.0)         # 1001 / 20001 samples
    per_step = (fine["peak_B"] - coarse["peak_B"]) / (50000 - 2000)
    per_sample = (many["peak_B"] - few["peak_B"]) / (many["samples"] - few["samples"])
    wall_per_step = fine["wall_s"] / 50000
    print(f"base (2000 steps, 1001 samples): peak RSS {coarse['peak_B'] / 1e6:.0f} MB "
          f"(estimate uses {resources.BASE_BYTES / 1e6:.0f} MB)")
    print(f"per time step: {per_step:.0f} B (estimate uses {resources.BYTES_PER_STEP:.0f} B)")
    print(f"per stored sample: {per_sample:.0f} B (estimate uses "
          f"{resources.BYTES_PER_STORED_SAMPLE:.0f} B)")
    print(f"wall time per step: {wall_per_step:.3g} s (estimate uses "
          f"{resources.WALL_S_PER_STEP:.3g} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
