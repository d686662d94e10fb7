"""Studies that explain the reproduction (issue 12): heavier than ``reproduce``, run by
``wagon-inverse study``; each returns a plain dict (JSON) and a Markdown section.

- :func:`paper_assumption` — Case 1 and Case 2 on the truth as built (friction wedges) and on
  the paper-assumption truth (``detail.secondary = "kelvin_voigt"``: the inverse's own linear
  nest spring and viscous damper, the bolster held to the car body);
- :func:`wedge_sweep` — between the two: wedge friction μ_w and stick stiffness, the fraction
  of time each wedge sticks and the ``full2d`` error (the figure of the reproduction);
- :func:`twist` — the wagon's quasi-static twist response (EN 14363 / AAR M-1001 form);
- :func:`table1` — Table 1 (max wheel unloading on FRA class 3) against speed, loaded and
  empty, cross level as synthesised, ×0.5, ×0.25 and off, over several realisations;
- :func:`track_flexibility` — rigid rails against Zhai's ballasted track under each wheel.
"""
from __future__ import annotations

import time
from typing import Any

import numpy as np

from scenarios.runs import load_run, parse_run
from validation import engine, metrics, paper
from validation.pipeline import SKIP_S, measured_inputs, nominal_wagon

KV = {"secondary": "kelvin_voigt"}
STUDY_VARIANTS = {"full2d_nodrift": ("full2d", {"drift": "none"}),
                  "full2d_highpass": ("full2d", {"drift_anchor": False})}
"""Report names of the studies beyond the pipeline's: full2d integrating from rest, and with
the drift high-pass alone (no quasi-static anchor below its cut-off)."""
PEAK_KEYS = ("ss_peak_error_max", "ps_peak_error_max", "wr_peak_error_max")


# --- one job, module level (picklable for the engine) ------------------------------------------
def case_job(item: dict) -> dict:
    """Simulate ``item["run"]`` (a resolved run dict, its ``detail`` table included), invert
    with ``item["methods"]``; the inverse is told the nominal wagon, with ``item["nominal"]``
    changes (a design value it would know, such as μ_w). Returns peak errors, true peaks,
    wedge stick fractions and wall times."""
    import inverse
    from forward.simulation import simulate_model
    from validation.pipeline import quiet
    run = parse_run(item["run"], where=item.get("label", "study"))
    t0 = time.perf_counter()
    # the stick fractions need the wedges' element sensors; a study that does not report them
    # (Table 1) leaves them out
    sticks = item.get("stick_fraction", True)
    model, truth = simulate_model(run, element_sensors=sticks)
    try:
        wall = time.perf_counter() - t0
        stick = stick_fractions(model, truth, run) if sticks else {}
    finally:
        model.close()   # an unclosed Exudyn model is never freed: a worker would grow by runs
    inputs = measured_inputs(run.build_sensors().apply(truth))
    wagon = run.build_wagon()
    nominal = nominal_wagon(run)
    if item.get("nominal"):
        nominal = nominal.replace(**item["nominal"])
    q0 = wagon.static_wheel_load
    out: dict[str, Any] = {"label": item.get("label", run.name), "forward_wall_s": wall,
                           "simulated_s": float(truth.time[-1]), "stick_fraction": stick,
                           "truth": _peaks(truth, q0), "methods": {}}
    for name in item.get("methods", ()):
        base, opts = STUDY_VARIANTS.get(name) or (name, {})   # registry names as they are
        opts = {**opts, **item.get("options", {}).get(name, {})}
        with quiet("inverse"):        # its warnings once per run would flood the console
            res = inverse.invert(inputs, method=base, wagon=nominal, **opts)
        summary = metrics.summarise(metrics.compare(truth, res.forces, skip_s=SKIP_S, q0=q0))
        out["methods"][name] = {k: float(summary[k]) for k in PEAK_KEYS}
    return out


def _peaks(sig, q0: float) -> dict:
    res = {}
    for group in ("ss", "ps", "wr"):
        cols = [c for c in sig.columns if c.startswith(f"force_{group}_z_")]
        res[f"{group}_min_kN"] = min(float(sig[c].min()) for c in cols) / 1e3
        res[f"{group}_max_kN"] = max(float(sig[c].max()) for c in cols) / 1e3
    res["wu_max"] = max(metrics.wheel_unloading(sig[c], q0) for c in sig.columns
                        if c.startswith("force_wr_z_"))
    return res


