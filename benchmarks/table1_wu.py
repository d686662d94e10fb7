"""Table 1 wheel unloading at chosen speeds and track seeds: WU error and the warp's error.

Simulates the Table 1 runs (loaded wagon, FRA Class 3, the sweep's track with ``--seeds``
replacing its seed; 10 km/h is ~144 s simulated) once into ``--cache`` (later calls reuse the
files), inverts each with ``--methods`` as the reproduction does, and prints per run and method:
the maximum-WU error (sim − pred) / sim, both WUs, the warp W = (F_1l − F_1r) − (F_2l − F_2r)
of the nest forces, its error RMS (estimated − true, after the comparison's 0.5 s warm-up)
against the true warp's RMS, and its error at the sample of the true maximum WU. With
``--sticking-stiffness`` the inverse is also run with the nominal wagon's
``wedge_sticking_stiffness`` replaced by each value given (N/m; 4.84e9 = the former 1000 × the
nest's stiffness), on the same truth; ``--wagon NAME=VALUE`` likewise runs it with one nominal
parameter changed per value given (e.g. ``--wagon centre_bowl_height=0.6``). ``--step-s`` simulates the truth at another solver step;
``--detail NAME=VALUE`` changes a field of the truth's model detail (``forward.detail``), e.g.
``--detail wedge_law=elastoplastic`` (each change is part of the cached files' names);
``--sensors NAME=VALUE`` measures the cached truth through another sensor model (e.g.
``--sensors drift_rms=0.02``, seed 1 as the robustness suite). With bands (``kalman``) the
share of the true WR samples inside the 95 % band is printed too.

Usage: ``python benchmarks/table1_wu.py --cache DIR [--speeds 10 20 30 40] [--seeds 3 4]
[--methods rigidbody kalman] [--sticking-stiffness 4.84e9] [--step-s 2.5e-4]
[--detail wedge_law=elastoplastic] [--wagon centre_bowl_height=0.6] [--sensors drift_rms=0.02]``
"""
from __future__ import annotations

import argparse
import dataclasses
import logging
from pathlib import Path

import numpy as np

from inverse import invert
from scenarios import channels as ch
from scenarios.runs import load_sweep
from scenarios.signals import Signals
from validation import metrics
from validation.pipeline import SKIP_S, measured_inputs, nominal_wagon


def table1_run(speed_kmh: float, seed: int, step_s: float | None, detail: dict):
    """The Table 1 sweep's run at this speed on the track of this seed, with the truth's
    model detail changed by ``detail`` (field name -> value)."""
    for _, run in load_sweep("table1").runs():
        if abs(run.speed_kmh - speed_kmh) < 1e-9:
            changes = {"track.seed": seed, **{f"detail.{k}": v for k, v in detail.items()}}
            if step_s is not None:
                changes["solver.step_s"] = step_s
            return run.with_changes(**changes)
    raise SystemExit(f"--speeds {speed_kmh:g}: not a Table 1 speed")


def detail_change(text: str) -> tuple[str, object]:
    """``NAME=VALUE`` of ``--detail`` or ``--wagon`` as (name, value): a number where VALUE
    reads as one."""
    name, sep, value = text.partition("=")
    if not sep or not name:
        raise argparse.ArgumentTypeError(f"{text!r}: expected NAME=VALUE")
    try:
        return name, float(value)
    except ValueError:
        return name, value


def simulated(run, cache: Path, tag: str) -> tuple[Signals, Signals]:
    """(truth, the inverse's inputs) of a run, from the cache or simulated into it."""
    truth_p, inputs_p = cache / f"{tag}_truth.parquet", cache / f"{tag}_inputs.parquet"
    if not truth_p.exists():
        import forward

        truth = forward.simulate(run)
        measured_inputs(run.build_sensors().apply(truth)).write(inputs_p)
        truth.write(truth_p)
    return Signals.read(truth_p), Signals.read(inputs_p)


def warp(f: np.ndarray) -> np.ndarray:
    """W = (F_1l − F_1r) − (F_2l − F_2r) of the four nest forces (n, 4) [N]."""
    return (f[:, 0] - f[:, 1]) - (f[:, 2] - f[:, 3])


def nest_forces(sig: Signals, t: np.ndarray) -> np.ndarray:
    """The four vertical nest forces of ``sig`` at the times t (n, 4) [N]."""
    return np.column_stack([np.interp(t, np.asarray(sig.time), np.asarray(sig[c]))
                            for c in ch.FORCE_SS_Z])


def method_spec(text: str) -> tuple[str, dict]:
    """``NAME`` or ``NAME:OPTION=VALUE[,OPTION=VALUE]`` (e.g. ``kalman:axlebox=false``, the car
    body and sideframes alone): the method and its options (true/false, numbers, else text)."""
    name, _, rest = text.partition(":")
    options = {}
    for item in filter(None, rest.split(",")):
        try:
            key, value = detail_change(item)
        except argparse.ArgumentTypeError:
            raise argparse.ArgumentTypeError(f"{text!r}: options must be OPTION=VALUE") from None
        if isinstance(value, str) and value.lower() in ("true", "false"):
            value = value.lower() == "true"
        elif item.partition("=")[2].strip().lstrip("+-").isdigit():
            value = int(value)           # a count (band_draws=0), not a float
        options[key] = value
    return name, options


