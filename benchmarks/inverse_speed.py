"""CPU seconds per simulated second of the inverse methods on one core (BLAS threads: 1),
against a baseline revision.

Runs on a forward (truth-model) Case 1 run when forward/ is importable, else on synthetic
signals of the same shape (1 kHz, every channel). numba compile time is excluded: every
configuration is run once on a short record first (the compiled loops are also cached on disk).

The same configurations are also timed with the code of ``--baseline`` (a git revision of this
repository, whose ``inverse`` and ``scenarios`` packages are unpacked into a temporary folder,
or the path of a folder holding them), in a worker subprocess on the same signals. Each run is
timed by its own process's CPU time, and the runs alternate (baseline, today's, baseline,
today's, ...: ``--repeat`` of each, the median kept), so that a shared machine's load falls on
both alike and the ratio holds where wall times do not. Each row prints the baseline's and
today's multiple of real time, the speed-up, and the largest difference
between the two estimates as a fraction of the static wheel load. A configuration whose options
the baseline does not have is timed there with the method's default options (marked so).
``--baseline none`` skips it.

``--profile`` prints, per method, where one run's time goes: the functions with the largest
own time (cProfile: a compiled kernel is a single entry), their share and number of calls. ``--tile N`` runs on the record tiled N times, forwards and time-reversed
in turn (every signal continuous at the joins): a long record, where the cost per sample
dominates the cost per call (``--tile 132``: 600 s of Case 1).

Usage: ``python benchmarks/inverse_speed.py [--repeat N] [--baseline REV|DIR|none]
[--methods M ...] [--profile] [--profile-top N] [--tile N]``.
"""
from __future__ import annotations

import os

# one core, as the figures are quoted: BLAS/LAPACK threads (set before numpy loads) would
# only contend with the compiled loops and the other processes of a shared machine (the
# Riccati solves of kalman's models ran 7x slower with OpenBLAS's default threads on a
# loaded 2-core machine); the baseline's subprocess inherits the same setting
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse
import pickle
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

import inverse
from scenarios import channels as ch
from scenarios.signals import Signals
from scenarios.wagon import WagonParameters

BASELINE_REV = "b52e8e8"
"""The code before the inverse speed work of issue 13 (one warp root search by bisection, the
filters designed on every call)."""

CONFIGS = [
    ("full2d", {"integrator": "zhai"}, "Zhai explicit, paper step ≤ 3.5e-5 s"),
    ("full2d", {"integrator": "newmark"}, "implicit Newmark, 1e-3 s"),
    ("full2d", {"integrator": "newmark", "step_s": 2.5e-4}, "implicit Newmark, 2.5e-4 s"),
    ("full2d", {"integrator": "rk4"}, "Runge-Kutta, 3.3e-4 s at 60 km/h"),
    ("rigidbody", {}, "rigid car body + 28-DoF, auto: Runge-Kutta 3.3e-4 s at 60 km/h"),
    ("rigidbody", {"integrator": "zhai"}, "rigid car body + 28-DoF, Zhai 3.5e-5 s"),
    ("simplified", {}, "eq. (13) + 3-DoF chains, Zhai 2.5e-4 s"),
    ("equilibrium", {}, "no time stepping"),
    ("kalman", {}, "steady-state Kalman + RTS, no track geometry"),
    ("kalman", {"band_draws": 0, "band_parameters": False}, "the same without its bands"),
]

_WORKER = """
import pickle, sys, time
sys.path.insert(0, sys.argv[1])
import inverse
sig, short, configs = pickle.load(open(sys.argv[2], "rb"))
own = []
for method, opts in configs:
    try:                      # an option the baseline does not know: its default instead
        inverse.invert(short, method, **opts)
        own.append(True)
    except Exception:
        own.append(False)
        inverse.invert(short, method)
results = {}
print("ready", flush=True)
for line in sys.stdin:        # one timed run of configuration j per line "j"; "end": results
    if line.strip() == "end":
        break
    j = int(line)
    method, opts = configs[j]
    t0 = time.process_time()
    res = inverse.invert(sig, method, **(opts if own[j] else {}))
    print(time.process_time() - t0, flush=True)
    results[j] = (res.forces.data, own[j])
pickle.dump(results, open(sys.argv[3], "wb"))
"""
"""The baseline's worker: compiles every configuration on the short record, then times one run
of a configuration per request (process CPU seconds), so that the caller can interleave its
runs with its own; at the end it writes each configuration's last estimate."""