def stick_fractions(model, truth, run) -> dict[str, float]:
    """Fraction of time each friction wedge sticks, from when the first axle reaches the
    track's irregularity to the end of the run. Elasto-plastic wedges (``ModelDetail.wedge_law``,
    the default): a wedge slips in a step when its anchor moved (its elastic force went beyond
    a friction level), and sticks otherwise. Bristle elements: a wedge slips when its force has
    reached its friction level (μ_w × coil force, 2 % margin for the level's one-step lag and
    update tolerance). No wedges (paper-assumption truth) or μ_w = 0: 0."""
    wagon = model.wagon
    t_start = run.build_track().extent[0] / run.speed
    anchors = getattr(model.pre_step, "anchors", None)
    out = {}
    for pos, _, _ in model.nests:
        if wagon.wedge_friction_ratio == 0:
            out[pos] = 0.0
        elif pos in model.wedge_anchor_vars and anchors is not None:
            out[pos] = _anchor_stick_fraction(anchors, model.wedge_anchor_vars[pos], t_start)
        elif f"wedge_{pos}" in model.sensors:
            out[pos] = _bristle_stick_fraction(model, pos, t_start)
        else:
            out[pos] = 0.0
    return out


def _anchor_stick_fraction(anchors, var, t_start: float) -> float:
    """Fraction of the steps ending at or after t_start [s] in which the elasto-plastic wedge
    of anchor variable ``var`` kept its anchor (``forward.simulation.WedgeAnchors``)."""
    j = next(i for i, v in enumerate(anchors.vars) if v is var)
    t, z = anchors.history()
    z = np.concatenate([[anchors.initial[j]], z[:, j]])
    moved = np.diff(z) != 0
    keep = t >= t_start
    return float(1.0 - np.mean(moved[keep])) if keep.any() else 0.0


def _bristle_stick_fraction(model, pos: str, t_start: float) -> float:
    """Fraction of the samples from t_start [s] on in which the bristle element of nest
    ``pos`` carries less than its friction level (its force and the nest's element sensors)."""
    wedge = np.asarray(model.mbs.GetSensorStoredData(model.sensors[f"wedge_{pos}"]))
    nest = np.asarray(model.mbs.GetSensorStoredData(model.sensors[f"nest_{pos}"]))
    level = model.wagon.wedge_friction_ratio * np.maximum(-nest[:, 3], 0.0)
    keep = wedge[:, 0] >= t_start
    slipping = np.abs(wedge[keep, 1]) >= 0.98 * level[keep]
    return float(1.0 - np.mean(slipping)) if keep.any() else 0.0


def _run_all(items, workers, desc):
    results = [None] * len(items)
    for i, res in engine.map_unordered(case_job, items, workers=workers, desc=desc):
        results[i] = res
    return results


def _case_run(kind: str, speed_kmh: float = 60.0, load: str = "loaded", **changes):
    run = load_run(kind).with_changes(speed_kmh=speed_kmh, **{"wagon.load": load})
    return run.with_changes(**changes) if changes else run


# --- 1. paper-assumption truth ---------------------------------------------------------------
PA_METHODS = ("full2d", "simplified_nominal", "rigidbody")


def paper_assumption(workers: int | None = None) -> dict:
    """Peak errors of the paper's methods (and ours) on both truths, Case 1 and Case 2,
    loaded, 60 km/h; full2d also without drift control (integration from rest: exact for
    noise-free signals, isolates the model from the filter)."""
    items = _paper_assumption_items()
    return _paper_assumption_result(_run_all(items, workers, "paper-assumption truth"))


def _paper_assumption_items() -> list[dict]:
    items = []
    for truth, detail in (("wedges", {}), ("kelvin_voigt", KV)):
        for kind in ("case1", "case2"):
            d = _case_run(kind).resolved()
            if detail:
                d["detail"] = dict(detail)
            items.append({"run": d, "label": f"{kind} {truth}",
                          "methods": PA_METHODS + ("full2d_nodrift", "full2d_highpass")})
    return items


def _paper_assumption_result(rows: list[dict]) -> dict:
    """The rows, and their errors as ``errors[case][truth][method][key]`` (the gate's paths)."""
    errors: dict = {}
    for r in rows:
        case, truth = r["label"].split()
        errors.setdefault(case, {})[truth] = r["methods"]
    return {"rows": rows, "errors": errors}


