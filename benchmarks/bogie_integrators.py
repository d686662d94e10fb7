"""Speed and accuracy of the 28-DoF bogie model's integrators against Zhai's method at the
paper's step (3.5e-5 s), on the model inputs of `rigidbody` and `full2d`.

Runs the truth model on Case 1, Case 2 and FRA Class 3 at 60 km/h (the Table 1 track, the
first ``--class3-length-m`` of it), inverts each with both methods, and runs the 28-DoF model
(:func:`inverse.bogie.simulate_bogies`) on the very inputs the method gives it with every
configuration. Prints, per run and method, each configuration's internal step, multiple of
real time of the bogie model alone (one core, numba compile excluded, best of ``--repeat``;
with the method's primary law, and for ``rigidbody``'s compression-only one also Zhai's method
with the paper's linear law on the same inputs, the ratio side by side) and the largest
difference from Zhai at 3.5e-5 s at any sample, as a fraction of the static wheel
load Q0, for the vertical forces (PS z, WR z) and the lateral ones (PS y, WR y).

Usage: ``python benchmarks/bogie_integrators.py [--repeat N] [--class3-length-m L]
[--configs INTEGRATOR:STEP ...]`` (STEP ``default`` for the integrator's own).
"""
from __future__ import annotations

import argparse
import logging
import time

import numpy as np

import inverse
from inverse import bogie
from inverse.methods import _steps

DEFAULT_CONFIGS = ("rk4:default", "rk4:5e-4", "zhai:1e-4", "newmark:default",
                   "newmark:2.5e-4")


def runs(class3_length_m: float):
    """(name, truth signals) of Case 1, Case 2 and the Table 1 track at 60 km/h."""
    from forward.simulation import simulate_model
    from scenarios.runs import load_run, load_sweep

    class3 = [r for _, r in load_sweep("table1").runs() if abs(r.speed_kmh - 60.0) < 1e-9][0]
    configs = {"case1": load_run("case1"), "case2": load_run("case2"),
               "class3_60": class3.with_changes(**{"track.length_m": class3_length_m})}
    for name, run in configs.items():
        yield name, simulate_model(run)[1]


def bogie_inputs(sig, method: str):
    """The arguments ``method`` passes to :func:`inverse.bogie.simulate_bogies` on ``sig``:
    inputs, input step, wagon, speed and its force law (``unilateral``)."""
    captured = []
    original = _steps.bogie.simulate_bogies

    def spy(x_in, dt_in, wagon, speed_ms, integrator, step, creep, primary_roll, unilateral):
        captured.append((np.array(x_in), dt_in, wagon, speed_ms, unilateral))
        return original(x_in, dt_in, wagon, speed_ms, integrator, step, creep, primary_roll,
                        unilateral)

    _steps.bogie.simulate_bogies = spy
    try:
        inverse.invert(sig, method)
    finally:
        _steps.bogie.simulate_bogies = original
    return captured[0]


def timed(x, dt, wagon, speed, integrator, step, repeat, unilateral=False):
    """Best wall time [s] of ``repeat`` runs, records and info (compile excluded)."""
    bogie.simulate_bogies(x[:1100], dt, wagon, speed, integrator, step, unilateral=unilateral)
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        rec, info = bogie.simulate_bogies(x, dt, wagon, speed, integrator, step,
                                          unilateral=unilateral)
        best = min(best, time.perf_counter() - t0)
    return best, rec, info


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=3, help="timed runs per configuration")
    ap.add_argument("--class3-length-m", type=float, default=150.0,
                    help="length of the Class 3 track simulated [m]")
    ap.add_argument("--configs", nargs="+", default=list(DEFAULT_CONFIGS),
                    help="INTEGRATOR:STEP pairs (STEP in s or 'default')")
    args = ap.parse_args()
    configs = []
    for c in args.configs:
        integrator, _, step = c.partition(":")
        configs.append((integrator, None if step in ("", "default") else float(step)))
    logging.disable(logging.WARNING)
    print("28-DoF model alone, one core, compile excluded; |diff| = largest difference from "
          "Zhai at 3.5e-5 s at any sample / Q0 (vertical: PS z, WR z; lateral: PS y, WR y)")
    print(f"{'run':<10} {'method':<10} {'integrator':<8} {'step [s]':>9} {'x real time':>11} "
          f"{'speed-up':>8} {'|diff| z':>9} {'|diff| y':>9}")
    for name, sig in runs(args.class3_length_m):
        for method in ("rigidbody", "full2d"):
            x, dt, wagon, speed, unilateral = bogie_inputs(sig, method)
            duration = (x.shape[0] - 1) * dt
            q0 = wagon.static_wheel_load
            t_ref, ref, info = timed(x, dt, wagon, speed, "zhai", None, args.repeat, unilateral)
            print(f"{name:<10} {method:<10} {'zhai':<8} {info['step_s']:>9.3g} "
                  f"{duration / t_ref:>11.0f} {1.0:>8.2f} {0.0:>8.3f}% {0.0:>8.3f}%   "
                  f"primary {info['primary']}")
            if unilateral:
                # the compression-only law's cost: the same inputs with the paper's linear one
                t_lin, _, _ = timed(x, dt, wagon, speed, "zhai", None, args.repeat)
                print(f"{'':<10} {'':<10} {'zhai':<8} {'(linear primary)':>20} "
                      f"{duration / t_lin:>11.0f} {t_ref / t_lin:>8.2f}")
            for integrator, step in configs:
                t, rec, info = timed(x, dt, wagon, speed, integrator, step, args.repeat,
                                     unilateral)
                d = np.max(np.abs(rec - ref), axis=0) / q0
                dz = max(d[bogie.REC_PS_Z].max(), d[bogie.REC_WR_Z].max())
                dy = max(d[bogie.REC_PS_Y].max(), d[bogie.REC_WR_Y].max())
                print(f"{'':<10} {'':<10} {integrator:<8} {info['step_s']:>9.3g} "
                      f"{duration / t:>11.0f} {t_ref / t:>8.2f} {100 * dz:>8.3f}% "
                      f"{100 * dy:>8.3f}%", flush=True)


if __name__ == "__main__":
    main()
