"""Band calibration over an ensemble of wagons (``wagon-inverse robustness --ensemble N``).

A band that carries the uncertainty of a parameter cannot be checked on one wagon: on that
wagon the parameter's error is one offset for the whole record, so the band over-covers where
the wagon has the nominal value and under-covers where it is off by two sigma (the robustness
rows). What a 95 % band claims is a statement over the wagons it may be fitted to: of all the
wagons whose parameters lie as the band states (``inverse.methods.kalman.BandOptions``), 95 %
of the true wheel loads lie inside it. This module checks that claim directly: ``members``
wagons are drawn from exactly those stated distributions (the same defaults the band uses, read
from the method's options, not restated here), each truth runs the cases, and the nominal
wagon inverts them. The coverage of the true WR forces is pooled over every sample of every
wheel, case and member; per case, per wheel and per member it is reported too.

Draws, one standard deviation each as the band states it:
- primary roll stiffness: log-normal, factor ``band_primary_roll_factor`` per sigma;
- wedge friction, nest vertical stiffness, car-body mass (payload; its inertias alike):
  normal relative changes (wedge friction kept above 0.2 of nominal);
- the centre plate's rim radius (the truth's ``forward.detail`` value, four rim points):
  normal relative change ``band_centre_bowl_radius``, drawn from a stream of its own (the
  other draws stay those of the members before it was drawn);
- speed: the inverse is told the true speed times a normal relative error;
- each of the four car-body vertical accelerometers: off its spot by a normal dx and dy (its
  signal the rigid car body's acceleration there).
"""
from __future__ import annotations

import dataclasses
import logging
import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from scenarios import channels as ch
from scenarios.errors import ScenarioError
from scenarios.wagon import WagonParameters

log = logging.getLogger(__name__)

CASES = ("case1", "case2", "class3_40", "class3_80")
"""The ensemble's cases: Case 1, Case 2 (60 km/h) and the quick suite's 150 m Class 3 track at
40 and 80 km/h, loaded."""

MAX_MEMBERS = 500
"""The most wagons an ensemble draws: each is a truth run and an inversion on every one of
:data:`CASES`, so 500 wagons are 2000 runs, the most a ``dataset`` sweep starts
(:data:`validation.resources.MAX_SWEEP_RUNS`). The pooled coverage's bootstrap interval is
already narrow at a few dozen wagons; more only costs hours."""

DEFAULT_SEED = 2026
GOAL = (0.90, 0.98)
"""Issue goal for the pooled coverage of the 95 % band."""


@dataclass(frozen=True)
class Member:
    """One wagon of the ensemble: what its truth has (factors on the nominal), what the
    inverse is told of the speed, and where its car-body accelerometers sit."""

    index: int
    primary_roll_factor: float
    wedge_friction_factor: float
    nest_stiffness_factor: float
    carbody_mass_factor: float
    speed_factor: float
    sensor_offsets_m: tuple[tuple[float, float], ...]   # (dx, dy) per BOGIE_SIDES sensor
    centre_bowl_radius_factor: float = 1.0

    def as_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


def stated_sigmas() -> dict[str, float]:
    """The band's stated one-sigma uncertainties: the defaults of ``kalman``'s band options."""
    from inverse.methods.kalman import BandOptions

    return {f.name: float(f.default) for f in dataclasses.fields(BandOptions)}


def check_members(n: int, where: str = "ensemble members") -> None:
    """Refuse an ensemble of more than :data:`MAX_MEMBERS` wagons before any run."""
    if isinstance(n, int) and n > MAX_MEMBERS:
        raise ScenarioError(f"{where} {n}: at most {MAX_MEMBERS} wagons ({len(CASES)} truth "
                            f"runs each: {MAX_MEMBERS * len(CASES)} runs, dataset's limit)")


