"""The robustness section of ``reproduce``: its rows, an earlier suite read back, the report's
section and the gate's limits on it."""
import json

import pytest

from scenarios.errors import ScenarioError
from validation import gate, report
from validation import reproduce as rep
from validation import robustness as rb


def _suite():
    res = [{"case": case, "rows": {name: {m: {
        "wr_peak_error_max": 0.01, "ps_peak_error_max": 0.008, "ss_peak_error_max": 0.005,
        "wu_true": 0.2, "wu_pred": 0.19, "wu_error": 0.05, "coverage95": 0.93}
        for m in rb.QUICK_METHODS} for name in rb.REPORT_ROWS}}
        for case in ("case1", "case2", "class3_40", "class3_80", "joint")]
    return rb.collect(res, True, rb.QUICK_METHODS, rb.REPORT_ROWS)


def test_report_rows_are_the_briefs_subset_of_the_quick_suite():
    names = [p.name for p in rb.perturbations(True, rb.REPORT_ROWS)]
    assert names == [p.name for p in rb.PERTURBATIONS if p.name in rb.REPORT_ROWS]
    assert set(rb.REPORT_ROWS) <= set(rb.QUICK)
    families = {p.family for p in rb.PERTURBATIONS if p.name in rb.REPORT_ROWS}
    assert families == {"nominal", "noise + bias", "sensor position", "car-body mass",
                        "primary roll stiffness", "braking", "fault: sync", "fault: sync, aligned"}


def test_an_earlier_suite_is_read_back_and_its_files_copied(tmp_path):
    src = tmp_path / "rob"
    src.mkdir()
    m = _suite()
    (src / "robustness.json").write_text(json.dumps(m))
    (src / "robustness.md").write_text("tables")
    got = rep._robustness(tmp_path / "out" / "robustness", "subset", src,
                          rb.read_suite(src), workers=1, progress=False)
    assert got["methods"] == m["methods"] and "earlier" in got["source"]
    assert (tmp_path / "out" / "robustness" / "robustness.md").read_text() == "tables"


@pytest.mark.parametrize("make, message", [
    (lambda d: None, "not a folder"),
    (lambda d: d.mkdir(), "no robustness.json in it"),
    (lambda d: (d.mkdir(), (d / "robustness.json").write_text("{")), "unreadable"),
    (lambda d: (d.mkdir(), (d / "robustness.json").write_text('{"cases": {}}')),
     "not the metrics of a robustness run"),
])
def test_a_folder_that_is_not_a_suite_is_refused_in_one_line(tmp_path, make, message):
    d = tmp_path / "rob"
    make(d)
    with pytest.raises(ScenarioError) as e:
        rb.read_suite(d)
    assert message in str(e.value) and "--robustness-from" in str(e.value)
    assert "\n" not in str(e.value)


def test_reproduce_refuses_a_bad_robustness_source_before_any_work(tmp_path, capsys):
    from validation.cli import main

    out = tmp_path / "res"
    assert main(["reproduce", "--out", str(out), "--robustness-from",
                 str(tmp_path / "none")]) == 2
    assert "--robustness-from" in capsys.readouterr().err
    assert not out.exists()


def test_report_has_the_robustness_section():
    m = _suite()
    m["source"], m["wall_s"] = "run here: subset", 123.0
    text = "\n".join(report._robustness(m))
    assert "## Robustness" in text and "### kalman" in text and "### rigidbody" in text
    assert "run here: subset, 123 s" in text
    assert f"| {rb.BRAKING_ROW} | 1.00 % |" in text
    assert "](robustness/robustness.png)" in text
    assert "\n# " not in text                       # no second title inside the report
    assert report._robustness(None) == []


def test_the_gate_reads_the_robustness_section():
    limits = [lim for lim in gate.load_thresholds() if lim.metric.startswith("robustness.")]
    assert any(lim.metric.endswith(f"{rb.BRAKING_ROW}.case1_wr") for lim in limits)
    for lim in limits:
        parts = gate.split_path(lim.metric)
        assert parts[1] == "methods" and parts[2] in rb.QUICK_METHODS
        assert parts[3] in ("rows", "worst")
        if parts[3] == "rows":
            assert parts[4] in rb.REPORT_ROWS
    # the subset's metrics, every value well inside: the section's limits hold; one crossed
    m = {"robustness": _suite()}
    for mm in m["robustness"]["methods"].values():
        for r in mm["rows"].values():
            for k in ("case1_wr", "case2_wr", "case2_ps", "joint_wr"):
                r[k] = 1e-4
            r["class3_wu"] = {s: 1e-4 for s in r["class3_wu"]}
            r["warned"] = 1.0
        mm["worst"] = {k: (1.0 if "ratio" in k else 1e-4) for k in mm["worst"]}
    assert gate.check(m, limits) == []
    m["robustness"]["methods"]["kalman"]["rows"][rb.BRAKING_ROW]["case1_wr"] = 0.5
    bad = gate.check(m, limits)
    assert len(bad) == 1 and rb.BRAKING_ROW in bad[0]
