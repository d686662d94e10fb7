"""Wall seconds per simulated second of the inverse methods.

Runs on a forward (truth-model) Case 1 run when forward/ is importable, else on synthetic
signals of the same shape (1 kHz, every channel). numba compile time is excluded: every
configuration is run once on a short record first (the compiled loops are also cached on disk).
Usage: ``python benchmarks/inverse_speed.py [--repeat N] [--kalman-baseline REV]``.

``kalman`` is also timed as the git revision ``--kalman-baseline`` had it (default: the commit
before its speed-up), in a subprocess on the same signals, and the ratio printed; the
estimate's largest difference to the baseline's is printed as a fraction of the static wheel
load. ``--kalman-baseline none`` skips it.
"""
from __future__ import annotations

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

KALMAN_BASELINE_REV = "b52e8e8"
"""The code before the ``kalman`` speed-up (cached likelihood search, batched channels and
noise draws, the car body's forces reused where a parameter does not touch them)."""

KALMAN_CONFIGS = [
    ({}, "default (bands: 4 noise draws + parameters)"),
    ({"band_draws": 0, "band_parameters": False}, "no bands"),
]

_BASELINE_RUNNER = """
import pickle, sys, time
sys.path.insert(0, sys.argv[1])
import inverse
sig, short, configs, repeat = pickle.load(open(sys.argv[2], "rb"))
out = []
for opts in configs:
    inverse.invert(short, "kalman", **opts)
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        res = inverse.invert(sig, "kalman", **opts)
        best = min(best, time.perf_counter() - t0)
    out.append((best, res.forces.data))
pickle.dump(out, open(sys.argv[3], "wb"))
"""


def kalman_baseline(rev: str, sig: Signals, short: Signals, repeat: int):
    """Best wall times and estimates of ``kalman`` at git revision ``rev`` (its ``inverse`` and
    ``scenarios`` packages, run in a subprocess), one per :data:`KALMAN_CONFIGS` entry."""
    root = Path(__file__).resolve().parents[1]
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        archive = subprocess.run(["git", "-C", str(root), "archive", rev, "inverse", "scenarios"],
                                 capture_output=True, check=True).stdout
        (tmp / "src.tar").write_bytes(archive)
        with tarfile.open(tmp / "src.tar") as tar:
            tar.extractall(tmp / "src", filter="data")
        with open(tmp / "in.pkl", "wb") as f:
            pickle.dump((sig, short, [o for o, _ in KALMAN_CONFIGS], repeat), f)
        subprocess.run([sys.executable, "-c", _BASELINE_RUNNER, str(tmp / "src"),
                        str(tmp / "in.pkl"), str(tmp / "out.pkl")], check=True, cwd=tmp)
        with open(tmp / "out.pkl", "rb") as f:
            return pickle.load(f)


CONFIGS = [
    ("full2d", {"integrator": "zhai"}, "Zhai explicit, paper step ≤ 3.5e-5 s"),
    ("full2d", {"integrator": "newmark"}, "implicit Newmark, 1e-3 s"),
    ("full2d", {"integrator": "newmark", "step_s": 2.5e-4}, "implicit Newmark, 2.5e-4 s"),
    ("rigidbody", {}, "rigid car body + 28-DoF, Zhai 3.5e-5 s"),
    ("simplified", {}, "eq. (13) + 3-DoF chains, Zhai 2.5e-4 s"),
    ("equilibrium", {}, "no time stepping"),
    ("kalman", {}, "steady-state Kalman + RTS, no track geometry"),
]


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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=3, help="timed runs per method (best is kept)")
    ap.add_argument("--kalman-baseline", default=KALMAN_BASELINE_REV,
                    help="git revision to time kalman against in the same run ('none': skip)")
    ap.add_argument("--methods", nargs="+", default=None, help="time only these methods")
    args = ap.parse_args()
    sig, what = signals()
    duration = sig.time[-1] - sig.time[0]
    short = Signals(sig.data.iloc[:1100].reset_index(drop=True), dict(sig.meta))  # >= 1 s
    print(f"input: {what}, {duration:.2f} s at {sig.sample_rate:.0f} Hz; numba compile excluded")
    print(f"{'method':<12} {'configuration':<42} {'step [s]':>10} {'wall s/sim s':>13} "
          f"{'x real time':>12}")

    def timed(method, opts):
        inverse.invert(short, method, **opts)                   # compile / load the cache
        best = np.inf
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            res = inverse.invert(sig, method, **opts)
            best = min(best, time.perf_counter() - t0)
        return best, res

    for method, opts, label in CONFIGS:
        if args.methods and method not in args.methods:
            continue
        best, res = timed(method, opts)
        step = res.info.get("bogie_step_s", float("nan"))
        rate = best / duration
        print(f"{method:<12} {label:<42} {step:>10.3g} {rate:>13.2e} {1 / rate:>12.0f}")
    if args.kalman_baseline.lower() == "none" or (args.methods and "kalman" not in args.methods):
        return
    base = kalman_baseline(args.kalman_baseline, sig, short, args.repeat)
    q0 = WagonParameters().with_load(sig.meta.get("load", "loaded")).static_wheel_load
    print(f"\nkalman against {args.kalman_baseline} (same signals, same run; x real time)")
    print(f"{'configuration':<46} {'baseline':>9} {'now':>9} {'speed-up':>9} "
          f"{'max |diff| / Q0':>16}")
    for (opts, label), (t_base, f_base) in zip(KALMAN_CONFIGS, base):
        t_now, res = timed("kalman", opts)
        cols = [c for c in f_base.columns if c != "time"]
        diff = float(np.max(np.abs(res.forces.data[cols].to_numpy()
                                   - f_base[cols].to_numpy())))
        print(f"{label:<46} {duration / t_base:>9.1f} {duration / t_now:>9.1f} "
              f"{t_base / t_now:>9.2f} {diff / q0:>16.1e}")


if __name__ == "__main__":
    main()
