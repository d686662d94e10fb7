"""Metrics in the paper's conventions, and the CI gate."""
import json
from pathlib import Path
import math

import numpy as np
import pandas as pd
import pytest

from scenarios.errors import ScenarioError, SignalError
from scenarios.signals import Signals
from validation import gate, metrics
from validation.cli import main


def test_peak_error_is_pred_minus_true_over_true():
    true = np.array([100.0, 166.4, 97.5])
    pred = np.array([100.0, 163.4, 97.0])
    e = metrics.peak_errors(true, pred)
    assert e["err_max"] == pytest.approx((163.4 - 166.4) / 166.4)
    assert e["err_min"] == pytest.approx((97.0 - 97.5) / 97.5)


def test_time_history_error_relative_to_dynamic_part():
    t = np.arange(1000) / 1000.0  # whole periods
    true = 1e5 + 1e4 * np.sin(2 * np.pi * 3 * t)
    assert metrics.time_history_error(true, true) == 0.0
    assert metrics.time_history_error(true, true + 1e3) == pytest.approx(1e3 / (1e4 / np.sqrt(2)))


def test_lag_of_a_delayed_signal():
    dt = 1e-3
    t = np.arange(0, 4, dt)
    true = np.exp(-((t - 2) / 0.1) ** 2)
    pred = np.exp(-((t - 2.025) / 0.1) ** 2)
    assert metrics.lag(true, pred, dt) == pytest.approx(0.025, abs=dt)
    assert metrics.correlation(true, true) == pytest.approx(1.0)


def test_wheel_unloading_and_table1_sign_convention():
    assert metrics.wheel_unloading(np.array([127.4, 50.96]), 127.4) == pytest.approx(0.6)
    t = metrics.table1({10.0: (0.074, 0.091), 50.0: (0.342, 0.338)})
    assert t["rows"]["10"]["error"] == pytest.approx(-0.23, abs=0.005)  # paper: -23 %
    assert t["rows"]["50"]["error"] == pytest.approx(0.012, abs=0.001)  # paper: 1.2 %
    # by hand: ((0.074 - 0.091) / 0.074 + (0.342 - 0.338) / 0.342) / 2 = (-0.22973 + 0.01170) / 2
    assert t["error_avg"] == pytest.approx(-0.10902, abs=1e-5)


def _signals(values, **meta):
    t = np.arange(len(values)) / 100.0
    return Signals(pd.DataFrame({"time": t, "force_wr_z_w1l": values}), meta)


def test_compare_interpolates_and_skips_warmup():
    truth = _signals(np.r_[np.zeros(50), np.full(150, 1.0e5)])
    pred = _signals(np.r_[np.full(50, 9e9), np.full(150, 1.01e5)])
    rows = metrics.compare(truth, pred, skip_s=0.5, q0=1.0e5)
    r = rows["force_wr_z_w1l"]
    assert r["err_max"] == pytest.approx(0.01) and r["wu_true"] == pytest.approx(0.0)


def test_a_coarser_prediction_is_compared_where_it_reaches_and_a_short_one_refused():
    """A 200 Hz prediction of a 1 kHz truth whose record is 4.502 s long ends at 4.500 s, in the
    truth's last partial 5 ms: compared on the truth's samples up to there (a peak at the
    very end is not in it); one that stops more than one of its intervals short is refused."""
    t = np.arange(4503) / 1000.0
    f = 1.0e5 + 1.0e4 * np.sin(2 * np.pi * t)
    f[-1] = 5e5                                   # after the prediction's end: not compared
    truth = Signals(pd.DataFrame({"time": t, "force_wr_z_w1l": f}))
    tp = np.arange(901) / 200.0                   # 0 … 4.500 s
    pred = Signals(pd.DataFrame({"time": tp, "force_wr_z_w1l": 1.0e5 + 1.0e4 * np.sin(2 * np.pi * tp)}))
    r = metrics.compare(truth, pred, q0=1.0e5)["force_wr_z_w1l"]
    assert abs(r["err_max"]) < 1e-3 and abs(r["err_min"]) < 1e-3
    short = Signals(pred.data.iloc[:-2].reset_index(drop=True))     # ends at 4.490 s
    with pytest.raises(SignalError, match="does not cover the truth's"):
        metrics.compare(truth, short)


