"""``wagon-inverse simulate``: run the Exudyn truth model over a track and write the signals."""
from __future__ import annotations

from pathlib import Path

from scenarios import runs
from validation import outputs


def register(sub) -> None:
    p = sub.add_parser(
        "simulate", help="simulate the 11-body wagon (truth model) and write its signals",
        description="Simulate the 11-body three-piece-bogie wagon in Exudyn over the run's "
                    "track and write its signals (accelerations in m/s² without gravity, forces "
                    "in N with compression / wheel load positive, rail heights in m) at the "
                    "run's output rate. The accelerations pass through the run file's "
                    "[sensors] model (noise, bias, drift, quantisation, sample rate) when it has "
                    "one; forces and rail heights stay true and noise-free (resampled alike); "
                    "the metadata says which (measured, sensor_model). RUN is case1, case2 "
                    "(shipped run files) or a run TOML file. The file type follows the "
                    "extension of --out: .parquet (metadata inside) or .csv (metadata in a "
                    ".json beside it). A run that would not fit in memory is refused before it "
                    "starts.")
    p.add_argument("run", metavar="RUN", help="case1 | case2 | FILE.toml")
    p.add_argument("--out", required=True, type=outputs.path_arg, help="output file (.parquet or .csv)")
    p.add_argument("--speed-kmh", type=float, help="wagon speed [km/h] (overrides the run file)")
    p.add_argument("--load", choices=("loaded", "empty"), help="load state of the car body")
    p.add_argument("--step-s", type=float, help="fixed time step [s] (default 5e-4)")
    p.add_argument("--duration-s", type=float,
                   help="simulated time [s] (default: until the last axle is solver.settle_s "
                        "past the irregularity)")
    p.add_argument("--output-rate-hz", type=float, help="output sample rate [Hz] (default 1000)")
    p.add_argument("--no-sensors", action="store_true",
                   help="write the true accelerations, ignoring the run's [sensors] section")
    p.set_defaults(func=run)


def build_run(args) -> runs.RunConfig:
    cfg = runs.load_run(args.run)
    changes = {}
    if args.speed_kmh is not None:
        changes["speed_kmh"] = args.speed_kmh
    if args.load is not None:
        changes["wagon.load"] = args.load
    if args.step_s is not None:
        changes["solver.step_s"] = args.step_s
    if args.duration_s is not None:
        changes["duration_s"] = args.duration_s
    if args.output_rate_hz is not None:
        changes["output_rate_hz"] = args.output_rate_hz
    return cfg.with_changes(**changes) if changes else cfg


def run(args) -> int:
    source = Path(args.run) if Path(args.run).is_file() else None
    out = outputs.Output("--out", args.out, outputs.SIGNAL_SUFFIXES)
    outputs.check([out], inputs=[source])
    # an earlier truth record may be replaced (a rerun), a prediction or a user's file not
    outputs.check_own_file(out, "forward_model", "simulate", absent="inverse_method")
    cfg = build_run(args)
    from validation.resources import check_run

    est = check_run(cfg, f"simulate {cfg.name}")
    outputs.check_free_space("--out", args.out, 2 * est.file_bytes)   # float64 columns
    from forward import simulate
    from validation.engine import progress_bar

    with progress_bar(est.steps, f"simulate {cfg.name}") as bar:
        bar.unit = "step"
        signals = simulate(cfg, progress=bar)
    sensors = cfg.build_sensors()
    measured = not (args.no_sensors or sensors.is_ideal)
    if measured:
        signals = sensors.apply(signals)
    signals.meta = dict(signals.meta, measured=measured,
                        sensor_model=cfg.sensors.model_dump() if measured else None,
                        true_channels="forces and rail heights (noise-free)"
                        + ("" if measured else ", accelerations"))
    signals.write(args.out)
    m = signals.meta
    print(f"wrote {args.out}: {cfg.name}, {m['speed_kmh']:g} km/h, {m['load']}, "
          f"{len(signals.data)} samples at {signals.sample_rate:g} Hz, "
          f"{len(signals.columns) - 1} channels"
          f"{', accelerations through the [sensors] model' if measured else ''} "
          f"({m['wall_time_s']:.1f} s wall)")
    return 0
