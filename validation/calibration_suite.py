"""Self-calibration before/after on the robustness suite (``wagon-inverse robustness
--calibrate``).

For each perturbation of a parameter the error hangs on (payload ±5 %, primary roll ×0.3 / ×3 /
none, wedge friction ±30 %, the centre plate's radius 0.15 / 0.21 m, constant wedges: the wedge
type; the nominal wagon and the plate's radius also empty, :data:`EMPTY_ROWS`, whose plates rock
under a fifth of the loaded wagon's load), the perturbed truth runs a
*calibration record*: a Class 3 stretch (:data:`CALIBRATION_TRACK_LENGTH_M` m, track seed :data:`CALIBRATION_TRACK_SEED`, a realisation
the evaluation cases never use) at :data:`CALIBRATION_SPEED_KMH` km/h. The wagon is calibrated
from it (:func:`inverse.calibration.calibrate`) in two ways:

- ``accelerations``: the record's accelerations and speed only (ordinary running, no rails);
  car body, sideframes and axleboxes;
- ``wheel loads``: the same with its wheel–rail forces as an instrumented wheelset would
  measure them (the truth's, with :data:`FORCE_NOISE_FRACTION` of the static wheel load as
  white noise).

Then Case 1 and Case 2 with the same perturbed truth are inverted (``kalman``, the suite's
options) with the nominal wagon (before) and each calibrated wagon with its narrowed band
options (after).
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from scenarios import channels as ch
from scenarios.errors import ScenarioError

EMPTY = ", empty"
"""Suffix of a row run on the empty wagon (its calibration record and cases empty)."""
PLATE_ROWS = ("centre-bowl radius 0.15 m", "centre-bowl radius 0.21 m")
EMPTY_ROWS = tuple(n + EMPTY for n in ("nominal",) + PLATE_ROWS)
"""The rows run on the empty wagon too: the nominal truth (whose plate bears on four rim points,
the inverse's on a ring: its calibrated radius is an effective one) and the plate's radius."""
PERTURBATIONS = ("car-body mass -5 %", "car-body mass +5 %", "primary roll x0.3",
                 "primary roll x3", "primary roll none", "wedge friction -30 %",
                 "wedge friction +30 %") + PLATE_ROWS + ("wedge type constant",) + EMPTY_ROWS
MODEL_FORM_ROWS = ("wedge type constant",)
"""Rows whose truth differs in a model form (the wedge type) rather than a parameter value: left
out of ``worst``, the parameter rows' worst, and gated on their own; so are
:data:`EMPTY_ROWS` (``worst_empty``: the empty wagon's Case 2 is a few per cent off even
nominal, ``inverse/README.md``, The empty wagon)."""
CALIBRATION_SPEED_KMH = 60.0
CALIBRATION_TRACK_SEED = 11
CALIBRATION_TRACK_LENGTH_M = 150.0
FORCE_NOISE_FRACTION = 0.01
MODES = ("accelerations", "wheel loads")
METHOD = "kalman"


def calibration_run(load: str = "loaded"):
    from scenarios.runs import load_sweep

    return load_sweep("table1").base.with_changes(**{
        "track.seed": CALIBRATION_TRACK_SEED, "track.length_m": CALIBRATION_TRACK_LENGTH_M,
        "speed_kmh": CALIBRATION_SPEED_KMH, "name": "calibration", "wagon.load": load})


def _row(name: str) -> tuple[str, str]:
    """(the robustness suite's perturbation, the load state) of a row of :data:`PERTURBATIONS`."""
    if name.endswith(EMPTY):
        return name[:-len(EMPTY)], "empty"
    return name, "loaded"


def record(truth, with_forces: bool, q0: float, seed: int = 7):
    """What a calibration record carries: the accelerations (and speed, load), with the
    wheel–rail forces (noisy) if ``with_forces``."""
    from validation import pipeline

    rec = pipeline.measured_inputs(truth)
    rec.data = rec.data.drop(columns=[c for c in ch.TRACK_Z if c in rec.data.columns])
    if with_forces:
        rng = np.random.default_rng(seed)
        for c in ch.FORCE_WR_Z:
            f = truth[c]
            rec.data[c] = f + FORCE_NOISE_FRACTION * q0 * rng.standard_normal(len(f))
    return rec


def run_job(name: str) -> dict[str, Any]:
    """One perturbation: its calibration record, both calibrations, Case 1 and 2 before and
    after."""
    import logging

    import inverse
    from inverse import calibration
    from scenarios.runs import load_run
    from scenarios.wagon import WagonParameters
    from validation import metrics, pipeline, robustness

    logging.getLogger("inverse").setLevel(logging.ERROR)
    base, load = _row(name)
    p = next((q for q in robustness.PERTURBATIONS if q.name == base), None)
    if p is None:
        raise ScenarioError(f"calibration suite: perturbation {name!r} unknown")
    method, options = robustness.METHODS[METHOD]
    crun = calibration_run(load)
    truth_w = robustness.truth_wagon(crun, p)
    ctruth = robustness._simulate(crun, truth_w, p.detail)
    nominal = WagonParameters().with_load(crun.wagon.load)
    out: dict[str, Any] = {"estimates": {}}
    wagons = {"before": (nominal, options)}
    for mode in MODES:
        rec = record(ctruth, mode == "wheel loads", truth_w.static_wheel_load)
        # the calibration run uses every sensor it has (kalman's default: the axleboxes too,
        # which measure the wheelset rolls the primary roll moment acts on)
        try:
            cal = calibration.calibrate([rec], nominal, rails="none")
        except robustness.CELL_ERRORS as exc:
            # a calibration that fails is that mode's cells, not the end of the suite
            out["estimates"][mode] = {}
            out[mode] = {"error": f"calibration: {exc}"}
            continue
        # the calibrated wagon with its narrowed bands (as invert --wagon uses it)
        wagons[mode] = (cal.wagon, {**options, **cal.band_options()})
        out["estimates"][mode] = {k: e.to_dict() for k, e in cal.estimates.items()}
        out.setdefault("wedge_type", {})[mode] = cal.criteria["wedge_type"]
    for case in ("case1", "case2"):
        run = load_run(case).with_changes(**{"wagon.load": load})
        w = robustness.truth_wagon(run, p)
        truth = robustness._simulate(run, w, p.detail)
        measured = pipeline.measured_inputs(truth)
        q0 = w.static_wheel_load
        for key, (wagon, opts) in wagons.items():
            try:
                res = inverse.invert(measured, method=method,
                                     wagon=wagon.with_load(run.wagon.load), **opts)
                s = metrics.summarise(metrics.compare(truth, res.forces,
                                                      skip_s=robustness.SKIP_S, q0=q0))
            except robustness.CELL_ERRORS as exc:
                out.setdefault(key, {})["error"] = f"{case}: {exc}"
                continue
            out.setdefault(key, {})[f"{case}_wr"] = s["wr_peak_error_max"]
            out[key][f"{case}_coverage95"] = s.get("wr_coverage95_min")
    return {"name": name, **out}


def selected(names=None) -> list[str]:
    """The rows of :data:`PERTURBATIONS` among ``names`` (None: all; a row named runs its empty
    wagon's row too, where there is one); none: a one-line error."""
    todo = [n for n in PERTURBATIONS if names is None or _row(n)[0] in names]
    if not todo:
        raise ScenarioError("calibration suite: none of the rows named is calibrated (rows: "
                            + ", ".join(PERTURBATIONS) + ")")
    return todo


def run(workers: int | None = None, progress: bool | None = None,
        names=None) -> dict[str, Any]:
    """Every perturbation of :data:`PERTURBATIONS` (``names``: those of them named only):
    metrics ``rows`` (name → before, after per mode, estimates, the wedge type's verdict) and
    ``worst`` (each column's worst over the loaded wagon's parameter rows: all but
    :data:`MODEL_FORM_ROWS` and :data:`EMPTY_ROWS`; those of the empty rows prefixed
    ``empty_``)."""
    from validation.engine import map_unordered

    todo = selected(names)
    rows: dict[str, Any] = {}
    for _i, res in map_unordered(run_job, todo, workers=workers,
                                 desc="calibration", progress=progress,
                                 preload=("inverse", "forward")):
        rows[res.pop("name")] = res
    rows = {n: rows[n] for n in todo}
    worst: dict[str, float] = {}
    for prefix, chosen in (("", lambda n: n not in MODEL_FORM_ROWS + EMPTY_ROWS),
                           ("empty_", lambda n: n in EMPTY_ROWS)):
        for key in ("before",) + MODES:
            for col in ("case1_wr", "case2_wr"):
                vals = [r[key][col] for n, r in rows.items()
                        if r.get(key, {}).get(col) is not None and chosen(n)]
                if vals:
                    worst[f"{prefix}{col}_{key.replace(' ', '_')}"] = max(vals)
    return {"method": METHOD, "record": {
        "track": f"FRA class 3, seed {CALIBRATION_TRACK_SEED}, {CALIBRATION_TRACK_LENGTH_M:g} m",
        "speed_kmh": CALIBRATION_SPEED_KMH, "force_noise_fraction": FORCE_NOISE_FRACTION},
        "rows": rows, "worst": worst}


def _pct(x) -> str:
    return "–" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{100 * x:.2f} %"


def _est(est: dict, wedge: dict | None = None) -> str:
    cells = []
    if wedge is not None:
        other = "constant" if wedge["nominal"] == "variable" else "variable"
        cells.append(f"wedge type {wedge['chosen']} (Δln p {wedge['log_evidence_ratio']:+.0f} "
                     f"for {other})")
    for name, e in est.items():
        short = {"carbody_mass": "mass", "primary_roll_stiffness": "roll",
                 "wedge_friction_ratio": "wedge", "centre_bowl_radius": "plate"}[name]
        if e["identified"] and e.get("limit_factor") is not None:
            cells.append(f"{short} ×{e['factor']:.3g} (at its bound; 2σ limit "
                         f"×{e['limit_factor']:.2g})")
        elif e["identified"]:
            cells.append(f"{short} ×{e['factor']:.3g} ± {100 * e['se_relative']:.1f} %")
        else:
            cells.append(f"{short} –")
    return ", ".join(cells)


def render(c: dict) -> str:
    r = c["record"]
    lines = ["## Self-calibration before/after", "",
             f"Method {c['method']}. Calibration record: the perturbed truth on {r['track']} at "
             f"{r['speed_kmh']:g} km/h (not an evaluation case); 'accelerations': its "
             "accelerations and speed only; 'wheel loads': with its wheel-rail forces "
             f"(noise {100 * r['force_noise_fraction']:g} % of Q0). Estimates: factor ± "
             "standard error; – not identified (left nominal); the wedge type chosen from the "
             "record (Δln p: log-evidence ratio, likelihood and friction-level prior, of the "
             "other type over the nominal variable). Columns: worst WR peak error.",
             "", "| perturbation | Case 1 before | Case 2 before | Case 1 after (acc.) | "
             "Case 2 after (acc.) | estimates (acc.) | Case 1 after (wheel loads) | "
             "Case 2 after (wheel loads) | estimates (wheel loads) |", "|" + "---|" * 9]
    failed = []
    for name, row in c["rows"].items():
        b, a, f = (row.get(k, {}) for k in ("before",) + MODES)
        wedge = row.get("wedge_type", {})
        est = row.get("estimates", {})
        lines.append(f"| {name} | {_pct(b.get('case1_wr'))} | {_pct(b.get('case2_wr'))} | "
                     f"{_pct(a.get('case1_wr'))} | {_pct(a.get('case2_wr'))} | "
                     f"{_est(est.get('accelerations', {}), wedge.get('accelerations'))} | "
                     f"{_pct(f.get('case1_wr'))} | {_pct(f.get('case2_wr'))} | "
                     f"{_est(est.get('wheel loads', {}), wedge.get('wheel loads'))} |")
        failed += [f"- failed: {name}, {k}: {row[k]['error']}" for k in ("before",) + MODES
                   if "error" in row.get(k, {})]
    lines += [""] + failed if failed else []
    lines += ["", "Worst over the parameter rows: " + ", ".join(f"{k} {_pct(v)}"
                                                      for k, v in c["worst"].items()), ""]
    return "\n".join(lines)

