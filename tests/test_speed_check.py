"""The speed from the accelerations alone: the rear bogie's sideframes meet the front bogie's
rails a bogie spacing later (inverse.checks.speed_from_bogie_delay), and the warning where the
told speed disagrees."""
import numpy as np
import pandas as pd
import pytest

import inverse
from inverse import checks
from inverse.inputs import Inputs
from scenarios import channels as ch
from scenarios.signals import Signals
from scenarios.track import fra_track
from scenarios.wagon import WagonParameters
from scenarios.errors import SignalError

W = WagonParameters()


def _sideframes(distance, t, seed=2):
    """Sideframe vertical accelerations (each at the mean of its two axles' rails) for a wagon
    whose leading axle has run ``distance`` [m] at times ``t`` over an FRA class 4 track."""
    track = fra_track(4, length=float(distance[-1]) + 40.0, seed=seed, start=20.0)
    data = {"time": t}
    for b in range(2):
        for side, k in (("l", 0), ("r", 1)):
            z = np.mean([track.heights(distance + W.axle_x[2 * b + a])[k] for a in (0, 1)],
                        axis=0)
            data[f"acc_sideframe_z_b{b + 1}{side}"] = np.gradient(np.gradient(z, t), t)
    return pd.DataFrame(data)


def _inputs(df, speed_kmh, column=None):
    data = df.copy()
    if column is not None:
        data["speed_kmh"] = column
    sig = Signals(data, {"speed_kmh": speed_kmh})
    return Inputs.from_signals(sig, list(ch.ACC_SIDEFRAME_Z), 1e-3, sig.speed_kmh / 3.6)


@pytest.fixture(scope="module")
def constant_60():
    t = np.arange(12_001) * 1e-3
    return _sideframes(60 / 3.6 * t + 30.0, t)


@pytest.mark.parametrize("told, factor", [(60.0, 1.0), (61.2, 60 / 61.2), (60 / 3.6, 3.6),
                                          (40.0, 1.5), (75.0, 0.8)])
def test_the_delay_gives_the_speed(constant_60, told, factor):
    found = checks.speed_from_bogie_delay(_inputs(constant_60, told), W)
    assert found["factor"] == pytest.approx(factor, rel=0.01)
    assert found["speed_kmh"] == pytest.approx(60.0, rel=0.01)
    assert found["correlation"] > 0.9


def test_a_wrong_speed_is_warned_about_and_a_close_one_is_not(constant_60):
    names = list(ch.ACC_SIDEFRAME_Z)
    assert checks._speed_warning(_inputs(constant_60, 60.0), W, names) == []
    assert checks._speed_warning(_inputs(constant_60, 58.8), W, names) == []   # -2 %
    (w,) = checks._speed_warning(_inputs(constant_60, 60 / 3.6), W, names)
    assert "3.6 times the told speed_kmh (~60 km/h) (a speed in m/s given as km/h?)" in w
    (w,) = checks._speed_warning(_inputs(constant_60, 75.0), W, names)
    assert "0.8 times" in w and "(a speed" not in w


@pytest.mark.parametrize("told", [1.0, 5.0, 10.0])
def test_a_told_speed_far_too_low_is_warned_about(constant_60, told):
    """Told 1-10 km/h on a 60 km/h record: the told speed's own bogie delay (4-43 s) lies
    beyond the 12 s record, but the bogies meet the same rails 0.72 s apart, a speed the
    search reaches (down to MAX_SPEED_KMH's delay); before, the search stopped at 4 times the
    told speed and said nothing."""
    found = checks.speed_from_bogie_delay(_inputs(constant_60, told), W)
    assert found["speed_kmh"] == pytest.approx(60.0, rel=0.01) and found["correlation"] > 0.9
    (w,) = checks._speed_warning(_inputs(constant_60, told), W, list(ch.ACC_SIDEFRAME_Z))
    assert "(~60 km/h)" in w and "a unit or typing error in speed_kmh?" in w