def test_compare_needs_shared_force_columns():
    t = np.arange(10) / 100.0
    truth = Signals(pd.DataFrame({"time": t, "force_wr_z_w1l": t}))
    pred = Signals(pd.DataFrame({"time": t, "force_ps_z_w1l": t}))
    with pytest.raises(SignalError, match="share no force column"):
        metrics.compare(truth, pred)
    with pytest.raises(SignalError, match="force_ps_z_w1l.*missing from the truth"):
        metrics.compare(truth, pred, channels=["force_ps_z_w1l"])


def test_compare_refuses_two_different_runs_of_the_same_length():
    values = np.full(200, 1.0e5)
    case1 = dict(scenario="case1", track_kind="case1", config={"track": {"kind": "case1"}})
    case2 = dict(scenario="case2", track_kind="case2", config={"track": {"kind": "case2"}})
    with pytest.raises(SignalError, match="different runs.*scenario 'case2' against 'case1'"):
        metrics.compare(_signals(values, **case2), _signals(values, **case1))
    seeded = [dict(scenario="fra", config={"track": {"kind": "fra", "seed": s}}) for s in (3, 4)]
    with pytest.raises(SignalError, match="a different track"):
        metrics.compare(_signals(values, **seeded[0]), _signals(values, **seeded[1]))
    # the same run, its prediction from a noisy copy, or files that carry no run metadata
    noisy = dict(case1, config={**case1["config"], "sensors": {"noise_rms": 0.05}})
    for truth_meta, pred_meta in ((case1, noisy), ({}, case2), (case1, {})):
        metrics.compare(_signals(values, **truth_meta), _signals(values, **pred_meta))


def _metrics_within(limits, fraction=0.5):
    """A metrics dict that holds every limit (each value at ``fraction`` of its bound)."""
    m: dict = {}
    for lim in limits:
        parts = gate.split_path(lim.metric)      # a quoted row name may hold a dot
        keys = [["40", "80"] if p == "*" else [p] for p in parts]
        import itertools

        for combo in itertools.product(*keys):
            cur = m
            for p in combo[:-1]:
                cur = cur.setdefault(p, {})
            cur[combo[-1]] = lim.value * fraction if lim.bound != "min" else lim.value * 2
    return m


METRICS = _metrics_within(gate.load_thresholds())


def test_shipped_thresholds_hold_the_papers_limits_or_tighter():
    by_metric = {lim.metric: lim.value for lim in gate.load_thresholds()}
    assert by_metric["cases.case1.methods.rigidbody.summary.wr_peak_error_max"] <= 0.018
    assert by_metric["cases.case2.methods.rigidbody.summary.ps_peak_error_max"] <= 0.039
    assert by_metric["cases.case2.methods.rigidbody.summary.wr_peak_error_max"] <= 0.039
    assert by_metric["table1.methods.rigidbody.rows.*.error"] <= 0.10


def test_thresholds_hold_on_good_metrics():
    assert gate.check(METRICS, gate.load_thresholds()) == []


def test_gate_lists_every_violated_limit_with_its_value():
    bad = json.loads(json.dumps(METRICS))
    bad["cases"]["case1"]["methods"]["rigidbody"]["summary"]["wr_peak_error_max"] = 0.025
    bad["table1"]["methods"]["rigidbody"]["rows"]["80"]["error"] = -0.15
    lines = gate.check(bad, gate.load_thresholds())
    assert len(lines) == 2
    assert "case1.methods.rigidbody.summary.wr_peak_error_max = 0.025" in lines[0]
    assert "rows.80.error = -0.15" in lines[1]


def test_gate_speed_filter_ignores_low_speeds():
    m = json.loads(json.dumps(METRICS))
    m["table1"]["methods"]["rigidbody"]["rows"]["10"] = {"error": -0.23}
    # -23 % at 10 km/h is outside the 40-80 km/h band of the paper's limit
    assert gate.check(m, gate.load_thresholds()) == []


