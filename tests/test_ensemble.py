"""The band calibration over an ensemble of wagons (validation/ensemble.py)."""
import math

import numpy as np
import pandas as pd
import pytest

from scenarios import channels as ch
from scenarios.errors import ScenarioError
from scenarios.signals import Signals
from scenarios.wagon import WagonParameters
from validation import ensemble


def test_members_are_drawn_from_the_band_s_own_stated_uncertainties():
    """The draws' spread is the kalman method's band options' defaults (read, not restated):
    log-normal primary roll with ln(factor) per sigma, the others normal."""
    from inverse.methods.kalman import BandOptions

    s = BandOptions()
    members = ensemble.draw_members(4000, seed=5)
    roll = np.log([m.primary_roll_factor for m in members])
    assert np.std(roll) == pytest.approx(math.log(s.band_primary_roll_factor), rel=0.05)
    for attr, sigma in (("carbody_mass_factor", s.band_carbody_mass),
                        ("nest_stiffness_factor", s.band_nest_stiffness),
                        ("speed_factor", s.band_speed),
                        ("wedge_friction_factor", s.band_wedge_friction),
                        ("centre_bowl_radius_factor", s.band_centre_bowl_radius)):
        x = np.array([getattr(m, attr) for m in members])
        assert np.mean(x) == pytest.approx(1.0, abs=3 * sigma / math.sqrt(4000)), attr
        assert np.std(x) == pytest.approx(sigma, rel=0.05), attr
    offs = np.array([m.sensor_offsets_m for m in members])          # (n, 4, 2)
    assert offs.shape == (4000, 4, 2)
    assert np.std(offs) == pytest.approx(s.band_sensor_position_m, rel=0.05)
    assert ensemble.draw_members(3, seed=5) == members[:3]          # reproducible
    # the plate's radius from a stream of its own: the other draws are those before it was
    # drawn (an ensemble's earlier members keep their wagons)
    rng = np.random.default_rng(5)
    z = rng.standard_normal(5)
    assert members[0].primary_roll_factor == pytest.approx(s.band_primary_roll_factor ** z[0])
    assert members[0].speed_factor == pytest.approx(1.0 + s.band_speed * z[4])
    with pytest.raises(ScenarioError, match="ensemble members"):
        ensemble.draw_members(0)


def test_a_moved_sensor_reads_the_rigid_car_body_s_acceleration_there():
    """Bounce, pitch and roll accelerations of a rigid car body: each of the four sensors moved
    by its (dx, dy) reads a + α_pitch dx + α_roll dy exactly."""
    w = WagonParameters()
    t = np.arange(200) * 1e-3
    bounce, pitch, roll = np.sin(7 * t), 0.3 * np.cos(5 * t), -0.2 * np.sin(3 * t)

    def acc(x, y):
        return bounce + pitch * x + roll * y

    pos = {}
    for p in ch.BOGIE_SIDES:
        x = w.bogie_x[int(p[1]) - 1]
        y = w.sideframe_y if p[2] == "l" else -w.sideframe_y
        pos[p] = (x, y)
    data = pd.DataFrame({"time": t, **{f"acc_carbody_z_{p}": acc(*pos[p])
                                      for p in ch.BOGIE_SIDES}})
    offsets = ((0.1, -0.05), (-0.2, 0.0), (0.0, 0.15), (0.07, 0.07))
    from validation import robustness

    moved = robustness.moved_sensors(Signals(data, {}), w, dict(zip(ch.BOGIE_SIDES, offsets)))
    for p, (dx, dy) in zip(ch.BOGIE_SIDES, offsets):
        x, y = pos[p]
        np.testing.assert_allclose(moved[f"acc_carbody_z_{p}"], acc(x + dx, y + dy), atol=1e-12)


def _result(member, case, covered, samples=1000):
    return {"member": member, "case": case,
            "wheels": {"w1l": {"covered": covered, "samples": samples, "peak_error": 0.01},
                       "w1r": {"covered": samples, "samples": samples, "peak_error": 0.02}}}


def test_pooled_coverage_counts_every_sample_and_its_interval_resamples_members():
    members = ensemble.draw_members(4, seed=1)
    results = [_result(0, "case1", 1000), _result(1, "case1", 900), _result(2, "case1", 1000),
               _result(3, "case1", 500),
               {"member": 3, "case": "case2", "error": "diverged"}]
    m = ensemble.collect(members, results, seed=1)
    assert m["coverage95"] == pytest.approx((2000 + 1900 + 2000 + 1500) / 8000)
    assert m["coverage95_case_wheel_min"] == pytest.approx((1000 + 900 + 1000 + 500) / 4000)
    assert m["coverage95_member_min"] == pytest.approx(0.75)
    assert m["failed"] == [{"member": 3, "case": "case2", "error": "diverged"}]
    lo, hi = m["coverage95_interval90"]
    assert 0.75 <= lo < m["coverage95"] < hi <= 1.0
    # identical members: no spread, the interval is the value
    same = [_result(i, "case1", 950) for i in range(4)]
    lo, hi = ensemble.bootstrap_interval(same, [0, 1, 2, 3])
    assert lo == hi == pytest.approx(0.975)
    assert "ensemble of wagons" in ensemble.render(m)


def test_the_ensemble_s_cases_follow_the_suite_s_case_selection():
    assert ensemble.cases_of(None) == ensemble.CASES
    assert ensemble.cases_of(["case2", "class3"]) == ("case2", "class3_40", "class3_80")
    with pytest.raises(ScenarioError, match="loaded case1, case2 and class3"):
        ensemble.cases_of(["case2_empty"])


@pytest.mark.slow
def test_robustness_ensemble_end_to_end(tmp_path):
    """Two wagons on Case 1 through the command: the section and its metrics are written, the
    pooled coverage is a fraction, every member has its draws."""
    import json

    from validation.cli import main

    out = tmp_path / "r"
    code = main(["robustness", "--out", str(out), "--row", "nominal", "--case", "case1",
                 "--methods", "kalman", "--ensemble", "2", "--workers", "1"])
    assert code == 0
    m = json.loads((out / "robustness.json").read_text())["ensemble"]
    assert m["members"] == 2 and m["cases"] == ["case1"] and not m["failed"]
    assert 0.0 <= m["coverage95"] <= 1.0
    assert len(m["per_member"]) == 2 and "primary_roll_factor" in m["per_member"][0]
    assert "Band calibration over an ensemble" in (out / "robustness.md").read_text()


def test_the_ensemble_gate_names_metrics_the_section_writes():
    from pathlib import Path

    from validation import gate

    members = ensemble.draw_members(2, seed=1)
    m = {"ensemble": ensemble.collect(members, [_result(0, "case1", 990),
                                                _result(1, "case2", 960)], seed=1)}
    limits = gate.load_thresholds(Path(ensemble.__file__).with_name("thresholds_ensemble.toml"))
    assert limits and all(lim.metric.startswith("ensemble.") for lim in limits)
    for lim in limits:
        head, _, rest = lim.metric.partition(".")
        key = rest.split(".")[0]
        assert key in m["ensemble"], lim.metric
