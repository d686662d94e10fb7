"""The Table 1 WU benchmark's run selection: ``--detail NAME=VALUE`` changes the truth's model
detail (the elasto-plastic wedges), numbers read as numbers, and a malformed change is refused."""
import argparse
import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _benchmark():
    spec = importlib.util.spec_from_file_location("table1_wu", ROOT / "benchmarks" / "table1_wu.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_detail_changes_reach_the_truth_run_and_numbers_read_as_numbers():
    bench = _benchmark()
    assert bench.detail_change("wedge_law=elastoplastic") == ("wedge_law", "elastoplastic")
    assert bench.detail_change("centre_bowl_height=0.6") == ("centre_bowl_height", 0.6)
    run = bench.table1_run(40.0, 4, 2.5e-4, {"wedge_law": "elastoplastic"})
    assert run.detail["wedge_law"] == "elastoplastic"
    assert run.track.seed == 4 and run.solver.step_s == 2.5e-4 and run.speed_kmh == 40.0


@pytest.mark.parametrize("text", ["wedge_law", "=elastoplastic"])
def test_a_change_without_name_or_value_is_refused(text):
    with pytest.raises(argparse.ArgumentTypeError, match="expected NAME=VALUE"):
        _benchmark().detail_change(text)


def test_a_method_takes_its_options_typed_and_a_malformed_option_is_refused():
    bench = _benchmark()
    assert bench.method_spec("rigidbody") == ("rigidbody", {})
    assert bench.method_spec("kalman:axlebox=false,track_class=4") == (
        "kalman", {"axlebox": False, "track_class": 4.0})
    assert bench.method_spec("kalman:wheelsets=sideframe") == ("kalman", {"wheelsets": "sideframe"})
    with pytest.raises(argparse.ArgumentTypeError, match="OPTION=VALUE"):
        bench.method_spec("kalman:axlebox")
