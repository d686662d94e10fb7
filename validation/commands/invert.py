"""``wagon-inverse invert``: predicted SS, PS and WR forces of a run file from its accelerations."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from scenarios.errors import SignalError
from scenarios.signals import Signals


def register(sub) -> None:
    from inverse.api import METHODS

    p = sub.add_parser(
        "invert", help="predict wheel-rail, primary and secondary forces from accelerations",
        description="Read a run (Parquet or CSV; channel names and file format: "
                    "scenarios/channels.md in the installed package): time [s, uniform, "
                    ">= 200 Hz], accelerations [m/s², gravity not included], rail heights "
                    "track_z_w* [m] (full2d, simplified, rigidbody) and speed_kmh [km/h] "
                    "(metadata or column). "
                    "Write the predicted forces [N] force_ss_z_*, force_ps_z_*, force_wr_z_* "
                    "(and lateral ones where the method gives them) on the same time base. "
                    "Methods: full2d = the paper's 2-D model (Kelvin-Voigt SS forces from "
                    "double integration + 28-DoF sideframe/wheelset model); simplified = eq. (13) "
                    "+ 3-DoF vertical chains; rigidbody = rigid car-body Newton-Euler SS forces + "
                    "the 28-DoF model; equilibrium = rigid car body + sideframe/wheelset "
                    "Newton-Euler from sideframe and axlebox accelerations (no track needed).")
    p.add_argument("run", type=Path, help="input run file (.parquet or .csv)")
    p.add_argument("--method", default="full2d", choices=METHODS,
                   help="inverse method (default full2d)")
    p.add_argument("--load", choices=("loaded", "empty"),
                   help="load state (default: the file's metadata, else loaded)")
    p.add_argument("--out", required=True, type=Path, help="output file (.parquet or .csv)")
    p.add_argument("--integrator", choices=("zhai", "newmark"),
                   help="bogie model integrator (default zhai, the paper's explicit method)")
    p.add_argument("--step-s", type=float,
                   help="largest internal step [s] (default 3.5e-5 zhai, 1e-3 newmark)")
    p.add_argument("--drift", choices=("highpass", "none"),
                   help="drift control of the double integration (default highpass)")
    p.add_argument("--longest-wavelength-m", type=float,
                   help="longest track wavelength kept by the drift high-pass [m] (default 40)")
    p.add_argument("--info", type=Path, help="also write what the method did as JSON here")
    p.set_defaults(func=run)


def run(args) -> int:
    from inverse import invert
    from scenarios.wagon import WagonParameters

    from validation import outputs

    outputs.check([outputs.Output("--out", args.out, outputs.SIGNAL_SUFFIXES),
                   outputs.Output("--info", args.info, outputs.JSON_SUFFIXES)
                   if args.info else None], inputs=[args.run])
    signals = Signals.read(args.run)
    if args.step_s is not None and args.step_s > 0 and len(signals.time) >= 2:
        from validation.resources import check_inverse_step

        check_inverse_step("--step-s", args.step_s, signals.time[-1] - signals.time[0],
                           signals.dt)
    options = {}
    for opt, key in (("integrator", "integrator"), ("step_s", "step"), ("drift", "drift"),
                     ("longest_wavelength_m", "longest_wavelength_m")):
        v = getattr(args, opt)
        if v is not None:
            options[key] = v
    wagon = WagonParameters(load=args.load) if args.load else None
    try:
        result = invert(signals, method=args.method, wagon=wagon, **options)
    except (np.linalg.LinAlgError, FloatingPointError) as exc:
        # numerics that break on an option far outside its useful range (a drift high-pass
        # corner of 1e-8 Hz from --longest-wavelength-m 1e9): name what was given
        given = ", ".join(f"--{k.replace('_', '-')} {v}" for k, v in vars(args).items()
                          if k in ("integrator", "step_s", "drift", "longest_wavelength_m")
                          and v is not None) or "the defaults"
        raise SignalError(f"{args.run}: method {args.method} failed numerically "
                          f"({type(exc).__name__}: {exc}) with {given}: an option is outside "
                          "its useful range") from None
    result.forces.write(args.out)
    if args.info:
        from scenarios.tomlio import atomic_write_bytes

        atomic_write_bytes(args.info, json.dumps(result.info, indent=2, default=str).encode())
    for w in result.warnings:
        print(f"warning: {w}")
    print(f"wrote {args.out} ({len(result.forces.data)} rows, method {args.method}, "
          f"{result.info['wall_s']:.2f} s)")
    return 0
