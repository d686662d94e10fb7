"""``wagon-inverse study``: the studies that explain the reproduction (``validation.studies``)."""
from __future__ import annotations

from validation import outputs, studies


def register(sub) -> None:
    p = sub.add_parser(
        "study", help="paper-assumption truth, wedge stick sweep, twist response, track "
                      "flexibility, Table 1 study",
        description="Run the studies of validation/studies.py and write studies.md, "
                    "studies.json and figures into OUT (built aside, moved into place when "
                    "whole; OUT must be new, empty or written by an earlier study). The full "
                    "set takes long (the Table 1 study alone is 320 runs).")
    p.add_argument("--out", type=outputs.path_arg, required=True, help="output folder")
    p.add_argument("--only", nargs="+", choices=studies.STUDIES, default=list(studies.STUDIES),
                   help="which studies (default: all)")
    p.add_argument("--workers", type=int, default=None, help="processes (default: cores)")
    p.add_argument("--quick", action="store_true", help="fewer points, for a first look")
    p.set_defaults(func=run)


def run(args) -> int:
    # OUT is replaced as a whole: only a folder that a study wrote (stamped), or a new or
    # empty one, never a user's folder or file
    outputs.check([outputs.Output("--out", args.out, folder=True)])
    outputs.check_replaceable("--out", args.out)
    studies.run_studies(args.out, args.only, args.workers, args.quick)
    outputs.stamp(args.out, "study")
    print(f"wrote {args.out / 'studies.md'}")
    return 0
