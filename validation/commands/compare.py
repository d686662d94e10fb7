"""``wagon-inverse compare``: predicted against true forces for a user's own pair of files."""
from __future__ import annotations

import json
import math

from scenarios.errors import ScenarioError
from scenarios.signals import Signals
from scenarios.tomlio import atomic_write_bytes
from scenarios.wagon import WagonParameters
from validation import metrics, outputs

SCALE_FLOOR_OF_Q0 = 0.01
"""Smallest channel scale for near-zero peaks: 1 % of the static wheel load Q0."""


def register(sub) -> None:
    p = sub.add_parser(
        "compare", help="compare predicted with true forces (peaks, time history, WU)",
        description="Compare every force column (force_*, N) that TRUTH and PRED share: min and "
                    "max of each and their relative errors (pred - true)/true; for a peak near "
                    "zero (below 5 % of the channel's scale, max(|min|, |max|, max - min, "
                    "1 % of Q0)) the error relative to that scale instead, marked 's'. Also "
                    "the time-history error RMS(pred - true)/RMS(true - mean), correlation, lag "
                    "[s], and wheel unloading WU = (Q0 - Qmin)/Q0 of every wheel load, true and "
                    "predicted.")
    p.add_argument("truth", type=outputs.path_arg, help="run file with the true forces (.parquet/.csv)")
    p.add_argument("pred", type=outputs.path_arg, help="file with the predicted forces (.parquet/.csv)")
    p.add_argument("--json", type=outputs.path_arg, help="also write the numbers here (.json)")
    p.add_argument("--skip-s", type=float, default=0.0,
                   help="leave out the first seconds (filter warm-up) [s], >= 0")
    p.add_argument("--load", choices=["loaded", "empty"],
                   help="load state for Q0, the nominal wagon's (default: the truth file's "
                        "static_wheel_load_N or load metadata, else the prediction's load)")
    p.set_defaults(func=run)


