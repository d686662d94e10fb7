"""``wagon-inverse robustness``: the mismatch and sensor suite (:mod:`validation.robustness`)."""
from __future__ import annotations

from pathlib import Path

from scenarios.errors import ScenarioError
from scenarios.wagon import WagonParameters
from validation import outputs


def register(sub) -> None:
    from validation import ensemble, robustness

    p = sub.add_parser(
        "robustness", help="run the truth with what the inverse cannot know, invert with the "
                           "nominal wagon: tables, figure, metrics",
        description="Parameter perturbations (wedge friction, type and model form, nest and "
                    "primary roll stiffness, centre bowl, side bearers, car-body mass) and "
                    "sensor perturbations (noise, bias, drift, 200 Hz, an accelerometer 0.2 m "
                    "off, speed ±2 %, braking 80 → 40 km/h) on Case 1, Case 2 and a Class 3 "
                    "track at 10-80 km/h; the inverse always gets the nominal wagon. Writes robustness.json (check it "
                    "with: wagon-inverse check DIR/robustness.json --thresholds "
                    "validation/thresholds_robustness.toml), robustness.md and robustness.png.")
    p.add_argument("--out", type=outputs.path_arg, required=True, help="output directory")
    p.add_argument("--quick", action="store_true",
                   help=f"{len(robustness.QUICK)} perturbations on Case 1, Case 2 and a "
                        f"{robustness.QUICK_CLASS3_LENGTH_M:g} m Class 3 track at "
                        f"{', '.join(f'{v:g}' for v in robustness.QUICK_CLASS3_SPEEDS_KMH)} "
                        "km/h (CI-sized)")
    p.add_argument("--methods",
                   help="comma-separated, from: " + ", ".join(robustness.METHODS) + " (default "
                        "all; --quick: " + ", ".join(robustness.QUICK_METHODS) + ")")
    p.add_argument("--wagon", type=outputs.path_arg,
                   help="wagon parameter TOML the inverse gets instead of the nominal one (a "
                        "self-calibrated wagon, `wagon-inverse calibrate`)")
    p.add_argument("--calibrate", action="store_true",
                   help="also self-calibration before/after: payload ±5 %%, primary roll x0.3 / "
                        "x3 / none, wedge friction ±30 %%, centre plate radius 0.15 / 0.21 m "
                        "(also empty), each calibrated on its own Class 3 record, then Case 1 "
                        "and Case 2 with the calibrated wagon (metrics "
                        "calibration.*: check them with --thresholds "
                        "validation/thresholds_calibration.toml)")
    p.add_argument("--row", action="append", metavar="NAME",
                   help="run only this perturbation (repeatable; its name as in the tables, "
                        "e.g. 'primary roll none')")
    p.add_argument("--case", action="append", choices=robustness.CASE_KINDS,
                   help="run only this case (repeatable; default all)")
    p.add_argument("--ensemble", type=_members, metavar="N",
                   help="also the band calibration: N wagons drawn from the bands' stated "
                        "uncertainties (payload, primary roll, wedge friction, nest stiffness, "
                        "centre plate radius, speed, accelerometer positions), each on Case 1, "
                        "Case 2 and the Class 3 track at 40 and 80 km/h, inverted with the "
                        "nominal wagon (N at most "
                        f"{ensemble.MAX_MEMBERS}: as many runs as dataset's limit); the pooled "
                        "coverage of the 95 %% band (metrics ensemble.*: check them with "
                        "--thresholds validation/thresholds_ensemble.toml)")
    p.add_argument("--ensemble-seed", type=int, metavar="S",
                   help="seed of the ensemble's draws (default 2026)")
    p.add_argument("--workers", type=int, help="processes (default: all cores)")
    p.set_defaults(func=run)


def _members(text: str) -> int:
    import argparse

    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: a whole number of wagons >= 1")
    return n


def run(args) -> int:
    from validation import ensemble, outputs, robustness

    # every output path checked before the suite's minutes of work
    outputs.check([outputs.Output("--out", args.out, folder=True)]
                  + [outputs.Output("--out", args.out / name, (Path(name).suffix,))
                     for name in robustness.SUITE_FILES],
                  inputs=[args.wagon])
    # written into, as dataset does: a new or empty folder, or an earlier suite's (never a
    # folder of the user's own files)
    outputs.check_resumable("--out", args.out, robustness.SUITE_FILES)
    if args.ensemble is not None:
        ensemble.check_members(args.ensemble, "--ensemble")
    methods = (tuple(m.strip() for m in args.methods.split(",") if m.strip())
               if args.methods is not None else None)
    if methods == ():
        raise ScenarioError(f"--methods {args.methods!r}: names no method (give a "
                            "comma-separated list, or leave --methods out for all)")
    nominal = WagonParameters.load_toml(args.wagon) if args.wagon else None
    m = robustness.run_suite(args.out, quick=args.quick, workers=args.workers,
                             methods=methods, nominal=nominal, calibrate=args.calibrate,
                             rows=args.row, kinds=args.case, ensemble=args.ensemble,
                             ensemble_seed=args.ensemble_seed)
    print(robustness.render(m))
    print(f"wrote {args.out / 'robustness.json'}, robustness.md, robustness.png")
    return 0
