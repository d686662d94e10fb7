"""A sideframe channel whose gain is off, seen without axleboxes or rails: the rear bogie's
sideframe meets the rail its front one met a bogie spacing earlier, at the same level
(inverse.checks._sideframe_gain_warning)."""
import numpy as np
import pytest

import inverse
from inverse import checks
from inverse.inputs import Inputs
from scenarios.signals import Signals
from scenarios.wagon import WagonParameters


def _car_body_and_sideframes(signals, column=None, gain=1.0):
    data = signals.data.drop(columns=[c for c in signals.columns
                                      if c.startswith(("acc_axlebox_", "track_z_"))])
    if column is not None:
        data[column] = data[column] * gain
    return Signals(data, dict(signals.meta))


def _gain_warnings(signals):
    names = [c for c in signals.columns if c.startswith("acc_")]
    inputs = Inputs.from_signals(signals, names, signals.dt, signals.speed_kmh / 3.6)
    wagon = WagonParameters(load=signals.meta["load"])
    return [w for w in checks.check_inputs(inputs, wagon) if "gain looks off" in w]


def test_the_truth_runs_sideframes_agree(case1, case2, case2_empty):
    for truth in (case1, case2, case2_empty):
        sig = _car_body_and_sideframes(truth)
        assert _gain_warnings(sig) == []
        names = [c for c in sig.columns if c.startswith("acc_")]
        found = checks.speed_from_bogie_delay(
            Inputs.from_signals(sig, names, sig.dt, sig.speed_kmh / 3.6),
            WagonParameters(load=sig.meta["load"]))
        assert np.allclose(found["side_ratio"], 1.0, atol=0.08)
        assert min(found["side_correlation"]) > 0.85


@pytest.mark.parametrize("run, column, gain", [
    ("case1", "acc_sideframe_z_b1l", 2.0),
    ("case2_empty", "acc_sideframe_z_b2r", 0.5),
    ("case2", "acc_sideframe_z_b1r", 1.4),
])
def test_a_mis_scaled_sideframe_is_named(request, run, column, gain):
    truth = request.getfixturevalue(run)
    (w,) = _gain_warnings(_car_body_and_sideframes(truth, column, gain))
    ratio = float(w.split(" reads ")[1].split(" times ")[0])
    front_is_off = column.endswith(("b1l", "b1r"))
    assert ratio == pytest.approx(1.0 / gain if front_is_off else gain, rel=0.06)
    assert repr(column) in w.split("sound record): ")[1]


def test_invert_passes_it_on_and_why(case1):
    """Case 1 without axleboxes, one sideframe read x2: kalman's wheel unloading is far off
    (inverse/README.md quotes it), and the result says which channel."""
    from validation import metrics

    def wu_error(signals):
        res = inverse.invert(signals, "kalman", band_draws=0, band_parameters=False)
        q0 = WagonParameters().static_wheel_load
        m = metrics.compare(case1, res.forces, skip_s=0.5, q0=q0)
        true = max(r["wu_true"] for r in m.values() if "wu_true" in r)
        pred = max(r["wu_pred"] for r in m.values() if "wu_pred" in r)
        return (true - pred) / true, res.warnings

    sound, warned = wu_error(_car_body_and_sideframes(case1))
    assert abs(sound) < 0.03 and not any("gain looks off" in w for w in warned)
    off, warned = wu_error(_car_body_and_sideframes(case1, "acc_sideframe_z_b1l", 2.0))
    assert abs(off) > 0.12
    assert any("gain looks off" in w and "'acc_sideframe_z_b1l' mis-scaled" in w
               for w in warned)


def _swap_warnings(signals, bogie=None):
    """The sideframe-swap warnings of ``signals`` without axleboxes (with ``bogie``'s left and
    right sideframe columns exchanged)."""
    sig = _car_body_and_sideframes(signals)
    if bogie is not None:
        data = sig.data.copy()
        left, right = f"acc_sideframe_z_b{bogie}l", f"acc_sideframe_z_b{bogie}r"
        data[[left, right]] = data[[right, left]].to_numpy()
        sig = Signals(data, dict(sig.meta))
    names = [c for c in sig.columns if c.startswith("acc_")]
    inputs = Inputs.from_signals(sig, names, sig.dt, sig.speed_kmh / 3.6)
    wagon = WagonParameters(load=sig.meta["load"])
    return [w for w in checks.check_inputs(inputs, wagon) if "swapped left for right" in w]


@pytest.mark.parametrize("bogie", [1, 2])
def test_a_bogie_with_its_sideframes_sides_swapped_is_named(case2, case2_empty, fra_run,
                                                             bogie):
    """Without axleboxes a bogie whose left and right sideframe channels are exchanged was
    inverted in silence (its left/right forces off); the rear bogie's sideframes then read
    the front one's rails crossed, which the check names. Sound records stay quiet."""
    for truth in (case2, case2_empty, fra_run(duration_s=24.0)):
        assert _swap_warnings(truth) == []
        (w,) = _swap_warnings(truth, bogie)
        assert "acc_sideframe_z_b1l" in w and "acc_sideframe_z_b2r" in w


def test_a_swap_on_a_symmetric_track_changes_nothing_and_is_not_named(case1):
    """On Case 1's symmetric dip the two rails are alike: a swap changes no force, and the
    crossed pairing reads what the straight one reads."""
    assert _swap_warnings(case1, 2) == []
