"""Comparing predicted with true forces: the paper's peak errors, time-history error,
correlation and lag, and wheel unloading (Table 1).

Sign conventions follow the paper. Peak error = (predicted − true) / true, for the minimum and the
maximum of a force. Table 1's error = (simulated − predicted) / simulated of the maximum WU (its
7.4 vs 9.1 gives −23 %).
"""
from __future__ import annotations

import math
from typing import Iterable

import numpy as np

from scenarios.errors import SignalError
from scenarios.signals import Signals
from scenarios import channels as ch


def peak_errors(true: np.ndarray, pred: np.ndarray) -> dict[str, float]:
    """Min and max of truth and prediction and their relative errors (pred − true) / true."""
    t_min, t_max = float(np.min(true)), float(np.max(true))
    p_min, p_max = float(np.min(pred)), float(np.max(pred))
    return {"true_min": t_min, "true_max": t_max, "pred_min": p_min, "pred_max": p_max,
            "err_min": _rel(p_min, t_min), "err_max": _rel(p_max, t_max)}


def _rel(pred: float, true: float) -> float:
    return (pred - true) / true if true != 0 else (0.0 if pred == 0 else math.inf)


NEAR_ZERO_FRACTION = 0.05
"""A peak smaller than this share of its channel's scale is "near zero": its error relative to
itself says nothing (0.01 kN against 0.02 kN is 100 %), so it is given relative to the scale."""


NEAR_LIFT_FRACTION = 0.25
"""A wheel load whose true minimum is below this share of the static wheel load Q0 (a wheel
unloaded by more than 75 %, near lifting: the empty wagon on rough track) has its minimum's
error relative to Q0, the wheel-unloading error in points: relative to itself a few kN of
difference at a minimum of 2 kN read 60–100 %."""


def scaled_peak_errors(row: dict, floor: float = 0.0) -> dict[str, float | str]:
    """Peak errors for display and summary: relative to the true peak, or, where that peak is
    near zero, relative to the channel's scale max(|true min|, |true max|, true max - true min,
    ``floor``) [N]; a wheel load's minimum near lifting (the row's ``q0_N``, as
    :func:`compare` gives a ``force_wr_z_*`` row with ``q0``: below
    :data:`NEAR_LIFT_FRACTION` of it) relative to Q0. ``basis`` says which, per peak: "true",
    "scale" or "q0"."""
    t_min, t_max = row["true_min"], row["true_max"]
    scale = max(abs(t_min), abs(t_max), t_max - t_min, floor)
    q0 = row.get("q0_N")
    out: dict[str, float | str] = {"scale_N": scale}
    for k in ("min", "max"):
        t, p = row[f"true_{k}"], row[f"pred_{k}"]
        if k == "min" and q0 and abs(t) < NEAR_LIFT_FRACTION * q0:
            out[f"err_{k}"], out[f"basis_{k}"] = (p - t) / q0, "q0"
        elif scale > 0 and abs(t) < NEAR_ZERO_FRACTION * scale:
            out[f"err_{k}"], out[f"basis_{k}"] = (p - t) / scale, "scale"
        else:
            out[f"err_{k}"], out[f"basis_{k}"] = row[f"err_{k}"], "true"
    return out


def time_history_error(true: np.ndarray, pred: np.ndarray) -> float:
    """RMS(pred − true) / RMS(true − mean(true)): error relative to the dynamic part."""
    dyn = np.sqrt(np.mean((true - np.mean(true)) ** 2))
    err = np.sqrt(np.mean((pred - true) ** 2))
    return float(err / dyn) if dyn > 0 else (0.0 if err == 0 else math.inf)


def correlation(true: np.ndarray, pred: np.ndarray) -> float:
    a, b = true - np.mean(true), pred - np.mean(pred)
    den = np.sqrt(np.sum(a * a) * np.sum(b * b))
    return float(np.sum(a * b) / den) if den > 0 else 0.0


