"""The studies' own measurements: the wedges' stick fraction."""
import pytest

from scenarios.runs import load_run
from validation import studies


def _job(detail=None, **changes):
    d = load_run("case1").with_changes(**changes).resolved()
    if detail:
        d["detail"] = detail
    return studies.case_job({"run": d, "methods": ()})


def test_wedges_stick_throughout_a_tiny_dip_and_slip_on_the_design_dip():
    tiny = _job(**{"track.depth_mm": 0.2})
    assert min(tiny["stick_fraction"].values()) > 0.99     # 0.2 mm: far below break-out
    design = _job()
    assert max(design["stick_fraction"].values()) < 0.99   # 20 mm: they slip some of the time
    assert min(design["stick_fraction"].values()) > 0.5


def test_paper_assumption_truth_has_no_stick():
    r = _job(detail={"secondary": "kelvin_voigt"})
    assert set(r["stick_fraction"].values()) == {0.0}
    assert r["truth"]["wr_min_kN"] < 127.4 < r["truth"]["wr_max_kN"]


def test_unknown_study_is_refused(tmp_path):
    from scenarios.errors import ScenarioError

    with pytest.raises(ScenarioError, match="nonsense"):
        studies.run_studies(tmp_path / "out", ["nonsense"])
    assert not (tmp_path / "out").exists()
