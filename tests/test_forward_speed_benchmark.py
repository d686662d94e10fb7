"""The forward speed benchmark's solver levers: ``--detail NAME=VALUE`` reaches the model of
every run, and a run reports the solver's per-step statistics."""
import argparse
import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SHORT = """name = "short"
speed_kmh = 60.0
duration_s = 0.1

[track]
kind = "case1"
length_m = 7.0
depth_mm = 20.0
start_m = 1.0
shape = "cosine"
"""


def _benchmark():
    spec = importlib.util.spec_from_file_location("forward_speed",
                                                  ROOT / "benchmarks" / "forward_speed.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_detail_arguments_are_parsed_to_numbers_and_words():
    b = _benchmark()
    p = argparse.ArgumentParser()
    assert b._parse_detail(p, ["spectral_radius=0.5", "track=flexible"]) == {
        "spectral_radius": 0.5, "track": "flexible"}
    with pytest.raises(SystemExit):
        b._parse_detail(p, ["spectral_radius"])


def test_child_run_applies_the_detail_and_reports_solver_statistics(tmp_path):
    run = tmp_path / "short.toml"
    run.write_text(SHORT)
    r = _benchmark().child(str(ROOT), str(run), None, 1.0, False, {"spectral_radius": 0.5})
    assert r["model_detail"]["spectral_radius"] == 0.5
    assert r["steps"] == 201          # Exudyn's step index after the 200 steps of 0.1 s at 5e-4 s
    assert r["jacobians"] >= 1
    assert r["discontinuous"] >= 200      # at least one post-Newton (stick/slip) pass a step
    assert r["newton"] >= 200


def test_baseline_defaults_runs_the_baseline_without_the_new_settings():
    b = _benchmark()
    args = argparse.Namespace(step_s=1e-3, detail=["wedge_law=elastoplastic"],
                              baseline_defaults=True)
    assert b._settings_of("baseline", args) == (None, [])
    assert b._settings_of("this", args) == (1e-3, ["wedge_law=elastoplastic"])
    args.baseline_defaults = False
    assert b._settings_of("baseline", args) == (1e-3, ["wedge_law=elastoplastic"])


def test_case_names_a_run_of_a_sweep_by_its_speed():
    from scenarios.runs import load_run

    b = _benchmark()
    run = b._load_case("table1@60", load_run)
    assert run.speed_kmh == 60.0 and run.track.fra_class == 3
    with pytest.raises(SystemExit, match="no run at 55"):
        b._load_case("table1@55", load_run)
    empty = b._load_case("case2,wagon.load=empty,speed_kmh=40", load_run)
    assert empty.wagon.load == "empty" and empty.speed_kmh == 40.0