def signals() -> tuple[Signals, str]:
    try:
        from forward import simulate
        from scenarios.runs import load_run

        return simulate(load_run("case1")), "forward Case 1 run"
    except Exception as exc:  # forward missing or failing: synthetic signals of the same shape
        n = 4546
        t = np.arange(n) * 1e-3
        rng = np.random.default_rng(0)
        data = {"time": t}
        for c in ch.ACCELERATIONS:
            data[c] = 0.5 * np.sin(2 * np.pi * 2 * t) + 0.05 * rng.standard_normal(n)
        for c in ch.TRACK_Z:
            data[c] = -0.01 * (1 - np.cos(2 * np.pi * np.clip(t - 1, 0, 0.42) / 0.42))
        return Signals(pd.DataFrame(data), {"speed_kmh": 60.0, "load": "loaded"}), \
            f"synthetic signals ({type(exc).__name__})"


def tiled(sig: Signals, times: int) -> Signals:
    """``sig`` tiled ``times`` times, forwards and time-reversed in turn, on one time base."""
    d = sig.data
    blocks = [d if i % 2 == 0 else d.iloc[::-1] for i in range(times)]
    data = pd.concat(blocks, ignore_index=True)
    dt = float(sig.time[1] - sig.time[0])
    data["time"] = sig.time[0] + dt * np.arange(len(data))
    return Signals(data, dict(sig.meta))


class Baseline:
    """The code of ``rev`` (a git revision or a folder holding ``inverse`` and ``scenarios``) in
    a worker subprocess on the same signals: :meth:`run` times one run of configuration j
    there (process CPU seconds), :meth:`close` returns each configuration's last estimate and
    whether it ran with its own options."""

    def __init__(self, rev: str, sig: Signals, short: Signals, configs):
        root = Path(__file__).resolve().parents[1]
        self._tmp = tempfile.TemporaryDirectory()
        tmp = Path(self._tmp.name)
        src = Path(rev)
        if not (src / "inverse").is_dir():
            archive = subprocess.run(["git", "-C", str(root), "archive", rev, "inverse",
                                      "scenarios"], capture_output=True, check=True).stdout
            (tmp / "src.tar").write_bytes(archive)
            with tarfile.open(tmp / "src.tar") as tar:
                tar.extractall(tmp / "src", filter="data")
            src = tmp / "src"
        with open(tmp / "in.pkl", "wb") as f:
            pickle.dump((sig, short, [(m, o) for m, o, _ in configs]), f)
        self._out = tmp / "out.pkl"
        self._proc = subprocess.Popen(
            [sys.executable, "-c", _WORKER, str(src.resolve()), str(tmp / "in.pkl"),
             str(self._out)], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
            cwd=tmp)
        if self._proc.stdout.readline().strip() != "ready":
            raise RuntimeError(f"baseline {rev}: its worker failed to start")

    def run(self, j: int) -> float:
        """Process CPU seconds of one run of configuration ``j`` with the baseline's code."""
        self._proc.stdin.write(f"{j}\n")
        self._proc.stdin.flush()
        return float(self._proc.stdout.readline())

    def close(self) -> dict:
        self._proc.stdin.write("end\n")
        self._proc.stdin.close()
        if self._proc.wait() != 0:
            raise RuntimeError("the baseline's worker failed")
        with open(self._out, "rb") as f:
            out = pickle.load(f)
        self._tmp.cleanup()
        return out


