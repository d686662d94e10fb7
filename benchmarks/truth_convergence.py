"""Convergence of the truth in its time step: the vertical force peaks (wheel-rail, primary,
secondary) of a run at step h against the same run at h/4, for the cases whose peaks the
reports quote.

    python benchmarks/truth_convergence.py [--step-s H ...] [--detail NAME=VALUE ...]
                                           [--case CASE ...]

For each case and step it prints, per force family, the largest change of a channel's maximum
over the largest maximum of the h/4 run, and the same of the minima over the smallest minimum
(``max / min``, %), with the h/4 run's peaks [kN]. Cases as ``benchmarks/forward_speed.py``
names them (``case1``, ``table1@60``, ``case2,wagon.load=empty``); ``--detail`` sets a
``forward.ModelDetail`` field in every run (``--detail wedge_law=bristle``: the other wedge
law). The default step is the run files' (5e-4 s); the goal is every peak within 0.1 %.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from forward_speed import _load_case, _parse_detail  # noqa: E402

CASES = ("case1", "case2", "table1@60", "case2,wagon.load=empty")
GOAL = 1e-3
"""Peaks within 0.1 % of the h/4 run (issue 13)."""


def families():
    """Force family name -> its vertical channels."""
    from scenarios import channels

    return {"WR": channels.FORCE_WR_Z, "PS": channels.FORCE_PS_Z, "SS": channels.FORCE_SS_Z}


def peaks(case: str, step: float | None, factor: float, detail: dict) -> dict:
    """One run of ``case`` at (step or the run's) × factor: per family the channels' maxima
    and minima [N], and the step [s]."""
    from forward import simulate
    from scenarios.runs import load_run

    run = _load_case(case, load_run)
    h = (step or run.solver.step_s) * factor
    run = run.with_changes(**{"solver.step_s": h},
                           **{f"detail.{k}": v for k, v in detail.items()})
    sig = simulate(run)
    out = {"step": h}
    for name, cols in families().items():
        f = sig.data[list(cols)].to_numpy()
        out[name] = (f.max(axis=0), f.min(axis=0))
    return out


def peak_errors(a: dict, ref: dict, family: str) -> tuple[float, float]:
    """(max, min) peak error [1/1] of run ``a`` against ``ref`` for one family: the largest
    change of a channel's maximum over ref's largest maximum, of a minimum over ref's smallest
    minimum."""
    hi, lo = a[family]
    rhi, rlo = ref[family]
    return (float(np.max(np.abs(hi - rhi)) / np.max(rhi)),
            float(np.max(np.abs(lo - rlo)) / np.min(rlo)))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--step-s", type=float, action="append", help="step h [s] (repeatable; "
                   "default the run file's)")
    p.add_argument("--detail", action="append", default=[], metavar="NAME=VALUE")
    p.add_argument("--case", action="append", help=f"cases (default {', '.join(CASES)})")
    args = p.parse_args(argv)
    detail = _parse_detail(p, args.detail)
    worst = 0.0
    print(f"peaks at h against h/4 (max / min, %), detail {detail or 'default'}")
    for case in args.case or CASES:
        for step in args.step_s or [None]:
            run, ref = peaks(case, step, 1.0, detail), peaks(case, step, 0.25, detail)
            cells = []
            for fam in families():
                e = peak_errors(run, ref, fam)
                worst = max(worst, *e)
                cells.append(f"{fam} {100 * e[0]:.3f} / {100 * e[1]:.3f} "
                             f"({ref[fam][0].max() / 1e3:.2f} / {ref[fam][1].min() / 1e3:.2f} kN)")
            print(f"  {case:24s} h = {run['step']:.3g} s: " + "; ".join(cells), flush=True)
    print(f"goal: every peak within {100 * GOAL:.1f} % of h/4: "
          f"{'met' if worst <= GOAL else 'NOT met'} (worst {100 * worst:.3f} %)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
