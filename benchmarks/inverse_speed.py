"""Wall seconds per simulated second of the inverse methods on one core (BLAS threads: 1),
against a baseline revision.

Runs on a forward (truth-model) Case 1 run when forward/ is importable, else on synthetic
signals of the same shape (1 kHz, every channel). numba compile time is excluded: every
configuration is run once on a short record first (the compiled loops are also cached on disk).

The same configurations are also timed with the code of ``--baseline`` (a git revision of this
repository, whose ``inverse`` and ``scenarios`` packages are unpacked into a temporary folder,
or the path of a folder holding them), in a subprocess on the same signals; each row prints
the baseline's and today's multiple of real time, the speed-up, and the largest difference
between the two estimates as a fraction of the static wheel load. A configuration whose options
the baseline does not have is timed there with the method's default options (marked so).
``--baseline none`` skips it.

``--profile`` prints, per method, where one run's time goes (cProfile: the compiled kernels
are single entries). ``--tile N`` runs on the record tiled N times, forwards and time-reversed
in turn (every signal continuous at the joins): a long record, where the cost per sample
dominates the cost per call (``--tile 132``: 600 s of Case 1).

Usage: ``python benchmarks/inverse_speed.py [--repeat N] [--baseline REV|DIR|none]
[--methods M ...] [--profile] [--tile N]``.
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

_RUNNER = """
import pickle, sys, time
sys.path.insert(0, sys.argv[1])
import inverse
sig, short, configs, repeat = pickle.load(open(sys.argv[2], "rb"))
out = []
for method, opts in configs:
    try:                      # an option the baseline does not know: its default instead
        inverse.invert(short, method, **opts)
        own = True
    except Exception:
        opts, own = {}, False
        inverse.invert(short, method)
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        res = inverse.invert(sig, method, **opts)
        best = min(best, time.perf_counter() - t0)
    out.append((best, res.forces.data, own))
pickle.dump(out, open(sys.argv[3], "wb"))
"""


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


def baseline(rev: str, sig: Signals, short: Signals, configs, repeat: int):
    """Best wall times and estimates of ``configs`` with the code of ``rev`` (a git revision or
    a folder holding ``inverse`` and ``scenarios``), run in a subprocess."""
    root = Path(__file__).resolve().parents[1]
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        src = Path(rev)
        if not (src / "inverse").is_dir():
            archive = subprocess.run(["git", "-C", str(root), "archive", rev, "inverse",
                                      "scenarios"], capture_output=True, check=True).stdout
            (tmp / "src.tar").write_bytes(archive)
            with tarfile.open(tmp / "src.tar") as tar:
                tar.extractall(tmp / "src", filter="data")
            src = tmp / "src"
        with open(tmp / "in.pkl", "wb") as f:
            pickle.dump((sig, short, [(m, o) for m, o, _ in configs], repeat), f)
        subprocess.run([sys.executable, "-c", _RUNNER, str(src.resolve()), str(tmp / "in.pkl"),
                        str(tmp / "out.pkl")], check=True, cwd=tmp)
        with open(tmp / "out.pkl", "rb") as f:
            return pickle.load(f)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=3, help="timed runs per method (best is kept)")
    ap.add_argument("--baseline", default=BASELINE_REV,
                    help="git revision or folder to time against in the same run ('none': skip)")
    ap.add_argument("--methods", nargs="+", default=None, help="time only these methods")
    ap.add_argument("--profile", action="store_true", help="print where each method's time goes")
    ap.add_argument("--tile", type=int, default=1,
                    help="run on the record tiled this many times (forwards, reversed, ...)")
    args = ap.parse_args()
    sig, what = signals()
    if args.tile > 1:
        sig, what = tiled(sig, args.tile), f"{what} tiled {args.tile} times"
    duration = sig.time[-1] - sig.time[0]
    short = Signals(sig.data.iloc[:1100].reset_index(drop=True), dict(sig.meta))  # >= 1 s
    configs = [c for c in CONFIGS if not args.methods or c[0] in args.methods]
    base = (baseline(args.baseline, sig, short, configs, args.repeat)
            if args.baseline.lower() != "none" else None)
    q0 = WagonParameters().with_load(sig.meta.get("load", "loaded")).static_wheel_load
    print(f"input: {what}, {duration:.2f} s at {sig.sample_rate:.0f} Hz; numba compile excluded")
    if base is not None:
        print(f"baseline: {args.baseline} (same signals, same run)")
    print(f"{'method':<12} {'configuration':<42} {'step [s]':>10} {'wall s/sim s':>13} "
          f"{'x real time':>12}" + (f" {'baseline':>9} {'speed-up':>9} {'max|diff|/Q0':>13}"
                                    if base is not None else ""))
    for j, (method, opts, label) in enumerate(configs):
        inverse.invert(short, method, **opts)                   # compile / load the cache
        best = np.inf
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            res = inverse.invert(sig, method, **opts)
            best = min(best, time.perf_counter() - t0)
        step = res.info.get("bogie_step_s", float("nan"))
        rate = best / duration
        line = f"{method:<12} {label:<42} {step:>10.3g} {rate:>13.2e} {1 / rate:>12.0f}"
        if base is not None:
            t_base, f_base, own = base[j]
            cols = [c for c in f_base.columns if c != "time"]
            diff = float(np.max(np.abs(res.forces.data[cols].to_numpy()
                                       - f_base[cols].to_numpy())))
            line += (f" {duration / t_base:>9.0f} {t_base / best:>9.2f} {diff / q0:>13.1e}"
                     + ("" if own else "  (baseline: its default options)"))
        print(line)
        if args.profile:
            profile(sig, method, opts)


def profile(sig: Signals, method: str, opts: dict, top: int = 5) -> None:
    """The functions that take most of one run's own time, as shares of the run."""
    import cProfile
    import pstats

    prof = cProfile.Profile()
    prof.runcall(inverse.invert, sig, method, **opts)
    stats = pstats.Stats(prof).stats
    total = sum(v[2] for v in stats.values())
    for (path, line, name), v in sorted(stats.items(), key=lambda kv: -kv[1][2])[:top]:
        print(f"    {100 * v[2] / total:5.1f} %  {name} ({Path(path).name}:{line})")


if __name__ == "__main__":
    main()
