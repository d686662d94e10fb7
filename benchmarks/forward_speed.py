"""Speed of the forward (truth) model: seconds per simulated second for Case 1 (loaded, 60 km/h,
default step), for this checkout and for a baseline commit in the same sitting, and the
wheel-rail force peaks against a run at a quarter of the step.

    python benchmarks/forward_speed.py [--repeat 3] [--baseline REF]
                                       [--case case1|table1@60[,KEY=VALUE...]]
                                       [--profile]
                                       [--step-s H] [--detail NAME=VALUE ...]
                                       [--baseline-defaults]

Each configuration runs in a fresh process, the configurations taking turns, ``--repeat`` times;
the best time of each is printed (other processes sharing the cores only ever add time). CPU
time is this process's own; wall time is what a user waits for. Both cover the whole
``simulate()``: build, static equilibrium, time integration, output. Configurations:

* ``baseline``: the code of ``--baseline`` (a git commit, default the state before the speed
  work; exported with ``git archive``, run on the same interpreter and Exudyn);
* ``this``: this checkout as a user gets it;
* ``fast``: this checkout on Exudyn's fast module (``EXUDYN_MODULE=fast``: no range checks,
  AVX2). Not the default: the module is chosen once per process at the first ``import
  exudyn``, and its results differ from the regular module's in the last bits, so a dataset
  would depend on which module a worker happened to load.

``--profile`` adds, for the baseline and this checkout, Exudyn's CPU-time split of one run
("ODE2RHS": force evaluation, "Python": the pre-step callback, "writeSolution": Exudyn's
sensors, none in this checkout's ``simulate()``, whose pre-step records the states),
the force evaluations per time step (counted) and the cost of one force evaluation by family
of elements. ``--detail NAME=VALUE`` (repeatable) sets a ``forward.ModelDetail`` field
(solver settings such as ``spectral_radius``, ``newton_relative_tolerance``,
``discontinuous_tolerance``) in every run, the h/4 reference included: the levers of the
solver, measured against the same reference; with ``--baseline-defaults`` the baseline runs
without them, as its commit's user gets it (a new setting against the old default). Goal (issue 13): <= 0.1 s per simulated second
with the peaks within 0.1 % of the h/4 run.
"""
from __future__ import annotations

import argparse
import inspect
import json
import math
import re
import os
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BASELINE = "cedf068"
"""main before the channels came from the states recorded by the pre-step (no Exudyn sensors
in ``simulate()``). Earlier: b52e8e8, before the element forces moved out of the solver loop
(0.19 s CPU per simulated second on the 2-core machine; 5d11e80, before any speed work, took
0.22)."""


# --- child: one run of one configuration ---------------------------------------------------------
def child(root: str, case: str, step: float | None, step_factor: float, profile: bool,
          detail: dict | None = None) -> dict:
    sys.path.insert(0, root)
    from forward.simulation import simulate_model
    from scenarios import channels
    from scenarios.runs import load_run

    run = _load_case(case, load_run)
    h = (step or run.solver.step_s) * step_factor
    if h != run.solver.step_s:
        run = run.with_changes(**{"solver.step_s": h})
    if detail:
        run = run.with_changes(**{f"detail.{k}": v for k, v in detail.items()})
    if profile:
        return _profile(run, simulate_model)
    t0, c0 = time.perf_counter(), time.process_time()
    model, sig = simulate_model(run, **_simulate_options(simulate_model))
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    it = model.mbs.sys["dynamicSolver"].it
    steps, newton = int(it.currentStepIndex), int(it.newtonStepsCount)
    jacobians, discontinuous = int(it.newtonJacobiCount), int(it.discontinuousIterationsCount)
    model.close()   # repeats in one process: an unclosed model is never freed
    q = sig.data[list(channels.FORCE_WR_Z)].to_numpy()
    import exudyn

    return dict(wall=wall, cpu=cpu, duration=float(sig.meta["duration_s"]),
                step=float(run.solver.step_s), steps=steps,
                newton=newton, jacobians=jacobians, discontinuous=discontinuous,
                q_max=q.max(axis=0).tolist(),
                q_min=q.min(axis=0).tolist(), model_detail=sig.meta.get("model_detail"),
                fast="exudyn.exudynCPPfast" in sys.modules, exudyn=exudyn.__version__)


