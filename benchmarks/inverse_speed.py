"""Wall seconds per simulated second of the inverse methods.

Runs on a forward (truth-model) Case 1 run when forward/ is importable, else on synthetic
signals of the same shape (1 kHz, every channel). numba compile time is excluded: every
configuration is run once on a short record first (the compiled loops are also cached on disk).
Usage: ``python benchmarks/inverse_speed.py [--repeat N]``.
"""
from __future__ import annotations

import argparse
import time

import numpy as np
import pandas as pd

import inverse
from scenarios import channels as ch
from scenarios.signals import Signals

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
    args = ap.parse_args()
    sig, what = signals()
    duration = sig.time[-1] - sig.time[0]
    short = Signals(sig.data.iloc[:1100].reset_index(drop=True), dict(sig.meta))  # >= 1 s
    print(f"input: {what}, {duration:.2f} s at {sig.sample_rate:.0f} Hz; numba compile excluded")
    print(f"{'method':<12} {'configuration':<42} {'step [s]':>10} {'wall s/sim s':>13} "
          f"{'x real time':>12}")
    for method, opts, label in CONFIGS:
        inverse.invert(short, method, **opts)                   # compile / load the cache
        best = np.inf
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            res = inverse.invert(sig, method, **opts)
            best = min(best, time.perf_counter() - t0)
        step = res.info.get("bogie_step_s", float("nan"))
        rate = best / duration
        print(f"{method:<12} {label:<42} {step:>10.3g} {rate:>13.2e} {1 / rate:>12.0f}")


if __name__ == "__main__":
    main()
