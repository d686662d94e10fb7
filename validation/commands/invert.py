"""``wagon-inverse invert``: predicted SS, PS and WR forces of a run file from its accelerations."""
from __future__ import annotations

import json
import logging
import os

import numpy as np

from scenarios.errors import SignalError
from scenarios.signals import Signals
from validation import outputs


def register(sub) -> None:
    import inverse

    from scenarios import channels as ch

    methods = "; ".join(f"{m} = {inverse.get(m).summary}" for m in inverse.METHODS)
    on_rails = ", ".join(m for m in inverse.METHODS if ch.TRACK_Z[0] in inverse.get(m).required)
    p = sub.add_parser(
        "invert", help="predict wheel-rail, primary and secondary forces from accelerations",
        description="Read a run (Parquet or CSV; channel names and file format: "
                    "scenarios/channels.md in the installed package): time [s, uniform, "
                    ">= 200 Hz], accelerations [m/s², gravity not included], rail heights "
                    f"track_z_w* [m] ({on_rails}) and speed_kmh [km/h] (metadata or column), "
                    "'load' metadata or --load. "
                    "Write the predicted forces [N] force_ss_z_*, force_ps_z_*, force_wr_z_* "
                    "(and lateral ones where the method gives them) on the same time base. "
                    f"Methods: {methods}. The method options below are those of "
                    "inverse.invert; each names the methods it applies to.")
    p.add_argument("run", type=outputs.path_arg,
                   help="input run file (.parquet or .csv); a quoted glob pattern ('DIR/*.parquet') "
                        "inverts every file it matches into the folder --out (batch)")
    p.add_argument("--method", default="full2d", choices=inverse.METHODS,
                   help="inverse method (default full2d)")
    p.add_argument("--load", choices=("loaded", "empty"),
                   help="load state (default: the file's 'load' metadata; one of the two is "
                        "required)")
    p.add_argument("--out", required=True, type=outputs.path_arg,
                   help="output file (.parquet or .csv); for a batch, the output folder "
                        "(one .parquet per input and manifest.json)")
    p.add_argument("--carbody-sensor-height-m", type=float,
                   help="height of the car-body accelerometers above rail [m] (default: the "
                        "file's carbody_sensor_height_m metadata, else 0.70; not with "
                        "--layout, which gives every sensor's position)")
    p.add_argument("--speed-source", choices=("told", "bogies", "axles"), default="told",
                   help="told: the speed as given (default); bogies: the told speed scaled to "
                        "the one the delay between the two bogies' sideframes gives (an "
                        "odometer's scale error, worn wheels, taken out; the record's first "
                        "120 s when chunked); axles: to the one the delay between the two "
                        "wheelsets of each bogie gives (the axleboxes needed; within 0.1 %%, "
                        "whatever the two bogies' loggers' clocks)")
    p.add_argument("--align", choices=("none", "measured"), default="none",
                   help="none: each reading at its stamped time (default; the input check warns "
                        "of loggers out of sync); measured: the channels the sync check finds "
                        "late (the car body's logger, the axleboxes', a logger per bogie) read "
                        "that much later, the delays measured on the record's first 300 s")
    p.add_argument("--layout", type=outputs.path_arg,
                   help="sensor layout TOML (or a shipped one: layout_paper, layout_minimal): "
                        "the file's own column names, sensor positions, polarity, units (g or "
                        "m/s²) and noise, transferred to the standard channels by rigid-body "
                        "kinematics")
    p.add_argument("--wagon", type=outputs.path_arg,
                   help="wagon parameter TOML instead of the nominal wagon (a self-calibrated "
                        "one, `wagon-inverse calibrate`: with --method kalman its narrowed "
                        "band options apply unless given here)")
    p.add_argument("--info", type=outputs.path_arg, help="also write what the method did as JSON here")
    from validation.batch import add_arguments

    add_arguments(p)
    group = p.add_argument_group("method options (from each method's option set)")
    for name, spec in method_flags().items():
        group.add_argument(spec["flag"], dest=f"opt_{name}", default=None, **spec["kwargs"])
    p.set_defaults(func=run)