def test_gate_reads_a_quoted_key_that_holds_dots():
    m = {"rows": {"noise 0.1 m/s²": {"class3_wu": {"10": 0.02, "20": -0.3}}, "noise 0": {}}}
    limit = gate.Limit('rows."noise 0.1 m/s²".class3_wu.*', "abs_max", 0.05)
    assert gate.split_path(limit.metric) == ["rows", "noise 0.1 m/s²", "class3_wu", "*"]
    assert gate.check(m, [limit]) == [
        "rows.noise 0.1 m/s².class3_wu.20 = -0.3: violates |x| <= 0.05"]
    # unquoted, the dots split the name and nothing is found: a violation, not a pass
    assert "missing" in gate.check(m, [gate.Limit("rows.noise 0.1 m/s².class3_wu.*",
                                                  "abs_max", 0.05)])[0]


def test_gate_fails_on_a_missing_metric():
    m = json.loads(json.dumps(METRICS))
    n_case2 = sum(lim.metric.startswith("cases.case2") for lim in gate.load_thresholds())
    del m["cases"]["case2"]
    lines = gate.check(m, gate.load_thresholds())
    assert len(lines) == n_case2 and all("missing" in x for x in lines)


def test_check_command_exit_codes(tmp_path, capsys):
    good, bad = tmp_path / "good.json", tmp_path / "bad.json"
    good.write_text(json.dumps(METRICS))
    m = json.loads(json.dumps(METRICS))
    m["cases"]["case2"]["methods"]["full2d"]["summary"]["ps_peak_error_max"] = 0.06
    bad.write_text(json.dumps(m))
    assert main(["check", str(good)]) == 0
    assert main(["check", str(bad)]) == 1
    assert "ps_peak_error_max = 0.06" in capsys.readouterr().out
    (tmp_path / "broken.json").write_text("{")
    assert main(["check", str(tmp_path / "broken.json")]) == 2
    assert main(["check", str(tmp_path / "none.json")]) == 2


def test_check_with_the_thresholds_of_another_metrics_kind_is_refused(tmp_path, capsys):
    good = tmp_path / "metrics.json"
    good.write_text(json.dumps(METRICS))
    rc = main(["check", str(good), "--thresholds",
               str(Path(gate.DEFAULT_THRESHOLDS).with_name("thresholds_robustness.toml"))])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert len(err.strip().splitlines()) == 1 and "no limit's metric" in err
    assert "wrong thresholds file" in err
    m = json.loads(json.dumps(METRICS))      # some limits' metrics missing: still violations
    del m["cases"]["case2"]
    good.write_text(json.dumps(m))
    assert main(["check", str(good)]) == 1


def test_a_toml_file_with_a_byte_order_mark_is_read(tmp_path):
    """An editor that saves UTF-8 with a byte-order mark: the file is read as without it."""
    p = tmp_path / "t.toml"
    p.write_bytes(b"\xef\xbb\xbf[[limit]]\nmetric = 'a'\nmax = 1\n")
    assert [(x.metric, x.bound, x.value) for x in gate.load_thresholds(p)] == [("a", "max", 1.0)]
    p.write_bytes(b"[[limit]]\nmetric = '\xff'\nmax = 1\n")
    with pytest.raises(ScenarioError, match="not UTF-8"):
        gate.load_thresholds(p)


@pytest.mark.parametrize("text, message", [
    ("[[limit]]\nabs_max = 0.1\n", "metric: missing"),
    ("[[limit]]\nmetric = 'a'\n", "exactly one of"),
    ("[[limit]]\nmetric = 'a'\nabs_max = 'x'\n", "must be a number"),
    ("[[limit]]\nmetric = 'a'\nmax = 1\nmin = 0\n", "exactly one of"),
    ("[[limit]]\nmetric = 'a'\nmax = 1\ncolour = 2\n", "colour: unknown key"),
    ("[thresholds]\n", "unknown key"),
    ("[[limit]]\nmetric = 'a.\"b c'\nmax = 1\n", "quoted key is not closed"),
    ("[[limit]]\nmetric = 'a.\"b\"c'\nmax = 1\n", "followed by a dot"),
    ("[[limit]]\nmetric = 'a..b'\nmax = 1\n", "an empty key"),
    ("[[limit]]\nmetric = 'a'\nabs_max = -0.01\n", "could never hold"),
    ("[[limit]]\nmetric = 'a'\nmax = nan\n", "must be a finite number"),
])
def test_bad_thresholds_file_is_an_error(tmp_path, text, message):
    p = tmp_path / "t.toml"
    p.write_text(text)
    with pytest.raises(ScenarioError, match=message):
        gate.load_thresholds(p)


