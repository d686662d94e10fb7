"""Accuracy of the inverse methods on noise-free truth-model runs (loaded, 60 km/h).

The truth model (forward/, Exudyn) is simulated once per case for this module. Peak error =
(pred − true)/true of the minimum and of the maximum of each force; time-history error =
RMS(pred − true) / RMS(true − mean(true)). The bounds below are what the methods achieve today
(regression guards, a little above the measured figures); where they are looser than the paper's
targets (Case 1 WR 1.8 %, Case 2 PS and WR 3.9 %) the target is missed, see the inverse note.
"""
import logging

import numpy as np
import pytest

import forward
import inverse
from scenarios import channels as ch
from scenarios.runs import load_run
from scenarios.signals import Signals
from scenarios.wagon import WagonParameters


@pytest.fixture(scope="module")
def case1():
    return forward.simulate(load_run("case1"))


@pytest.fixture(scope="module")
def case2():
    return forward.simulate(load_run("case2"))


@pytest.fixture(scope="module")
def case2_empty():
    return forward.simulate(load_run("case2").with_changes(**{"wagon.load": "empty"}))


def inputs_only(sig: Signals) -> Signals:
    """What a measurement gives: accelerations, rail heights, time, speed and load."""
    keep = ["time"] + [c for c in sig.columns if c.startswith(("acc_", "track_"))]
    return Signals(sig.data[keep].copy(), {"speed_kmh": sig.meta["speed_kmh"],
                                          "load": sig.meta["load"]})


def peak_errors(pred: Signals, true: Signals, names) -> np.ndarray:
    """(n, 2): relative error of the minimum and of the maximum per channel."""
    return np.array([[(pred[n].min() - true[n].min()) / true[n].min(),
                      (pred[n].max() - true[n].max()) / true[n].max()] for n in names])


def history_error(pred, true) -> float:
    return float(np.sqrt(np.mean((pred - true) ** 2)) / np.std(true))


def test_truth_nest_force_balances_its_sideframe(case1, case2):
    """The truth's own consistency, which the SS comparisons and the equilibrium method rely on:
    force_ss_z = PS_front + PS_rear − m_sf (a_sf + g) (sideframe vertical balance). Earlier truth
    versions had isolated one-sample kicks in the sideframe accelerations at wedge reversals
    (Case 2, b1r, t = 2.238 s: −92 m/s² with smooth forces, 47 kN of imbalance): a few such
    samples are tolerated, a systematic imbalance is not."""
    w = WagonParameters()
    for sig in (case1, case2):
        for nest in ch.BOGIE_SIDES:
            b, side = int(nest[1]), nest[2]
            balance = (sig[f"force_ps_z_w{2 * b - 1}{side}"] + sig[f"force_ps_z_w{2 * b}{side}"]
                       - w.sideframe.mass * (sig[f"acc_sideframe_z_{nest}"] + w.gravity))
            off = np.abs(balance - sig[f"force_ss_z_{nest}"])
            assert np.sqrt(np.mean(off ** 2)) < 1e3
            assert np.count_nonzero(off > 1e3) <= 3


@pytest.fixture(scope="module")
def predictions(case1, case2):
    logging.disable(logging.WARNING)
    try:
        out = {}
        for name, sig in (("case1", case1), ("case2", case2)):
            measured = inputs_only(sig)
            for method in ("full2d", "rigidbody", "equilibrium", "simplified"):
                out[name, method] = inverse.invert(measured, method).forces
            out[name, "rigidbody-newmark"] = inverse.invert(measured, "rigidbody",
                                                            integrator="newmark").forces
        return out
    finally:
        logging.disable(logging.NOTSET)


def test_the_inverse_does_not_see_the_truth(case1, predictions):
    """Same prediction from the full truth table and from its measurable columns only."""
    full = inverse.invert(case1, "rigidbody").forces
    for n in ch.FORCE_WR_Z:
        np.testing.assert_array_equal(full[n], predictions["case1", "rigidbody"][n])