def method_flags() -> dict[str, dict]:
    """One command-line flag per option name of any method: ``--lowpass-hz``, ``--eq13-static``,
    ``--creep/--no-creep`` … with type, choices and a help naming the unit, the methods it
    applies to and their defaults."""
    import argparse

    import inverse

    found: dict[str, dict] = {}
    for m in inverse.METHODS:
        for d in inverse.options_of(m).describe():
            entry = found.setdefault(d["name"], {"desc": d, "methods": {}})
            entry["methods"][m] = d["default"]
    flags = {}
    for name, entry in found.items():
        d = entry["desc"]
        defaults = {repr(v) if isinstance(v, str) else str(v) for v in entry["methods"].values()}
        if defaults == {"None"}:
            default = ""      # the doc names the method's own default
        elif len(defaults) == 1:
            default = f"; default {defaults.pop()}"
        else:
            default = "; default " + ", ".join(f"{v!r} ({m})" if isinstance(v, str) else f"{v} ({m})"
                                             for m, v in entry["methods"].items())
        unit = f" [{d['unit']}]" if d["unit"] else ""
        only = (f"; {', '.join(entry['methods'])} only"
                if len(entry["methods"]) < len(inverse.METHODS) else "")
        help_ = f"{d['doc']}{unit}{only}{default}"
        kwargs: dict = {"help": help_.replace("%", "%%")}
        if d["kind"] == "bool":
            kwargs["action"] = argparse.BooleanOptionalAction
        else:
            kwargs["type"] = {"float": float, "int": int, "str": str}[d["kind"]]
            if d["choices"]:
                kwargs["choices"] = d["choices"]
            if d["unit"]:
                kwargs["metavar"] = d["unit"].replace(" ", "")
        flags[name] = {"flag": "--" + name.replace("_", "-"), "kwargs": kwargs,
                       "methods": tuple(entry["methods"])}
    return flags


def run(args) -> int:
    from inverse import invert
    from scenarios.errors import ScenarioError
    from scenarios.wagon import WagonParameters
    from validation import batch, outputs, streaming

    options, given = {}, []
    for name, spec in method_flags().items():
        v = getattr(args, f"opt_{name}")
        if v is None:
            continue
        if args.method not in spec["methods"]:
            raise ScenarioError(f"{spec['flag']}: does not apply to method {args.method!r} "
                                f"(only {', '.join(spec['methods'])})")
        options[name] = v
        given.append(f"{spec['flag']} {v}")
    if args.carbody_sensor_height_m is not None:
        if args.layout:
            raise ScenarioError("--carbody-sensor-height-m with --layout: the layout states "
                                "every sensor's position, its height too; give one of the two")
        options["carbody_sensor_height_m"] = args.carbody_sensor_height_m
    if args.speed_source != "told":
        options["speed_source"] = args.speed_source
    if args.align != "none":
        options["align"] = args.align
    wagon = None
    if args.wagon:
        wagon = WagonParameters.load_toml(args.wagon)
        if not batch.is_batch(args.run):       # (a batch is refused --wagon below)
            wagon = wagon.with_load(_load_of(args.load, args.wagon, args.run))
        if args.method == "kalman":
            from inverse.calibration import band_options_of

            for name, v in band_options_of(args.wagon).items():
                options.setdefault(name, v)
    elif args.load:
        wagon = WagonParameters(load=args.load)
    flags = method_flags()
    _check_options(args.method, options, flags)
    if batch.is_batch(args.run):
        if args.wagon:
            raise ScenarioError("--wagon: not for a batch (invert the files one by one)")
        if args.layout:
            raise ScenarioError("--layout: not for a batch (give files with channels.md names)")
        return batch.run_command(args, options)
    outputs.check([outputs.Output("--out", args.out, outputs.SIGNAL_SUFFIXES),
                   outputs.Output("--info", args.info, outputs.JSON_SUFFIXES)
                   if args.info else None], inputs=[args.run] + ([args.wagon] if args.wagon else []))
    outputs.check_own_file(outputs.Output("--out", args.out, outputs.SIGNAL_SUFFIXES),
                           "inverse_method", "invert")
    if args.info:     # what an earlier run's --info wrote: the result's info, timed
        outputs.check_own_file(outputs.Output("--info", args.info, outputs.JSON_SUFFIXES),
                               "wall_s", "invert")
    extent = _extent(args.run)     # the file's rows and step, read once for the checks below
    _check_output_space(extent, args.out, args.method)
    if options.get("step_s") is not None and options["step_s"] > 0:
        from validation.resources import check_inverse_step

        rows, dt = extent or Signals.time_extent(args.run)     # unreadable: its error
        check_inverse_step("--step-s", options["step_s"], (rows - 1) * dt, dt)
    # the command prints the result's warnings once, below: the library's log of each one (and
    # of the chunker's first pass, which inverts the fit record) would repeat them
    api_log = logging.getLogger("inverse.api")
    level = api_log.level
    api_log.setLevel(logging.ERROR)
    try:
        if args.layout:       # a user's own layout: read whole, mapped to the channel names
            from scenarios.layout import SensorLayout, read_with_layout
            from validation.resources import check_inverse_memory

            check_inverse_memory(str(args.run), args.method,
                                 (extent or Signals.time_extent(args.run))[0],
                                 "a file read with --layout")

            signals = read_with_layout(args.run, SensorLayout.load_toml(args.layout))
            result = invert(signals, method=args.method, wagon=wagon, **options)
            result.forces.write(args.out)
            rows, wall = len(result.forces.data), result.info["wall_s"]
        else:                 # chunk by chunk (memory bounded whatever the length)
            result = streaming.invert_file(args.run, args.out, method=args.method, wagon=wagon,
                                           chunk_s=args.chunk_s, **options)
            rows, wall = result.rows, result.wall_s
    except ScenarioError as exc:
        # the library names options as Python does; here they are flags, and the file is named
        raise ScenarioError(f"{args.run}: {_flag_names(str(exc), flags)}") from None
    except (np.linalg.LinAlgError, FloatingPointError) as exc:
        # numerics that break on an option far outside its useful range: name what was given
        raise SignalError(f"{args.run}: method {args.method} failed numerically "
                          f"({type(exc).__name__}: {exc}) with "
                          f"{', '.join(given) or 'the defaults'}: an option is outside its "
                          "useful range") from None
    finally:
        api_log.setLevel(level)
    if args.info:
        from scenarios.atomic import atomic_write_bytes

        atomic_write_bytes(args.info, json.dumps(result.info, indent=2, default=str).encode())
    for w in result.warnings:
        print(f"warning: {w}")
    if "alignment_s" in result.info:
        print(f"aligned: {describe_alignment(result.info['alignment_s'])}")
    print(f"wrote {args.out} ({rows} rows, method {args.method}, {wall:.2f} s)")
    return 0