def paper_assumption_md(d: dict) -> list[str]:
    lines = ["## The paper-assumption truth", "",
             "The truth's secondary suspension replaced by exactly what the paper's inverse "
             "assumes: per nest the inverse's linear spring (coils + wedge control springs, "
             "4.84 MN/m) and viscous damper (its equivalent wedge damping from the nominal "
             "parameters), no friction; the bolster held to the car body (the paper's nests "
             "sit between car body and sideframes). Loaded, 60 km/h, noise-free; worst peak "
             "error over all wheels/nests.", "",
             "| truth | case | method | SS | PS | WR |", "|---|---|---|---|---|---|"]
    for r in d["rows"]:
        case, truth = r["label"].split()
        for m, e in r["methods"].items():
            lines.append(f"| {truth} | {case} | {m} | " + " | ".join(
                f"{100 * e[k]:.2f} %" for k in PEAK_KEYS) + " |")
    lines += ["", "`full2d_nodrift`: `full2d` with `drift=\"none\"` (double integration from "
              "rest, no high-pass: exact for these noise-free signals). The default drift "
              "control high-passes the nest deflections at min(V/40 m, f_bounce/5) and takes "
              "their part below the cut-off from the quasi-static deflection the track imposes "
              "(car-body roll and warp on the nests, option `drift_anchor`); "
              "`full2d_highpass`: the high-pass alone (`drift_anchor=False`), which takes the "
              "part of Case 2's quasi-static roll and warp below the cut-off away.", ""]
    return lines


# --- 2. wedge friction and stick stiffness ----------------------------------------------------
MU_W = (0.0, 0.02, 0.04, 0.06, 0.08, 0.10, 0.12, 0.15)
STICK_STIFFNESS = (5e6, 5e7, 5e8)


def wedge_sweep(workers: int | None = None, mu_w=MU_W, stiffness=STICK_STIFFNESS,
                kind: str = "case1") -> dict:
    """Case ``kind`` (loaded, 60 km/h) for every μ_w × wedge stick stiffness; the inverse is
    told the μ_w (its c_eq scales with it). Plus the paper-assumption truth as the end point."""
    items = _wedge_sweep_items(mu_w, stiffness, kind)
    return _wedge_sweep_result(items, _run_all(items, workers, "wedge sweep"), kind)


def _wedge_sweep_items(mu_w, stiffness, kind: str) -> list[dict]:
    items = []
    for k in stiffness:
        for mu in mu_w:
            d = _case_run(kind, **{"wagon.overrides": {"wedge_friction_ratio": mu}}).resolved()
            d["detail"] = {"wedge_sticking_stiffness": k}
            items.append({"run": d, "label": f"mu_w={mu:g} k_stick={k:.0e}",
                          "methods": ("full2d",), "nominal": {"wedge_friction_ratio": mu},
                          "mu_w": mu, "k_stick": k})
    d = _case_run(kind).resolved()
    d["detail"] = dict(KV)
    items.append({"run": d, "label": "paper-assumption", "methods": ("full2d",),
                  "mu_w": None, "k_stick": None})
    return items


def _wedge_sweep_result(items: list[dict], res: list[dict], kind: str) -> dict:
    for it, r in zip(items, res):
        r["mu_w"], r["k_stick"] = it["mu_w"], it["k_stick"]
        r["stick_mean"] = float(np.mean(list(r["stick_fraction"].values())))
    return {"kind": kind, "rows": res}


def wedge_sweep_md(d: dict, fig: str) -> list[str]:
    lines = [f"## Wedge friction and stick: the finding of the reproduction ({d['kind']})", "",
             "Between the two truths: wedge friction μ_w and the stiffness of a sticking wedge "
             "(bristle) swept; the stick fraction is the share of time from the first axle's "
             "arrival at the dip to the end of the run in which a wedge's force stays below "
             "its friction level (mean over the four wedges); `full2d` is told μ_w (its "
             "equivalent c scales with it).", "",
             "| μ_w | stick stiffness N/m | stick fraction b1l/b1r/b2l/b2r | full2d SS | WR |",
             "|---|---|---|---|---|"]
    for r in d["rows"]:
        sf = "/".join(f"{v:.2f}" for v in r["stick_fraction"].values())
        mu = "paper-assumption" if r["mu_w"] is None else f"{r['mu_w']:g}"
        k = "" if r["k_stick"] is None else f"{r['k_stick']:.0e}"
        e = r["methods"]["full2d"]
        lines.append(f"| {mu} | {k} | {sf} | {100 * e['ss_peak_error_max']:.2f} % | "
                     f"{100 * e['wr_peak_error_max']:.2f} % |")
    lines += ["", f"![full2d error against stick fraction]({fig})", ""]
    return lines


