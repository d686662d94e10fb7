"""Speed of the forward (truth) model: wall seconds per simulated second for Case 1, loaded,
60 km/h, default settings, and the wheel-rail force peak error against a run at a quarter of
the step.

    python benchmarks/forward_speed.py [--repeat 3] [--fast] [--profile]

``--fast`` imports Exudyn's fast module (no range checks, needs AVX2); ``--profile`` prints
Exudyn's CPU-time split of one run. Target (issue 3): <= 0.3 s per simulated second with
< 1 % peak error.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=3, help="timed repeats (best and median)")
    p.add_argument("--fast", action="store_true", help="use exudyn's fast module")
    p.add_argument("--profile", action="store_true", help="print Exudyn's CPU-time split")
    args = p.parse_args(argv)
    if args.fast:
        sys.exudynFast = True
    import numpy as np
    import exudyn as exu

    from forward.simulation import simulate_model
    from scenarios import channels
    from scenarios.runs import load_run

    run = load_run("case1")
    duration = run.resolved_duration()
    walls, cpus = [], []
    for _ in range(max(1, args.repeat)):
        t0, c0 = time.perf_counter(), time.process_time()
        model, sig = simulate_model(run)
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
        it = model.mbs.sys["dynamicSolver"].it
    steps, newton = it.currentStepIndex, it.newtonStepsCount
    print(f"exudyn {exu.__version__}{' (fast module)' if args.fast else ''}; Case 1 loaded "
          f"{run.speed_kmh:g} km/h, h = {run.solver.step_s:g} s, {duration:.3f} s simulated, "
          f"{steps} steps, {newton / steps:.2f} Newton iterations per step")
    per = [w / duration for w in walls]
    print(f"wall per simulated second: best {min(per):.3f} s/s, median "
          f"{statistics.median(per):.3f} s/s; CPU time of this process: best "
          f"{min(cpus) / duration:.3f} s/s (whole simulate(): build, static, run, output; "
          f"{len(per)} repeats; wall times rise when other processes share the cores)")

    t0 = time.perf_counter()
    ref = simulate_model(run.with_changes(**{"solver.step_s": run.solver.step_s / 4}))[1]
    t_ref = time.perf_counter() - t0
    q = sig.data[list(channels.FORCE_WR_Z)].to_numpy()
    qr = ref.data[list(channels.FORCE_WR_Z)].to_numpy()
    e_max = np.max(np.abs(q.max(axis=0) - qr.max(axis=0))) / qr.max()
    e_min = np.max(np.abs(q.min(axis=0) - qr.min(axis=0))) / qr.min()
    e_rms = np.sqrt(np.mean((q - qr) ** 2)) / np.sqrt(np.mean((qr - qr.mean(axis=0)) ** 2))
    print(f"WR peak error vs h/4 ({t_ref / duration:.3f} s/s): max {100 * e_max:.3f} %, "
          f"min {100 * e_min:.3f} %; WR max {q.max() / 1e3:.2f} kN (h/4: {qr.max() / 1e3:.2f}), "
          f"min {q.min() / 1e3:.2f} kN (h/4: {qr.min() / 1e3:.2f}); dynamic RMS error "
          f"{100 * e_rms:.2f} %")

    if args.profile:
        from forward.model import build_model
        from forward.rails import RailInput
        from forward.simulation import _PreStep, _settings, static_state

        wagon, track = run.build_wagon(), run.build_track()
        m = build_model(wagon, run.speed)
        static_state(m)
        pre = _PreStep(m, RailInput(track), run.solver.step_s, duration)
        m.mbs.SetPreStepUserFunction(pre)
        ss = _settings(m.detail, run.solver.step_s, duration, 1e-3)
        ss.show.computationTime = True
        ss.show.statistics = True
        ss.timeIntegration.verboseMode = 1
        m.mbs.SolveDynamic(ss, solverType=exu.DynamicSolverType.GeneralizedAlpha)
        t0 = time.perf_counter()
        n = 2000
        for k in range(n):
            pre(m.mbs, k * run.solver.step_s)
        print(f"pre-step callback (rail heights, wedge friction): "
              f"{(time.perf_counter() - t0) / n * 1e6:.1f} µs per step")
    return 0


if __name__ == "__main__":
    sys.exit(main())