def test_compare_command_writes_json(tmp_path, capsys):
    truth = _signals(np.linspace(1.2e5, 1.3e5, 200), load="loaded")
    pred = _signals(np.linspace(1.2e5, 1.31e5, 200))
    truth.write(tmp_path / "t.parquet")
    pred.write(tmp_path / "p.csv")
    assert main(["compare", str(tmp_path / "t.parquet"), str(tmp_path / "p.csv"), "--json",
                 str(tmp_path / "m.json")]) == 0
    out = json.loads((tmp_path / "m.json").read_text())
    assert out["channels"]["force_wr_z_w1l"]["err_max"] == pytest.approx(0.01 / 1.3, rel=1e-6)
    assert "force_wr_z_w1l" in capsys.readouterr().out


def test_compare_command_bad_input_exits_nonzero(tmp_path):
    _signals(np.ones(20)).write(tmp_path / "t.parquet")
    assert main(["compare", str(tmp_path / "t.parquet"), str(tmp_path / "missing.parquet"),
                 "--json", str(tmp_path / "m.json")]) == 2
    assert not (tmp_path / "m.json").exists()


def test_summary_error_of_a_lifted_wheel_is_relative_to_the_channel():
    """A wheel that lifts in the truth (minimum 0) predicted at -3 kN: 5 % of the channel's
    60 kN scale, not an infinite relative error; a minimum away from zero keeps its own."""
    true = np.concatenate([np.full(50, 40e3), np.zeros(10), np.full(50, 60e3)])
    lifted = metrics.compare_channel(true, np.where(true == 0, -3e3, true), 1e-3)
    s = metrics.summarise({"force_wr_z_w1l": lifted})
    assert metrics.peak_errors(true, np.where(true == 0, -3e3, true))["err_min"] == math.inf
    assert s["wr_min_error_max"] == pytest.approx(0.05)
    kept = metrics.compare_channel(true + 30e3, np.where(true == 0, 27e3, true + 30e3), 1e-3)
    assert metrics.summarise({"force_wr_z_w1l": kept})["wr_min_error_max"] == pytest.approx(
        0.1)


def test_a_wheel_near_lifting_has_its_minimum_error_relative_to_q0():
    """True minimum 2.9 kN, predicted 1.1 kN, Q0 25 kN: -7.2 % of Q0 (the WU error in points),
    not -63 % of itself; through compare's q0, in the summary and the display alike."""
    t = np.linspace(0.0, 1.0, 200)
    true = 25e3 + 22e3 * np.sin(2 * math.pi * 3 * t)
    true -= true.min() - 2.9e3
    pred = true.copy()
    pred[np.argmin(true)] = 1.1e3
    truth, p = _signals(true, load="empty"), _signals(pred)
    rows = metrics.compare(truth, p, q0=25e3)
    row = rows["force_wr_z_w1l"]
    assert row["err_min"] == pytest.approx(-1.8 / 2.9)
    e = metrics.scaled_peak_errors(row)
    assert e["basis_min"] == "q0" and e["err_min"] == pytest.approx(-1.8 / 25)
    assert metrics.summarise(rows)["wr_min_error_max"] == pytest.approx(1.8 / 25)
    # loaded, the minimum far from lifting: its own relative error, as the paper's
    rows = metrics.compare(truth, p, q0=5e3)
    assert metrics.summarise(rows)["wr_min_error_max"] == pytest.approx(1.8 / 2.9)