def _load_case(case: str, load_run):
    """A run file, or ``SWEEP@SPEED``: the run of a sweep file at that speed [km/h]
    (``table1@60``: Table 1's Class 3 track at 60 km/h); either followed by ``,KEY=VALUE``
    changes of the run (``case2,wagon.load=empty``)."""
    name, *changes = case.split(",")
    if "@" in name:
        from scenarios.runs import load_sweep

        sweep, speed = name.split("@")
        runs = [r for pt, r in load_sweep(sweep).runs() if pt.get("speed_kmh") == float(speed)]
        if not runs:
            raise SystemExit(f"--case {case}: the sweep {sweep} has no run at {speed} km/h")
        run = runs[0]
    else:
        run = load_run(name)
    if changes:
        run = run.with_changes(**_parse_detail(argparse.ArgumentParser(prog="--case"), changes))
    return run


def _simulate_options(simulate_model) -> dict:
    """What ``simulate()`` records (this checkout: no single-element sensors), through
    ``simulate_model``, which keeps the model for the solver's statistics."""
    if "element_sensors" in inspect.signature(simulate_model).parameters:
        return {"element_sensors": False}
    return {}


def _profile(run, simulate_model) -> dict:
    """One run with Exudyn's own CPU-time split printed by the solver ("Python" is the pre-step
    callback, "writeSolution" the sensors, "ODE2RHS" the force evaluation)."""
    import logging

    import forward.simulation as fs

    settings = fs._settings

    def timed(*a, **k):
        ss = settings(*a, **k)
        ss.show.computationTime = True
        ss.timeIntegration.verboseMode = 1
        return ss

    fs._settings = timed
    logging.getLogger("forward.simulation").setLevel(logging.DEBUG)  # let Exudyn print
    simulate_model(run, **_simulate_options(simulate_model))[0].close()
    fs._settings = settings
    logging.getLogger("forward.simulation").setLevel(logging.WARNING)
    _force_evaluations_per_step(run, simulate_model)
    _force_evaluation_split(run)
    return {}


def _force_evaluations_per_step(run, simulate_model) -> None:
    """Force evaluations (Exudyn's ODE2RHS) per time step of one run, counted by an extra
    element of zero force whose Python user function Exudyn calls at every evaluation
    (counted from the end of the static solve; the run's one Jacobian adds a few calls)."""
    import forward.simulation as fs
    from exudyn import itemInterface as ii

    calls = [0]
    build, static = fs.build_model, fs.static_state

    def counting(*a, **k):
        model = build(*a, **k)
        mbs = model.mbs
        ground = mbs.AddMarker(ii.MarkerNodeCoordinate(
            nodeNumber=mbs.AddNode(ii.NodePointGround()), coordinate=0))
        body = mbs.AddMarker(ii.MarkerNodeCoordinate(nodeNumber=model.nodes["carbody"],
                                                     coordinate=0))

        def zero_force(mbs_, t, item, u, v, k_, d, offset):
            calls[0] += 1
            return 0.0

        model._keep.append(zero_force)
        mbs.AddObject(ii.ObjectConnectorCoordinateSpringDamper(
            markerNumbers=[ground, body], stiffness=0.0, damping=0.0,
            springForceUserFunction=zero_force))
        mbs.Assemble()
        return model

    def static_then_reset(model):
        static(model)
        calls[0] = 0

    fs.build_model, fs.static_state = counting, static_then_reset
    try:
        model, _ = simulate_model(run, **_simulate_options(simulate_model))
    finally:
        fs.build_model, fs.static_state = build, static
    steps = int(model.mbs.sys["dynamicSolver"].it.currentStepIndex)
    model.close()
    print(f"  force evaluations: {calls[0] / steps:.2f} per step ({calls[0]} in {steps} steps)")


