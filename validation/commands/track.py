"""``wagon-inverse track``: write (and plot) the rail heights of a case, a class or a run file."""
from __future__ import annotations

import re
from pathlib import Path

from scenarios import runs
from scenarios.errors import ScenarioError
from scenarios.tomlio import atomic_write_bytes


def register(sub) -> None:
    p = sub.add_parser(
        "track", help="write the rail heights of a track (like the paper's Fig. 4)",
        description="Write rail height irregularity [m, positive up] of the left and right rail "
                    "against distance [m] as CSV (distance_m, left_m, right_m), and optionally a "
                    "plot. TRACK is case1, case2, classN (FRA class N = 1..6, random, seeded) "
                    "or a run TOML file.")
    p.add_argument("track", metavar="TRACK", help="case1 | case2 | class1..class6 | FILE.toml")
    p.add_argument("--out", required=True, type=Path, help="output CSV path")
    p.add_argument("--plot", type=Path, help="also write a PNG plot here")
    p.add_argument("--dx-m", type=float, default=0.05, help="grid spacing [m] (default 0.05)")
    p.add_argument("--length-m", type=float, default=500.0,
                   help="length of a random classN track [m] (default 500)")
    p.add_argument("--seed", type=int, default=0, help="seed of a random classN track")
    p.set_defaults(func=run)


def resolve_track(name: str, length_m: float = 500.0, seed: int = 0):
    m = re.fullmatch(r"class([0-9]+)", name)
    if m:
        spec = runs.FraTrackSpec(kind="fra", fra_class=1, length_m=length_m, seed=seed)
        k = int(m.group(1))
        if not 1 <= k <= 6:
            raise ScenarioError(f"track = {name!r}: FRA class must be 1..6")
        spec = spec.model_copy(update={"fra_class": k})
        return spec.build(), name
    if name in ("case1", "case2") and not Path(name).is_file():
        return runs.DefectTrackSpec(kind=name).build(), name
    cfg = runs.load_any(name)
    base = cfg if isinstance(cfg, runs.RunConfig) else cfg.base
    return base.build_track(), base.name


def run(args) -> int:
    if not (args.dx_m > 0):
        raise ScenarioError(f"--dx-m = {args.dx_m}: must be > 0")
    track, label = resolve_track(args.track, args.length_m, args.seed)
    df = track.to_frame(dx=args.dx_m)
    if args.plot:
        from validation.figures import plot_track

        plot_track(df, label, args.plot)
    atomic_write_bytes(args.out, df.to_csv(index=False).encode())
    print(f"wrote {args.out} ({len(df)} rows, {df.distance_m.iloc[0]:.1f}..."
          f"{df.distance_m.iloc[-1]:.1f} m)")
    return 0