def lag(true: np.ndarray, pred: np.ndarray, dt: float, max_lag_s: float = 0.5) -> float:
    """Delay of the prediction behind the truth [s] (positive: prediction late), from the peak
    of the cross-correlation of the dynamic parts within ±max_lag_s."""
    a, b = true - np.mean(true), pred - np.mean(pred)
    n = a.size
    m = int(min(max_lag_s / dt, n - 1))
    if m < 1 or not np.any(a) or not np.any(b):
        return 0.0
    nfft = 1 << int(np.ceil(np.log2(2 * n)))
    xc = np.fft.irfft(np.fft.rfft(b, nfft) * np.conj(np.fft.rfft(a, nfft)), nfft)
    lags = np.concatenate([np.arange(0, m + 1), np.arange(-m, 0)])
    vals = np.concatenate([xc[:m + 1], xc[-m:]])
    return float(lags[int(np.argmax(vals))] * dt)


def wheel_unloading(q: np.ndarray, q0: float) -> float:
    """WU = (Q0 − Q_min) / Q0 of one wheel (1.0 = the wheel lifts)."""
    if not q0 > 0:
        raise SignalError(f"static wheel load Q0 = {q0!r}: must be > 0")
    return float((q0 - np.min(q)) / q0)


BAND_Z95 = 1.959963984540054
"""Half width of a two-sided 95 % normal band in standard deviations."""


def band_coverage(true: np.ndarray, pred: np.ndarray, std: np.ndarray,
                  z: float = BAND_Z95) -> float:
    """Fraction of samples whose true value lies inside the band pred ± z·std (edges
    included)."""
    true, pred, std = (np.asarray(v, dtype=float) for v in (true, pred, std))
    if not (true.shape == pred.shape == std.shape) or true.size == 0:
        raise SignalError(f"band coverage: shapes {true.shape}, {pred.shape}, {std.shape} "
                          "must agree and be non-empty")
    if np.any(std < 0) or not np.all(np.isfinite(std)):
        raise SignalError("band coverage: the standard deviations must be finite and >= 0")
    return float(np.mean(np.abs(true - pred) <= z * std))


def compare_channel(true: np.ndarray, pred: np.ndarray, dt: float) -> dict[str, float]:
    out = peak_errors(true, pred)
    out.update(th_error=time_history_error(true, pred), corr=correlation(true, pred),
               lag_s=lag(true, pred, dt))
    return out


RUN_IDENTITY = ("scenario", "track_kind", "seed", "load")
"""Metadata that names the run a file comes from (a prediction carries its input's): truth and
prediction must agree on each that both carry."""


SAME_SPEED_REL = 0.05
"""Largest relative difference of the ``speed_kmh`` of truth and prediction taken as one run:
the robustness suite's speed error (±2 %) inverts a run told a speed a little off; a
prediction of the same case at another speed of the sweep (10 km/h apart) is another run."""


def check_same_run(truth_meta: dict, pred_meta: dict) -> None:
    """Refuse to compare forces of two different runs (the prediction of Case 1 against the
    truth of Case 2 has the same length and rate, and would give plausible, wrong errors;
    Case 1 at 60 km/h against Case 1 at 80 km/h likewise). Only what both files carry is
    compared: a user's own measurement has none of it; the sensors may differ (a prediction
    from a noisy copy of the run), and the speed by up to :data:`SAME_SPEED_REL`."""
    diff = [f"{k} {truth_meta[k]!r} against {pred_meta[k]!r}" for k in RUN_IDENTITY
            if k in truth_meta and k in pred_meta and truth_meta[k] != pred_meta[k]]
    vt, vp = _speed_of(truth_meta), _speed_of(pred_meta)
    if vt is not None and vp is not None and abs(vp - vt) > SAME_SPEED_REL * vt:
        diff.append(f"speed_kmh {vt:g} against {vp:g}, more than "
                    f"{100 * SAME_SPEED_REL:g} % apart")
    tt = (truth_meta.get("config") or {}).get("track")
    tp = (pred_meta.get("config") or {}).get("track")
    if tt is not None and tp is not None and tt != tp:
        diff.append("a different track (config.track)")
    if diff:
        raise SignalError("truth and prediction are of different runs (metadata: "
                          + "; ".join(diff) + "): compare a prediction with the truth of the "
                          "record it was inverted from")


