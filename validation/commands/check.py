"""``wagon-inverse check``: the CI gate on a metrics file."""
from __future__ import annotations

from validation import gate, outputs


def register(sub) -> None:
    p = sub.add_parser(
        "check", help="exit 0 if every limit of thresholds.toml holds, 1 otherwise",
        description="Check the metrics.json that 'reproduce' writes against the limits of "
                    "validation/thresholds.toml (relative peak errors as fractions: 0.018 = "
                    "1.8 percent). Lists every violated limit with its value (a metric missing "
                    "from the file violates its limit; a thresholds file none of whose "
                    "metrics is in the file is refused, exit 2). (The JSON of "
                    "'compare --json' describes one pair of files, not the reproduction: it is "
                    "refused.)")
    p.add_argument("metrics", type=outputs.path_arg, help="metrics.json written by 'reproduce'")
    p.add_argument("--thresholds", type=outputs.path_arg, default=gate.DEFAULT_THRESHOLDS,
                   help="limits file (default: validation/thresholds.toml)")
    p.set_defaults(func=run)


def run(args) -> int:
    limits = gate.load_thresholds(args.thresholds)
    metrics = gate.read_metrics(args.metrics)
    gate.check_applies(metrics, limits, args.metrics, args.thresholds)
    bad = gate.check(metrics, limits)
    if bad:
        print(f"{len(bad)} of {len(limits)} limits violated:")
        for line in bad:
            print(f"  FAIL {line}")
        return 1
    print(f"all {len(limits)} limits hold")
    return 0