def compare(truth: Signals, inputs: Signals, wagon, method: str, q0: float,
            options: dict | None = None) -> dict:
    """WU error and warp error of one method (with its ``options``) on one run."""
    pred = invert(inputs, method=method, wagon=wagon, diverged="warn", **(options or {})).forces
    rows = metrics.compare(truth, pred, skip_s=SKIP_S, q0=q0)
    wu_pred = max(r["wu_pred"] for r in rows.values() if "wu_pred" in r)
    wheels = [c for c in truth.columns if c.startswith("force_wr_z_")]
    wu_true = max(metrics.wheel_unloading(truth[c], q0) for c in wheels)
    worst = max(wheels, key=lambda c: metrics.wheel_unloading(truth[c], q0))
    t = np.asarray(truth.time)
    i_min = int(np.argmin(np.asarray(truth[worst])))
    w_true = warp(nest_forces(truth, t))
    dw = warp(nest_forces(pred, t)) - w_true
    sel = t > t[0] + SKIP_S
    covered = [r["coverage95"] for c, r in rows.items()
               if c.startswith("force_wr_z_") and "coverage95" in r]
    return {"error": (wu_true - wu_pred) / wu_true, "wu_true": wu_true, "wu_pred": wu_pred,
            "coverage": float(np.mean(covered)) if covered else None,
            "warp_rms": float(np.sqrt(np.mean(dw[sel] ** 2))),
            "warp_true_rms": float(np.sqrt(np.mean(w_true[sel] ** 2))),
            "warp_at_min": float(dw[i_min]), "t_min": float(t[i_min]), "wheel": worst[-3:]}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cache", required=True, help="folder for the simulated runs")
    ap.add_argument("--speeds", type=float, nargs="+", default=[10.0, 20.0, 30.0, 40.0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[3, 4])
    ap.add_argument("--methods", type=method_spec, nargs="+",
                    default=[("rigidbody", {}), ("kalman", {})],
                    help="NAME or NAME:OPTION=VALUE[,...], e.g. kalman:axlebox=false")
    ap.add_argument("--sticking-stiffness", type=float, nargs="*", default=[])
    ap.add_argument("--step-s", type=float, default=None)
    ap.add_argument("--detail", type=detail_change, nargs="*", default=[],
                    help="NAME=VALUE changes of the truth's model detail")
    ap.add_argument("--wagon", type=detail_change, nargs="*", default=[],
                    help="NAME=VALUE: also invert with this nominal parameter changed")
    ap.add_argument("--sensors", type=detail_change, nargs="*", default=[],
                    help="NAME=VALUE changes of the measurement (scenarios.sensors.SensorModel, "
                         "e.g. drift_rms=0.02 noise_rms=0.05), seed 1 as the robustness suite")
    args = ap.parse_args(argv)
    logging.getLogger("inverse").setLevel(logging.ERROR)
    cache = Path(args.cache)
    cache.mkdir(parents=True, exist_ok=True)
    for seed in args.seeds:
        for v in args.speeds:
            run = table1_run(v, seed, args.step_s, dict(args.detail))
            step = "" if args.step_s is None else f"_h{args.step_s:g}"
            step += "".join(f"_{k}-{val}" for k, val in args.detail)
            truth, inputs = simulated(run, cache, f"table1_s{seed}_v{v:g}{step}")
            if args.sensors:
                sensors = dataclasses.replace(run.build_sensors(), seed=1, **dict(args.sensors))
                inputs = measured_inputs(sensors.apply(truth))
            nominal = nominal_wagon(run)
            q0 = run.build_wagon().static_wheel_load
            variants = [("nominal", nominal)] + [
                (f"k_s={ks:.3g}", nominal.replace(wedge_sticking_stiffness=ks))
                for ks in args.sticking_stiffness] + [
                (f"{k}={val:g}" if isinstance(val, float) else f"{k}={val}",
                 nominal.replace(**{k: val})) for k, val in args.wagon]
            for label, wagon in variants:
                for m, options in args.methods:
                    r = compare(truth, inputs, wagon, m, q0, options)
                    name = m + "".join(f":{k}={val}" for k, val in options.items())
                    print(f"seed {seed} {v:4.0f} km/h {name:9s} {label:12s} WU error "
                          f"{100 * r['error']:+6.1f} % (sim {100 * r['wu_true']:.1f}, pred "
                          f"{100 * r['wu_pred']:.1f}); warp error RMS "
                          f"{r['warp_rms'] / 1e3:5.1f} kN of {r['warp_true_rms'] / 1e3:5.1f}, "
                          f"at the WU minimum {r['warp_at_min'] / 1e3:+6.1f} kN "
                          f"({r['wheel']}, t = {r['t_min']:.3f} s)"
                          + ("" if r["coverage"] is None else
                             f"; WR 95 % band covers {100 * r['coverage']:.1f} %"), flush=True)


if __name__ == "__main__":
    main()