def run(args) -> int:
    if not (math.isfinite(args.skip_s) and args.skip_s >= 0):
        raise ScenarioError(f"--skip-s = {args.skip_s}: must be a finite number >= 0")
    json_out = outputs.Output("--json", args.json, outputs.JSON_SUFFIXES) if args.json else None
    outputs.check([json_out], inputs=[args.truth, args.pred])
    if json_out is not None:   # a rerun replaces its own numbers, a user's JSON is kept
        outputs.check_own_output(json_out, lambda p: outputs.is_json_of_kind(p, "compare"),
                                 "compare", "it is no JSON object of kind 'compare'")
    from scenarios.signals import column_names
    from validation.resources import COMPARE_COPIES, check_read_memory

    rows = max(Signals.time_extent(args.truth)[0], Signals.time_extent(args.pred)[0])
    width = len(column_names(args.truth)) + len(column_names(args.pred))
    check_read_memory(str(args.truth), rows, 8.0 * COMPARE_COPIES * width,
                      "compare holds the truth and the prediction")
    truth, pred = Signals.read(args.truth), Signals.read(args.pred)
    duration = float(truth.time[-1] - truth.time[0]) if len(truth.data) else 0.0
    if args.skip_s >= duration:
        raise ScenarioError(f"--skip-s = {args.skip_s:g}: not shorter than the truth's "
                            f"{duration:g} s")
    # the wheel unloading's Q0: --load's, else the truth's, else its load state's (the
    # prediction carries the one it was inverted with); never a guess (an empty wagon's Q0 is
    # a fifth of loaded). --load was ignored where the truth states its Q0 (and printed
    # beside the truth's Q0 as though it were its)
    load = args.load or truth.meta.get("load") or pred.meta.get("load")
    q0 = None if args.load else truth.meta.get("static_wheel_load_N")
    if q0 is not None:
        from scenarios.signals import meta_number

        q0 = meta_number(q0, f"{args.truth}: metadata static_wheel_load_N")
    q0_warnings = []
    if q0 is not None:
        # a stated Q0 its own wheel loads contradict (kN for N) put every WU far off
        off = metrics.q0_disagreement(truth, q0)
        if off is not None:
            raise ScenarioError(f"{args.truth}: metadata static_wheel_load_N = {q0:g}: "
                                f"{off}: given in kN (it is in N), or another wagon's?")
    else:
        if load is None:
            raise ScenarioError(f"{args.truth}: load state unknown (no 'load' or "
                                "'static_wheel_load_N' metadata in either file): give --load "
                                "(loaded or empty)")
        q0 = WagonParameters(load=load).static_wheel_load
        off = metrics.q0_disagreement(truth, q0)
        if off is not None:       # a wagon loaded partly, or the other load state
            q0_warnings.append(f"the nominal {load} wagon's {off}: the wheel unloading is "
                               "against that Q0 (the other --load? state the truth's "
                               "static_wheel_load_N in its metadata)")
    rows = metrics.compare(truth, pred, skip_s=args.skip_s, q0=q0)
    summary = metrics.summarise(rows)
    warnings = (q0_warnings + metrics.incomplete_warnings(truth, pred)
                + metrics.level_warning(truth, pred) + metrics.unrelated_warning(rows))
    print(f"{'channel':<18} {'true min':>9} {'pred min':>9} {'err':>8} {'true max':>9} "
          f"{'pred max':>9} {'err':>8} {'TH err':>7} {'corr':>6} {'lag ms':>7}")
    for c, r in rows.items():
        e = metrics.scaled_peak_errors(r, SCALE_FLOOR_OF_Q0 * q0)
        r["display_errors"] = e
        mark = {k: {"scale": "s", "q0": "q"}.get(e[f"basis_{k}"], "%") for k in ("min", "max")}
        print(f"{c:<18} {r['true_min'] / 1e3:9.2f} {r['pred_min'] / 1e3:9.2f} "
              f"{100 * e['err_min']:7.2f}{mark['min']} {r['true_max'] / 1e3:9.2f} "
              f"{r['pred_max'] / 1e3:9.2f} {100 * e['err_max']:7.2f}{mark['max']} "
              f"{100 * r['th_error']:6.1f}% {r['corr']:6.3f} {1e3 * r['lag_s']:7.1f}")
    print("(forces in kN; err in % of the true peak, or 's': in % of the channel's scale, the "
          "peak being near zero, or 'q': in % of Q0, a wheel near lifting)")
    wheels = [(c, r) for c, r in rows.items() if "wu_true" in r]
    if wheels:
        print(f"wheel unloading WU = (Q0 - Qmin)/Q0, Q0 = {q0 / 1e3:.2f} kN ({load}):")
        for c, r in wheels:
            print(f"  {c:<18} true {100 * r['wu_true']:6.1f} %  pred {100 * r['wu_pred']:6.1f} %"
                  f"  diff {100 * (r['wu_pred'] - r['wu_true']):+6.1f} points")
        wt = max(r["wu_true"] for _, r in wheels)
        wp = max(r["wu_pred"] for _, r in wheels)
        summary.update(wu_true_max=wt, wu_pred_max=wp)
        print(f"  max WU: true {100 * wt:.1f} %, pred {100 * wp:.1f} %")
    covered = {c: r["coverage95"] for c, r in rows.items() if "coverage95" in r}
    if covered:
        print("95 % band coverage (fraction of true samples inside pred ± 1.96 std_*): "
              + ", ".join(f"{c} {100 * v:.1f} %" for c, v in covered.items()))
    for w in warnings:
        print(f"warning: {w}")
    if args.json:
        out = {"kind": "compare", "channels": rows, "summary": summary, "q0_N": q0,
               "truth": str(args.truth), "pred": str(args.pred), "warnings": warnings}
        atomic_write_bytes(args.json, json.dumps(out, indent=2).encode())
    return 0
