"""The studies' own measurements: the wedges' stick fraction."""
import pytest

from scenarios.runs import load_run
from validation import studies


def _job(detail=None, **changes):
    d = load_run("case1").with_changes(**changes).resolved()
    if detail:
        d["detail"] = detail
    return studies.case_job({"run": d, "methods": ()})


@pytest.mark.parametrize("law", ["elastoplastic", "bristle"])
def test_wedges_stick_throughout_a_tiny_dip_and_slip_on_the_design_dip(law):
    """Read from each wedge law's own state (the anchors, the bristle element's force): a
    law whose state is not read would give 0 here."""
    tiny = _job(detail={"wedge_law": law}, **{"track.depth_mm": 0.2})
    assert min(tiny["stick_fraction"].values()) > 0.99     # 0.2 mm: far below break-out
    design = _job(detail={"wedge_law": law})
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


def test_reproduce_takes_the_table1_study_only_from_a_study_folder(tmp_path):
    from scenarios.errors import ScenarioError

    with pytest.raises(ScenarioError, match="no studies.json"):
        studies.load_table1(tmp_path)
    (tmp_path / "studies.json").write_text('{"twist": {"rows": []}}')
    with pytest.raises(ScenarioError, match="no Table 1 study"):
        studies.load_table1(tmp_path)
    (tmp_path / "studies.json").write_text("{")
    with pytest.raises(ScenarioError, match="unreadable"):
        studies.load_table1(tmp_path)


def test_a_bad_studies_folder_stops_reproduce_before_any_work(tmp_path):
    from validation import reproduce as rep
    from scenarios.errors import ScenarioError

    with pytest.raises(ScenarioError, match="--studies"):
        rep.reproduce(tmp_path / "out", quick=True, workers=1, progress=False,
                      studies_from=tmp_path / "nowhere")
    assert not (tmp_path / "out").exists()


def test_studies_sections_of_the_report(tmp_path):
    """The report's study sections from the studies' dict: every row of the paper-assumption
    table, the sweep's and the Table 1 study's figures written, the Table 1 study's source."""
    err = {k: 0.01 for k in studies.PEAK_KEYS}
    rows = [{"label": f"{c} {t}", "methods": {"full2d": err}}
            for t in ("wedges", "kelvin_voigt") for c in ("case1", "case2")]
    sweep = [{"mu_w": mu, "k_stick": 5e7, "stick_mean": s, "stick_fraction": {"b1l": s},
              "methods": {"full2d": err}} for mu, s in ((0.0, 0.0), (0.1, 0.9))]
    sweep.append({"mu_w": None, "k_stick": None, "stick_mean": 0.0,
                  "stick_fraction": {"b1l": 0.0}, "methods": {"full2d": err}})
    t1 = {"speeds_kmh": [10.0, 80.0], "seeds": [1, 2], "track_length_m": 100.0,
          "wu": {"loaded": {"1": {"10": [0.3, 0.35], "80": [0.4, 0.5]}}}}
    d = {"paper_assumption": {"rows": rows}, "wedge_sweep": {"kind": "case1", "rows": sweep},
         "twist": {"rows": []}, "table1": t1, "table1_source": "quick",
         "wall_s": {"twist": 3.0}}
    text = "\n".join(studies.reproduce_md(d, tmp_path))
    assert text.count("| full2d | 1.00 % | 1.00 % | 1.00 % |") == 4
    assert "quick form" in text and "32.5 [30.0–35.0]" in text and "twist 3 s" in text
    assert (tmp_path / "fig_wedge_stick.png").is_file()
    assert (tmp_path / "fig_table1_study.png").is_file()
    del d["table1"]
    assert "Not run in a quick reproduction" in "\n".join(studies.reproduce_md(d, tmp_path))


def test_every_study_run_frees_its_model(monkeypatch):
    """A worker runs hundreds of study runs: each Exudyn model must be closed (an unclosed one
    is never freed; the full Table 1 study grew one worker to 12 GB before this)."""
    from forward.model import WagonModel
    from forward import twist

    closed, built = [], []
    close, init = WagonModel.close, WagonModel.__init__

    def counting_close(self):
        closed.append(id(self))
        close(self)

    def counting_init(self, *a, **k):
        built.append(id(self))
        init(self, *a, **k)

    monkeypatch.setattr(WagonModel, "close", counting_close)
    monkeypatch.setattr(WagonModel, "__init__", counting_init)
    d = load_run("case1").with_changes(**{"track.depth_mm": 0.2}).resolved()
    with_sticks = studies.case_job({"run": d, "methods": ()})
    without = studies.case_job({"run": d, "methods": (), "stick_fraction": False})
    assert with_sticks["stick_fraction"] and without["stick_fraction"] == {}
    assert with_sticks["truth"] == without["truth"]      # the element sensors change nothing
    twist.wheel_loads(load_run("case1").build_wagon(), {"w1l": 0.001})
    assert built and sorted(closed) == sorted(built)
