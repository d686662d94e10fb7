"""``wagon-inverse track``: write (and plot) the rail heights of a case, a class or a run file."""
from __future__ import annotations

import io
import math
import re
from pathlib import Path

from scenarios import runs
from scenarios.errors import ScenarioError
from scenarios.tomlio import atomic_write_bytes
from validation import outputs

TABLE_SUFFIXES = (".csv", ".parquet")


def register(sub) -> None:
    p = sub.add_parser(
        "track", help="write the rail heights of a track (like the paper's Fig. 4)",
        description="Write rail height irregularity [m, positive up] of the left and right rail "
                    "against distance [m] (columns distance_m, left_m, right_m) as CSV or "
                    "Parquet (by the suffix of --out), and optionally a plot (PNG, JPEG, PDF "
                    "or SVG by the suffix of --plot). TRACK is case1, case2, classN (FRA class "
                    "N = 1..6, random, seeded) or a run TOML file.")
    p.add_argument("track", metavar="TRACK", help="case1 | case2 | class1..class6 | FILE.toml")
    p.add_argument("--out", required=True, type=outputs.path_arg, help="output table (.csv or .parquet)")
    p.add_argument("--plot", type=outputs.path_arg, help="also write a plot here (.png/.jpg/.pdf/.svg)")
    p.add_argument("--dx-m", type=float, default=0.05, help="grid spacing [m] (default 0.05)")
    p.add_argument("--length-m", type=float, default=None,
                   help="length of a random classN track [m] (default 500; classN only)")
    p.add_argument("--seed", type=int, default=None,
                   help="seed of a random classN track (default 0; classN only)")
    p.set_defaults(func=run)


def resolve_track(name: str, length_m: float | None = None, seed: int | None = None):
    m = re.fullmatch(r"class([0-9]+)", name)
    if m:
        k = int(m.group(1))
        if not 1 <= k <= 6:
            raise ScenarioError(f"track = {name!r}: FRA class must be 1..6")
        length_m = 500.0 if length_m is None else length_m
        if not (math.isfinite(length_m) and length_m > 0):
            raise ScenarioError(f"--length-m = {length_m!r}: must be a finite number > 0")
        try:
            spec = runs.FraTrackSpec(kind="fra", fra_class=k, length_m=length_m,
                                     seed=0 if seed is None else seed)
        except runs.ValidationError as exc:
            raise runs.format_validation(exc, "track") from None
        return spec.build(), name
    for flag, value in (("--length-m", length_m), ("--seed", seed)):
        if value is not None:
            raise ScenarioError(f"{flag} = {value!r}: applies to a random classN track only, "
                                f"not to {name!r} (its length and shape come from its "
                                "definition)")
    if name in ("case1", "case2") and not Path(name).is_file():
        return runs.DefectTrackSpec(kind=name).build(), name
    cfg = runs.load_any(name)
    base = cfg if isinstance(cfg, runs.RunConfig) else cfg.base
    return base.build_track(), base.name


TRACK_COLUMNS = ("distance_m", "left_m", "right_m")
"""The columns of the table ``track --out`` writes, in order."""


def _is_track_table(path: Path) -> bool:
    """``path`` is a table of :data:`TRACK_COLUMNS` (an earlier ``track --out``)."""
    from scenarios.signals import column_names

    return tuple(column_names(path)) == TRACK_COLUMNS


def run(args) -> int:
    if not (math.isfinite(args.dx_m) and args.dx_m > 0):
        raise ScenarioError(f"--dx-m = {args.dx_m}: must be a finite number > 0")
    source = Path(args.track) if Path(args.track).is_file() else None
    out = outputs.Output("--out", args.out, TABLE_SUFFIXES)
    plot = outputs.Output("--plot", args.plot, outputs.PLOT_SUFFIXES) if args.plot else None
    outputs.check([out, plot], inputs=[source])
    # a rerun replaces its own table and figure; a user's file of that name is kept
    outputs.check_own_output(out, _is_track_table, "track",
                             "its columns are not " + ", ".join(TRACK_COLUMNS))
    if plot is not None:
        from validation.figures import is_own_figure

        outputs.check_own_output(plot, is_own_figure, "track", "not a figure it drew")
    track, label = resolve_track(args.track, args.length_m, args.seed)
    df = track.to_frame(dx=args.dx_m)
    if args.out.suffix.lower() == ".parquet":
        buf = io.BytesIO()
        df.to_parquet(buf, index=False)
        table = buf.getvalue()
    else:
        table = df.to_csv(index=False).encode()
    if args.plot:
        from validation.figures import plot_track

        plot_track(df, label, args.plot)
    atomic_write_bytes(args.out, table)
    print(f"wrote {args.out} ({len(df)} rows, {df.distance_m.iloc[0]:.1f}..."
          f"{df.distance_m.iloc[-1]:.1f} m)")
    return 0
