"""Channels out of sync (loggers whose clocks differ): the delay between groups of channels
that move together (inverse.checks.channel_delays), the warning, and a layout's delay_s that
takes it out."""
import numpy as np
import pytest

import inverse
from inverse import checks
from inverse.inputs import Inputs
from scenarios.errors import ScenarioError, SignalError
from scenarios.layout import SensorLayout
from scenarios.signals import Signals
from scenarios.tomlio import read_toml
from scenarios.layout import resolve_layout


def _late(signals, prefix, delay_s):
    """``signals`` with the channels named ``prefix…`` (one prefix or a tuple of them) stamped
    ``delay_s`` late (the reading stamped t is the motion at t − delay_s)."""
    data = signals.data.copy()
    t = data["time"].to_numpy()
    for c in data.columns:
        if c.startswith(prefix):
            data[c] = np.interp(t - delay_s, t, data[c].to_numpy())
    return Signals(data, dict(signals.meta))


def _warnings(signals):
    names = [c for c in signals.columns if c.startswith("acc_")]
    inputs = Inputs.from_signals(signals, names, signals.dt, signals.speed_kmh / 3.6)
    return checks._sync_warning(inputs, names)


def test_the_delay_of_a_shifted_band_limited_signal_is_found():
    """A known answer: a random signal and its copy 37.4 samples later (shifted exactly, by a
    phase ramp), at 1 kHz."""
    rng = np.random.default_rng(3)
    n, dt = 8192, 1e-3
    spec = np.fft.rfft(rng.standard_normal(n))
    f = np.fft.rfftfreq(n, dt)
    spec[f > 30.0] = 0.0
    a = np.fft.irfft(spec, n)
    b = np.fft.irfft(spec * np.exp(-2j * np.pi * f * 0.0374), n)
    delay, corr = checks.delay_between(a - a.mean(), b - b.mean(), dt)
    assert delay == pytest.approx(0.0374, abs=2e-4)
    assert corr > 0.99
    delay, _ = checks.delay_between(b - b.mean(), a - a.mean(), dt)
    assert delay == pytest.approx(-0.0374, abs=2e-4)


def test_the_truth_runs_are_in_sync(case1, case2, case2_empty):
    for truth in (case1, case2, case2_empty):
        assert _warnings(truth) == []
        names = [c for c in truth.columns if c.startswith("acc_")]
        rows = checks.channel_delays(
            Inputs.from_signals(truth, names, truth.dt, truth.speed_kmh / 3.6), names)
        assert rows                                   # every run gives some verdict
        for r in rows:
            assert abs(r["delay_s"]) < 0.6 * r["limit_s"]


@pytest.mark.parametrize("speed_kmh", [20.0, 80.0])
def test_a_suspension_driven_through_its_spring_alone_is_in_sync(fra_run, speed_kmh):
    """The fixture's car body bounces at 2 Hz, 20 % damped, through its spring alone: it lags
    its sideframes by 41-58 ms below 1 Hz (more than a suspension whose damper acts beside the
    spring), inside the limit; stamped 0.1 s later still, it is caught."""
    run = fra_run(speed_kmh=speed_kmh)
    assert _warnings(run) == []
    assert any("the acc_carbody_* channels lag" in w
               for w in _warnings(_late(run, "acc_carbody_", 0.1)))


@pytest.mark.parametrize("run, prefix, delay_s, late, early", [
    ("case1", "acc_carbody_", 0.1, "acc_carbody_", "acc_sideframe_"),
    ("case2", "acc_carbody_", 0.1, "acc_carbody_", "acc_sideframe_"),    # from the lateral
    ("case2_empty", "acc_carbody_", -0.1, "acc_sideframe_", "acc_carbody_"),
    ("case1", "acc_axlebox_", 0.02, "acc_axlebox_", "acc_sideframe_"),
])
def test_a_late_group_is_named_with_its_delay(request, run, prefix, delay_s, late, early):
    truth = request.getfixturevalue(run)
    found = [w for w in _warnings(_late(truth, prefix, delay_s))
             if f"the {late}* channels lag the {early}* ones" in w]
    assert len(found) == 1, _warnings(_late(truth, prefix, delay_s))
    figure = float(found[0].split(" ones by ")[1].split(" s ")[0])
    assert figure == pytest.approx(abs(delay_s), abs=0.045)


def test_late_sideframes_are_named_against_both_neighbours(case1):
    got = _warnings(_late(case1, "acc_sideframe_", 0.1))
    assert any("the acc_sideframe_* channels lag the acc_carbody_* ones" in w for w in got)
    assert any("the acc_sideframe_* channels lag the acc_axlebox_* ones" in w for w in got)