def test_compare_refuses_the_same_case_at_another_speed():
    """Case 1 at 80 km/h against its truth at 60 km/h is another run; a speed told 2 % off
    (the robustness suite's speed error) is the same run."""
    values = np.full(200, 1.0e5)
    case1 = dict(scenario="case1", track_kind="case1", config={"track": {"kind": "case1"}})
    with pytest.raises(SignalError, match=r"different runs.*speed_kmh 60 against 80, more than "
                                          r"5 % apart"):
        metrics.compare(_signals(values, **case1, speed_kmh=60.0),
                        _signals(values, **case1, speed_kmh=80.0))
    metrics.compare(_signals(values, **case1, speed_kmh=60.0),
                    _signals(values, **case1, speed_kmh=61.2))
    metrics.compare(_signals(values, **case1, speed_kmh=60.0), _signals(values, **case1))


def _wheel_loads(seed, meta=None, n=4000):
    """A table of the eight wheel loads: 120 kN plus a random 2-20 Hz motion of 20 kN RMS."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 1e-3
    data = {"time": t}
    for w in ("w1l", "w1r", "w2l", "w2r", "w3l", "w3r", "w4l", "w4r"):
        x = np.convolve(rng.normal(size=n), np.hanning(41), mode="same")
        data[f"force_wr_z_{w}"] = 120e3 + 20e3 * x / x.std()
    return Signals(pd.DataFrame(data), dict(meta or {}))


def test_a_prediction_that_does_not_follow_its_truth_is_warned_of():
    """Two records whose metadata cannot tell them apart: the wheel loads of one against the
    other's correlate near 0, their time-history error above 100 %; a prediction of the same
    record (its truth with 30 % noise of the motion) is not warned of."""
    truth, other = _wheel_loads(1), _wheel_loads(2)
    warned = metrics.unrelated_warning(metrics.compare(truth, other))
    assert len(warned) == 1 and warned[0].startswith(
        "the predicted wheel loads do not follow the true ones (median correlation ")
    noisy = Signals(truth.data.copy(), {})
    rng = np.random.default_rng(3)
    for c in noisy.columns[1:]:
        noisy.data[c] = noisy.data[c] + 6e3 * rng.normal(size=len(noisy.data))
    assert metrics.unrelated_warning(metrics.compare(truth, noisy)) == []


def test_a_truth_and_a_prediction_given_the_other_way_round_are_refused():
    truth = _wheel_loads(1, {"load": "loaded"})
    pred = _wheel_loads(1, {"load": "loaded", "inverse_method": "kalman"})
    metrics.compare(truth, pred)
    with pytest.raises(SignalError, match="the first file is a prediction .*'kalman'.* give the "
                                          "truth .* first"):
        metrics.compare(pred, truth)
    metrics.compare(pred, pred)          # two predictions: each may stand for the other


def test_compare_warns_of_a_prediction_in_part_or_at_another_level(tmp_path, capsys):
    """compare took the channels the two files share without a word: a prediction without
    two wheels' loads gave a maximum WU over six wheels, and one in kN its table of -99.9 %
    errors with no hint why. Now each is warned of, on the screen and in --json; a whole
    prediction at the truth's level is not."""
    import json

    from validation.cli import main

    truth = _wheel_loads(1, {"load": "loaded"})
    truth.write(tmp_path / "truth.parquet")
    part = Signals(truth.data.drop(columns=["force_wr_z_w4l", "force_wr_z_w4r"]), {})
    part.write(tmp_path / "part.parquet")
    kn = Signals(truth.data.copy(), {})
    for c in kn.columns[1:]:
        kn.data[c] = kn.data[c] / 1e3
    kn.write(tmp_path / "kn.parquet")
    Signals(truth.data.copy(), {}).write(tmp_path / "whole.parquet")
    expected = {"part": "the prediction has 6 of the 8 force_wr_z_* channels, not "
                        "force_wr_z_w4l, force_wr_z_w4r",
                "kn": "the predicted wheel loads' mean is 0.119 kN against the true 119 kN",
                "whole": None}
    for name, warning in expected.items():
        out_json = tmp_path / f"{name}.json"
        assert main(["compare", str(tmp_path / "truth.parquet"), str(tmp_path / f"{name}.parquet"),
                     "--json", str(out_json)]) == 0
        out = capsys.readouterr().out
        warned = json.loads(out_json.read_text())["warnings"]
        if warning is None:
            assert "warning:" not in out and warned == []
        else:
            assert f"warning: {warning}" in out, out
            assert len(warned) == 1 and warned[0].startswith(warning)
