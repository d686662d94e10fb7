"""A run whose speed varies (braking): the profile, the run file's keys, the truth that follows
it, the inverse that reads the speed per sample, and the suite's braking row."""
import math

import numpy as np
import pandas as pd
import pytest

from scenarios import channels as ch
from scenarios.errors import ScenarioError, SignalError
from scenarios.runs import load_run, parse_run
from scenarios.signals import Signals
from scenarios.speedprofile import SpeedProfile

V0, V1, A, SB = 80 / 3.6, 40 / 3.6, 1.0, 20.0


# --- the profile --------------------------------------------------------------------------------
def test_profile_distance_is_the_integral_of_its_speed():
    p = SpeedProfile(V0, V1, A, SB)
    t = np.linspace(0.0, 20.0, 200_001)
    v = p.speed(t)
    s_num = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))])
    assert np.max(np.abs(p.distance(t) - s_num)) < 1e-6
    # hand calculation: 20 m at 80 km/h, then (v0² - v1²) / 2a of braking, then 40 km/h
    assert p.braking_time == pytest.approx(20.0 / V0)
    assert p.braking_duration == pytest.approx((V0 - V1) / A)
    assert p.braking_distance == pytest.approx((V0 ** 2 - V1 ** 2) / (2 * A))
    assert v[0] == V0 and v[-1] == pytest.approx(V1)
    assert np.all(np.diff(v) <= 0)


@pytest.mark.parametrize("s", [0.0, 5.0, 20.0, 50.0, 100.0, 205.2, 500.0])
def test_time_at_inverts_distance(s):
    p = SpeedProfile(V0, V1, A, SB)
    assert p.distance(p.time_at(s)) == pytest.approx(s, abs=1e-9)


def test_constant_profile_is_speed_times_time_exactly():
    t = np.arange(1000) * 5e-4
    p = SpeedProfile(V0)
    assert p.constant and np.array_equal(p.distance(t), V0 * t)
    assert np.array_equal(p.speed(t), np.full(t.shape, V0))


# --- the run file -------------------------------------------------------------------------------
def test_braking_run_duration_follows_track_and_profile():
    run = parse_run({"speed_kmh": 80.0, "final_speed_kmh": 40.0, "deceleration_ms2": 1.0,
                     "track": {"kind": "case1"}, "solver": {"settle_s": 1.0}})
    wagon, track = run.build_wagon(), run.build_track()
    d = track.extent[1] - min(wagon.axle_x)           # the last axle past the dip
    # uniform deceleration from t = 0: d = v0 t - a t² / 2 (the braking is not over)
    assert d < run.speed_profile().braking_distance
    t = (V0 - math.sqrt(V0 ** 2 - 2 * A * d)) / A
    assert run.resolved_duration() == pytest.approx(t + 1.0, rel=1e-12)
    constant = parse_run({"speed_kmh": 80.0, "track": {"kind": "case1"},
                          "solver": {"settle_s": 1.0}})
    assert constant.resolved_duration() == pytest.approx(d / V0 + 1.0, rel=1e-12)


def test_runs_without_braking_keep_their_hash():
    run = load_run("case1")
    assert not {"final_speed_kmh", "deceleration_ms2", "braking_start_m"} & set(run.resolved())
    braking = run.with_changes(final_speed_kmh=40.0, deceleration_ms2=1.0)
    assert braking.config_hash() != run.config_hash()
    assert braking.with_changes(final_speed_kmh=None, deceleration_ms2=None).config_hash() \
        == run.config_hash()


