"""report.md and the paper-style figures of a reproduction."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from scenarios import fra
from scenarios.runs import load_run, load_sweep
from scenarios.signals import Signals
from scenarios.atomic import atomic_write_bytes
from validation import paper
from validation.figures import fig4_tracks, save, subplots

KN = 1e-3


def _load(files: dict[str, str], key: str) -> Signals:
    return Signals.read(files[key])


def _panel(ax, t, series, title, ylabel):
    for label, y, style in series:
        ax.plot(t, y, style, label=label, lw=1)
    ax.set_title(title, fontsize=9)
    ax.set_xlabel("time [s]")
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, ncol=2)


def fig5_accelerations(path: Path, runs: dict[str, dict]) -> Path:
    fig, axes = subplots(2, 2, figsize=(11, 6), sharex="col")
    for col, name in enumerate(("case1", "case2")):
        s = _load(runs[name], "truth")
        for row, where in enumerate(("carbody", "sideframe")):
            chans = [c for c in s.columns if c.startswith(f"acc_{where}_z_")]
            _panel(axes[row, col], s.time, [(c.rsplit("_", 1)[1], s[c], "-") for c in chans],
                   f"{'(a)' if col == 0 and row == 0 else ''} {where} vertical, {name}",
                   "acceleration [m/s²]")
    return save(fig, path)


def _side_filter(name: str):
    """Case 1 is symmetric: like the paper, show the right side only."""
    return (lambda c: c.endswith("r")) if name == "case1" else (lambda c: True)


def _force_axis(ax, s: Signals, chans, title, styles="-"):
    for c in chans:
        ax.plot(s.time, s[c] * KN, styles, lw=1, label=c.rsplit("_", 1)[1])
    ax.set_title(title, fontsize=9)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("force [kN]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, ncol=4)


def _true_vs_pred(path: Path, runs: dict[str, dict], panels, method: str) -> Path:
    """Paper layout: a row per panel, the truth on the left, ``method``'s prediction on the
    right, same axis limits."""
    fig, axes = subplots(len(panels), 2, figsize=(12, 3.2 * len(panels)), squeeze=False)
    letters = iter("abcdefgh")
    for row, (name, group, what) in enumerate(panels):
        truth = _load(runs[name], "truth")
        pred = _load(runs[name], method)
        keep = _side_filter(name)
        chans = [c for c in truth.columns if c.startswith(f"force_{group}_z_") and keep(c)
                 and c in pred]
        _force_axis(axes[row, 0], truth, chans, f"({next(letters)}) truth: {what}, {name}")
        _force_axis(axes[row, 1], pred, chans, f"({next(letters)}) {method}: {what}, {name}")
        lo = min(min(truth[c].min(), pred[c].min()) for c in chans) * KN
        hi = max(max(truth[c].max(), pred[c].max()) for c in chans) * KN
        pad = 0.05 * (hi - lo + 1e-9)
        for ax in axes[row]:
            ax.set_ylim(lo - pad, hi + pad)
    return save(fig, path)


def fig_methods(path: Path, runs: dict[str, dict], methods) -> Path:
    """Every method against the truth on the most unloaded wheel of each case."""
    names = [n for n in ("case1", "case2") if n in runs]
    fig, axes = subplots(len(names), 1, figsize=(10, 3.4 * len(names)), squeeze=False)
    for ax, name in zip(axes[:, 0], names):
        truth = _load(runs[name], "truth")
        wr = [c for c in truth.columns if c.startswith("force_wr_z_")]
        c = min(wr, key=lambda x: truth[x].min())
        ax.plot(truth.time, truth[c] * KN, "k-", lw=1.6, label="truth")
        for m in methods:
            if m in runs[name]:
                p = _load(runs[name], m)
                ax.plot(p.time, p[c] * KN, lw=1, label=m)
        ax.set_title(f"{name}: wheel load of {c.rsplit('_', 1)[1]} (most unloaded), every method",
                     fontsize=9)
        ax.set_xlabel("time [s]")
        ax.set_ylabel("force [kN]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, ncol=len(methods) + 1)
    return save(fig, path)


def fig9_spectra_and_60kmh(path: Path, runs: dict[str, dict], methods) -> Path:
    """(a) the FRA Class 3 spectra and the realisation's Welch PSD; (b) at 60 km/h, 3 s around
    the deepest unloading of the most unloaded wheel, the truth and every method."""
    fig, axes = subplots(1, 2, figsize=(11, 4))
    ax = axes[0]
    base = load_sweep("table1").base
    track = base.build_track()
    lo, hi = base.track.wavelength_min_m, base.track.wavelength_max_m
    omega = np.logspace(np.log10(2 * np.pi / hi), np.log10(2 * np.pi / lo), 200)
    for comp, style in (("vertical", "-"), ("crosslevel", "--")):
        ax.loglog(omega, fra.fra_psd(omega, base.track.fra_class, comp) * 1e4, style,
                  label=f"FRA class {base.track.fra_class} {comp}")
    from scipy import signal as sps

    dx = float(track.distance[1] - track.distance[0])
    for y, comp in (((track.left + track.right) / 2, "vertical"), (track.left - track.right,
                                                                    "crosslevel")):
        n, p = sps.welch(y, fs=1 / dx, nperseg=min(1024, y.size))
        keep = n > 0
        ax.loglog(2 * np.pi * n[keep], p[keep] / (2 * np.pi) * 1e4, ".", ms=3,
                  label=f"realisation {comp}")
    band = fra.fra_psd(omega, base.track.fra_class, "vertical") * 1e4
    ax.set_xlim(omega[0] * 0.8, omega[-1] * 1.25)
    ax.set_ylim(band.min() * 1e-2, band.max() * 10)
    ax.set_xlabel("wavenumber Ω [rad/m]")
    ax.set_ylabel("PSD [cm²/(rad/m)]")
    ax.set_title("(a) track geometry spectra", fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    key = next((k for k in runs if k.startswith("table1@60")), None)
    ax = axes[1]
    if key:
        truth = _load(runs[key], "truth")
        wr = [c for c in truth.columns if c.startswith("force_wr_z_")]
        c = min(wr, key=lambda x: truth[x].min())
        i = int(np.argmin(truth[c]))
        win = (truth.time > truth.time[i] - 1.5) & (truth.time < truth.time[i] + 1.5)
        ax.plot(truth.time[win], truth[c][win] * KN, "k-", lw=1.6, label=f"{c[-3:]} truth")
        for m in methods:
            if m in runs[key]:
                p = _load(runs[key], m)
                w = (p.time > truth.time[i] - 1.5) & (p.time < truth.time[i] + 1.5)
                ax.plot(p.time[w], p[c][w] * KN, lw=1, label=f"{c[-3:]} {m}")
        ax.set_xlabel("time [s]")
        ax.set_ylabel("wheel load [kN]")
        ax.legend(fontsize=7)
        ax.grid(True, alpha=0.3)
    ax.set_title("(b) Class 3 track at 60 km/h", fontsize=9)
    return save(fig, path)


def fig_table1(path: Path, m: dict) -> Path:
    fig, ax = subplots(figsize=(7, 4))
    t = m["table1"]
    ax.plot(paper.TABLE1["speeds_kmh"], paper.TABLE1["sim_wu_pct"], "k-o", ms=4,
            label="paper: VAMPIRE")
    ax.plot(paper.TABLE1["speeds_kmh"], paper.TABLE1["pred_wu_pct"], "k--s", ms=4,
            label="paper: inverse")
    ax.plot(t["speeds_kmh"], np.array(t["sim_wu"]) * 100, "C0-o", ms=4, label="ours: truth")
    for i, (name, tab) in enumerate(t["methods"].items()):
        pred = [tab["rows"][f"{v:g}"]["pred_wu"] * 100 for v in t["speeds_kmh"]]
        ax.plot(t["speeds_kmh"], pred, f"C{i + 1}--s", ms=4, label=f"ours: {name}")
    ax.set_xlabel("speed [km/h]")
    ax.set_ylabel("max wheel unloading [%]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    return save(fig, path)


def write_report(out: Path, m: dict, results) -> Path:
    out = Path(out)
    runs = {label: r.files for label, r in results.items()}
    methods = m["meta"]["methods"]
    figs = {
        "fig4": fig4_tracks(out / "fig4_track_defects.png").name,
        "fig5": fig5_accelerations(out / "fig5_accelerations.png", runs).name,
        "fig6": _true_vs_pred(out / "fig6_ss_forces.png", runs,
                              [("case1", "ss", "SS forces"), ("case2", "ss", "SS forces")],
                              methods[0]).name,
        "fig7": _true_vs_pred(out / "fig7_ps_wr_forces.png", runs,
                              [("case1", "wr", "WR forces"), ("case2", "ps", "PS forces"),
                               ("case2", "wr", "WR forces")], methods[0]).name,
        "methods": fig_methods(out / "fig_methods.png", runs, methods).name,
        "fig9": fig9_spectra_and_60kmh(out / "fig9_spectra_60kmh.png", runs, methods).name,
        "table1": fig_table1(out / "fig_table1_wheel_unloading.png", m).name,
    }
    text = render(m, figs)
    if "studies" in m:
        from validation import studies

        text = text + "\n".join(studies.reproduce_md(m["studies"], out))
    atomic_write_bytes(out / "report.md", text.encode())
    return out / "report.md"


_SHOWN = [("nest_vertical_stiffness", 1e-6, "MN/m", "spring nest, vertical, per side"),
          ("nest_lateral_stiffness", 1e-6, "MN/m", "spring nest, lateral, per side"),
          ("wedge_type", None, "", "friction wedges"),
          ("wedge_friction_ratio", 1.0, "", "wedge friction / nest force"),
          ("primary_vertical_stiffness", 1e-6, "MN/m", "primary, vertical, per axlebox"),
          ("hertz_coefficient", 1e-11, "1e11 N/m^1.5", "Hertz coefficient C_H"),
          ("friction_coefficient", 1.0, "", "wheel-rail friction"),
          ("conicity", 1.0, "", "wheel conicity")]


def _parameters(w: dict) -> str:
    """The main parameters of the nominal set (all of them are in metrics.json)."""
    if not w:
        return ""
    rows = []
    for key, scale, unit, what in _SHOWN:
        if key in w:
            v = w[key] if scale is None else f"{w[key] * scale:g}"
            rows.append(f"{what} {v}{' ' + unit if unit else ''}")
    return ("**Wagon parameters** (`scenarios/wagon.py`, sources in `wagon-data.md`): "
            + "; ".join(rows) + ". The full set is under `meta.wagon` in `metrics.json`.")


def _warnings(m: dict) -> list[str]:
    """What the inverse methods warned about, once per method and message."""
    seen: dict[str, dict[str, list[str]]] = {}
    for case in m["cases"].values():
        for method, info in case.get("info", {}).items():
            for w in (info or {}).get("warnings", []):
                seen.setdefault(method, {}).setdefault(w, []).append(case.get("label", ""))
    for method, info in m["table1"].get("info", {}).items():
        for w in info:
            seen.setdefault(method, {}).setdefault(w, [])
    if not seen:
        return []
    out = ["", "## Warnings of the inverse methods", ""]
    for method, msgs in seen.items():
        for w in msgs:
            out.append(f"- `{method}`: {w}")
    return out


def _studies_pointer() -> list[str]:
    """Where the studies that explain the differences live (too heavy for this report)."""
    from validation import studies

    return ["## Why our figures differ from the paper's", "",
            "`wagon-inverse study --out DIR` (`validation/studies.py`) runs "
            + ", ".join(f"`{s}`" for s in studies.STUDIES) + ": the paper's methods on a truth "
            "built to the paper's assumptions, the full2d error against the wedges' stick "
            "fraction, the wagon's twist response, the track flexibility and Table 1 against "
            "speed with the cross level scaled. Its report is `DIR/studies.md`.", ""]


def _pct(x) -> str:
    return "–" if x is None else f"{100 * x:+.1f} %"


def render(m: dict, figs: dict[str, str]) -> str:
    meta = m["meta"]
    methods = meta["methods"]
    lines = [
        "# wagon-inverse: reproduction of the paper's comparisons",
        "",
        f"Code version {meta['code_version']}, {meta['created']}, {meta['workers']} worker(s), "
        f"wall time {meta['wall_time_s']:.0f} s{' (quick: Table 1 at 40-80 km/h only)' if meta['quick'] else ''}.",
        "",
        "**What was run.** The 11-body three-piece-bogie wagon of the paper's Appendix 1 "
        "(loaded), as our Exudyn truth model (forward/), over Case 1 (top-surface dip, 7 m, "
        "20 mm, both rails), Case 2 (cross level, 6 m, left rail −10 mm, right rail +10 mm) at "
        "60 km/h, and one realisation of FRA Class 3 track (vertical profile and cross level, "
        f"{m['table1']['track_length_m']:g} m) at 10…80 km/h. Noise-free accelerations at "
        f"the nest ends, the rail heights and the speed are the inverse's only inputs. Methods: "
        f"{', '.join(methods)}. Errors of peaks are (predicted − true)/true; Table 1's error is "
        "(simulated − predicted)/simulated as in the paper. Our truth model is not VAMPIRE: "
        "its truth differs from the paper's, so compare the *errors*, not the forces.",
        "",
        _parameters(meta.get("wagon", {})),
        "",
        f"![track defects]({figs['fig4']})",
        "",
        "## Case 1: top-surface dip, 60 km/h",
        "",
        "| | WR min kN | WR max kN | error of min | error of max | worst wheel peak error | TH error |",
        "|---|---|---|---|---|---|---|",
        f"| paper, VAMPIRE | {paper.CASE1['wr']['vampire'][0]} | {paper.CASE1['wr']['vampire'][1]} | | | | |",
        f"| paper, inverse | {paper.CASE1['wr']['inverse'][0]} | {paper.CASE1['wr']['inverse'][1]} | "
        f"{_pct(paper.CASE1['wr']['inverse'][0] / paper.CASE1['wr']['vampire'][0] - 1)} | "
        f"{_pct(paper.CASE1['wr']['inverse'][1] / paper.CASE1['wr']['vampire'][1] - 1)} | ≤ 1.8 % | |",
    ]
    c1 = m["cases"]["case1"]["methods"]
    first = next(iter(c1.values()))["summary"]
    lines.append(f"| ours, truth | {first['wr_true_min'] / 1e3:.1f} | {first['wr_true_max'] / 1e3:.1f} | | | | |")
    for name in methods:
        s = c1[name]["summary"]
        lines.append(f"| ours, {name} | {s['wr_pred_min'] / 1e3:.1f} | {s['wr_pred_max'] / 1e3:.1f} | "
                     f"{_pct(s['wr_pred_min'] / s['wr_true_min'] - 1)} | "
                     f"{_pct(s['wr_pred_max'] / s['wr_true_max'] - 1)} | "
                     f"{100 * s['wr_peak_error_max']:.2f} % | {100 * s['wr_th_error_max']:.1f} % |")
    lines += ["", "## Case 2: cross level, 60 km/h", "",
              "| | PS min kN | PS max kN | WR min kN | WR max kN | worst PS peak error | worst WR peak error | WR TH error |",
              "|---|---|---|---|---|---|---|---|",
              f"| paper, VAMPIRE | {paper.CASE2['ps']['vampire'][0]} | {paper.CASE2['ps']['vampire'][1]} | "
              f"{paper.CASE2['wr']['vampire'][0]} | {paper.CASE2['wr']['vampire'][1]} | | | |",
              f"| paper, inverse | {paper.CASE2['ps']['inverse'][0]} | {paper.CASE2['ps']['inverse'][1]} | "
              f"{paper.CASE2['wr']['inverse'][0]} | {paper.CASE2['wr']['inverse'][1]} | ≤ 3.9 % | ≤ 3.9 % | |"]
    c2 = m["cases"]["case2"]["methods"]
    s = next(iter(c2.values()))["summary"]
    lines.append(f"| ours, truth | {s.get('ps_true_min', float('nan')) / 1e3:.1f} | "
                 f"{s.get('ps_true_max', float('nan')) / 1e3:.1f} | {s['wr_true_min'] / 1e3:.1f} | "
                 f"{s['wr_true_max'] / 1e3:.1f} | | | |")
    for name in methods:
        s = c2[name]["summary"]
        ps = (f"{s['ps_pred_min'] / 1e3:.1f} | {s['ps_pred_max'] / 1e3:.1f}"
              if "ps_pred_min" in s else "– | –")
        lines.append(f"| ours, {name} | {ps} | {s['wr_pred_min'] / 1e3:.1f} | "
                     f"{s['wr_pred_max'] / 1e3:.1f} | "
                     f"{100 * s.get('ps_peak_error_max', float('nan')):.2f} % | "
                     f"{100 * s['wr_peak_error_max']:.2f} % | {100 * s['wr_th_error_max']:.1f} % |")
    lines += ["", "Secondary-suspension forces, worst peak error over the four nests:", "",
              "| method | Case 1 SS | Case 2 SS |", "|---|---|---|"]
    for name in methods:
        a = c1[name]["summary"].get("ss_peak_error_max")
        b = c2[name]["summary"].get("ss_peak_error_max")
        lines.append(f"| {name} | {_pct(a)} | {_pct(b)} |")
    lines += ["", f"![accelerations]({figs['fig5']})", "", f"![SS forces]({figs['fig6']})", "",
              f"![PS and WR forces]({figs['fig7']})", "",
              f"![every method]({figs['methods']})", "",
              "## Table 1: maximum wheel unloading on Class 3 track", ""]
    t = m["table1"]
    speeds = t["speeds_kmh"]
    head = "| speed km/h | " + " | ".join(f"{v:g}" for v in speeds) + " | average |"
    lines += [head, "|---" * (len(speeds) + 2) + "|"]
    p = paper.TABLE1
    idx = [p["speeds_kmh"].index(v) for v in speeds if v in p["speeds_kmh"]]
    lines.append("| paper: simulated WU % | " + " | ".join(f"{p['sim_wu_pct'][i]:g}" for i in idx) + " | |")
    lines.append("| paper: predicted WU % | " + " | ".join(f"{p['pred_wu_pct'][i]:g}" for i in idx) + " | |")
    lines.append("| paper: error % | " + " | ".join(f"{p['error_pct'][i]:g}" for i in idx)
                 + f" | {p['error_avg_pct']:g} (10-80) |")
    lines.append("| ours: truth WU % | " + " | ".join(f"{100 * x:.1f}" for x in t["sim_wu"]) + " | |")
    for name, tab in t["methods"].items():
        rows = [tab["rows"][f"{v:g}"] for v in speeds]
        lines.append(f"| ours: {name} WU % | " + " | ".join(f"{100 * r['pred_wu']:.1f}" for r in rows) + " | |")
        lines.append(f"| ours: {name} error % | " + " | ".join(f"{100 * r['error']:.1f}" for r in rows)
                     + f" | {100 * tab['error_avg']:.1f} |")
    lines += ["", f"![Table 1]({figs['table1']})", "", f"![spectra and 60 km/h]({figs['fig9']})"]
    lines += _warnings(m)
    lines += [
              "", "Every number above is in `metrics.json`; the run files (truth, measured "
              "inputs, predictions) are in `runs/`.", ""]
    if "studies" not in m:
        lines += _studies_pointer()
    return "\n".join(lines) + "\n"
