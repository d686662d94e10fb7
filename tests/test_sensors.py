"""Measurement model on clean accelerations."""
import numpy as np
import pandas as pd
import pytest

from scenarios.errors import ScenarioError
from scenarios.sensors import SensorModel
from scenarios.signals import Signals


@pytest.fixture
def clean():
    t = np.arange(20000) / 1000.0
    return Signals(pd.DataFrame({"time": t, "acc_carbody_z_b1l": np.sin(2 * np.pi * 2 * t),
                                 "force_wr_z_w1l": np.full(t.size, 1.2e5)}), {"speed_kmh": 60})


def test_ideal_sensor_changes_nothing(clean):
    out = SensorModel().apply(clean)
    np.testing.assert_array_equal(out["acc_carbody_z_b1l"], clean["acc_carbody_z_b1l"])


def test_noise_has_the_given_rms_and_forces_stay_clean(clean):
    out = SensorModel(noise_rms=0.05, seed=1).apply(clean)
    err = out["acc_carbody_z_b1l"] - clean["acc_carbody_z_b1l"]
    assert np.std(err) == pytest.approx(0.05, rel=0.05)
    np.testing.assert_array_equal(out["force_wr_z_w1l"], clean["force_wr_z_w1l"])


def test_bias_drift_and_quantisation(clean):
    out = SensorModel(bias=0.1, drift_rms=0.02, quantisation=0.01, seed=2).apply(clean)
    err = out["acc_carbody_z_b1l"] - clean["acc_carbody_z_b1l"]
    assert np.mean(err) == pytest.approx(0.1, abs=0.02)
    q = out["acc_carbody_z_b1l"] / 0.01
    np.testing.assert_allclose(q, np.round(q), atol=1e-9)


def test_same_seed_same_noise_different_seed_different_noise(clean):
    a, b, c = (SensorModel(noise_rms=0.1, seed=s).apply(clean)["acc_carbody_z_b1l"] for s in (3, 3, 4))
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)


def test_resampling_keeps_a_low_frequency_and_removes_an_aliasing_one():
    t = np.arange(20000) / 1000.0
    x = np.sin(2 * np.pi * 2 * t) + np.sin(2 * np.pi * 180 * t)
    s = Signals(pd.DataFrame({"time": t, "acc_carbody_z_b1l": x}), {})
    out = SensorModel(sample_rate_hz=200.0).apply(s)
    assert out.sample_rate == pytest.approx(200.0)
    y = out["acc_carbody_z_b1l"][100:-100]
    ref = np.sin(2 * np.pi * 2 * out.time)[100:-100]
    assert np.max(np.abs(y - ref)) < 0.05  # the 180 Hz component would alias to 20 Hz


@pytest.mark.parametrize("kwargs, field", [
    (dict(noise_rms=-1.0), "noise_rms"), (dict(sample_rate_hz=0.0), "sample_rate_hz"),
    (dict(drift_cutoff_hz=0.0), "drift_cutoff_hz"), (dict(bias=float("nan")), "bias"),
])
def test_bad_sensor_model_is_an_error(kwargs, field):
    with pytest.raises(ScenarioError, match=field):
        SensorModel(**kwargs)
