"""A dataset worker's memory stays flat over many runs (issue 9: it grew by about 3 MB per run
because no Exudyn model was ever freed)."""
import gc
import json
import subprocess
import sys
from pathlib import Path

import pytest

from scenarios.runs import parse_run

ROOT = Path(__file__).resolve().parents[1]
SHORT = {"name": "short", "speed_kmh": 60.0, "duration_s": 0.2,
         "track": {"kind": "fra", "fra_class": 4, "length_m": 40.0, "start_m": 1.0, "seed": 3}}


def _rss_mb() -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    raise AssertionError("no VmRSS")


@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="needs Linux /proc")
def test_simulate_frees_its_model():
    """20 short runs in this process: RSS grows by less than 0.4 MB per run. The old path
    (models never freed) grows by about 1 MB per short run (``benchmarks/worker_memory.py
    --keep-models``), so the bound can fail. The first few runs settle the allocator's arenas
    (0.29 MB per run was once measured over the first 20 on a loaded machine), so the
    growth is taken after 5 of them."""
    from forward import simulate

    run = parse_run(SHORT)
    for _ in range(5):                # warm-up: imports, library pools, allocator arenas
        simulate(run)
    gc.collect()
    start = _rss_mb()
    for _ in range(20):
        simulate(run)
    gc.collect()
    assert (_rss_mb() - start) / 20 < 0.4


def test_close_is_idempotent_and_frees_the_system():
    from forward.simulation import simulate_model

    model, sig = simulate_model(parse_run(SHORT))
    assert model.mbs is not None and len(sig.data) > 100
    model.close()
    model.close()
    assert model.mbs is None and model.SC is None and not model._keep


@pytest.mark.slow
def test_worker_memory_flat_over_300_runs():
    """The benchmark's figure: 300 short runs through the dataset worker in ONE worker process,
    RSS from the end of the first run to the end within 50 MB (the old path, ``--keep-models``:
    about +310 MB)."""
    out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "worker_memory.py"),
                          "--runs", "300", "--json"], capture_output=True, text=True,
                         check=True, timeout=1800)
    r = json.loads(out.stdout.strip().splitlines()[-1])
    assert r["runs"] == 300 and r["failed"] == 0
    assert r["growth_mb"] <= 50.0, r