PREDICTION_KEY = "inverse_method"
"""The metadata key an inversion's output carries (``inverse.invert``): a prediction."""


def check_order(truth_meta: dict, pred_meta: dict) -> None:
    """Refuse a truth and a prediction given the other way round: the first file's metadata
    names the inverse method it came from (a prediction) and the second's does not. Compared
    so, every error has its sign flipped and its scale the prediction's."""
    if PREDICTION_KEY in truth_meta and PREDICTION_KEY not in pred_meta:
        raise SignalError(f"the first file is a prediction (metadata {PREDICTION_KEY} "
                          f"{truth_meta[PREDICTION_KEY]!r}) and the second is not: give the "
                          "truth (or measurement) first, then the prediction")


UNRELATED_MAX_CORRELATION = 0.3
"""Median correlation of the wheel loads (``force_wr_z_*``) below which, together with a median
time-history error above :data:`UNRELATED_MIN_TH_ERROR`, a comparison is warned of as of two
records that do not belong together: a prediction of its own truth followed it at 0.65 or more
on the runs tried, the worst the dipped joint without axleboxes (77 % off: 0.68, time-history
error 73 %), while Case 1's prediction against Case 2's truth gave 0.02 and 121 %."""

UNRELATED_MIN_TH_ERROR = 1.0
"""... and the median time-history error above this (the error's RMS over the truth's)."""


Q0_AGREEMENT = 1.25
"""Largest factor, either way, between the static wheel load Q0 a comparison's wheel unloading
is taken against and the true wheel loads' own mean (over every wheel and the record) [-]: the
wagon's weight rests on its wheels whatever the track does, so its mean is Q0 (a truth run's
within 1 %); a Q0 stated in kN (127.4 for 127 400 N), or the other load state's (an empty
wagon's 24.6 kN on a loaded record), is far outside it."""


def q0_disagreement(truth: Signals, q0: float) -> str | None:
    """What is wrong with ``q0`` [N] against the truth's own wheel loads (all eight
    ``force_wr_z_*``, their mean over the record): None where it agrees within
    :data:`Q0_AGREEMENT`, or where the truth does not carry every wheel load."""
    if not all(c in truth for c in ch.FORCE_WR_Z):
        return None
    mean = float(np.mean([np.mean(truth[c]) for c in ch.FORCE_WR_Z]))
    if mean > 0 and 1.0 / Q0_AGREEMENT <= q0 / mean <= Q0_AGREEMENT:
        return None
    return (f"Q0 = {q0 / 1e3:.4g} kN against the true wheel loads' mean of {mean / 1e3:.4g} kN, "
            f"more than {Q0_AGREEMENT:g} times apart")


def unrelated_warning(channel_metrics: dict[str, dict]) -> list[str]:
    """A warning where the predicted wheel loads do not follow the true ones at all (their
    median correlation below :data:`UNRELATED_MAX_CORRELATION` and median time-history error
    above :data:`UNRELATED_MIN_TH_ERROR`): files of different records whose metadata is too
    sparse for :func:`check_same_run`, or a time base shifted between them."""
    rows = [r for c, r in channel_metrics.items() if c.startswith("force_wr_z_")]
    if not rows:
        return []
    corr = float(np.median([r["corr"] for r in rows]))
    th = float(np.median([r["th_error"] for r in rows]))
    if corr >= UNRELATED_MAX_CORRELATION or th <= UNRELATED_MIN_TH_ERROR:
        return []
    return [f"the predicted wheel loads do not follow the true ones (median correlation "
            f"{corr:.2f}, time-history error {100 * th:.0f} % over the {len(rows)} wheels): "
            "are the two files of the same record, on the same time base? Compare a "
            "prediction with the truth of the record it was inverted from"]


FORCE_GROUPS = (ch.FORCE_SS_Z, ch.FORCE_SS_Y, ch.FORCE_PS_Z, ch.FORCE_PS_Y, ch.FORCE_WR_Z,
                ch.FORCE_WR_Y)