def draw_members(n: int, seed: int = DEFAULT_SEED) -> list[Member]:
    """``n`` wagons drawn from the band's stated distributions (module docstring)."""
    if not isinstance(n, int) or n < 1:
        raise ScenarioError(f"ensemble members {n!r}: must be a whole number >= 1")
    s = stated_sigmas()
    rng = np.random.default_rng(seed)
    plate = np.random.default_rng([seed, 1]).standard_normal(n)
    out = []
    for i in range(n):
        z = rng.standard_normal(5)
        offs = rng.standard_normal((len(ch.BOGIE_SIDES), 2)) * s["band_sensor_position_m"]
        out.append(Member(
            index=i,
            primary_roll_factor=float(s["band_primary_roll_factor"] ** z[0]),
            wedge_friction_factor=float(max(1.0 + s["band_wedge_friction"] * z[1], 0.2)),
            nest_stiffness_factor=float(1.0 + s["band_nest_stiffness"] * z[2]),
            carbody_mass_factor=float(1.0 + s["band_carbody_mass"] * z[3]),
            speed_factor=float(1.0 + s["band_speed"] * z[4]),
            sensor_offsets_m=tuple((float(dx), float(dy)) for dx, dy in offs),
            centre_bowl_radius_factor=float(max(1.0 + s["band_centre_bowl_radius"] * plate[i],
                                                0.2))))
    return out


def cases_of(kinds=None) -> tuple[str, ...]:
    """The ensemble's cases among the robustness suite's ``kinds`` (``--case``; None: all):
    case1, case2, class3 (at 40 and 80 km/h); the empty wagon's are not in the ensemble."""
    if kinds is None:
        return CASES
    out = tuple(k for k in CASES if k in kinds or (k.startswith("class3_") and "class3" in kinds))
    if not out:
        raise ScenarioError(f"robustness --ensemble with --case {', '.join(kinds)}: the ensemble "
                            "runs the loaded case1, case2 and class3 only")
    return out


def _case(key: str):
    from validation import robustness as rb

    if key in ("case1", "case2"):
        return rb.Case(key)
    speed = float(key.split("_")[1])
    return rb.Case("class3", speed_kmh=speed, track_length_m=rb.QUICK_CLASS3_LENGTH_M)


def _plate_detail(member: Member) -> dict[str, float]:
    """The truth's model detail of the member's centre plate (none: the default plate)."""
    if member.centre_bowl_radius_factor == 1.0:
        return {}
    from forward.detail import ModelDetail

    return {"centre_bowl_radius": ModelDetail().centre_bowl_radius
            * member.centre_bowl_radius_factor}


def run_member_case(job: tuple[Member, str, dict | None]) -> dict[str, Any]:
    """One member's truth on one case, inverted with the nominal wagon (``kalman``, car body
    and sideframes only, default options): per WR wheel the samples inside the 95 % band."""
    import inverse
    from validation import metrics, pipeline
    from validation import robustness as rb

    member, key, nominal_dict = job
    logging.getLogger("inverse").setLevel(logging.ERROR)
    case = _case(key)
    run = case.run()
    p = rb.Perturbation(
        f"member {member.index}", "ensemble",
        scales={"primary_roll_stiffness": member.primary_roll_factor,
                "wedge_friction_ratio": member.wedge_friction_factor,
                "nest_vertical_stiffness": member.nest_stiffness_factor},
        carbody_mass=member.carbody_mass_factor)
    wagon = rb.truth_wagon(run, p)
    nominal = (WagonParameters.from_dict(nominal_dict) if nominal_dict
               else WagonParameters().with_load(run.wagon.load))
    out: dict[str, Any] = {"member": member.index, "case": key}
    t0 = time.perf_counter()
    try:
        truth = rb._simulate(run, wagon, _plate_detail(member))
        measured = pipeline.measured_inputs(
            dataclasses.replace(run.build_sensors(), seed=1 + member.index).apply(truth))
        measured = rb.moved_sensors(measured, wagon,
                                    dict(zip(ch.BOGIE_SIDES, member.sensor_offsets_m)))
        measured.meta["speed_kmh"] = measured.meta["speed_kmh"] * member.speed_factor
        method, options = rb.METHODS["kalman"]
        res = inverse.invert(measured, method=method, wagon=nominal, **options)
        rows = metrics.compare(truth, res.forces, skip_s=rb.SKIP_S,
                               q0=wagon.static_wheel_load)
    except rb.CELL_ERRORS as exc:
        out["error"] = str(exc)
        return out
    t = truth.time
    mask = t >= t[0] + rb.SKIP_S
    n = int(mask.sum())
    out["wheels"] = {c[len("force_wr_z_"):]: {"covered": int(round(rows[c]["coverage95"] * n)),
                                              "samples": n,
                                              "peak_error": max(abs(rows[c]["err_min"]),
                                                                abs(rows[c]["err_max"]))}
                     for c in ch.FORCE_WR_Z if c in rows and "coverage95" in rows[c]}
    out["wall_s"] = time.perf_counter() - t0
    return out


