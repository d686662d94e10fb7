"""The pipeline hands the inverse only what a wagon in service gives, and a reproduction is
written whole or not at all."""
import numpy as np
import pandas as pd
import pytest

from scenarios.signals import Signals
from validation import reproduce as rep
from validation.outputs import STAMP
from validation.pipeline import measured_inputs, nominal_wagon
from scenarios.runs import parse_run


def test_inverse_inputs_hold_no_true_force_and_no_truth_metadata():
    t = np.arange(10) / 1000.0
    df = pd.DataFrame({"time": t, "acc_carbody_z_b1l": t, "track_z_w1l": t,
                       "force_wr_z_w1l": t, "force_ss_z_b1l": t})
    s = Signals(df, {"speed_kmh": 60.0, "load": "loaded", "wagon": {"x": 1}, "config": {}})
    inp = measured_inputs(s)
    assert inp.columns == ["time", "acc_carbody_z_b1l", "track_z_w1l"]
    assert set(inp.meta) == {"speed_kmh", "load"}


def test_inverse_gets_the_nominal_wagon_not_the_varied_one():
    run = parse_run({"wagon": {"load": "empty", "scales": {"nest_vertical_stiffness": 1.2}}})
    assert run.build_wagon().nest_vertical_stiffness == pytest.approx(1.2 * 4.36e6)
    nom = nominal_wagon(run)
    assert nom.nest_vertical_stiffness == 4.36e6 and nom.load == "empty"


def test_reproduction_plan_is_the_papers():
    jobs = rep.plan(quick=True, methods=("simplified",))
    labels = [j.label for j in jobs]
    assert labels[:2] == ["case1", "case2"]
    assert labels[2:] == [f"table1@{v}" for v in (40, 50, 60, 70, 80)]
    full = rep.plan(quick=False, methods=("simplified",))
    assert [j.label for j in full[2:]] == [f"table1@{v}" for v in (10, 20, 30, 40, 50, 60, 70, 80)]
    # the same track realisation at every speed, quick or not
    assert {j.run["track"]["seed"] for j in jobs[2:] + full[2:]} == {3}
    assert {j.run["track"]["length_m"] for j in jobs[2:] + full[2:]} == {400.0}


def test_failed_reproduction_leaves_previous_results_untouched(tmp_path, monkeypatch):
    out = tmp_path / "results"
    out.mkdir()
    (out / "report.md").write_text("previous")
    (out / STAMP).write_text("")          # an earlier reproduction's folder

    def boom(job):
        raise RuntimeError("simulated failure")

    monkeypatch.setattr(rep, "run_job", boom)
    with pytest.raises(RuntimeError):
        rep.reproduce(out, quick=True, workers=1, progress=False)
    assert (out / "report.md").read_text() == "previous"
    assert [p.name for p in tmp_path.iterdir()] == ["results"]
    assert sorted(p.name for p in out.iterdir()) == sorted([STAMP, "report.md"])


def test_the_pipeline_runs_the_registry_s_methods():
    import inverse
    from validation.pipeline import METHODS, known_methods

    assert METHODS == inverse.METHODS and known_methods() == list(inverse.METHODS)
    nominal = inverse.get("simplified_nominal").make_options()
    assert nominal.eq13_static == "nominal"
    assert inverse.get("simplified").make_options().eq13_static == "paper"


@pytest.mark.parametrize("args, message", [
    (["--methods", "full2d,magic"], "unknown method 'magic'"),
    (["--methods", ","], "at least one method"),
    (["--workers", "0"], "--workers = 0"),
])
def test_reproduce_rejects_bad_options_before_running(tmp_path, capsys, args, message):
    from validation.cli import main

    out = tmp_path / "res"
    assert main(["reproduce", "--out", str(out), *args]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_a_machine_short_of_memory_runs_fewer_workers_instead_of_refusing(monkeypatch, caplog):
    from validation import resources

    runs = [(r, label, None) for r, _, label in rep._runs(quick=False, keep_runs=False)]
    need = max(resources.estimate(r).memory_bytes for r, _, _ in runs)
    # room for two of the largest run at once: 4 workers asked, 2 granted
    monkeypatch.setattr(resources, "available_memory",
                        lambda: 2.5 * need / resources.MEMORY_FRACTION)
    with caplog.at_level("WARNING"):
        assert resources.fitting_workers(runs, "reproduce", 4) == 2
    assert "2 workers instead of 4" in caplog.text
    monkeypatch.setattr(resources, "available_memory",
                        lambda: 0.5 * need / resources.MEMORY_FRACTION)
    with pytest.raises(resources.ResourceError, match="table1@10: needs about"):
        resources.fitting_workers(runs, "reproduce", 2)