@pytest.mark.parametrize("data, message", [
    ({"speed_kmh": 40.0, "final_speed_kmh": 80.0, "deceleration_ms2": 1.0},
     "final_speed_kmh = 80.0: above speed_kmh = 40.0"),
    ({"speed_kmh": 80.0, "final_speed_kmh": 40.0}, "deceleration_ms2: missing key"),
    ({"speed_kmh": 80.0, "deceleration_ms2": 1.0}, "deceleration_ms2 = 1.0: only with "
                                                   "final_speed_kmh"),
    ({"speed_kmh": 80.0, "braking_start_m": 10.0}, "braking_start_m = 10.0: only with"),
    ({"final_speed_kmh": 0.0}, "final_speed_kmh = 0.0: Input should be greater than 0"),
    ({"final_speed_kmh": 40.0, "deceleration_ms2": 9.81}, "deceleration_ms2 = 9.81"),
    ({"final_speed": 40.0}, "did you mean final_speed_kmh (km/h)?"),
])
def test_bad_braking_keys_are_named_in_one_line(data, message):
    with pytest.raises(ScenarioError) as e:
        parse_run(data, where="r.toml")
    text = str(e.value)
    assert message in text and text.startswith("r.toml: ") and "\n" not in text


# --- the truth ----------------------------------------------------------------------------------
_WHEEL_LOADS = list(ch.FORCE_WR_Z)


@pytest.fixture(scope="module")
def braking_truth():
    """A short braking run (80 → 40 km/h at 2 m/s² from 5 m) and its constant-speed twin."""
    import forward

    base = load_run("case1").with_changes(speed_kmh=80.0, duration_s=2.5,
                                          output_rate_hz=500.0)
    run = base.with_changes(final_speed_kmh=40.0, deceleration_ms2=2.0, braking_start_m=5.0)
    model, signals = forward.simulation.simulate_model(run, element_sensors=False)
    speed_at_end = float(model.speed_var.Evaluate())
    model.close()
    return base, run, signals, speed_at_end


def test_constant_profile_equals_the_constant_speed_run_bit_for_bit():
    import forward

    base = load_run("case1").with_changes(speed_kmh=80.0, duration_s=2.2,
                                          output_rate_hz=500.0)
    a = forward.simulate(base)
    b = forward.simulate(base.with_changes(final_speed_kmh=80.0, deceleration_ms2=1.0))
    assert list(a.data.columns) == list(b.data.columns)
    assert "speed_kmh" not in b.data.columns
    assert np.array_equal(a.data.to_numpy(), b.data.to_numpy())


def test_braking_truth_follows_its_profile(braking_truth):
    base, run, s, speed_at_end = braking_truth
    t = s.time
    v = s["speed_kmh"] / 3.6
    prof = run.speed_profile()
    assert np.allclose(v, prof.speed(t), rtol=0, atol=1e-12)
    # distance = ∫ v dt (trapezoidal rule on the output grid: exact for a piecewise-linear v
    # but at the two kinks)
    s_num = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))])
    assert np.max(np.abs(s["distance"] - s_num)) < 1e-3
    # each wheel's rail height is the track's at its true position s(t) + x_j
    track, wagon = run.build_track(), run.build_wagon()
    for pos, j in (("w1l", 0), ("w4r", 3)):
        left, right = track.heights(s["distance"] + wagon.axle_x[j])
        assert np.array_equal(s[f"track_z_{pos}"], left if pos[-1] == "l" else right)
    # the creepages' speed was set step by step: at the end, the speed at the last step
    assert speed_at_end == pytest.approx(float(prof.speed(2.5)), rel=1e-9)
    assert speed_at_end < 0.9 * V0
    assert s.meta["speed_profile"]["final_speed_kmh"] == pytest.approx(40.0)
    assert s.speed_kmh == pytest.approx(float(np.mean(s["speed_kmh"])))