def _force_evaluation_split(run) -> None:
    """CPU time of one evaluation of the force vector (Exudyn's "ODE2RHS") at the static
    state, whole and without each family of connection elements (deactivated in turn), and
    the share of the symbolic force laws in it (the family's user functions removed)."""
    import exudyn as exu

    import forward.simulation as fs
    from forward.model import build_model

    from forward import ModelDetail

    detail = ModelDetail().replace(**dict(getattr(run, "detail", None) or {}))
    model = build_model(run.build_wagon(), run.speed, detail)
    fs.static_state(model)
    mbs = model.mbs
    solver = exu.MainSolverImplicitSecondOrder()
    solver.InitializeSolver(mbs, fs._settings(model.detail, 5e-4, 1.0, 1e-3))

    def rhs_us(n=2000, repeat=7):
        best = math.inf
        for _ in range(repeat):
            c0 = time.process_time()
            for _ in range(n):
                solver.ComputeODE2RHS(mbs)
            best = min(best, (time.process_time() - c0) / n)
        return best * 1e6

    families: dict[str, list] = {}
    for name, o in model.elements.items():
        families.setdefault(re.sub(r"(_[wb]\d[lr]?|\d)$", "", name), []).append(o)
    whole = rhs_us()
    for o in (o for objs in families.values() for o in objs):
        mbs.SetObjectParameter(o, "activeConnector", False)
    bodies = rhs_us()
    for o in (o for objs in families.values() for o in objs):
        mbs.SetObjectParameter(o, "activeConnector", True)
    print(f"  force evaluation at the static state: {whole:.1f} µs CPU (bodies alone "
          f"{bodies:.1f} µs); without each family of elements / of which its force laws:")
    for fam, objs in families.items():
        for o in objs:
            mbs.SetObjectParameter(o, "activeConnector", False)
        off = rhs_us()
        for o in objs:
            mbs.SetObjectParameter(o, "activeConnector", True)
        law = ""
        if "springForceTorqueUserFunction" in mbs.GetObject(objs[0]):
            kept = [mbs.GetObjectParameter(o, "springForceTorqueUserFunction") for o in objs]
            for o in objs:
                mbs.SetObjectParameter(o, "springForceTorqueUserFunction", 0)
            law = f" / {whole - rhs_us():.1f} µs"
            for o, f in zip(objs, kept):
                mbs.SetObjectParameter(o, "springForceTorqueUserFunction", f)
        print(f"    {fam:22s} x{len(objs)}: {whole - off:.1f} µs{law}")
    if hasattr(model, "close"):
        model.close()


def _run_child(root: str, case: str, env: dict, step: float | None = None,
               step_factor: float = 1.0, profile: bool = False,
               detail: list[str] | None = None) -> dict:
    cmd = [sys.executable, __file__, "--child", root, "--case", case,
           "--step-factor", repr(step_factor)] + (["--profile"] if profile else []) + (
               ["--step-s", repr(step)] if step else []) + [
               a for d in detail or [] for a in ("--detail", d)]
    out = subprocess.run(cmd, env={**os.environ, **env}, capture_output=True, text=True)
    if out.returncode != 0:
        raise SystemExit(f"{root}: the benchmark run failed:\n{out.stderr[-2000:]}")
    if profile:
        sys.stdout.write("".join(f"  {line}\n" for line in out.stdout.splitlines()
                                 if "%" in line or "µs" in line or "per step" in line
                                 or line.startswith("  total time")))
    return json.loads(out.stdout.strip().splitlines()[-1])


def export(ref: str, into: str) -> str:
    """The tree of commit ``ref`` of this repository, exported into a folder."""
    tar = Path(into) / "tree.tar"
    subprocess.run(["git", "-C", str(ROOT), "archive", "--format=tar", "-o", str(tar), ref],
                   check=True)
    dest = Path(into) / "tree"
    with tarfile.open(tar) as t:
        t.extractall(dest)
    return str(dest)


def _parse_detail(p: argparse.ArgumentParser, items: list[str]) -> dict:
    """``NAME=VALUE`` strings as a dict of ModelDetail fields (VALUE a number or a word)."""
    out = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name:
            p.error(f"--detail {item!r}: expected NAME=VALUE")
        try:
            out[name] = float(value)
        except ValueError:
            out[name] = value
    return out


def _peak_error(a: dict, ref: dict) -> tuple[float, float]:
    import numpy as np

    hi, lo = np.array(a["q_max"]), np.array(a["q_min"])
    rhi, rlo = np.array(ref["q_max"]), np.array(ref["q_min"])
    return (float(np.max(np.abs(hi - rhi)) / rhi.max()),
            float(np.max(np.abs(lo - rlo)) / rlo.min()))