BOOTSTRAP = 2000
"""Resamples of the members for the pooled coverage's interval."""


def bootstrap_interval(results: list[dict], indices: list[int], level: float = 0.90,
                       seed: int = 0) -> tuple[float, float]:
    """Interval of the pooled coverage over resamples of the members (with replacement): a
    member's parameter error is one offset for all its samples, so the members, not the
    samples, are the independent draws (24 members give about ±4 points)."""
    cov = np.zeros(len(indices))
    tot = np.zeros(len(indices))
    where = {k: i for i, k in enumerate(indices)}
    for r in results:
        i = where[r["member"]]
        for w in r["wheels"].values():
            cov[i] += w["covered"]
            tot[i] += w["samples"]
    keep = tot > 0
    cov, tot = cov[keep], tot[keep]
    if not len(tot):
        return math.nan, math.nan
    rng = np.random.default_rng(seed)
    pick = rng.integers(0, len(tot), size=(BOOTSTRAP, len(tot)))
    stats = cov[pick].sum(axis=1) / tot[pick].sum(axis=1)
    a = (1.0 - level) / 2.0
    return float(np.quantile(stats, a)), float(np.quantile(stats, 1.0 - a))


def collect(members: list[Member], results: list[dict], seed: int) -> dict[str, Any]:
    """Pooled, per-case, per-wheel and per-member coverage of the 95 % band."""
    ok = [r for r in results if "wheels" in r]
    failed = [{"member": r["member"], "case": r["case"], "error": r["error"]}
              for r in results if "error" in r]

    def pooled(rs, wheel=None):
        c = sum(w["covered"] for r in rs for k, w in r["wheels"].items()
                if wheel is None or k == wheel)
        s = sum(w["samples"] for r in rs for k, w in r["wheels"].items()
                if wheel is None or k == wheel)
        return c / s if s else math.nan

    cases = sorted({r["case"] for r in ok}, key=CASES.index)
    per_case = {k: pooled([r for r in ok if r["case"] == k]) for k in cases}
    wheels = sorted({w for r in ok for w in r["wheels"]})
    per_wheel = {f"{k}/{w}": pooled([r for r in ok if r["case"] == k], w)
                 for k in cases for w in wheels}
    per_member = {str(m.index): pooled([r for r in ok if r["member"] == m.index])
                  for m in members}
    finite = [v for v in per_member.values() if not math.isnan(v)]
    lo, hi = bootstrap_interval(ok, [mem.index for mem in members])
    m = {"members": len(members), "seed": seed, "cases": cases,
         "stated_sigmas": stated_sigmas(),
         "coverage95": pooled(ok),
         "coverage95_interval90": [lo, hi],
         "coverage95_case": per_case,
         "coverage95_case_wheel_min": min(per_wheel.values()) if per_wheel else math.nan,
         "coverage95_case_wheel_max": max(per_wheel.values()) if per_wheel else math.nan,
         "coverage95_member_min": min(finite) if finite else math.nan,
         "coverage95_member_median": float(np.median(finite)) if finite else math.nan,
         "coverage95_member_max": max(finite) if finite else math.nan,
         "per_wheel": per_wheel,
         "per_member": [{**mem.as_dict(), "coverage95": per_member[str(mem.index)],
                         "wr_peak_error_max": max(
                             (w["peak_error"] for r in ok if r["member"] == mem.index
                              for w in r["wheels"].values()), default=math.nan)}
                        for mem in members],
         "failed": failed, "goal": list(GOAL)}
    return m