def test_invert_passes_the_warning_on(case2):
    res = inverse.invert(_late(case2, "acc_carbody_", 0.1), "kalman", axlebox=False,
                         band_draws=0, band_parameters=False)
    assert any("not in sync" in w for w in res.warnings)


def _minimal(delay_carbody_s=None):
    d = read_toml(resolve_layout("layout_minimal"))
    if delay_carbody_s is not None:
        for a in d["accelerometer"]:
            if a["body"] == "carbody":
                a["delay_s"] = delay_carbody_s
    return SensorLayout.from_dict(d)


def test_a_layout_delay_takes_the_delay_out(case1):
    late = _late(case1, "acc_carbody_", 0.1)
    as_read = _minimal().apply(late.data, late.meta)
    assert any("not in sync" in w for w in _warnings(as_read))
    fixed = _minimal(0.1).apply(late.data, late.meta)
    assert _warnings(fixed) == []
    sound = _minimal().apply(case1.data, case1.meta)
    inner = slice(110, -110)                 # the record's first and last 0.1 s are held
    for c in sound.columns:
        if c.startswith("acc_carbody_"):
            np.testing.assert_allclose(fixed[c][inner], sound[c][inner], atol=1e-9)


@pytest.mark.parametrize("value", [2.0, "0.1", float("nan"), True])
def test_a_bad_delay_is_refused_naming_it(value):
    with pytest.raises(ScenarioError, match="delay_s"):
        _minimal(value)


BOGIE2 = ("acc_carbody_z_b2", "acc_carbody_y_b2", "acc_sideframe_z_b2", "acc_sideframe_y_b2",
          "acc_axlebox_z_w3", "acc_axlebox_z_w4")
"""The channels of a logger on bogie 2 (its car-body corners, sideframes and axleboxes)."""


def test_a_logger_per_bogie_out_of_sync_is_named_from_the_car_body_roll(case2, case2_empty):
    """Each bogie's channels agree among themselves; the car body's roll over bogie 2 lags its
    roll over bogie 1 (a rigid body below its torsion: 0.0 ms on the truth)."""
    for truth in (case2, case2_empty):
        (w,) = [w for w in _warnings(_late(truth, BOGIE2, 0.05)) if "not in sync" in w]
        assert "the acc_carbody_z_b2* channels lag the acc_carbody_z_b1* ones by 0.050 s" in w
        assert "a logger per bogie" in w


@pytest.mark.parametrize("fault, worse_than", [
    (lambda s: _late(s, "acc_carbody_", 0.1), 0.045),
    (lambda s: _late(s, BOGIE2, 0.05), 0.05),
], ids=["car body 0.1 s late", "bogie 2's logger 0.05 s late"])
def test_a_fault_unnamed_costs_case2_its_accuracy(case2, fault, worse_than):
    """Why the warnings: Case 2's WR peaks, kalman without axleboxes, as given (below 2 %) and
    with the fault (the figures inverse/README.md quotes)."""
    from validation import metrics

    def wr(signals):
        res = inverse.invert(signals, "kalman", axlebox=False, band_draws=0,
                             band_parameters=False)
        return metrics.summarise(metrics.compare(case2, res.forces, skip_s=0.5))[
            "wr_peak_error_max"]

    assert wr(case2) < 0.02
    assert wr(fault(case2)) > worse_than


def test_a_late_bogie_logger_on_a_symmetric_record_is_named_by_the_speed_check(case1):
    """Case 1 has no roll; the rear bogie's channels 0.05 s late lengthen the bogies' delay
    as a 6.5 % slower speed would. Without axleboxes the speed warning names both causes; with
    them the axles' delay within each bogie gives the told speed (within 0.1 %), so the
    warning is of bogie 2's channels 0.050 s late, and of no speed."""
    from scenarios.wagon import WagonParameters

    def warnings_of(sig):
        names = [c for c in sig.columns if c.startswith("acc_")]
        return checks.check_inputs(
            Inputs.from_signals(sig, names, sig.dt, sig.speed_kmh / 3.6), WagonParameters())

    sig = _late(case1, BOGIE2, 0.05)
    bare = Signals(sig.data.drop(columns=[c for c in sig.columns
                                          if c.startswith("acc_axlebox_")]), dict(sig.meta))
    (w,) = [w for w in warnings_of(bare) if "speed looks wrong" in w]
    assert "0.935 times the told speed_kmh" in w
    assert "bogie 2's 0.050 s late, a logger per bogie?" in w
    got = warnings_of(sig)
    assert not any("speed looks wrong" in w for w in got)
    (w,) = [w for w in got if "not in sync" in w]
    assert "bogie 2's sideframes read 0.050 s late against bogie 1's" in w
    assert "a logger per bogie?" in w