def _settings_of(name: str, args) -> tuple[float | None, list[str]]:
    """The step (None: the run file's) and ``--detail`` items of configuration ``name``: those
    given, but none for the baseline with ``--baseline-defaults``."""
    if name == "baseline" and args.baseline_defaults:
        return None, []
    return args.step_s, list(args.detail)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=3, help="runs per configuration (best kept)")
    p.add_argument("--baseline", default=BASELINE, help="git commit to compare with ('' = none)")
    p.add_argument("--case", default="case1", help="run file (default case1), or SWEEP@SPEED "
                   "(table1@60: Table 1's run at 60 km/h), then ,KEY=VALUE changes of the run "
                   "(case2,wagon.load=empty)")
    p.add_argument("--profile", action="store_true", help="print where the time goes")
    p.add_argument("--step-s", type=float, help="solver step for every configuration and "
                   "4x finer for the reference (default: the run file's)")
    p.add_argument("--detail", action="append", default=[], metavar="NAME=VALUE",
                   help="a forward.ModelDetail field for every run (repeatable)")
    p.add_argument("--baseline-defaults", action="store_true",
                   help="run the baseline as its commit's user gets it (its own step and "
                   "details, without --step-s and --detail): a setting against the old default")
    p.add_argument("--child", help=argparse.SUPPRESS)
    p.add_argument("--step-factor", type=float, default=1.0, help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    detail = _parse_detail(p, args.detail)
    if args.child:
        print(json.dumps(child(args.child, args.case, args.step_s, args.step_factor,
                               args.profile, detail)))
        return 0

    with tempfile.TemporaryDirectory() as tmp:
        configs = {}
        if args.baseline:
            configs["baseline"] = (export(args.baseline, tmp), {"EXUDYN_MODULE": "regular"})
        configs["this"] = (str(ROOT), {"EXUDYN_MODULE": "regular"})
        configs["fast"] = (str(ROOT), {"EXUDYN_MODULE": "fast"})
        runs: dict[str, list[dict]] = {k: [] for k in configs}
        for _ in range(max(1, args.repeat)):
            for name, (root, env) in configs.items():
                step, details = _settings_of(name, args)
                runs[name].append(_run_child(root, args.case, env, step, detail=details))
        ref = _run_child(str(ROOT), args.case, {"EXUDYN_MODULE": "regular"}, args.step_s,
                         step_factor=0.25, detail=args.detail)

        r0 = runs["this"][0]
        print(f"exudyn {r0['exudyn']}; {args.case}, h = {r0['step']:g} s, {r0['duration']:.3f} s "
              f"simulated, {r0['steps']} steps, {r0['newton'] / r0['steps']:.2f} Newton "
              f"iterations and {r0['discontinuous'] / r0['steps']:.2f} discontinuous "
              f"(stick/slip) iterations per step, {r0['jacobians']} Jacobian(s) per run"
              + (f"; detail {', '.join(args.detail)}" if args.detail else "")
              + f"; best of {args.repeat} runs per configuration")
        best = {}
        for name, rs in runs.items():
            cpu = min(r["cpu"] for r in rs) / rs[0]["duration"]
            wall = min(r["wall"] for r in rs) / rs[0]["duration"]
            best[name] = cpu
            e_hi, e_lo = _peak_error(rs[0], ref)
            label = {"baseline": f"baseline {args.baseline}", "this": "this checkout",
                     "fast": "this, fast module" + ("" if rs[0]["fast"] else " (NOT loaded)")
                     }[name]
            print(f"  {label:28s} CPU {cpu:.3f} s/s, wall {wall:.3f} s/s; WR peaks vs h/4: max "
                  f"{100 * e_hi:.3f} %, min {100 * e_lo:.3f} %; WR {max(rs[0]['q_max']) / 1e3:.2f}"
                  f" / {min(rs[0]['q_min']) / 1e3:.2f} kN")
        print(f"  h/4 reference: WR {max(ref['q_max']) / 1e3:.2f} / {min(ref['q_min']) / 1e3:.2f}"
              f" kN")
        if "baseline" in runs:
            e_hi, e_lo = _peak_error(runs["this"][0], runs["baseline"][0])
            b0 = runs["baseline"][0]
            if args.baseline_defaults:
                print(f"baseline as its user gets it: h = {b0['step']:g} s, "
                      f"{b0['newton'] / b0['steps']:.2f} Newton iterations per step")
            print(f"speed-up against the baseline (CPU): {best['baseline'] / best['this']:.2f}x "
                  f"({best['baseline'] / best['fast']:.2f}x with the fast module); WR peaks "
                  f"moved by max {100 * e_hi:.4f} %, min {100 * e_lo:.4f} % against it")
        e_this = max(_peak_error(runs["this"][0], ref))
        met = best["this"] <= 0.1 and e_this <= 1e-3
        print(f"goal <= 0.1 s/s with peaks within 0.1 % of h/4: {'met' if met else 'NOT met'} "
              f"(CPU {best['this']:.3f} s/s, peaks {100 * e_this:.3f} %)")
        if args.profile:
            for name in ("baseline", "this"):
                if name in configs:
                    print(f"where the time goes, {name} (Exudyn's CPU-time split of one run):")
                    _run_child(configs[name][0], args.case, {"EXUDYN_MODULE": "regular"},
                               args.step_s, profile=True, detail=args.detail)
    return 0


if __name__ == "__main__":
    sys.exit(main())