def wedge_sweep_figure(d: dict, path) -> str:
    from validation.figures import subplots

    fig, ax = subplots(figsize=(6.5, 4.2))
    ks = sorted({r["k_stick"] for r in d["rows"] if r["k_stick"] is not None})
    for k, mk in zip(ks, "osd^v"):
        rows = [r for r in d["rows"] if r["k_stick"] == k]
        x = [r["stick_mean"] for r in rows]
        y = [100 * r["methods"]["full2d"]["wr_peak_error_max"] for r in rows]
        ax.plot(x, y, mk + "-", label=f"stick stiffness {k:.0e} N/m")
        for r, xi, yi in zip(rows, x, y):
            ax.annotate(f"{r['mu_w']:g}", (xi, yi), fontsize=7, xytext=(3, 3),
                        textcoords="offset points")
    pa = [r for r in d["rows"] if r["k_stick"] is None]
    if pa:
        ax.plot([pa[0]["stick_mean"]], [100 * pa[0]["methods"]["full2d"]["wr_peak_error_max"]],
                "k*", ms=12, label="paper-assumption truth")
    ax.axhline(100 * paper.CASE1["max_error"], color="grey", ls=":",
               label="paper's Case 1 WR error")
    ax.set_xlabel("fraction of time the wedges stick (labels: μ_w)")
    ax.set_ylabel("full2d worst WR peak error [%]")
    ax.set_title(f"{d['kind']}: full2d error against wedge stick fraction")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return str(path)


# --- 3. twist response ---------------------------------------------------------------------------
TWISTS_MM = (2.0, 5.0, 10.0, 20.0)


def twist(twists_mm=TWISTS_MM) -> dict:
    """Quasi-static twist response, loaded and empty, both bases, wedges free and locked."""
    from forward.twist import TWIST_BASES, WEDGE_STATES, twist_response
    from scenarios.wagon import WagonParameters

    rows = []
    for load in ("loaded", "empty"):
        w = WagonParameters().with_load(load)
        for base in TWIST_BASES:
            for wedges in WEDGE_STATES:
                for h in twists_mm:
                    r = twist_response(w, base, h * 1e-3, wedges=wedges)
                    rows.append({"load": load, "base": base, "wedges": wedges, "twist_mm": h,
                                 "max_unloading": r["max_unloading"],
                                 "unloading_per_mm": r["unloading_per_mm"],
                                 "wheel": r["wheel"]})
    return {"rows": rows}


def twist_md(d: dict) -> list[str]:
    lines = ["## Twist response (quasi-static)", "",
             "Static equilibrium of the full model on twisted rails (EN 14363 / AAR M-1001 "
             "form): bogie-centre twist = cross level h under the front bogie, rear bogie "
             "level; wheelbase twist = cross level h under the first wheelset only. Friction "
             "wedges free (inactive: elastic response) or locked (a spring of the sticking "
             "stiffness, no friction limit): a real test's hysteresis lies between. ΔQ/Q0 of "
             "the most unloaded wheel.", "",
             "| load | base | wedges | twist mm | max ΔQ/Q0 | per mm | wheel |",
             "|---|---|---|---|---|---|---|"]
    for r in d["rows"]:
        lines.append(f"| {r['load']} | {r['base']} | {r['wedges']} | {r['twist_mm']:g} | "
                     f"{100 * r['max_unloading']:.2f} % | {100 * r['unloading_per_mm']:.3f} %/mm "
                     f"| {r['wheel']} |")
    return lines + [""]


# --- 4. Table 1 study -------------------------------------------------------------------------
T1_SPEEDS = (10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 70.0, 80.0)
T1_SCALES = (1.0, 0.5, 0.25, 0.0)
T1_SEEDS = (1, 2, 3, 4, 5)