def test_braking_keeps_the_static_loads_on_level_track(braking_truth):
    base, run, s, _ = braking_truth
    # before the first axle reaches the dip (30 m) the track is level: every wheel carries
    # W/8 through the whole braking start (no longitudinal inertia in the model)
    level = s["distance"] + max(run.build_wagon().axle_x) < run.track.start_m
    assert level.sum() > 100 and s["speed_kmh"][level].min() < 79.0   # braking has begun
    q = s.data.loc[level, _WHEEL_LOADS].to_numpy()
    w8 = s.meta["static_wheel_load_N"]
    assert np.max(np.abs(q - w8)) < 1e-6 * w8
    assert w8 == pytest.approx(run.build_wagon().total_mass * 9.81 / 8, rel=1e-3)


def test_braking_meets_the_dip_later_and_softer_than_at_constant_speed(braking_truth):
    import forward

    base, run, s, _ = braking_truth
    const = forward.simulate(base)
    # the front wheel enters the dip (30 m) when s(t) = 30 m: later when braking
    start = run.track.start_m

    def first_drop(sig):
        drop = sig["force_wr_z_w1l"] < sig.meta["static_wheel_load_N"] * (1 - 1e-4)
        return float(sig.time[np.flatnonzero(drop)[0]])
    assert first_drop(const) == pytest.approx(start / V0, abs=0.01)
    assert first_drop(s) == pytest.approx(run.speed_profile().time_at(start), abs=0.01)
    # a slower passage over the same dip unloads the wheels less
    assert s["force_wr_z_w1l"].min() > const["force_wr_z_w1l"].min()


# --- the inverse's inputs -----------------------------------------------------------------------
def _table(speed_kmh):
    t = np.arange(2001) / 1000.0
    cols = {"time": t, "acc_carbody_z_b1l": np.zeros_like(t)}
    if speed_kmh is not None:
        cols["speed_kmh"] = speed_kmh(t)
    return Signals(pd.DataFrame(cols), {"speed_kmh": 60.0})


def test_inputs_take_the_speed_per_sample():
    from inverse.inputs import Inputs

    s = _table(lambda t: 80.0 - 10.0 * t)             # 80 → 60 km/h in 2 s (2.8 m/s²)
    inp = Inputs.from_signals(s, ["acc_carbody_z_b1l"], 1e-3, s.speed_kmh / 3.6)
    assert inp.speed_ms == pytest.approx(70 / 3.6)
    assert inp.slowest_speed_ms == pytest.approx(60 / 3.6)
    t = s.time
    # a linear speed: the trapezoidal distance is exact
    assert np.allclose(inp.distance_m(), (80 * t - 5 * t * t) / 3.6, rtol=0, atol=1e-9)
    const = _table(lambda t: np.full(t.shape, 60.0))
    inp = Inputs.from_signals(const, ["acc_carbody_z_b1l"], 1e-3, 60 / 3.6)
    assert inp.speed_series_ms is None and inp.distance_m() is None
    assert np.array_equal(inp.speed_at_samples(), np.full(inp.n, 60 / 3.6))


def test_a_bad_speed_sample_is_named():
    from inverse.inputs import Inputs

    s = _table(lambda t: np.where(t > 1.0, 0.0, 60.0))
    with pytest.raises(SignalError, match=r"column 'speed_kmh' = 0.0 at t = 1.001 s"):
        Inputs.from_signals(s, ["acc_carbody_z_b1l"], 1e-3, 30 / 3.6)


def test_pipeline_passes_the_speed_column_to_the_inverse():
    from validation.pipeline import measured_inputs

    s = _table(lambda t: 80.0 - 20.0 * t)
    s.data["distance"] = s.time
    assert measured_inputs(s).columns == ["time", "acc_carbody_z_b1l", "speed_kmh"]