def run(members: int, seed: int = DEFAULT_SEED, workers: int | None = None,
        progress: bool | None = None, nominal: WagonParameters | None = None,
        cases=CASES) -> dict[str, Any]:
    """Draw ``members`` wagons, run and invert each on ``cases``; the metrics of
    :func:`collect` (``robustness.json``'s ``ensemble``)."""
    from validation.engine import map_unordered

    unknown = [k for k in cases if k not in CASES]
    if unknown:
        raise ScenarioError(f"ensemble case {unknown[0]!r}: unknown; cases: {', '.join(CASES)}")
    check_members(members)
    mems = draw_members(members, seed)
    todo = [(m, k, nominal.with_load("loaded").to_dict() if nominal is not None else None)
            for m in mems for k in cases]
    # longest first (the Class 3 track at 40 km/h)
    todo.sort(key=lambda j: j[1] != "class3_40")
    results = [r for _, r in map_unordered(run_member_case, todo, workers=workers,
                                           desc="ensemble", progress=progress,
                                           preload=("inverse", "forward"))]
    return collect(mems, results, seed)


def render(m: dict) -> str:
    """The ensemble section of ``robustness.md``."""
    lo, hi = m["goal"]
    lines = ["## Band calibration over an ensemble of wagons", "",
             f"{m['members']} wagons drawn from the band's stated one-sigma uncertainties "
             f"(seed {m['seed']}: " + ", ".join(f"{k[5:]} {v:g}"
                                                for k, v in m["stated_sigmas"].items())
             + "; primary roll log-normal, the others normal; each car-body accelerometer "
             "off its spot by its own dx, dy), each on " + ", ".join(m["cases"])
             + ", inverted with the nominal wagon (kalman, car body + sideframes). Fraction of "
             "the true WR forces inside the 95 % band:", "",
             "| pooled (90 % interval over the members) | " + " | ".join(m["cases"])
             + " | worst case/wheel | members: min, median, max |",
             "|---|" + "---|" * len(m["cases"]) + "---|---|",
             f"| {100 * m['coverage95']:.1f} % ({100 * m['coverage95_interval90'][0]:.1f}–"
             f"{100 * m['coverage95_interval90'][1]:.1f} %) | "
             + " | ".join(f"{100 * m['coverage95_case'][k]:.1f} %" for k in m["cases"])
             + f" | {100 * m['coverage95_case_wheel_min']:.1f} % | "
             f"{100 * m['coverage95_member_min']:.1f}, "
             f"{100 * m['coverage95_member_median']:.1f}, "
             f"{100 * m['coverage95_member_max']:.1f} % |", "",
             f"Goal: pooled {100 * lo:.0f}–{100 * hi:.0f} %."]
    worst = sorted(m["per_member"], key=lambda r: r["coverage95"])[:3]
    lines += ["", "Least covered members: " + "; ".join(
        f"#{r['index']} {100 * r['coverage95']:.1f} % (primary roll ×{r['primary_roll_factor']:.2f}, "
        f"wedge ×{r['wedge_friction_factor']:.2f}, nest ×{r['nest_stiffness_factor']:.3f}, "
        f"payload ×{r['carbody_mass_factor']:.3f}, plate ×{r['centre_bowl_radius_factor']:.3f}, "
        f"speed ×{r['speed_factor']:.3f}; worst WR "
        f"peak error {100 * r['wr_peak_error_max']:.1f} %)" for r in worst), ""]
    lines += [f"- failed: member {f['member']}, {f['case']}: {f['error']}" for f in m["failed"]]
    return "\n".join(lines) + "\n"