def test_a_braking_record_is_judged_on_its_distance():
    """80 → 50 km/h at 1.5 m/s²: the column integrated gives the distance, on which the delay
    is a bogie spacing; the column scaled by 1/3.6 is found out."""
    t = np.arange(12_001) * 1e-3
    v = np.maximum(80 / 3.6 - 1.5 * t, 50 / 3.6)
    s = 30.0 + np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * 1e-3)])
    df = _sideframes(s, t)
    found = checks.speed_from_bogie_delay(_inputs(df, None, v * 3.6), W)
    assert found["factor"] == pytest.approx(1.0, rel=0.01)
    names = list(ch.ACC_SIDEFRAME_Z)
    assert checks._speed_warning(_inputs(df, None, v * 3.6), W, names) == []
    (w,) = checks._speed_warning(_inputs(df, None, v), W, names)
    assert "a speed in m/s given as km/h?" in w


def test_no_verdict_without_a_shared_track():
    """Two bogies on unrelated rails (independent noise) correlate at no delay: no warning."""
    rng = np.random.default_rng(5)
    t = np.arange(8001) * 1e-3
    df = pd.DataFrame({"time": t, **{n: rng.standard_normal(t.size) for n in ch.ACC_SIDEFRAME_Z}})
    found = checks.speed_from_bogie_delay(_inputs(df, 60.0), W)
    assert found["correlation"] < checks.SPEED_MIN_CORRELATION
    assert checks._speed_warning(_inputs(df, 60.0), W, list(ch.ACC_SIDEFRAME_Z)) == []


def test_invert_warns_on_a_speed_in_m_per_s(fra_run):
    sig = fra_run(duration_s=8.0)
    wrong = Signals(sig.data, {**sig.meta, "speed_kmh": 60 / 3.6})
    res = inverse.invert(wrong, method="equilibrium")
    assert any("a speed in m/s given as km/h?" in w for w in res.warnings)
    assert not any("speed looks wrong" in w for w in inverse.invert(sig, "equilibrium").warnings)


# --- the speed taken from the bogies ---------------------------------------------------------------
def test_speed_source_bogies_takes_an_odometer_error_out(fra_run):
    """Told 3 % fast: with speed_source='bogies' the forces are those of the right speed
    (within what the delay's 0.1 % leaves), info['speed'] says both speeds."""
    sig = fra_run(duration_s=12.0)
    fast = Signals(sig.data, {**sig.meta, "speed_kmh": 60.0 * 1.03})
    opts = {"track_prior": "off"}
    right = inverse.invert(sig, "kalman", **opts).forces.data.to_numpy()[:, 1:]
    told = inverse.invert(fast, "kalman", **opts).forces.data.to_numpy()[:, 1:]
    res = inverse.invert(fast, "kalman", speed_source="bogies", **opts)
    fixed = res.forces.data.to_numpy()[:, 1:]
    assert res.info["speed"]["told_kmh"] == pytest.approx(61.8)
    assert res.info["speed"]["used_kmh"] == pytest.approx(60.0, rel=2e-3)
    assert res.forces.meta["speed_kmh"] == pytest.approx(60.0, rel=2e-3)
    q0 = W.static_wheel_load
    err_told = np.abs(told - right).max() / q0
    err_fixed = np.abs(fixed - right).max() / q0
    assert err_fixed < 0.2 * err_told, (err_fixed, err_told)
    assert not any("speed looks wrong" in w for w in res.warnings)


@pytest.mark.parametrize("source", ["bogies", "axles"])
def test_speed_source_bogies_chunked_uses_one_factor(fra_run, tmp_path, source):
    sig = fra_run(duration_s=24.0)
    fast = Signals(sig.data, {**sig.meta, "speed_kmh": 60.0 * 1.03})
    path = tmp_path / "fast.parquet"
    fast.write(path)
    from validation import streaming

    whole = inverse.invert(fast, "rigidbody", speed_source=source)
    assert whole.info["speed"]["used_kmh"] == pytest.approx(60.0, rel=2e-3)
    res = streaming.invert_file(path, tmp_path / "out.parquet", method="rigidbody",
                                chunk_s=5.0, speed_source=source)
    assert res.windows >= 3
    chunked = Signals.read(res.path)
    assert chunked.meta["speed_kmh"] == pytest.approx(whole.forces.meta["speed_kmh"], rel=1e-6)
    assert "record_speed_factor" not in chunked.meta
    assert "record_speed_source" not in chunked.meta
    assert res.info["speed"]["source"] == f"{source} (the whole record's)"
    diff = np.abs(chunked.data.to_numpy()[:, 1:] - whole.forces.data.to_numpy()[:, 1:])
    assert diff.max() / W.static_wheel_load < 1e-3