def _extent(run) -> tuple[int, float] | None:
    """The run file's rows and first step (:meth:`Signals.time_extent`); None for an input
    that is no regular file (a named pipe would block here) or cannot be read: left to the
    inversion's own check, which names what is wrong with it."""
    from scenarios.errors import WagonInverseError

    if not os.path.isfile(run):
        return None
    try:
        return Signals.time_extent(run)
    except WagonInverseError:
        return None


def _check_output_space(extent: tuple[int, float] | None, out, method: str) -> None:
    """Refuse, before any work, a forces file larger than the free space of its disk (the
    inversion wrote until the disk was full); ``extent``: the input's (:func:`_extent`),
    None: left to the inversion."""
    from validation.resources import inverse_output_bytes

    if extent is None:
        return
    outputs.check_free_space("--out", out, inverse_output_bytes(
        method, extent[0], os.path.splitext(str(out))[1]))


NOT_METHOD_OPTIONS = ("carbody_sensor_height_m", "speed_source", "align")
"""Keyword arguments of :func:`inverse.invert` the command gathers with the method's options."""


def _check_options(method: str, options: dict, flags: dict) -> None:
    """Refuse, before any file is read, a method option out of its range (``--band-wedge-friction
    15``): a batch inverted every file to record the same error against each."""
    import inverse
    from scenarios.errors import ScenarioError

    try:
        inverse.get(method).make_options(
            **{k: v for k, v in options.items() if k not in NOT_METHOD_OPTIONS})
    except ScenarioError as exc:
        raise ScenarioError(_flag_names(str(exc), flags)) from None


def _flag_names(msg: str, flags: dict) -> str:
    """``msg`` with the options named as their flags (``option lowpass_hz =`` ->
    ``--lowpass-hz =``)."""
    for name, spec in flags.items():
        msg = msg.replace(f"option {name} =", f"{spec['flag']} =")
    return msg


def _load_of(load: str | None, wagon_file, run) -> str:
    """The load state of a record inverted with ``--wagon``: ``--load``, else the one the wagon
    file states, else the record's ``load`` metadata. A wagon file that gives parameters
    alone took the dataclass's "loaded" over an empty record's metadata before (warned of as
    "differs from wagon.load 'loaded': using the wagon's", which no one had given)."""
    from scenarios.errors import SignalError
    from scenarios.signals import read_meta
    from scenarios.wagon import LOAD_STATES, stated_load

    load = load or stated_load(wagon_file)
    if load is not None:
        return load
    load = read_meta(run).get("load")
    if load is None:
        raise SignalError(f"{run}: load state unknown: the file has no 'load' metadata and "
                          f"--wagon {wagon_file} states none; give --load "
                          f"({', '.join(LOAD_STATES)}) or load in the wagon file")
    if load not in LOAD_STATES:
        raise SignalError(f"{run}: metadata load = {load!r}: must be one of {LOAD_STATES}")
    return load


def describe_alignment(delays: dict[str, float]) -> str:
    """The channels read late, grouped by their delay: "acc_carbody_* read 0.108 s later"."""
    if not delays:
        return "every channel in sync, none moved"
    groups: dict[float, list[str]] = {}
    for name, d in delays.items():
        groups.setdefault(round(d, 4), []).append(name)
    return "; ".join(f"{', '.join(names)} read {abs(d):.4f} s {'later' if d > 0 else 'earlier'}"
                     for d, names in groups.items())