def table1(workers: int | None = None, speeds=T1_SPEEDS, scales=T1_SCALES, seeds=T1_SEEDS,
           loads=("loaded", "empty"), length_m: float | None = None) -> dict:
    """Max wheel unloading of the truth over FRA class 3 realisations (the Table 1 sweep's
    base run with its seed replaced), for each load, cross-level scale and speed."""
    from scenarios.runs import load_sweep

    base = load_sweep("table1").base
    items = []
    for load in loads:
        for scale in scales:
            for seed in seeds:
                for v in speeds:
                    ch = {"speed_kmh": v, "wagon.load": load, "track.seed": seed,
                          "track.crosslevel_scale": scale}
                    if length_m:
                        ch["track.length_m"] = length_m
                    items.append({"run": base.with_changes(**ch).resolved(), "methods": (),
                                  "stick_fraction": False,
                                  "label": f"{load} x{scale:g} seed {seed} {v:g} km/h",
                                  "key": (load, scale, seed, v)})
    res = _run_all(items, workers, "Table 1 study")
    table: dict = {}
    for it, r in zip(items, res):
        load, scale, seed, v = it["key"]
        table.setdefault(load, {}).setdefault(f"{scale:g}", {}).setdefault(f"{v:g}", []).append(
            r["truth"]["wu_max"])
    return {"speeds_kmh": list(speeds), "scales": list(scales), "seeds": list(seeds),
            "track_length_m": length_m or base.track.length_m, "wu": table,
            "forward_wall_s": sum(r["forward_wall_s"] for r in res)}


def table1_md(d: dict, fig: str, source: str = "") -> list[str]:
    p = paper.TABLE1
    sp = d["speeds_kmh"]
    lines = ["## Table 1 study: wheel unloading against speed, cross level scaled", "",
             f"FRA class 3, {d['track_length_m']:g} m, {len(d['seeds'])} realisations (seeds "
             f"{', '.join(map(str, d['seeds']))}): median [min–max] of the max WU over the "
             "wheels, %." + (f" {source}" if source else ""), "",
             "| load | cross level | " + " | ".join(f"{v:g}" for v in sp) + " |",
             "|---|---|" + "---|" * len(sp)]
    idx = {v: p["speeds_kmh"].index(v) for v in sp if v in p["speeds_kmh"]}
    lines.append("| paper (VAMPIRE) | ? | " + " | ".join(
        f"{p['sim_wu_pct'][idx[v]]:g}" if v in idx else "" for v in sp) + " |")
    for load, by_scale in d["wu"].items():
        for scale, by_v in by_scale.items():
            cells = []
            for v in sp:
                x = 100 * np.asarray(by_v[f"{v:g}"])
                cells.append(f"{np.median(x):.1f} [{x.min():.1f}–{x.max():.1f}]")
            lines.append(f"| {load} | ×{scale} | " + " | ".join(cells) + " |")
    lines += ["", f"![Table 1 study]({fig})", ""]
    return lines