def cpu_seconds(sig: Signals, method: str, opts: dict):
    """Process CPU seconds of one run of ``method`` on ``sig``, and its result."""
    t0 = time.process_time()
    res = inverse.invert(sig, method, **opts)
    return time.process_time() - t0, res


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=3,
                    help="timed runs per method and code, interleaved (the median is kept)")
    ap.add_argument("--baseline", default=BASELINE_REV,
                    help="git revision or folder to time against in the same run ('none': skip)")
    ap.add_argument("--methods", nargs="+", default=None, help="time only these methods")
    ap.add_argument("--profile", action="store_true", help="print where each method's time goes")
    ap.add_argument("--profile-top", type=int, default=8,
                    help="functions listed per method with --profile")
    ap.add_argument("--tile", type=int, default=1,
                    help="run on the record tiled this many times (forwards, reversed, ...)")
    args = ap.parse_args()
    sig, what = signals()
    if args.tile > 1:
        sig, what = tiled(sig, args.tile), f"{what} tiled {args.tile} times"
    duration = sig.time[-1] - sig.time[0]
    # long enough for every input check to run (the car body / sideframe and speed checks
    # judge 2 s and more): on 1.1 s their compiled loops were compiled inside the first timed
    # run of a cold cache (kalman timed at 0.12x its baseline)
    short = Signals(sig.data.iloc[:min(len(sig.data), 3000)].reset_index(drop=True),
                    dict(sig.meta))
    configs = [c for c in CONFIGS if not args.methods or c[0] in args.methods]
    base = (Baseline(args.baseline, sig, short, configs)
            if args.baseline.lower() != "none" else None)
    q0 = WagonParameters().with_load(sig.meta.get("load", "loaded")).static_wheel_load
    rows = []
    for j, (method, opts, label) in enumerate(configs):
        inverse.invert(short, method, **opts)                   # compile / load the cache
        own, theirs = [], []
        for _ in range(args.repeat):        # baseline, new, baseline, new, ...: the same load
            if base is not None:
                theirs.append(base.run(j))
            t, res = cpu_seconds(sig, method, opts)
            own.append(t)
        rows.append((method, opts, label, float(np.median(own)),
                     float(np.median(theirs)) if theirs else None, res))
    estimates = base.close() if base is not None else None
    print(f"input: {what}, {duration:.2f} s at {sig.sample_rate:.0f} Hz; numba compile excluded;"
          f" process CPU time, median of {args.repeat}")
    if base is not None:
        print(f"baseline: {args.baseline} (same signals, runs interleaved with today's)")
    print(f"{'method':<12} {'configuration':<42} {'step [s]':>10} {'cpu s/sim s':>12} "
          f"{'x real time':>12}" + (f" {'baseline':>9} {'speed-up':>9} {'max|diff|/Q0':>13}"
                                    if base is not None else ""))
    for j, (method, opts, label, t_own, t_base, res) in enumerate(rows):
        step = res.info.get("bogie_step_s", float("nan"))
        rate = t_own / duration
        line = f"{method:<12} {label:<42} {step:>10.3g} {rate:>12.2e} {1 / rate:>12.0f}"
        if base is not None:
            f_base, own_opts = estimates[j]
            cols = [c for c in f_base.columns if c != "time"]
            diff = float(np.max(np.abs(res.forces.data[cols].to_numpy()
                                       - f_base[cols].to_numpy())))
            line += (f" {duration / t_base:>9.0f} {t_base / t_own:>9.2f} {diff / q0:>13.1e}"
                     + ("" if own_opts else "  (baseline: its default options)"))
        print(line)
        if args.profile:
            profile(sig, method, opts, args.profile_top)


def profile(sig: Signals, method: str, opts: dict, top: int = 8) -> None:
    """The ``top`` functions that take most of one run's own time: share of the run, calls."""
    import cProfile
    import pstats

    prof = cProfile.Profile()
    prof.runcall(inverse.invert, sig, method, **opts)
    stats = pstats.Stats(prof).stats
    total = sum(v[2] for v in stats.values())
    for (path, line, name), v in sorted(stats.items(), key=lambda kv: -kv[1][2])[:top]:
        print(f"    {100 * v[2] / total:5.1f} %  {v[1]:>6} calls  {name} "
              f"({Path(path).name}:{line})")


if __name__ == "__main__":
    main()