"""The force channels that come as a set (every nest, axlebox or wheel): a method predicts all
of a set or none of it."""


def incomplete_warnings(truth: Signals, pred: Signals) -> list[str]:
    """A warning per set of :data:`FORCE_GROUPS` the truth has whole and the prediction only in
    part: the comparison (its group errors, the maximum wheel unloading) is over the channels
    they share, and a prediction without two wheels' loads read as one of every wheel."""
    out = []
    for group in FORCE_GROUPS:
        missing = [c for c in group if c not in pred]
        if all(c in truth for c in group) and 0 < len(missing) < len(group):
            out.append(f"the prediction has {len(group) - len(missing)} of the {len(group)} "
                       f"{group[0].rsplit('_', 1)[0]}_* channels, not {', '.join(missing)}: "
                       "their group's errors (and for the wheel loads the maximum WU) are "
                       "over the others only")
    return out


def level_warning(truth: Signals, pred: Signals) -> list[str]:
    """A warning where the predicted wheel loads' mean is more than :data:`Q0_AGREEMENT` times
    off the true ones' (over the wheels both have): a prediction in kN, or of the other load
    state; the wagon's weight rests on its wheels, so any inversion of its record gives its
    mean within a few per cent."""
    shared = [c for c in ch.FORCE_WR_Z if c in truth and c in pred]
    if not shared:
        return []
    true = float(np.mean([np.mean(truth[c]) for c in shared]))
    got = float(np.mean([np.mean(pred[c]) for c in shared]))
    if true > 0 and got > 0 and 1.0 / Q0_AGREEMENT <= got / true <= Q0_AGREEMENT:
        return []
    return [f"the predicted wheel loads' mean is {got / 1e3:.4g} kN against the true "
            f"{true / 1e3:.4g} kN, more than {Q0_AGREEMENT:g} times apart: a prediction in kN "
            "(forces are in N), of the other load state or of another wagon?"]


def _speed_of(meta: dict) -> float | None:
    """A metadata ``speed_kmh`` as a positive number, else None (not compared)."""
    from scenarios.errors import SignalError
    from scenarios.signals import meta_number

    try:
        v = meta_number(meta.get("speed_kmh"), "speed_kmh")
    except SignalError:
        return None
    return v if np.isfinite(v) and v > 0 else None


def compare(truth: Signals, pred: Signals, channels: Iterable[str] | None = None,
            skip_s: float = 0.0, q0: float | None = None) -> dict:
    """Compare every force channel the two tables share (or ``channels``).

    ``skip_s`` [s] leaves out the start (filter warm-up). The prediction is interpolated onto the
    truth's time base if the two differ. With ``q0`` [N], per-wheel WU of truth and prediction is
    added for the ``force_wr_z_*`` channels. Where the prediction has a band (``std_<channel>``,
    one standard deviation), ``coverage95`` is the fraction of true samples inside its 95 %
    band.
    """
    check_order(truth.meta, pred.meta)
    check_same_run(truth.meta, pred.meta)
    t = truth.time
    shared = [c for c in pred.columns if c.startswith("force_") and c in truth]
    names = list(channels) if channels is not None else shared
    if not names:
        raise SignalError("truth and prediction share no force column (force_*): nothing to "
                          "compare")
    for c in names:
        for which, sig in (("truth", truth), ("prediction", pred)):
            if c not in sig:
                raise SignalError(f"column {c!r} is missing from the {which}")
    truth.require(names)
    pred.require(names)
    mask = t >= t[0] + skip_s
    if mask.sum() < 3:
        raise SignalError(f"skip_s = {skip_s}: leaves fewer than 3 samples")
    same_base = pred.time.size == t.size and np.allclose(pred.time, t, rtol=0, atol=1e-9)
    if not same_base:
        # a prediction sampled more coarsely (a 200 Hz recording of a 1 kHz truth) cannot
        # reach into the truth's last (or first) partial sample interval: compared on the
        # truth's samples inside its span, if it falls short by less than one of its intervals
        p_dt = float(np.median(np.diff(pred.time))) if pred.time.size > 1 else 0.0
        tol = max(p_dt - truth.dt, 0.0) + 1e-9
        if pred.time[0] > t[mask][0] + tol or pred.time[-1] < t[-1] - tol:
            raise SignalError(
                f"the prediction's time base ({pred.time[0]:.4f}…{pred.time[-1]:.4f} s) does "
                f"not cover the truth's ({t[mask][0]:.4f}…{t[-1]:.4f} s after skip_s)")
        mask &= (t >= pred.time[0] - 1e-9) & (t <= pred.time[-1] + 1e-9)
        if mask.sum() < 3:
            raise SignalError("the prediction overlaps fewer than 3 of the truth's samples")
    dt = truth.dt
    result: dict[str, dict] = {}
    for c in names:
        x = truth[c][mask]
        y = pred[c] if same_base else np.interp(t, pred.time, pred[c])
        y = y[mask]
        row = compare_channel(x, y, dt)
        band = f"std_{c}"
        if band in pred.columns:
            sd = pred[band] if same_base else np.interp(t, pred.time, pred[band])
            row["coverage95"] = band_coverage(x, y, sd[mask])
        if q0 is not None and c.startswith("force_wr_z_"):
            row["q0_N"] = float(q0)
            row["wu_true"] = wheel_unloading(x, q0)
            row["wu_pred"] = wheel_unloading(y, q0)
        result[c] = row
    return result