def test_kalman_rail_delay_follows_the_distance():
    """The rail model's delay line on a braking record: the trailing wheelset meets the
    leading one's rail 2 L_w later in distance. Synthetic rails, sideframe = mean of the two
    wheelsets (no axleboxes): with the distance the estimate is better than with the mean
    speed's constant delay, and at constant speed the hook changes nothing."""
    from inverse.kalman import RailEstimator
    from scenarios.wagon import WagonParameters

    wagon = WagonParameters()
    dt = 1e-3
    t = np.arange(12_000) * dt
    prof = SpeedProfile(V0, V1, A, 0.0)
    s = prof.distance(t)
    rng = np.random.default_rng(3)
    k = 2 * np.pi / np.array([3.1, 4.7, 7.3, 11.0])
    ph = rng.uniform(0, 2 * np.pi, (2, 4))

    def rail_acc(x, side, v):         # d²/dt² of sum sin(k x + φ) at speed v (dv/dt small)
        return -(v[:, None] ** 2 * k ** 2 * np.sin(np.outer(x, k) + ph[side])).sum(axis=1) * 1e-3
    v = prof.speed(t)
    lw2 = 2 * wagon.half_wheelbase
    lead = np.column_stack([rail_acc(s, i, v) for i in (0, 1)])
    trail = np.column_stack([rail_acc(s - lw2, i, v) for i in (0, 1)])
    sideframe = 0.5 * (lead + trail)
    truth = np.hstack([lead, trail])
    mean_v = float(np.mean(v))
    est = RailEstimator(dt, mean_v, wagon, float(np.std(lead)), 0.01 * float(np.std(lead)))
    with_distance = est.estimate(sideframe, None, False, s)
    without = est.estimate(sideframe, None, False)
    inner = slice(2000, -2000)

    def err(x):
        return float(np.sqrt(np.mean((x[inner] - truth[inner]) ** 2)) / np.std(truth[inner]))
    assert err(with_distance) < 0.5 * err(without)
    const = SpeedProfile(mean_v)
    same = est.estimate(sideframe, None, False, const.distance(t))
    assert np.allclose(same, without, rtol=0, atol=1e-9 * np.max(np.abs(without)))


def test_collect_keeps_the_named_rows_only():
    from validation import robustness as rb

    res = [{"case": "case1", "rows": {name: {"kalman": {
        "wr_peak_error_max": 0.01, "ps_peak_error_max": 0.01, "ss_peak_error_max": 0.01,
        "wu_true": 0.2, "wu_pred": 0.2, "wu_error": 0.0, "coverage95": 0.95}}
        for name in ("nominal", rb.BRAKING_ROW)}}]
    m = rb.collect(res, True, ("kalman",), names=(rb.BRAKING_ROW,))
    assert list(m["methods"]["kalman"]["rows"]) == [rb.BRAKING_ROW]
    with pytest.raises(ScenarioError, match="robustness row 'braking': unknown"):
        rb.perturbations(True, ("braking",))


# --- the suite's braking row ----------------------------------------------------------------------
def test_braking_row_runs_where_it_means_something():
    from validation import robustness as rb

    p = next(x for x in rb.PERTURBATIONS if x.name == rb.BRAKING_ROW)
    assert p.name in rb.QUICK and p.name in rb.REPORT_ROWS
    on = {c.key for c in rb.cases(quick=False) if p.applies(c)}
    assert on == {"case1", "case2", "case1_empty", "case2_empty", "class3_80", "joint"}
    case = rb.Case("case1")
    run = p.truth_run(case.run(), case)
    # the dip where the wagon has slowed to 60 km/h: (v0² - v²) / 2a = 108 m
    assert run.track.start_m == pytest.approx(((80 / 3.6) ** 2 - (60 / 3.6) ** 2) / 2.0)
    prof = run.speed_profile()
    assert prof.speed(prof.time_at(run.track.start_m)) == pytest.approx(60 / 3.6)
    c3 = rb.Case("class3", speed_kmh=80.0, track_length_m=150.0)
    run = p.truth_run(c3.run(), c3)
    assert run.track.start_m == 30.0 and run.final_speed_kmh == 40.0
    jobs = rb.jobs(quick=True, rows=(rb.BRAKING_ROW,))
    assert sorted(j.case.key for j in jobs) == ["case1", "case2", "class3_80", "joint"]
