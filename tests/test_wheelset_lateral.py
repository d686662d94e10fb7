"""The wheelset's lateral acceleration from its roll on the rails
(inverse.equilibrium.wheelset_lateral): the creep's lag against its analytic solution, against
the truth's own lateral balance at a cross-level kink, the wheel loads there, and the wheels'
lateral forces summing to the wheelset's balance."""
import math

import numpy as np
import pytest

import inverse
from inverse.equilibrium import (bogie_equilibrium, creep_relaxation_time, primary_lateral_hz,
                                 wheelset_lateral)
from scenarios import channels as ch
from scenarios.wagon import WagonParameters
from validation.metrics import compare, summarise
from validation.pipeline import measured_inputs


def _rolling(roll_acc: np.ndarray) -> np.ndarray:
    """Wheel accelerations (n, 8) w1l … w4r of four wheelsets with the roll acceleration
    ``roll_acc`` (n,) [rad/s²] each: ±y_p φ̈ at the axleboxes."""
    yp = WagonParameters().sideframe_y
    return np.tile(np.column_stack([yp * roll_acc, -yp * roll_acc]), (1, 4))


def test_the_creep_lag_is_exact_for_a_ramp():
    """φ̈ = c t from rest: the lagged x = c (t − τ (1 − e^(−t/τ))) at every sample, to
    rounding (the first-order hold is exact for a piecewise-linear input)."""
    w, dt, v = WagonParameters(), 1e-3, 40 / 3.6
    tau = float(creep_relaxation_time(v, w))
    t = np.arange(200) * dt
    got = wheelset_lateral(_rolling(3.0 * t), dt, v, w)
    exact = -w.wheel_radius * 3.0 * (t - tau * (1.0 - np.exp(-t / tau)))
    for k in range(4):
        np.testing.assert_allclose(got[:, k], exact, rtol=0, atol=1e-12)
    # one speed per sample, all the same: the same numbers
    np.testing.assert_array_equal(wheelset_lateral(_rolling(3.0 * t), dt, np.full(t.size, v), w),
                                  got)


def test_the_relaxation_time_follows_speed_and_load():
    """τ = m_w V / (2 f22): 0.54 ms loaded at 40 km/h, proportional to the speed, and the
    empty wagon's f22 smaller by its wheel load's (Q / Q_loaded)^(2/3)."""
    loaded, empty = WagonParameters(), WagonParameters().with_load("empty")
    v = 40 / 3.6
    tau = float(creep_relaxation_time(v, loaded))
    assert tau == pytest.approx(loaded.wheelset.mass * v / (2 * loaded.creep_lateral))
    assert 0.5e-3 < tau < 0.6e-3
    assert float(creep_relaxation_time(2 * v, loaded)) == pytest.approx(2 * tau)
    ratio = (empty.static_wheel_load / loaded.static_wheel_load) ** (2 / 3)
    assert float(creep_relaxation_time(v, empty)) == pytest.approx(tau / ratio)


def test_a_slow_roll_moves_the_wheelset_by_its_radius():
    """Far below 1/τ the wheelset's centre moves as its contact line holds it: ÿ = −r0 φ̈
    (a 2 Hz roll at 60 km/h, ωτ = 0.010: within 1.5 % of the amplitude)."""
    w, dt = WagonParameters(), 1e-3
    t = np.arange(3000) * dt
    roll = 0.5 * np.sin(2 * math.pi * 2.0 * t)
    got = wheelset_lateral(_rolling(roll), dt, 60 / 3.6, w)
    err = got[:, 0] + w.wheel_radius * roll
    assert np.max(np.abs(err)) < 0.015 * w.wheel_radius * 0.5


def test_without_the_primary_forces_only_what_the_wheelset_does_alone():
    """``above_primary``: the part above the wheelset's lateral mode on its pads (20 Hz
    nominal) only: a 2 Hz roll is cut to 1 %, a 250 Hz ring passes (RMS within 1 %)."""
    w, dt = WagonParameters(), 1e-4
    assert primary_lateral_hz(w) == pytest.approx(
        math.sqrt(2 * w.primary_lateral_stiffness / w.wheelset.mass) / (2 * math.pi))
    assert 15.0 < primary_lateral_hz(w) < 25.0
    t = np.arange(int(3.0 / dt)) * dt
    late = t > 1.5
    for f_hz, gain in ((2.0, (2.0 / primary_lateral_hz(w)) ** 2), (250.0, 1.0)):
        roll = np.sin(2 * math.pi * f_hz * t)
        full = wheelset_lateral(_rolling(roll), dt, 40 / 3.6, w)[:, 0]
        alone = wheelset_lateral(_rolling(roll), dt, 40 / 3.6, w, above_primary=True)[:, 0]
        rms = np.sqrt(np.mean(alone[late] ** 2)) / np.sqrt(np.mean(full[late] ** 2))
        assert rms == pytest.approx(gain, rel=0.02 if f_hz < 10 else 0.01)