def summarise(channel_metrics: dict[str, dict]) -> dict[str, float]:
    """Worst absolute peak error and time-history error per group (ss, ps, wr; vertical).

    A peak near zero (an empty wagon's unloaded nest) has its error relative to its channel's
    scale, a wheel load's minimum near lifting relative to Q0 (:func:`scaled_peak_errors`),
    not to itself: the relative error of a true minimum of 0 is infinite whatever the
    prediction, and said nothing (the empty wagon's Class 3 WR column read 100 % or inf
    wherever a wheel lifted). Every other peak's is (pred − true) / true as before."""
    out: dict[str, float] = {}
    for group in ("ss", "ps", "wr"):
        rows = [v for k, v in channel_metrics.items() if k.startswith(f"force_{group}_z_")]
        if not rows:
            continue
        errors = [scaled_peak_errors(r) for r in rows]
        out[f"{group}_peak_error_max"] = max(max(abs(e["err_min"]), abs(e["err_max"]))
                                             for e in errors)
        out[f"{group}_min_error_max"] = max(abs(e["err_min"]) for e in errors)
        out[f"{group}_max_error_max"] = max(abs(e["err_max"]) for e in errors)
        out[f"{group}_th_error_max"] = max(r["th_error"] for r in rows)
        out[f"{group}_true_min"] = min(r["true_min"] for r in rows)
        out[f"{group}_true_max"] = max(r["true_max"] for r in rows)
        out[f"{group}_pred_min"] = min(r["pred_min"] for r in rows)
        out[f"{group}_pred_max"] = max(r["pred_max"] for r in rows)
        covered = [r["coverage95"] for r in rows if "coverage95" in r]
        if covered:
            out[f"{group}_coverage95_min"] = min(covered)
            out[f"{group}_coverage95_max"] = max(covered)
    return out


def table1(rows: dict[float, tuple[float, float]]) -> dict:
    """The paper's Table 1 from {speed_kmh: (simulated max WU, predicted max WU)}.

    Error per speed = (sim − pred) / sim; the average is over all speeds, as in the paper.
    """
    speeds = sorted(rows)
    out = {"rows": {}, "speeds_kmh": speeds}
    errs = []
    for v in speeds:
        sim, pred = rows[v]
        err = (sim - pred) / sim if sim != 0 else (0.0 if pred == 0 else math.inf)
        errs.append(err)
        out["rows"][f"{v:g}"] = {"sim_wu": sim, "pred_wu": pred, "error": err}
    out["error_avg"] = float(np.mean(errs)) if errs else math.nan
    return out
