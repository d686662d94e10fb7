"""The accuracy table of ``inverse/README.md`` ("Accuracy on the truth model"): every method and
its main variants on the noise-free truth of Case 1 and Case 2 (loaded, 60 km/h, or
``--speed``), printed as the README's markdown rows.

Each cell: worst peak error over the wheels / nests of that group (of the minimum and of the
maximum, ``validation.metrics``) and, in brackets, the worst time-history error
RMS(pred − true) / RMS(true − mean). The truth is simulated with the forward model's default
detail (the elasto-plastic wedges); the commit it ran at is printed under the table.

Usage: ``python benchmarks/accuracy_table.py [--speed 60] [--load loaded]``
"""
from __future__ import annotations

import argparse
import logging
import subprocess
from pathlib import Path

import numpy as np

import forward
import inverse
from scenarios import channels as ch
from scenarios.runs import load_run
from validation.pipeline import measured_inputs

ROWS = (
    ("`rigidbody`", "rigidbody", {}),
    ("`rigidbody`, Newmark 1 ms", "rigidbody", {"integrator": "newmark", "step_s": 1e-3}),
    ("`rigidbody`, `warp=\"elastic\"`", "rigidbody", {"warp": "elastic"}),
    ("`rigidbody`, `primary_roll=False`", "rigidbody", {"primary_roll": False}),
    ("`rigidbody`, `gravity_roll=False`", "rigidbody", {"gravity_roll": False}),
    ("`kalman` (no rails; axleboxes)", "kalman", {}),
    ("`kalman`, car body + sideframes only", "kalman", {"axlebox": False}),
    ("`equilibrium`", "equilibrium", {}),
    ("`full2d`", "full2d", {}),
    ("`full2d`, Newmark 1 ms", "full2d", {"integrator": "newmark", "step_s": 1e-3}),
    ("`simplified` (as printed)", "simplified", {}),
    ("`simplified_nominal`", "simplified_nominal", {}),
)
"""(label, method, options) of each row."""

GROUPS = (("SS", ch.FORCE_SS_Z), ("PS", ch.FORCE_PS_Z), ("WR", ch.FORCE_WR_Z))


def cell(truth, pred, names) -> str:
    peak = max(max(abs((pred[n].min() - truth[n].min()) / truth[n].min()),
                   abs((pred[n].max() - truth[n].max()) / truth[n].max())) for n in names)
    hist = max(float(np.sqrt(np.mean((pred[n] - truth[n]) ** 2)) / np.std(truth[n]))
               for n in names)
    return f"{100 * peak:.2f} % ({100 * hist:.0f} %)"


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--speed", type=float, default=60.0, help="km/h")
    ap.add_argument("--load", default="loaded", choices=("loaded", "empty"))
    args = ap.parse_args(argv)
    logging.getLogger("inverse").setLevel(logging.ERROR)
    runs = {}
    for case in ("case1", "case2"):
        run = load_run(case).with_changes(**{"speed_kmh": args.speed, "wagon.load": args.load})
        truth = forward.simulate(run)
        runs[case] = (truth, measured_inputs(truth))
    head = [f"{c} {g}" for c in ("Case 1", "Case 2") for g, _ in GROUPS]
    print("| method | " + " | ".join(head) + " |")
    print("|---|" + "---|" * len(head))
    for label, method, options in ROWS:
        cells = []
        for case in ("case1", "case2"):
            truth, measured = runs[case]
            pred = inverse.invert(measured, method, diverged="warn", **options).forces
            cells += [cell(truth, pred, names) for _, names in GROUPS]
        print(f"| {label} | " + " | ".join(cells) + " |", flush=True)
    try:
        rev = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                             text=True, cwd=Path(__file__).parent, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        rev = "unknown"
    print(f"\n(Truth model's default detail, {args.load} wagon at {args.speed:g} km/h; "
          f"commit {rev}.)")


if __name__ == "__main__":
    main()
