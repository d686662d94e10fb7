"""Accuracy of the inverse methods on noise-free truth-model runs (loaded, 60 km/h).

The truth model (forward/, Exudyn) is simulated once per case for this module. Peak error =
(pred − true)/true of the minimum and of the maximum of each force; time-history error =
RMS(pred − true) / RMS(true − mean(true)). The bounds below are what the methods achieve today
(regression guards, a little above the measured figures); where they are looser than the paper's
targets (Case 1 WR 1.8 %, Case 2 PS and WR 3.9 %) the target is missed, see the inverse note.
The SS forces are compared with the nest force that the truth's own sideframes feel,
PS_front + PS_rear − m_sf (a_sf + g), because the truth's ``force_ss_z`` channel does not
satisfy that balance (it differs from it by up to ±49 kN: the friction wedges' force enters it
with the wrong sign; reported to the forward model's owner).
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


def sideframe_balance_ss(sig: Signals, wagon: WagonParameters) -> dict:
    out = {}
    for nest in ch.BOGIE_SIDES:
        b, side = int(nest[1]), nest[2]
        out[f"force_ss_z_{nest}"] = (sig[f"force_ps_z_w{2 * b - 1}{side}"]
                                     + sig[f"force_ps_z_w{2 * b}{side}"]
                                     - wagon.sideframe.mass * (sig[f"acc_sideframe_z_{nest}"]
                                                               + wagon.gravity))
    return out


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


def test_case1_rigidbody_wheel_loads_within_2_5_percent(case1, predictions):
    e = peak_errors(predictions["case1", "rigidbody"], case1, ch.FORCE_WR_Z)
    assert np.max(np.abs(e)) < 0.025, e


def test_case1_rigidbody_primary_forces_within_2_percent(case1, predictions):
    e = peak_errors(predictions["case1", "rigidbody"], case1, ch.FORCE_PS_Z)
    assert np.max(np.abs(e)) < 0.02, e


def test_case1_rigidbody_nest_forces_within_1_percent(case1, predictions):
    truth = Signals(case1.data.assign(**sideframe_balance_ss(case1, WagonParameters())),
                    case1.meta)
    e = peak_errors(predictions["case1", "rigidbody"], truth, ch.FORCE_SS_Z)
    assert np.max(np.abs(e)) < 0.01, e


def test_case1_rigidbody_time_histories(case1, predictions):
    pred = predictions["case1", "rigidbody"]
    assert max(history_error(pred[n], case1[n]) for n in ch.FORCE_WR_Z) < 0.20
    assert max(history_error(pred[n], case1[n]) for n in ch.FORCE_PS_Z) < 0.15


def test_case1_left_and_right_wheels_agree(predictions):
    pred = predictions["case1", "rigidbody"]
    for k in range(1, 5):
        np.testing.assert_allclose(pred[f"force_wr_z_w{k}l"], pred[f"force_wr_z_w{k}r"],
                                   rtol=1e-3)


def test_case1_zhai_and_newmark_agree_on_the_peaks(predictions):
    a, b = predictions["case1", "rigidbody"], predictions["case1", "rigidbody-newmark"]
    for n in ch.FORCE_WR_Z:
        assert abs(a[n].max() / b[n].max() - 1) < 0.03
        assert abs(a[n].min() / b[n].min() - 1) < 0.03


def test_case2_rigidbody_primary_and_wheel_loads(case2, predictions):
    """Paper target 3.9 % missed: 8 % (PS) and 14 % (WR) after the wedges' friction reversals."""
    pred = predictions["case2", "rigidbody"]
    assert np.max(np.abs(peak_errors(pred, case2, ch.FORCE_PS_Z))) < 0.09
    assert np.max(np.abs(peak_errors(pred, case2, ch.FORCE_WR_Z))) < 0.15
    assert max(history_error(pred[n], case2[n]) for n in ch.FORCE_WR_Z) < 0.40


def test_paper_full2d_is_limited_by_the_double_integration(case1, case2, predictions):
    """The paper's Kelvin–Voigt nest forces from integrated sideframe accelerations: the truth's
    sideframes jolt at each wedge reversal and their 1 kHz accelerations do not integrate back
    to their motion, so full2d stays far from the truth (27-30 % on the wheel loads)."""
    for name, sig in (("case1", case1), ("case2", case2)):
        e = np.max(np.abs(peak_errors(predictions[name, "full2d"], sig, ch.FORCE_WR_Z)))
        assert 0.05 < e < 0.35


def test_equilibrium_needs_no_track_but_feels_the_sideframe_jolts(case1, predictions):
    e = peak_errors(predictions["case1", "equilibrium"], case1, ch.FORCE_WR_Z)
    assert np.max(np.abs(e[:, 1])) < 0.02        # maxima
    assert np.max(np.abs(e[:, 0])) < 0.20        # minima: sideframe inertia spikes


def test_simplified_as_printed_is_a_third_low(case1, predictions):
    """Eq. (13)'s static part carries 0.125 (M_c + J_cy/L_c²) g instead of the static nest load
    to the rails: every predicted wheel load sits ≈ 31 % low."""
    w = WagonParameters()
    pred = predictions["case1", "simplified"]
    for n in ch.FORCE_WR_Z:
        assert np.median(pred[n]) / w.static_wheel_load - 1 == pytest.approx(-0.31, abs=0.01)