def test_speed_source_bogies_without_a_common_track_is_refused():
    rng = np.random.default_rng(5)
    t = np.arange(8001) * 1e-3
    df = pd.DataFrame({"time": t, **{n: rng.standard_normal(t.size) * 0.3
                                      for n in ch.ACC_CARBODY_Z + ch.ACC_SIDEFRAME_Z}})
    sig = Signals(df, {"speed_kmh": 60.0, "load": "loaded"})
    from scenarios.errors import SignalError

    with pytest.raises(SignalError, match="speed_source = 'bogies': the two bogies' sideframes "
                                          "meet no common track"):
        inverse.invert(sig, "kalman", speed_source="bogies")
    with pytest.raises(Exception, match="speed_source = 'odometer': must be one of told, bogies"):
        inverse.invert(sig, "kalman", speed_source="odometer")


def test_the_truth_runs_speed_is_found_within_half_a_per_cent(case1, case2, case2_empty):
    """The figure the docs quote: the truth's Case 1 and Case 2 (loaded and empty) at
    60 km/h, told right and told in m/s."""
    for truth in (case1, case2, case2_empty):
        dt = float(truth.time[1] - truth.time[0])
        for told in (60.0, 60.0 / 3.6):
            inp = Inputs.from_signals(truth, list(ch.ACC_SIDEFRAME_Z), dt, told / 3.6)
            found = checks.speed_from_bogie_delay(inp, WagonParameters(load=truth.meta["load"]))
            assert found["speed_kmh"] == pytest.approx(truth.meta["speed_kmh"], rel=5e-3)
            assert found["correlation"] > checks.SPEED_MIN_CORRELATION


def test_speed_source_bogies_scales_a_speed_column():
    """A braking record's column told 3 % high: the method's inputs get the column scaled
    back (its mean, its slowest value and its distance alike)."""
    t = np.arange(12_001) * 1e-3
    v = np.maximum(80 / 3.6 - 1.5 * t, 50 / 3.6)
    s = 30.0 + np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * 1e-3)])
    df = _sideframes(s, t)
    rng = np.random.default_rng(0)
    for n in ch.ACC_CARBODY_Z:       # the car body: anything that moves (not judged here)
        df[n] = 0.05 * rng.standard_normal(t.size)
    df["speed_kmh"] = 1.03 * v * 3.6
    sig = Signals(df, {"load": "loaded"})
    *_, told, _, _ = inverse.prepare(sig, "kalman")
    *_, inputs, _, _ = inverse.prepare(sig, "kalman", speed_source="bogies")
    assert inputs.speed_info["factor"] == pytest.approx(1 / 1.03, rel=2e-3)
    np.testing.assert_allclose(inputs.speed_series_ms, v, rtol=2e-3)
    assert inputs.speed_ms == pytest.approx(float(np.mean(v)), rel=2e-3)
    assert inputs.slowest_speed_ms == pytest.approx(50 / 3.6, rel=2e-3)
    assert told.speed_series_ms == pytest.approx(1.03 * v)


def test_no_verdict_where_one_bogie_has_not_met_the_track_yet(constant_60):
    """A stretch whose rear bogie is 20 times quieter than its front one (it has not reached
    what the front met: a short record's start) gives no verdict, right or wrong."""
    df = constant_60.copy()
    for n in ch.ACC_SIDEFRAME_Z[2:]:
        df[n] = 0.05 * df[n]
    names = list(ch.ACC_SIDEFRAME_Z)
    found = checks.speed_from_bogie_delay(_inputs(df, 75.0), W)
    assert found["level_ratio"] > checks.SPEED_MAX_LEVEL_RATIO
    assert checks._speed_warning(_inputs(df, 75.0), W, names) == []


def test_speed_source_axles_needs_the_axleboxes(fra_run):
    sig = fra_run(duration_s=6.0)
    bare = Signals(sig.data.drop(columns=[c for c in sig.columns
                                          if c.startswith("acc_axlebox_")]), dict(sig.meta))
    with pytest.raises(SignalError, match="speed_source = 'axles': needs the eight "
                                          "acc_axlebox_z_\\* channels"):
        inverse.invert(bare, "kalman", speed_source="axles")
