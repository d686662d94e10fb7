"""``wagon-inverse reproduce``: the paper's comparisons end to end."""
from __future__ import annotations

import time
from pathlib import Path

from scenarios.errors import ScenarioError
from validation import interrupts, outputs
from validation.pipeline import METHODS


def register(sub) -> None:
    p = sub.add_parser(
        "reproduce", help="reproduce the paper's Case 1, Case 2 and Table 1 comparisons",
        description="Simulate Case 1 and Case 2 (loaded, 60 km/h) and the Table 1 sweep (FRA "
                    "Class 3, 10...80 km/h) with the truth model, invert the noise-free "
                    "accelerations with every method, and write report.md, the figures (PNG) "
                    "and metrics.json into OUT. Forces in kN in the report, N in files. OUT "
                    "must be new, empty or an earlier reproduction's folder (stamped): nothing "
                    "else is replaced. Without a terminal, one line per finished run on stderr.")
    p.add_argument("--out", type=outputs.path_arg, default=Path("results"),
                   help="output folder (default results), replaced as a whole when complete")
    p.add_argument("--quick", action="store_true",
                   help="Table 1 at 40-80 km/h only, the speeds the gate holds (for CI); "
                        "the README gives a measured time, and every run prints its own")
    p.add_argument("--workers", type=int, default=None, help="parallel runs (default: all cores)")
    p.add_argument("--keep-runs", action="store_true",
                   help="keep every run's files in OUT/runs (default: those the figures need)")
    p.add_argument("--studies", type=Path, default=None, metavar="DIR",
                   help="take the Table 1 study from DIR, a folder `wagon-inverse study` "
                        "wrote (default: its quick form in a full reproduction, none with "
                        "--quick)")
    p.add_argument("--methods", default=",".join(METHODS),
                   help=f"comma-separated inverse methods (default {','.join(METHODS)})")
    p.set_defaults(func=run)


def run(args) -> int:
    from validation.reproduce import reproduce

    if args.workers is not None and args.workers < 1:
        raise ScenarioError(f"--workers = {args.workers}: must be >= 1")
    methods = tuple(m.strip() for m in args.methods.split(",") if m.strip())
    if not methods:
        raise ScenarioError("--methods: give at least one method")
    from validation.pipeline import known_methods

    known = known_methods()
    bad = [m for m in methods if m not in known]
    if bad:
        raise ScenarioError(f"--methods: unknown method {bad[0]!r}; known: {known}")
    t0 = time.perf_counter()
    with interrupts.sigterm_stops():
        m = reproduce(args.out, quick=args.quick, workers=args.workers, methods=methods,
                      keep_runs=args.keep_runs, studies_from=args.studies)
    print(f"wrote {args.out}/report.md, metrics.json and figures in {time.perf_counter() - t0:.0f} s")
    for name in ("case1", "case2"):
        for meth, v in m["cases"][name]["methods"].items():
            s = v["summary"]
            print(f"  {name} {meth:<12} WR peak error {100 * s['wr_peak_error_max']:.2f} %"
                  + (f", PS {100 * s['ps_peak_error_max']:.2f} %" if "ps_peak_error_max" in s else ""))
    for meth, tab in m["table1"]["methods"].items():
        print(f"  table1 {meth:<12} WU error average {100 * tab['error_avg']:.1f} %")
    for case, by_truth in m["studies"]["paper_assumption"]["errors"].items():
        e = by_truth["kelvin_voigt"]["full2d"]
        print(f"  paper-assumption truth {case} full2d WR peak error "
              f"{100 * e['wr_peak_error_max']:.2f} %, PS {100 * e['ps_peak_error_max']:.2f} %")
    print("  studies wall " + ", ".join(f"{k} {v:.0f} s"
                                        for k, v in m["studies"]["wall_s"].items()))
    return 0