def test_case1_rigidbody_wheel_loads_within_1_percent(case1, predictions):
    e = peak_errors(predictions["case1", "rigidbody"], case1, ch.FORCE_WR_Z)
    assert np.max(np.abs(e)) < 0.01, e


def test_case1_rigidbody_primary_and_nest_forces_within_1_percent(case1, predictions):
    pred = predictions["case1", "rigidbody"]
    assert np.max(np.abs(peak_errors(pred, case1, ch.FORCE_PS_Z))) < 0.01
    assert np.max(np.abs(peak_errors(pred, case1, ch.FORCE_SS_Z))) < 0.01


def test_case1_rigidbody_time_histories(case1, predictions):
    pred = predictions["case1", "rigidbody"]
    for group, bound in ((ch.FORCE_WR_Z, 0.15), (ch.FORCE_PS_Z, 0.15), (ch.FORCE_SS_Z, 0.15)):
        assert max(history_error(pred[n], case1[n]) for n in group) < bound


def test_case1_accelerometer_bias_and_drift_are_taken_off(case1):
    """A bias of 0.05 m/s² and a slow drift on every accelerometer: the car-body accelerations
    are detrended before they enter the rigid-body balance (else WR errs by 5 %)."""
    from scenarios.sensors import SensorModel

    measured = SensorModel(bias=0.05, drift_rms=0.02, seed=2).apply(inputs_only(case1))
    pred = inverse.invert(measured, "rigidbody").forces
    assert np.max(np.abs(peak_errors(pred, case1, ch.FORCE_WR_Z))) < 0.01
    raw = inverse.invert(measured, "rigidbody", detrend=False).forces
    assert np.max(np.abs(peak_errors(raw, case1, ch.FORCE_WR_Z))) > 0.03


def test_case1_noisy_accelerometers_need_the_low_pass(case1):
    """White noise of 0.1 m/s² RMS at 1 kHz: 16 % on the WR peaks unfiltered, 2.4 % with a 40 Hz
    zero-phase low-pass on the accelerations."""
    from scenarios.sensors import SensorModel

    measured = SensorModel(noise_rms=0.1, seed=1).apply(inputs_only(case1))
    pred = inverse.invert(measured, "rigidbody", lowpass_hz=40.0).forces
    assert np.max(np.abs(peak_errors(pred, case1, ch.FORCE_WR_Z))) < 0.03


def test_case1_left_and_right_wheels_agree(predictions):
    pred = predictions["case1", "rigidbody"]
    for k in range(1, 5):
        np.testing.assert_allclose(pred[f"force_wr_z_w{k}l"], pred[f"force_wr_z_w{k}r"],
                                   rtol=1e-3)


def test_case1_zhai_and_newmark_agree_on_the_peaks(predictions):
    a, b = predictions["case1", "rigidbody"], predictions["case1", "rigidbody-newmark"]
    for n in ch.FORCE_WR_Z:
        assert abs(a[n].max() / b[n].max() - 1) < 0.005
        assert abs(a[n].min() / b[n].min() - 1) < 0.005


def test_case2_rigidbody_primary_and_wheel_loads(case2, predictions):
    """PS within the paper's 3.9 % (2.7 %); WR misses it (5.9 %): the left/right split of each
    bogie's nest forces (the warp) is partly friction-locked in the truth, elastic here."""
    pred = predictions["case2", "rigidbody"]
    assert np.max(np.abs(peak_errors(pred, case2, ch.FORCE_PS_Z))) < 0.039
    assert np.max(np.abs(peak_errors(pred, case2, ch.FORCE_WR_Z))) < 0.07
    assert np.max(np.abs(peak_errors(pred, case2, ch.FORCE_SS_Z))) < 0.03
    assert max(history_error(pred[n], case2[n]) for n in ch.FORCE_WR_Z) < 0.40