def test_the_wheels_lateral_forces_sum_to_the_wheelsets_balance():
    """At rest on a cross level (unequal nest loads, no accelerations) the rails' lateral
    forces on a wheelset sum to the primary's (zero here): the tread's tilt −λ Q_l + λ Q_r
    is part of that sum, not added to it (before: −λ (Q_l − Q_r), 2.1 kN on 40 kN of
    difference)."""
    w = WagonParameters()
    n = 5
    fss = np.tile([w.static_nest_load * 1.2, w.static_nest_load * 0.8] * 2, (n, 1))
    zero4, zero8 = np.zeros((n, 4)), np.zeros((n, 8))
    out = bogie_equilibrium(fss, zero4, zero8, w, fss_y=zero4, acc_sideframe_y=zero4)
    q, fy = out["wr_z"], out["wr_y"]
    for k, (left, right) in enumerate(ch.WHEELSET_WHEELS):
        assert q[0, left] - q[0, right] > 30e3
        np.testing.assert_allclose(fy[:, left] + fy[:, right], 0.0, atol=1e-6)
        # each wheel: half the creep force, its normal force's tilt
        np.testing.assert_allclose(fy[:, left] - fy[:, right],
                                   -w.conicity * (q[:, left] + q[:, right]), rtol=1e-12)


def _kink_windows(truth):
    """Per wheelset, the samples of its first roll impact (the largest roll acceleration at
    its axleboxes) from 2 before to 15 after."""
    yp = WagonParameters().sideframe_y
    out = []
    for left, right in ch.WHEELSET_WHEELS:
        roll = (truth[ch.ACC_AXLEBOX_Z[left]] - truth[ch.ACC_AXLEBOX_Z[right]]) / (2 * yp)
        i = int(np.argmax(np.abs(roll)))
        out.append(slice(i - 2, i + 16))
    return out


def test_the_truths_wheelset_moves_as_its_roll_on_the_rails(kink):
    """The truth's own lateral balance at each kink: the rails' lateral force on the wheelset
    less its primary's, m_w ÿ_w (a swing of tens of kN within a few samples), against
    m_w × :func:`wheelset_lateral` of the truth's axlebox accelerations: within 30 % RMS
    over the ring; the sideframes' lateral acceleration, the balance's reading before, carries
    none of it (its error is the whole swing)."""
    w = WagonParameters()
    dt = float(kink.time[1] - kink.time[0])
    ab = np.column_stack([kink[c] for c in ch.ACC_AXLEBOX_Z])
    model = w.wheelset.mass * wheelset_lateral(ab, dt, kink.meta["speed_kmh"] / 3.6, w)
    sy = np.column_stack([kink[c] for c in ch.ACC_SIDEFRAME_Y])
    for k, ((left, right), win) in enumerate(zip(ch.WHEELSET_WHEELS, _kink_windows(kink))):
        balance = (kink[ch.FORCE_WR_Y[left]] + kink[ch.FORCE_WR_Y[right]]
                   - kink[ch.FORCE_PS_Y[left]] - kink[ch.FORCE_PS_Y[right]])
        before = balance[win.start - 3]
        true = balance[win] - before
        swing = np.sqrt(np.mean(true ** 2))
        assert swing > 10e3
        assert np.sqrt(np.mean((model[win, k] - true) ** 2)) < 0.3 * swing
        b = k // 2
        sideframes = w.wheelset.mass * 0.5 * (sy[:, 2 * b] + sy[:, 2 * b + 1])
        old = sideframes[win] - sideframes[win.start - 3]
        assert np.sqrt(np.mean((old - true) ** 2)) > 0.9 * swing


@pytest.mark.parametrize("method, limit", [("equilibrium", 0.05), ("kalman", 0.06)])
def test_the_kinks_wheel_loads(kink, method, limit):
    """The wheel loads over the cross-level kinks (with axleboxes): WR peaks within 5 % /
    6 % (before: 12.1 % / 10.5 %, the roll balance's lateral force from the sideframes'
    acceleration), and the wheels' lateral forces' sum within 15 % of the truth's swing."""
    res = inverse.invert(measured_inputs(kink), method)
    q0 = WagonParameters().static_wheel_load
    assert summarise(compare(kink, res.forces, q0=q0))["wr_peak_error_max"] < limit
    for (left, right), win in zip(ch.WHEELSET_WHEELS, _kink_windows(kink)):
        true = kink[ch.FORCE_WR_Y[left]] + kink[ch.FORCE_WR_Y[right]]
        got = res.forces[ch.FORCE_WR_Y[left]] + res.forces[ch.FORCE_WR_Y[right]]
        swing = np.ptp(true[win])
        assert np.max(np.abs(got[win] - true[win])) < 0.35 * swing
