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