def test_paper_full2d_is_limited_by_its_viscous_wedge(case1, case2, predictions):
    """The paper's Kelvin–Voigt nest forces with an equivalent viscous wedge: 7-9 % on the wheel
    load peaks, time histories 75-90 % (the wedge's friction is not viscous)."""
    for name, sig, bound in (("case1", case1, 0.10), ("case2", case2, 0.10)):
        e = np.max(np.abs(peak_errors(predictions[name, "full2d"], sig, ch.FORCE_WR_Z)))
        assert e < bound
        assert max(history_error(predictions[name, "full2d"][n], sig[n])
                   for n in ch.FORCE_WR_Z) < 1.0


def test_equilibrium_without_track_matches_rigidbody(case1, case2, predictions):
    """Case 1 as good as rigidbody; in Case 2 the truth's one-sample sideframe-acceleration glitch
    (see above, fixed in forward 00525f6) went straight into m_sf a_sf: PS −16 %, WR −17 %;
    now PS 3.8 %, WR 7.8 %."""
    e1 = peak_errors(predictions["case1", "equilibrium"], case1, ch.FORCE_WR_Z)
    e2 = peak_errors(predictions["case2", "equilibrium"], case2, ch.FORCE_WR_Z)
    assert np.max(np.abs(e1)) < 0.01
    assert np.max(np.abs(e2)) < 0.09


def test_simplified_as_printed_is_a_third_low(case1, predictions):
    """Eq. (13)'s static part carries 0.125 (M_c + J_cy/L_c²) g instead of the static nest load
    to the rails: every predicted wheel load sits ≈ 31 % low."""
    w = WagonParameters()
    pred = predictions["case1", "simplified"]
    for n in ch.FORCE_WR_Z:
        assert np.median(pred[n]) / w.static_wheel_load - 1 == pytest.approx(-0.31, abs=0.01)


def test_case2_lateral_forces_follow_the_truth(case2, predictions):
    """Lateral forces (from the lateral accelerations, the rigid-body split and the bogie model):
    in phase with the truth (correlation > 0.98) and their peaks within 2.5 kN."""
    pred = predictions["case2", "rigidbody"]
    for names in (ch.FORCE_SS_Y, ch.FORCE_PS_Y, ch.FORCE_WR_Y):
        for n in names:
            assert np.corrcoef(pred[n], case2[n])[0, 1] > 0.98, n
            assert abs(pred[n].min() - case2[n].min()) < 2.5e3, n
            assert abs(pred[n].max() - case2[n].max()) < 2.5e3, n


def test_case2_empty_wagon(case2_empty):
    """Empty: the bolsters rock on their lightly loaded centre bowls, which the warp model
    follows (SS 2 %, PS 6.7 %); the truth's wheel loads swing ±10 kN more than its primary forces
    (lateral and flange dynamics the 2-D inverse lacks): WR peaks off by up to 40 %."""
    pred = inverse.invert(inputs_only(case2_empty), "rigidbody").forces
    assert np.max(np.abs(peak_errors(pred, case2_empty, ch.FORCE_SS_Z))) < 0.03
    assert np.max(np.abs(peak_errors(pred, case2_empty, ch.FORCE_PS_Z))) < 0.08
    assert np.max(np.abs(peak_errors(pred, case2_empty, ch.FORCE_WR_Z))) < 0.45


@pytest.mark.slow
@pytest.mark.parametrize("speed_kmh", [30.0, 80.0])
def test_rigidbody_at_other_speeds(speed_kmh):
    """Case 1 stays within 1 % at 30 and 80 km/h; Case 2's WR error (the warp) stays under 9 %."""
    for case, wr_bound, ps_bound in (("case1", 0.01, 0.01), ("case2", 0.09, 0.05)):
        sig = forward.simulate(load_run(case).with_changes(speed_kmh=speed_kmh))
        pred = inverse.invert(inputs_only(sig), "rigidbody").forces
        assert np.max(np.abs(peak_errors(pred, sig, ch.FORCE_WR_Z))) < wr_bound, case
        assert np.max(np.abs(peak_errors(pred, sig, ch.FORCE_PS_Z))) < ps_bound, case
