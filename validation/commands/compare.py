"""``wagon-inverse compare``: predicted against true forces for a user's own pair of files."""
from __future__ import annotations

import json
from pathlib import Path

from scenarios.signals import Signals
from scenarios.tomlio import atomic_write_bytes
from scenarios.wagon import WagonParameters
from validation import metrics


def register(sub) -> None:
    p = sub.add_parser(
        "compare", help="compare predicted with true forces (peaks, time history, WU)",
        description="Compare every force column (force_*, N) that TRUTH and PRED share: min and "
                    "max of each and their relative errors (pred - true)/true, time-history "
                    "error RMS(pred - true)/RMS(true - mean), correlation, lag [s], and wheel "
                    "unloading (Q0 - Qmin)/Q0 of the wheel loads.")
    p.add_argument("truth", type=Path, help="run file with the true forces (.parquet/.csv)")
    p.add_argument("pred", type=Path, help="file with the predicted forces (.parquet/.csv)")
    p.add_argument("--json", type=Path, help="also write the numbers here")
    p.add_argument("--skip-s", type=float, default=0.0,
                   help="leave out the first seconds (filter warm-up) [s]")
    p.add_argument("--load", choices=["loaded", "empty"],
                   help="load state for Q0 (default: the truth file's metadata, else loaded)")
    p.set_defaults(func=run)


def run(args) -> int:
    truth, pred = Signals.read(args.truth), Signals.read(args.pred)
    load = args.load or truth.meta.get("load", "loaded")
    q0 = truth.meta.get("static_wheel_load_N") or WagonParameters(load=load).static_wheel_load
    rows = metrics.compare(truth, pred, skip_s=args.skip_s, q0=q0)
    summary = metrics.summarise(rows)
    print(f"{'channel':<18} {'true min':>9} {'pred min':>9} {'err':>7} {'true max':>9} "
          f"{'pred max':>9} {'err':>7} {'TH err':>7} {'corr':>6} {'lag ms':>7}")
    for c, r in rows.items():
        print(f"{c:<18} {r['true_min'] / 1e3:9.2f} {r['pred_min'] / 1e3:9.2f} "
              f"{100 * r['err_min']:6.2f}% {r['true_max'] / 1e3:9.2f} {r['pred_max'] / 1e3:9.2f} "
              f"{100 * r['err_max']:6.2f}% {100 * r['th_error']:6.1f}% {r['corr']:6.3f} "
              f"{1e3 * r['lag_s']:7.1f}")
    print("(forces in kN)")
    covered = {c: r["coverage95"] for c, r in rows.items() if "coverage95" in r}
    if covered:
        print("95 % band coverage (fraction of true samples inside pred ± 1.96 std_*): "
              + ", ".join(f"{c} {100 * v:.1f} %" for c, v in covered.items()))
    if args.json:
        out = {"channels": rows, "summary": summary, "q0_N": q0,
               "truth": str(args.truth), "pred": str(args.pred)}
        atomic_write_bytes(args.json, json.dumps(out, indent=2).encode())
    return 0
