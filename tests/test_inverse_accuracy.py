"""Accuracy of the inverse methods on noise-free truth-model runs (loaded, 60 km/h).

The truth model (forward/, Exudyn) is simulated once per case for this module. Peak error =
(pred − true)/true of the minimum and of the maximum of each force; time-history error =
RMS(pred − true) / RMS(true − mean(true)). The bounds below are what the methods achieve today
(regression guards, a little above the figures measured on the bristle-wedge truth at forward
79bfc18; they hold on today's elasto-plastic default, `benchmarks/accuracy_table.py`); where they
are looser than the paper's targets (Case 1 WR 1.8 %, Case 2 PS and WR 3.9 %) the target is
missed, see the inverse note.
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


@pytest.fixture(scope="module")
def predictions(case1, case2):
    logging.disable(logging.WARNING)
    try:
        out = {}
        for name, sig in (("case1", case1), ("case2", case2)):
            measured = inputs_only(sig)
            for method in ("full2d", "rigidbody", "equilibrium", "simplified"):
                out[name, method] = inverse.invert(measured, method).forces
            for integrator in ("newmark", "zhai"):
                out[name, f"rigidbody-{integrator}"] = inverse.invert(
                    measured, "rigidbody", integrator=integrator).forces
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
    are detrended before they enter the rigid-body balance: WR 1.0 % (else it errs by 5 %; the
    residual drift's spurious roll reaches the friction warp and the gravitational roll moment:
    0.84 % with neither)."""
    from scenarios.sensors import SensorModel

    measured = SensorModel(bias=0.05, drift_rms=0.02, seed=2).apply(inputs_only(case1))
    pred = inverse.invert(measured, "rigidbody").forces
    assert np.max(np.abs(peak_errors(pred, case1, ch.FORCE_WR_Z))) < 0.011
    raw = inverse.invert(measured, "rigidbody", detrend=False).forces
    assert np.max(np.abs(peak_errors(raw, case1, ch.FORCE_WR_Z))) > 0.03


def test_case1_noisy_accelerometers_need_the_low_pass(case1):
    """White noise of 0.1 m/s² RMS at 1 kHz: 16 % on the WR peaks unfiltered, 2.2 % with a 40 Hz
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


@pytest.mark.parametrize("case", ["case1", "case2"])
def test_rigidbody_runge_kutta_default_equals_zhai_at_the_paper_step(case, predictions):
    """rigidbody's default bogie integrator (Runge–Kutta, 3.3e-4 s at 60 km/h) gives the PS and
    WR forces of Zhai's method at 3.5e-5 s within 0.2 % of Q0 at every sample."""
    q0 = WagonParameters().static_wheel_load
    a, b = predictions[case, "rigidbody"], predictions[case, "rigidbody-zhai"]
    for n in ch.FORCE_WR_Z + ch.FORCE_WR_Y + ch.FORCE_PS_Z + ch.FORCE_PS_Y:
        assert np.max(np.abs(a[n] - b[n])) < 2e-3 * q0, n


@pytest.mark.parametrize("case", ["case1", "case2"])
def test_rigidbody_compression_only_primary_changes_nothing_where_nothing_lifts(case, case1,
                                                                               case2,
                                                                               predictions):
    """Loaded, no pad opens, no nest goes slack and no seat rocks on its edge: rigidbody's
    compression-only primary (the default) gives the paper's linear primary's forces to 1e-9 Q0
    at every sample; full2d, the paper's method, keeps the linear primary."""
    q0 = WagonParameters().static_wheel_load
    sig = {"case1": case1, "case2": case2}[case]
    logging.disable(logging.WARNING)
    try:
        linear = inverse.invert(inputs_only(sig), "rigidbody", unilateral=False)
    finally:
        logging.disable(logging.NOTSET)
    assert linear.info["bogie_primary"] == "linear"
    pred = predictions[case, "rigidbody"]
    for n in ch.FORCE_SS_Z + ch.FORCE_PS_Z + ch.FORCE_PS_Y + ch.FORCE_WR_Z + ch.FORCE_WR_Y:
        assert np.max(np.abs(linear.forces[n] - pred[n])) <= 1e-9 * q0, n
    assert inverse.invert(inputs_only(sig), "full2d").info["bogie_primary"] == "linear"


def test_case1_zhai_and_newmark_agree_on_the_peaks(predictions):
    a, b = predictions["case1", "rigidbody-zhai"], predictions["case1", "rigidbody-newmark"]
    for n in ch.FORCE_WR_Z:
        assert abs(a[n].max() / b[n].max() - 1) < 0.005
        assert abs(a[n].min() / b[n].min() - 1) < 0.005


def test_case2_rigidbody_primary_and_wheel_loads(case2, predictions):
    """Within the paper's 3.9 %: SS 1.1 %, PS 1.1 %, WR 2.2 % (time histories 12-13 %), with the
    warp through Coulomb-wedge nests, the gravitational roll moment and the primary roll
    stiffness in the bogie model (before: SS 2.6 %, PS 2.7 %, WR 5.9 %, time histories
    34-37 %)."""
    pred = predictions["case2", "rigidbody"]
    assert np.max(np.abs(peak_errors(pred, case2, ch.FORCE_PS_Z))) < 0.013
    assert np.max(np.abs(peak_errors(pred, case2, ch.FORCE_WR_Z))) < 0.024
    assert np.max(np.abs(peak_errors(pred, case2, ch.FORCE_SS_Z))) < 0.013
    assert max(history_error(pred[n], case2[n]) for n in ch.FORCE_WR_Z) < 0.15
    assert max(history_error(pred[n], case2[n]) for n in ch.FORCE_SS_Z) < 0.13


