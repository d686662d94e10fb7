"""The robustness suite's pieces: perturbations of the truth and the sensors, tables, metrics."""
import json

import numpy as np
import pandas as pd
import pytest

from scenarios import channels as ch
from scenarios.signals import Signals
from scenarios.wagon import WagonParameters
from validation import robustness as rb


def test_offset_sensor_follows_the_rigid_body():
    w = WagonParameters()
    t = np.linspace(0.0, 1.0, 11)
    # pure pitch + roll acceleration field a_z(x, y) = 2 + 0.3 x - 0.5 y
    field = {p: 2.0 + 0.3 * w.bogie_x[int(p[1]) - 1]
             - 0.5 * (w.sideframe_y if p[2] == "l" else -w.sideframe_y) for p in ch.BOGIE_SIDES}
    df = pd.DataFrame({"time": t, **{f"acc_carbody_z_{p}": np.full_like(t, v)
                                     for p, v in field.items()}})
    got = rb.offset_sensor(Signals(df, {}), w, 0.2, -0.2)
    x, y = w.bogie_x[0] + 0.2, w.sideframe_y - 0.2
    assert got["acc_carbody_z_b1l"] == pytest.approx(2.0 + 0.3 * x - 0.5 * y)
    assert np.array_equal(got["acc_carbody_z_b2r"], df["acc_carbody_z_b2r"])


def test_truth_wagon_payload_scales_mass_and_inertia():
    run = rb.Case("case1").run()
    p = next(x for x in rb.PERTURBATIONS if x.name == "car-body mass +5 %")
    w = rb.truth_wagon(run, p)
    n = WagonParameters()
    assert w.carbody.mass == pytest.approx(1.05 * n.carbody.mass)
    assert w.carbody.iyy == pytest.approx(1.05 * n.carbody.iyy)
    assert w.carbody.z == n.carbody.z
    q = next(x for x in rb.PERTURBATIONS if x.name == "primary roll x3")
    assert rb.truth_wagon(run, q).primary_roll_stiffness == pytest.approx(
        3 * n.primary_roll_stiffness)


def test_every_truth_perturbation_is_a_valid_model():
    from forward.detail import ModelDetail

    run = rb.Case("case2", "empty").run()
    for p in rb.PERTURBATIONS:
        rb.truth_wagon(run, p)
        ModelDetail().replace(**p.detail)
    assert set(rb.QUICK) <= {p.name for p in rb.PERTURBATIONS}


def test_jobs_share_a_truth_per_case():
    jobs = rb.jobs(quick=True)
    keys = {(j.case.key, j.truth[0].truth_key) for j in jobs}
    assert len(keys) == len(jobs)
    # one job per case and truth, the braking row on Class 3 at its starting speed only
    assert len(jobs) == sum(len({p.truth_key for p in rb.perturbations(True) if p.applies(c)})
                            for c in rb.cases(True))
    assert len(jobs) < len({p.truth_key for p in rb.perturbations(True)}) * len(rb.cases(True))


