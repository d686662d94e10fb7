"""``wagon-inverse calibrate``: a self-calibrated wagon parameter file from calibration records
(:mod:`inverse.calibration`)."""
from __future__ import annotations

from validation import outputs


def register(sub) -> None:
    p = sub.add_parser(
        "calibrate", help="estimate payload, primary roll stiffness, wedge friction, centre "
                          "plate radius and wedge type from calibration records; write a "
                          "wagon TOML",
        description="Estimate the wagon parameters the inverse's error hangs on (car-body mass, "
                    "primary roll stiffness, wedge friction level, the centre plate's rocking "
                    "radius from wheel loads; the wedge type, variable or "
                    "constant, chosen by the fit of the car body) from one or more records "
                    "(Parquet or CSV, channel names as for invert: car-body and sideframe "
                    "accelerations, speed_kmh; with --rails given the rail heights track_z_w*; "
                    "with measured wheel-rail forces force_wr_z_* the payload and the primary "
                    "roll stiffness too). Writes the nominal wagon with the identified "
                    "parameters replaced, and a [calibration] table (estimates, standard "
                    "errors, verdicts, records, the narrowed kalman band options) that "
                    "invert --wagon and robustness --wagon read. A parameter the records do not "
                    "pin down is reported and left nominal.")
    p.add_argument("records", nargs="+", type=outputs.path_arg, metavar="RECORD",
                   help="calibration record (.parquet or .csv)")
    p.add_argument("--out", type=outputs.path_arg, required=True,
                   help="calibrated wagon parameter file (.toml)")
    p.add_argument("--wagon", type=outputs.path_arg,
                   help="nominal wagon parameter TOML to start from (default: the built-in "
                        "nominal wagon)")
    p.add_argument("--load", choices=("loaded", "empty"),
                   help="load state (default: the records' 'load' metadata, else the wagon's)")
    p.add_argument("--layout", type=outputs.path_arg,
                   help="sensor layout TOML (or a shipped one: layout_paper, layout_minimal) "
                        "for records with their own column names")
    p.add_argument("--rails", choices=("given", "none"), default="none",
                   help="the records carry the rail heights of a measured track (given) or not "
                        "(none, default: the sideframes' own accelerations)")
    p.set_defaults(func=run)


def run(args) -> int:
    from inverse import calibration
    from scenarios.errors import ScenarioError
    from scenarios.signals import Signals
    from scenarios.wagon import WagonParameters, stated_load

    out = outputs.Output("--out", args.out, (".toml",))
    outputs.check([out], inputs=list(args.records) + ([args.wagon] if args.wagon else []))
    # a rerun replaces its own calibrated wagon; a user's wagon or run file is kept
    outputs.check_own_output(out, _is_calibrated_wagon, "calibrate",
                             "it has no [calibration] table")
    _refuse_repeated(args.records)
    wagon = WagonParameters.load_toml(args.wagon) if args.wagon else WagonParameters()
    layout = None
    if args.layout:
        from scenarios.layout import SensorLayout, read_with_layout

        layout = SensorLayout.load_toml(args.layout)
    from validation.resources import check_inverse_memory

    # every record is held whole and inverted (kalman) again and again by the search
    check_inverse_memory(str(args.records[0]), "kalman",
                         sum(Signals.time_extent(p)[0] for p in args.records),
                         "calibrate holds its records whole")
    records, loads = [], set()
    for path in args.records:
        sig = read_with_layout(path, layout) if layout else Signals.read(path)
        if layout:
            from scenarios.layout import unread_warning

            for w in unread_warning(sig.meta):
                print(f"warning: {path}: {w}")
        if sig.meta.get("load") is not None:
            loads.add(sig.meta["load"])
        records.append(sig)
    if args.load:
        wagon = wagon.with_load(args.load)
    elif len(loads) > 1:
        raise ScenarioError(f"records: load states differ ({', '.join(sorted(loads))}): "
                            "calibrate each load state on its own")
    elif loads:
        wagon = wagon.with_load(loads.pop())
    elif not (args.wagon and stated_load(args.wagon)):
        # as invert: an empty wagon calibrated as loaded is 4x off (a wagon file that gives
        # parameters alone does not state the load: its "loaded" is the dataclass's default)
        raise ScenarioError(f"{args.records[0]}: load state unknown: the records have no "
                            "'load' metadata"
                            + (f" and --wagon {args.wagon} states none" if args.wagon else "")
                            + "; give --load (loaded or empty)"
                            + ("" if args.wagon else " or --wagon"))
    recs = [calibration.prepare_record(s, str(p), args.rails)
            for s, p in zip(records, args.records)]
    cal = calibration.calibrate(recs, wagon, rails=args.rails)
    cal.save_toml(args.out)
    if "wedge_type" in cal.criteria:
        print(f"wedge_type: nominal {cal.criteria['wedge_type']['nominal']}, "
              f"{cal.criteria['wedge_type']['verdict']}")
    for e in cal.estimates.values():
        se = ("–" if e.se_factor == float("inf") else f"{100 * e.se_relative:.1f} %"
              if e.factor > 0 else f"{e.se_factor:.3g} of nominal")
        verdict = (f"identified ({e.criterion}{'; ' + e.note if e.note else ''})"
                   if e.identified else f"not identified, left nominal: {e.note}")
        print(f"{e.name}: nominal {e.nominal:.6g}, estimate {e.value:.6g} "
              f"(x{e.factor:.4g}, standard error {se}): {verdict}")
    print(f"wrote {args.out} ({len(recs)} record(s), load {cal.wagon.load})")
    return 0


def _is_calibrated_wagon(path) -> bool:
    """``path`` is a TOML file with a ``[calibration]`` table (an earlier ``calibrate --out``)."""
    from scenarios.tomlio import read_toml

    return isinstance(read_toml(path).get("calibration"), dict)


def _refuse_repeated(records) -> None:
    """The same record given twice (also through a link) would count as two independent ones:
    the standard errors would shrink by sqrt(2) for nothing."""
    import os

    from scenarios.errors import ScenarioError

    seen = []
    for p in records:
        for q in seen:
            try:
                same = os.path.samefile(p, q)
            except OSError:
                same = os.path.realpath(p) == os.path.realpath(q)
            if same:
                raise ScenarioError(f"RECORD {p}: the same file as {q}, given twice: each "
                                    "record counts once (give each file one time)")
        seen.append(p)