def test_case2_warp_needs_the_wedges_and_the_roll_stiffness(case2, predictions):
    """Each of the two additions matters on its own: elastic nests (warp='elastic') or the
    paper's bogie equations without the primary roll stiffness (primary_roll=False) miss the
    paper's 3.9 % or come close to it, and their time histories are two to three times worse."""
    logging.disable(logging.WARNING)
    try:
        measured = inputs_only(case2)
        elastic = inverse.invert(measured, "rigidbody", warp="elastic").forces
        no_roll = inverse.invert(measured, "rigidbody", primary_roll=False).forces
    finally:
        logging.disable(logging.NOTSET)
    best = predictions["case2", "rigidbody"]
    for pred in (elastic, no_roll):
        assert (np.max(np.abs(peak_errors(pred, case2, ch.FORCE_WR_Z)))
                > 1.3 * np.max(np.abs(peak_errors(best, case2, ch.FORCE_WR_Z))))
        assert (max(history_error(pred[n], case2[n]) for n in ch.FORCE_WR_Z)
                > 2.0 * max(history_error(best[n], case2[n]) for n in ch.FORCE_WR_Z))


def test_paper_full2d_is_limited_by_its_viscous_wedge(case1, case2, predictions):
    """The paper's Kelvin–Voigt nest forces with an equivalent viscous wedge: 8.5 % (Case 1) and
    6.7 % (Case 2) on the wheel load peaks, time histories 50-90 %: the truth's wedges stick
    through most of the motion (the nests move about 1 mm while their forces swing by ±30 kN),
    which no damper on the integrated relative motion can reproduce."""
    for name, sig, bound in (("case1", case1, 0.09), ("case2", case2, 0.075)):
        e = np.max(np.abs(peak_errors(predictions[name, "full2d"], sig, ch.FORCE_WR_Z)))
        assert e < bound
        assert max(history_error(predictions[name, "full2d"][n], sig[n])
                   for n in ch.FORCE_WR_Z) < 1.0


def test_equilibrium_without_track_matches_rigidbody(case1, case2, predictions):
    """Case 1 as good as rigidbody; Case 2 PS 1.6 %, WR 1.9 % (the primary roll moment from the
    integrated axlebox rolls; 7.8 % before), but its time histories (43-48 %) suffer from the
    high-passed axlebox displacements, which give the twist a slow tail before and after the
    cross level."""
    e1 = peak_errors(predictions["case1", "equilibrium"], case1, ch.FORCE_WR_Z)
    e2 = peak_errors(predictions["case2", "equilibrium"], case2, ch.FORCE_WR_Z)
    assert np.max(np.abs(e1)) < 0.01
    assert np.max(np.abs(e2)) < 0.02
    e2 = peak_errors(predictions["case2", "equilibrium"], case2, ch.FORCE_PS_Z)
    assert np.max(np.abs(e2)) < 0.02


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
    follows (SS 5.5 %, PS 10.4 %); the wheel loads swing ±10 kN more than the primary forces,
    which the primary roll stiffness between the wheelsets explains: WR 14.6 % (50 % with
    primary_roll=False)."""
    pred = inverse.invert(inputs_only(case2_empty), "rigidbody").forces
    assert np.max(np.abs(peak_errors(pred, case2_empty, ch.FORCE_SS_Z))) < 0.06
    assert np.max(np.abs(peak_errors(pred, case2_empty, ch.FORCE_PS_Z))) < 0.11
    assert np.max(np.abs(peak_errors(pred, case2_empty, ch.FORCE_WR_Z))) < 0.16


@pytest.mark.slow
@pytest.mark.parametrize("speed_kmh", [30.0, 80.0])
def test_rigidbody_at_other_speeds(speed_kmh):
    """Case 1 stays within 1 % at 30 and 80 km/h; Case 2 within 3 % (WR 2.1 % at 30 km/h,
    2.6 % at 80 km/h; PS 1.6 and 1.5 %)."""
    for case, wr_bound, ps_bound in (("case1", 0.01, 0.01), ("case2", 0.03, 0.02)):
        sig = forward.simulate(load_run(case).with_changes(speed_kmh=speed_kmh))
        pred = inverse.invert(inputs_only(sig), "rigidbody").forces
        assert np.max(np.abs(peak_errors(pred, sig, ch.FORCE_WR_Z))) < wr_bound, case
        assert np.max(np.abs(peak_errors(pred, sig, ch.FORCE_PS_Z))) < ps_bound, case


@pytest.mark.slow
def test_rigidbody_on_the_random_track():
    """Table 1's FRA Class 3 track at 60 km/h (profile and cross level): SS 1.5 %, PS 1.9 %,
    WR 3.1 % on the peaks (the 28-DoF model fed the truth's SS forces: 3.2 %), time histories
    6-11 % (before the Coulomb-wedge warp, the gravitational roll moment and the primary roll
    stiffness: 6.7 %, 6.5 %, 6.2 %, 24-37 %)."""
    from scenarios.runs import load_sweep

    run = next(r for _, r in load_sweep("table1").runs() if r.speed_kmh == 60.0)
    sig = forward.simulate(run)
    logging.disable(logging.WARNING)
    try:
        pred = inverse.invert(inputs_only(sig), "rigidbody").forces
    finally:
        logging.disable(logging.NOTSET)
    for group, bound, th in ((ch.FORCE_SS_Z, 0.02, 0.08), (ch.FORCE_PS_Z, 0.022, 0.09),
                             (ch.FORCE_WR_Z, 0.035, 0.13)):
        assert np.max(np.abs(peak_errors(pred, sig, group))) < bound
        assert max(history_error(pred[n], sig[n]) for n in group) < th