def test_jobs_select_rows_and_cases(tmp_path, capsys):
    """``robustness --row R --case K``: only those perturbations on those cases (Case 1 / 2
    loaded or empty, the Class 3 track at every speed); an unknown case or row is refused
    naming it, before any simulation."""
    from scenarios.errors import ScenarioError
    from validation.cli import main

    jobs = rb.jobs(quick=False, rows=("nominal", "primary roll none"),
                   kinds=("case2", "class3"))
    assert {j.case.key for j in jobs} == {"case2"} | {f"class3_{v:g}"
                                                      for v in rb.CLASS3_SPEEDS_KMH}
    assert {p.name for j in jobs for p in j.truth} == {"nominal", "primary roll none"}
    assert [c.key for c in rb.cases(False, ("case1_empty",))] == ["case1_empty"]
    # the empty wagon on the Class 3 track's first 150 m, in the full suite only
    empty = rb.cases(False, ("class3_empty",))
    assert [c.key for c in empty] == ["class3_40_empty", "class3_80_empty"]
    assert all(c.run().track.length_m == 150.0 and c.run().wagon.load == "empty" for c in empty)
    with pytest.raises(ScenarioError, match="class3_empty: not in the quick suite"):
        rb.cases(True, ("class3_empty",))
    with pytest.raises(ScenarioError, match="'class4'"):
        rb.cases(False, ("class4",))
    with pytest.raises(ScenarioError, match="case1_empty: not in the quick suite"):
        rb.cases(True, ("case1_empty",))             # selecting nothing is not a result
    out = tmp_path / "out"
    assert main(["robustness", "--out", str(out), "--row", "primary roll zero"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "'primary roll zero'" in err[0], err
    assert not out.exists()


def _fake(case, name, wr, ps, wu, cov):
    return {"case": case, "rows": {name: {"kalman": {
        "wr_peak_error_max": wr, "ps_peak_error_max": ps, "ss_peak_error_max": ps,
        "wu_true": 0.2, "wu_pred": 0.2 * (1 - wu), "wu_error": wu, "coverage95": cov}}}}


def test_collect_render_and_figure(tmp_path):
    res = [_fake("case1", "nominal", 0.004, 0.003, 0.01, 0.95),
           _fake("case2", "nominal", 0.02, 0.01, 0.02, 0.91),
           _fake("class3_40", "nominal", 0.03, 0.02, -0.03, 0.97),
           _fake("case1", "noise 0.05 + bias 0.05 m/s²", 0.006, 0.004, 0.01, 0.99),
           _fake("case2", "noise 0.05 + bias 0.05 m/s²", 0.025, 0.01, 0.02, 0.93),
           _fake("class3_40", "noise 0.05 + bias 0.05 m/s²", 0.03, 0.02, 0.06, 0.96),
           _fake("class3_80_empty", "nominal", 0.31, 0.2, -0.07, 0.92)]
    m = rb.collect(res, quick=True, methods=("kalman",))
    w = m["methods"]["kalman"]["worst"]
    assert w["class3_empty_wu_abs"] == 0.07            # the empty wagon: its own columns
    assert "empty WU 80 km/h | empty WR 80 km/h" in rb.render(m)
    assert "| -7.00 % | 31.00 % |" in rb.render(m)
    failed = {"case": "case1", "rows": {"nominal": {"kalman": {"error": "diverged: at w3l"}}}}
    assert ("- failed: nominal, case1: diverged: at w3l"
            in rb.render(rb.collect(res + [failed], quick=True, methods=("kalman",))))
    assert w["case1_wr"] == 0.006 and w["case2_wr"] == 0.025
    assert w["class3_wu_abs"] == 0.06
    assert w["coverage95_min"] == 0.91 and w["coverage95_max"] == 0.99
    assert w["case1_noise_bias_ratio"] == pytest.approx(1.5)
    nominal = m["methods"]["kalman"]["rows"]["nominal"]
    assert nominal["case1_coverage95"] == 0.95 and nominal["case2_coverage95"] == 0.91
    text = rb.render(m)
    assert "| 91–97 % | 95.0 % | 91.0 % |" in text        # all cases, then Case 1, Case 2
    assert "| nominal | 0.40 % |" in text and "| 3.00 % |" not in text   # Class 3: WU only
    assert "| -3.00 % |" in text
    rb.figure(m, tmp_path / "f.png")
    assert (tmp_path / "f.png").stat().st_size > 1000
    json.dumps(m)


def test_robustness_thresholds_read_and_name_metrics_the_suite_writes():
    from pathlib import Path

    from validation import gate

    names = ("thresholds_robustness.toml", "thresholds_robustness_full.toml",
             "thresholds_robustness_sensors.toml", "thresholds_robustness_faults.toml")
    limits = [lim for name in names
              for lim in gate.load_thresholds(Path(rb.__file__).with_name(name))]
    assert limits
    for lim in limits:
        parts = gate.split_path(lim.metric)
        assert parts[0] == "methods" and parts[1] in rb.METHODS
        assert parts[2] in ("rows", "worst")
        if parts[2] == "rows":
            assert parts[3] == "*" or parts[3] in {p.name for p in rb.PERTURBATIONS}



def test_fault_rows_count_the_cases_warned_and_stay_out_of_the_worst():
    """A fault row's cells record whether the checks named it; the row gives the fraction of
    cases, the table "k of n", and the worst over the rows leaves the faults out."""
    res = [_fake("case1", "nominal", 0.004, 0.003, 0.01, 0.95),
           _fake("case1", rb.CARBODY_LATE_ROW, 0.05, 0.04, 0.01, 0.60),
           _fake("case2", "nominal", 0.02, 0.01, 0.01, 0.95),
           _fake("case2", rb.CARBODY_LATE_ROW, 0.06, 0.04, 0.01, 0.70)]
    res[1]["rows"][rb.CARBODY_LATE_ROW]["kalman"]["warned"] = True
    res[3]["rows"][rb.CARBODY_LATE_ROW]["kalman"]["warned"] = False
    m = rb.collect(res, quick=False, methods=("kalman",), names=("nominal", rb.CARBODY_LATE_ROW))
    mm = m["methods"]["kalman"]
    assert mm["rows"][rb.CARBODY_LATE_ROW]["warned"] == 0.5
    assert mm["worst"]["fault_warned_min"] == 0.5
    assert mm["worst"]["case1_wr"] == 0.004 and mm["worst"]["case2_wr"] == 0.02
    assert "| 1 of 2 |" in rb.render(m)


def test_a_faulty_measurement_is_late_and_mis_scaled_as_named():
    t = np.arange(1000) * 1e-3
    sig = Signals(pd.DataFrame({"time": t, "acc_carbody_z_b1l": np.sin(7 * t),
                                "acc_sideframe_z_b1l": np.cos(5 * t)}), {"speed_kmh": 60.0})
    out = rb.faulty(sig, {"acc_carbody_": 0.1}, {"acc_sideframe_z_b1l": 2.0})
    np.testing.assert_allclose(out["acc_carbody_z_b1l"][100:], np.sin(7 * t[:-100]), atol=1e-12)
    np.testing.assert_allclose(out["acc_sideframe_z_b1l"], 2 * np.cos(5 * t))


def test_told_rows_share_their_truth_and_tell_the_inverse():
    """The constant-wedge truth with the inverse told so shares the constant row's simulation;
    the reverse swap shares the nominal's; each inverts with the wagon it is told (the others
    with the nominal); a calibration of rows it does not calibrate is refused in one line."""
    from scenarios.wagon import WagonParameters
    from validation import calibration_suite

    rows = ("nominal", "wedge type constant", rb.CONSTANT_KNOWN_ROW, rb.CONSTANT_SWAP_ROW)
    jobs = rb.jobs(quick=False, rows=rows, kinds=("case1",))
    assert sorted(sorted(p.name for p in j.truth) for j in jobs) == sorted(
        [sorted(["nominal", rb.CONSTANT_SWAP_ROW]),
         sorted(["wedge type constant", rb.CONSTANT_KNOWN_ROW])])
    nominal = WagonParameters()
    by_name = {p.name: p for p in rb.PERTURBATIONS}
    assert rb.told_wagon(nominal, by_name["wedge type constant"]) is nominal
    assert rb.told_wagon(nominal, by_name[rb.CONSTANT_KNOWN_ROW]).wedge_type == "constant"
    assert rb.told_wagon(nominal, by_name[rb.CONSTANT_SWAP_ROW]) == nominal.replace(
        wedge_type="constant")
    assert by_name[rb.CONSTANT_SWAP_ROW].truth_key == by_name["nominal"].truth_key
    # a row named runs its empty wagon's calibration row too, where it has one
    assert calibration_suite.selected(("wedge type constant", "nominal")) == [
        "wedge type constant", "nominal, empty"]
    assert calibration_suite.selected(("centre-bowl radius 0.21 m",)) == [
        "centre-bowl radius 0.21 m", "centre-bowl radius 0.21 m, empty"]
    with pytest.raises(rb.ScenarioError, match="none of the rows named is calibrated"):
        calibration_suite.selected(("side-bearer clearance 3 mm",))


def _static_forces(sig, wagon):
    """``sig`` given the truth's force columns at the wagon's static loads (a truth at rest)."""
    for names, f in ((ch.FORCE_WR_Z, wagon.static_wheel_load),
                     (ch.FORCE_PS_Z, wagon.static_primary_load),
                     (ch.FORCE_SS_Z, wagon.static_nest_load)):
        for c in names:
            sig.data[c] = f


def test_a_diverged_method_is_its_cell_not_the_end_of_the_suite(monkeypatch, quiet_run):
    """A method whose result diverges (rigidbody on the empty wagon at 80 km/h on Class 3)
    leaves an error in its own cell; the job's other methods are still compared."""
    import inverse
    from scenarios.errors import InversionError

    sig = quiet_run(duration_s=3.0, load="empty", speed_kmh=80.0)
    _static_forces(sig, WagonParameters(load="empty"))
    monkeypatch.setattr(rb, "_simulate", lambda run, wagon, detail: sig)
    real = inverse.invert

    def invert(signals, method, **kw):
        if method == "rigidbody":
            raise InversionError("method 'rigidbody' diverged: wheel load 370 kN at w3l")
        return real(signals, method, **kw)

    monkeypatch.setattr(inverse, "invert", invert)
    job = [j for j in rb.jobs(quick=False, methods=("rigidbody", "kalman"), rows=("nominal",),
                              kinds=("class3_empty",)) if j.case.speed_kmh == 80.0][0]
    row = rb.run_suite_job(job)["rows"]["nominal"]
    assert row["rigidbody"] == {"error": "method 'rigidbody' diverged: wheel load 370 kN at w3l"}
    assert "wr_peak_error_max" in row["kalman"]


def test_a_prediction_that_cannot_be_compared_is_its_cell_not_the_end_of_the_suite(
        monkeypatch, quiet_run):
    """The full suite once ended after 70 minutes on one cell's SignalError from the
    comparison (a 200 Hz record on the empty Class 3 case); now that cell carries the error and
    the job's other methods are compared."""
    from scenarios.errors import SignalError
    from validation import metrics

    sig = quiet_run(duration_s=3.0)
    _static_forces(sig, WagonParameters())
    monkeypatch.setattr(rb, "_simulate", lambda run, wagon, detail: sig)
    real = metrics.compare

    def compare(truth, pred, **kw):
        if "std_force_wr_z_w1l" not in pred.columns:          # rigidbody's: no bands
            raise SignalError("the prediction's time base does not cover the truth's")
        return real(truth, pred, **kw)

    monkeypatch.setattr(metrics, "compare", compare)
    job = [j for j in rb.jobs(quick=True, methods=("rigidbody", "kalman"), rows=("nominal",),
                              kinds=("case1",))][0]
    row = rb.run_suite_job(job)["rows"]["nominal"]
    assert row["rigidbody"] == {"error": "the prediction's time base does not cover the truth's"}
    assert "wr_peak_error_max" in row["kalman"]


def test_a_failed_calibration_or_inversion_is_its_cells_in_the_calibration_suite(
        monkeypatch, quiet_run):
    """In ``robustness --calibrate`` a calibration that is refused leaves its mode's cells
    with the error and an inversion that diverges its case's; the report lists them and the
    row's other cells are computed."""
    import inverse
    from inverse import calibration
    from scenarios.errors import InversionError
    from validation import calibration_suite as cs

    sig = quiet_run(duration_s=3.0)
    _static_forces(sig, WagonParameters())
    monkeypatch.setattr(rb, "_simulate", lambda run, wagon, detail: sig)

    def calibrate(records, nominal, **kw):
        raise rb.ScenarioError("calibration record: too short to calibrate")

    real = inverse.invert
    calls = []

    def invert(signals, method, **kw):        # Case 1, then Case 2 (only "before" is left)
        calls.append(method)
        if len(calls) == 2:
            raise InversionError("method 'kalman' diverged: wheel load 370 kN at w3l")
        return real(signals, method, **kw)

    monkeypatch.setattr(calibration, "calibrate", calibrate)
    monkeypatch.setattr(inverse, "invert", invert)
    row = cs.run_job("car-body mass +5 %")
    assert row["accelerations"] == {"error": "calibration: calibration record: too short to "
                                             "calibrate"}
    assert row["wheel loads"]["error"].startswith("calibration:")
    assert "case1_wr" in row["before"] and "case2_wr" not in row["before"]
    assert row["before"]["error"] == "case2: method 'kalman' diverged: wheel load 370 kN at w3l"
    text = cs.render({"method": "kalman", "rows": {row.pop("name"): row}, "worst": {},
                      "record": {"track": "t", "speed_kmh": 60.0, "force_noise_fraction": 0.01}})
    assert "- failed: car-body mass +5 %, accelerations: calibration:" in text
    assert "- failed: car-body mass +5 %, before: case2: method 'kalman' diverged" in text