def test_the_axles_give_the_speed_whatever_the_bogies_clocks(case1, case2, case2_empty):
    """Within 0.1 % on the truth (each bogie's two wheelsets 1.78 m apart), unmoved by bogie
    2's channels 0.05 s late; a told speed 3 % off is named from them."""
    from scenarios.wagon import WagonParameters

    for truth in (case1, case2, case2_empty):
        for sig in (truth, _late(truth, BOGIE2, 0.05)):
            names = [c for c in sig.columns if c.startswith("acc_")]
            found = checks.speed_from_axle_delay(
                Inputs.from_signals(sig, names, sig.dt, sig.speed_kmh / 3.6), WagonParameters())
            assert found["factor"] == pytest.approx(1.0, abs=1e-3)
    fast = Signals(case2.data, {**case2.meta, "speed_kmh": 1.03 * case2.speed_kmh})
    names = [c for c in fast.columns if c.startswith("acc_")]
    got = checks.check_inputs(Inputs.from_signals(fast, names, fast.dt, fast.speed_kmh / 3.6),
                              WagonParameters())
    (w,) = [w for w in got if "speed looks wrong" in w]
    assert "within each bogie the rear wheelset" in w and "0.971 times" in w
    res = inverse.invert(fast, "kalman", speed_source="axles", band_draws=0,
                         band_parameters=False)
    assert res.info["speed"]["used_kmh"] == pytest.approx(case2.speed_kmh, rel=1e-3)
    assert not any("speed looks wrong" in w for w in res.warnings)


def test_channels_out_of_sync_with_the_rails_are_not_called_inverted(fra_run):
    """At 80 km/h a 0.05 s offset moves the rails under a sideframe by 1.1 m, which turns the
    short waves' correlation negative at no delay: the refusal says out of sync, with the
    delay; a channel really inverted is still called so."""
    run = fra_run(speed_kmh=80.0)
    with pytest.raises(SignalError, match=r"'acc_sideframe_z_b2l' is not in sync with the rail "
                                          r"heights: it follows them 0.050 s late"):
        inverse.prepare(_late(run, BOGIE2, 0.05), "rigidbody")
    data = run.data.drop(columns=[c for c in run.columns if c.startswith("acc_axlebox_")])
    data["acc_sideframe_z_b2l"] *= -1.0
    with pytest.raises(SignalError, match="'acc_sideframe_z_b2l' reads inverted"):
        inverse.prepare(Signals(data, dict(run.meta)), "rigidbody")


def test_a_car_body_end_out_of_sync_is_named_on_a_record_without_roll(case1):
    """Case 1 does not roll, so the car body's two ends give no delay of their own; both
    bogies' car bodies lag their sideframes alike (the same suspension: 7.2 and 5.0 ms), and
    the bogie-2 end's channels 0.05 s late part them by 0.048 s. Unwarned it took Case 1's WR
    peaks from 0.39 to 7.2 % (``kalman`` without axleboxes)."""
    (w,) = [w for w in _warnings(_late(case1, ("acc_carbody_z_b2", "acc_carbody_y_b2"), 0.05))
            if "not in sync" in w]
    assert "over bogie 2 the car body's vertical channels lag their sideframes by +0.055 s" in w
    assert "the car body's bogie-2 end 0.048 s late (a logger per car-body end?)" in w
    # a logger per bogie moves bogie 2's car body with its sideframes: not this warning
    assert not any("over bogie 2" in w for w in _warnings(_late(case1, BOGIE2, 0.05)))


@pytest.mark.parametrize("k_lo, k_hi, m", [(-40, 40, 1), (0, 150, 2), (-7, 300, 3), (0, 999, 1)])
def test_lagged_products_are_the_direct_sums_over_many_blocks(monkeypatch, k_lo, k_hi, m):
    """The overlap-save blocks (forced small: many blocks, a short last one) against the sums
    written out, lag by lag, b zero beyond its ends."""
    monkeypatch.setattr(checks, "LAG_BLOCK_ROWS", 64)
    rng = np.random.default_rng(k_hi)
    n = 1000
    a, b = rng.normal(size=(n, m)), rng.normal(size=(n, m))
    direct = [sum(float(np.dot(a[max(0, -k):min(n, n - k), c], b[max(0, k):min(n, n + k), c]))
                  for c in range(m)) for k in range(k_lo, k_hi + 1)]
    got = checks.lagged_products(a if m > 1 else a[:, 0], b if m > 1 else b[:, 0], k_lo, k_hi)
    assert got.shape == (k_hi - k_lo + 1,)
    np.testing.assert_allclose(got, direct, rtol=0, atol=1e-10 * np.max(np.abs(direct)))