def table1_figure(d: dict, path) -> str:
    from validation.figures import subplots

    p = paper.TABLE1
    loads = list(d["wu"])
    fig, axes = subplots(1, len(loads), figsize=(5.2 * len(loads), 4), squeeze=False)
    for ax, load in zip(axes[0], loads):
        for scale, by_v in d["wu"][load].items():
            sp = d["speeds_kmh"]
            x = [100 * np.asarray(by_v[f"{v:g}"]) for v in sp]
            med = [np.median(a) for a in x]
            ax.plot(sp, med, "o-", label=f"cross level ×{scale}")
            ax.fill_between(sp, [a.min() for a in x], [a.max() for a in x], alpha=0.15)
        ax.plot(p["speeds_kmh"], p["sim_wu_pct"], "k*--", label="paper (VAMPIRE)")
        ax.set_title(f"{load}: max wheel unloading, FRA class 3")
        ax.set_xlabel("speed [km/h]")
        ax.set_ylabel("WU [%]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return str(path)


# --- 5. track flexibility -----------------------------------------------------------------------
def track_flexibility(workers: int | None = None) -> dict:
    """Case 1, Case 2 (loaded, 60 km/h) and a short dip (1 m, 3 mm, 80 km/h) on rigid rails and
    on the flexible track; peaks, the inverse's errors and the forward wall time."""
    cases = [("case1", _case_run("case1")), ("case2", _case_run("case2")),
             ("short dip 1 m 3 mm 80 km/h",
              _case_run("case1", 80.0, **{"track.length_m": 1.0, "track.depth_mm": 3.0}))]
    items = []
    for name, run in cases:
        for track in ("rigid", "flexible"):
            d = run.resolved()
            d["detail"] = {"track": track}
            items.append({"run": d, "label": f"{name} | {track}",
                          "methods": ("full2d", "rigidbody")})
    return {"rows": _run_all(items, workers, "track flexibility")}


def track_flexibility_md(d: dict) -> list[str]:
    from forward.detail import ModelDetail

    det = ModelDetail()
    lines = ["## Track flexibility", "",
             f"Under each wheel: rail, sleeper and ballast masses on rail pad, ballast and "
             f"subgrade springs and dampers (Zhai's ballasted track, ×{det.track_support_count():.2f} "
             f"rail seats per wheel from the Winkler beam): "
             f"{det.track_wheel_stiffness() / 1e6:.1f} MN/m per wheel statically. The inverse "
             "is not told.", "",
             "| case | track | WR min / max kN | PS min / max kN | max WU | full2d WR | rigidbody "
             "WR | forward wall s |", "|---|---|---|---|---|---|---|---|"]
    for r in d["rows"]:
        case, track = [s.strip() for s in r["label"].split("|")]
        t = r["truth"]
        lines.append(f"| {case} | {track} | {t['wr_min_kN']:.1f} / {t['wr_max_kN']:.1f} | "
                     f"{t['ps_min_kN']:.1f} / {t['ps_max_kN']:.1f} | {100 * t['wu_max']:.1f} % | "
                     f"{100 * r['methods']['full2d']['wr_peak_error_max']:.2f} % | "
                     f"{100 * r['methods']['rigidbody']['wr_peak_error_max']:.2f} % | "
                     f"{r['forward_wall_s']:.2f} |")
    return lines + [""]


# --- all of it ------------------------------------------------------------------------------
STUDIES = ("paper_assumption", "wedge_sweep", "twist", "track_flexibility", "table1")
QUICK_SWEEP = {"mu_w": (0.0, 0.05, 0.10, 0.15), "stiffness": (5e7,)}
"""The wedge sweep's quick form: four μ_w at the default stick stiffness."""
QUICK_TABLE1 = {"speeds": (10.0, 40.0, 80.0), "length_m": 100.0}
"""The Table 1 study's quick form: three speeds on 100 m of track."""


# --- inside ``reproduce`` ----------------------------------------------------------------------
def for_reproduce(workers: int | None = None, table1_from=None,
                  table1_quick: bool = True) -> dict:
    """The studies ``wagon-inverse reproduce`` includes: the paper-assumption truth and the
    quick wedge sweep (one pool of runs), the twist response, and the Table 1 study, read from
    ``table1_from`` (a folder ``wagon-inverse study`` wrote) or run in its quick form when
    ``table1_quick`` (else left out). Returns the studies' dict with the wall time of each."""
    res: dict[str, Any] = {"wall_s": {}}
    table1_saved = load_table1(table1_from) if table1_from is not None else None
    t0 = time.perf_counter()
    pa_items = _paper_assumption_items()
    sweep_items = _wedge_sweep_items(QUICK_SWEEP["mu_w"], QUICK_SWEEP["stiffness"], "case1")
    rows = _run_all(pa_items + sweep_items, workers, "studies")
    res["paper_assumption"] = _paper_assumption_result(rows[:len(pa_items)])
    res["wedge_sweep"] = _wedge_sweep_result(sweep_items, rows[len(pa_items):], "case1")
    res["wall_s"]["paper_assumption_and_wedge_sweep"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    res["twist"] = twist()
    res["wall_s"]["twist"] = time.perf_counter() - t0
    if table1_saved is not None:
        res["table1"] = table1_saved
        res["table1_source"] = str(table1_from)
    elif table1_quick:
        t0 = time.perf_counter()
        res["table1"] = table1(workers, **QUICK_TABLE1)
        res["table1_source"] = "quick"
        res["wall_s"]["table1"] = time.perf_counter() - t0
    return res


def load_table1(folder) -> dict:
    """The Table 1 study of a folder ``wagon-inverse study`` wrote (its ``studies.json``)."""
    import json
    from pathlib import Path

    from scenarios.errors import ScenarioError
    path = Path(folder) / "studies.json"
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise ScenarioError(f"--studies {folder}: no studies.json in it (write one with "
                            "wagon-inverse study --out DIR)") from None
    except (OSError, ValueError) as exc:
        raise ScenarioError(f"--studies {folder}: studies.json unreadable: {exc}") from None
    t1 = data.get("table1") if isinstance(data, dict) else None
    if not isinstance(t1, dict) or not {"wu", "speeds_kmh", "seeds"} <= set(t1):
        raise ScenarioError(f"--studies {folder}: studies.json has no Table 1 study (run "
                            "wagon-inverse study --only table1)")
    return t1


def reproduce_md(d: dict, out) -> list[str]:
    """The studies' sections of the reproduction's report; their figures into ``out``."""
    from pathlib import Path

    out = Path(out)
    lines = ["## Why our figures differ from the paper's: the studies", "",
             "Run inside this reproduction (`validation/studies.py`): the paper's methods on a "
             "truth built to the paper's assumptions, a quick wedge sweep (four μ_w), the "
             "wagon's twist response" + (", the Table 1 study" if "table1" in d else "")
             + ". `wagon-inverse study --out DIR` runs them in full, with the track "
             "flexibility study; `reproduce --studies DIR` then takes DIR's Table 1 study. Wall "
             "time: " + ", ".join(f"{k.replace('_', ' ')} {v:.0f} s"
                                  for k, v in d.get("wall_s", {}).items()) + ".", ""]
    lines += paper_assumption_md(d["paper_assumption"])
    fig = wedge_sweep_figure(d["wedge_sweep"], out / "fig_wedge_stick.png")
    lines += wedge_sweep_md(d["wedge_sweep"], Path(fig).name)
    lines += twist_md(d["twist"])
    if "table1" in d:
        fig = table1_figure(d["table1"], out / "fig_table1_study.png")
        src = ("Its quick form, run here." if d.get("table1_source") == "quick" else
               "From the study folder given with `--studies` (its `studies.json`).")
        lines += table1_md(d["table1"], Path(fig).name, src)
    else:
        lines += ["## Table 1 study", "", "Not run in a quick reproduction: "
                  "`wagon-inverse study --only table1 --out DIR`, then `reproduce --studies "
                  "DIR`.", ""]
    return lines


def run_studies(out, which=STUDIES, workers: int | None = None, quick: bool = False) -> dict:
    """Run the chosen studies; write ``studies.md``, ``studies.json`` and the figures into
    ``out``, built in a staging folder beside it and moved into place only when whole.
    ``quick``: fewer points (Table 1 at 10/40/80 km/h on 100 m; sweep μ_w 0/0.05/0.1/0.15
    at the default stick stiffness) for a first look."""
    import json
    import shutil
    from pathlib import Path

    unknown = [w for w in which if w not in STUDIES]
    if unknown:
        from scenarios.errors import ScenarioError
        raise ScenarioError(f"study {unknown[0]!r}: unknown; known: {', '.join(STUDIES)}")
    out = Path(out)
    stage = out.parent / f".{out.name}.partial"
    if stage.exists():
        shutil.rmtree(stage)
    stage.mkdir(parents=True)
    res: dict[str, Any] = {"quick": quick}
    lines = ["# Studies: why the reproduction differs from the paper", ""]
    t0 = time.perf_counter()
    try:
        if "paper_assumption" in which:
            res["paper_assumption"] = paper_assumption(workers)
            lines += paper_assumption_md(res["paper_assumption"])
        if "wedge_sweep" in which:
            kw = QUICK_SWEEP if quick else {}
            res["wedge_sweep"] = wedge_sweep(workers, **kw)
            fig = wedge_sweep_figure(res["wedge_sweep"], stage / "fig_wedge_stick.png")
            lines += wedge_sweep_md(res["wedge_sweep"], Path(fig).name)
        if "twist" in which:
            res["twist"] = twist()
            lines += twist_md(res["twist"])
        if "track_flexibility" in which:
            res["track_flexibility"] = track_flexibility(workers)
            lines += track_flexibility_md(res["track_flexibility"])
        if "table1" in which:
            kw = QUICK_TABLE1 if quick else {}
            res["table1"] = table1(workers, **kw)
            fig = table1_figure(res["table1"], stage / "fig_table1_study.png")
            lines += table1_md(res["table1"], Path(fig).name)
        res["wall_s"] = time.perf_counter() - t0
        lines += [f"Wall time {res['wall_s']:.0f} s; every number is in `studies.json`.", ""]
        (stage / "studies.json").write_text(json.dumps(res, indent=1, default=str))
        (stage / "studies.md").write_text("\n".join(lines))
        if out.exists():
            shutil.rmtree(out)
        stage.rename(out)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise
    return res
