"""The input checks (inverse/checks.py): each refuses or warns on a doctored input that would
otherwise give silently wrong forces, and lets the undoctored truth run through."""
import numpy as np
import pytest

import inverse
from inverse import bogie
from scenarios import channels as ch
from scenarios.errors import InversionError, ScenarioError, SignalError
from scenarios.signals import Signals
from scenarios.wagon import GRAVITY, WagonParameters


def measured(truth: Signals) -> Signals:
    keep = ["time"] + [c for c in truth.columns if c.startswith(("acc_", "track_"))]
    return Signals(truth.data[keep].copy(), {"speed_kmh": truth.meta["speed_kmh"],
                                            "load": truth.meta["load"]})


@pytest.mark.parametrize("method", ["full2d", "rigidbody", "equilibrium", "simplified", "kalman"])
def test_the_undoctored_truth_passes_every_check(case1, case2, case2_empty, method):
    for truth in (case1, case2, case2_empty):
        *_, warnings = inverse.prepare(measured(truth), method)
        assert not any("clipped" in w for w in warnings)
        assert not any("does not move with its sideframes" in w for w in warnings)
        assert not any("times its motion" in w for w in warnings)
        assert not any("speed looks wrong" in w for w in warnings)
        assert not any("lateral acceleration moves against" in w for w in warnings)


@pytest.mark.parametrize("fault", ["sideframe inverted", "car body in g", "car body x2",
                                   "car body x0.5"])
def test_a_car_body_that_does_not_follow_its_sideframes_is_warned_about(case1, fault):
    # without axleboxes or rails nothing else sees these: below the bounce frequency the car
    # body moves with its sideframes (Case 1: within 7 % RMS), here 90-100 % apart; all the
    # car body's channels read x2 or x0.5 (a logger's sensitivity wrong): 50 % apart
    sig = measured(case1)
    keep = [c for c in sig.columns if not c.startswith(("acc_axlebox", "track_"))]
    sig = Signals(sig.data[keep].copy(), sig.meta)
    if fault == "sideframe inverted":
        sig.data["acc_sideframe_z_b1l"] *= -1.0
        bogies = ["bogie 1"]
    else:
        gain = {"car body in g": 1 / GRAVITY, "car body x2": 2.0, "car body x0.5": 0.5}[fault]
        for c in ch.ACC_CARBODY_Z:
            sig.data[c] = sig.data[c] * gain
        bogies = ["bogie 1", "bogie 2"]
    *_, warnings = inverse.prepare(sig, "kalman")
    found = [w for w in warnings if "does not move with its sideframes" in w]
    assert [w.split(":")[0] for w in found] == bogies, warnings


@pytest.mark.parametrize("channel, gain", [("acc_carbody_z_b2l", 2.0),
                                           ("acc_carbody_z_b1r", 1 / GRAVITY),
                                           ("acc_sideframe_z_b1l", 2.0)])
def test_a_channel_off_by_a_factor_is_warned_about(case2, channel, gain):
    """One channel x2 (or in g among channels in m/s²): the car body's four readings, or a
    sideframe's with its axleboxes, then fit no rigid motion; the factor is named. (The car
    body's follow check saw a car-body channel x2 as 33-47 % apart, below its 50 %.)"""
    sig = measured(case2)
    sig.data[channel] *= gain
    *_, warnings = inverse.prepare(sig, "kalman")
    found = [w for w in warnings if "times its motion" in w]
    assert len(found) == 1 and f"{channel!r} reads {gain:.2g} times its motion" in found[0]


def test_an_inverted_lateral_car_body_channel_is_warned_about(case2):
    """Below 1 Hz the car body sways with its bogie (+0.9 on Case 2): inverted, it moves
    against it."""
    sig = measured(case2)
    sig.data["acc_carbody_y_b1"] *= -1.0
    *_, warnings = inverse.prepare(sig, "kalman")
    found = [w for w in warnings if "lateral acceleration moves against" in w]
    assert len(found) == 1 and found[0].startswith("bogie 1:") and "'acc_carbody_y_b1'" in found[0]
    *_, warnings = inverse.prepare(measured(case2), "kalman")
    assert not any("lateral acceleration moves against" in w for w in warnings)


def test_an_inverted_lateral_sideframe_is_refused(case2):
    """The two sideframes of a bogie move sideways together (+1.00 on the truth): one
    inverted is named with its partner."""
    sig = measured(case2)
    sig.data["acc_sideframe_y_b2r"] *= -1.0
    with pytest.raises(SignalError, match=r"one of 'acc_sideframe_y_b2l', 'acc_sideframe_y_b2r' "
                                          r"reads inverted: .* bogie 2 correlate at -1.00"):
        inverse.prepare(sig, "kalman")


@pytest.mark.parametrize("method", ["full2d", "rigidbody"])
def test_accelerations_in_g_are_refused(case1, method):
    sig = measured(case1)
    for c in ch.ACCELERATIONS:
        sig.data[c] = sig.data[c] / GRAVITY
    with pytest.raises(SignalError, match=r"acc_sideframe_z_\*.*ratio 0.1.*in g"):
        inverse.invert(sig, method)


def test_gravity_left_in_is_refused(case1):
    sig = measured(case1)
    for c in ch.ACC_CARBODY_Z:
        sig.data[c] = sig.data[c] + GRAVITY        # an accelerometer at rest reads +g
    with pytest.raises(SignalError, match="acc_carbody_z_b1l.*mean of 9.8.*gravity left in"):
        inverse.invert(sig, "equilibrium")


def test_g_with_gravity_left_in_is_refused(case1):
    sig = measured(case1)
    for c in ch.ACC_CARBODY_Z:
        sig.data[c] = (sig.data[c] - GRAVITY) / GRAVITY
    with pytest.raises(SignalError, match="mean of -1.*in g with gravity"):
        inverse.invert(sig, "simplified")


def test_an_rms_beyond_5_g_is_refused(case1):
    sig = measured(case1)
    sig.data["acc_axlebox_z_w3r"] = sig.data["acc_axlebox_z_w3r"] * 1000.0   # mm/s²
    with pytest.raises(SignalError, match="acc_axlebox_z_w3r.*RMS.*> 5 g"):
        inverse.invert(sig, "equilibrium")


def test_a_dead_lateral_sensor_is_refused(case2):
    sig = measured(case2)
    sig.data["acc_carbody_y_b2"] = 0.0
    with pytest.raises(SignalError, match="'acc_carbody_y_b2' is constant.*dead sensor"):
        inverse.invert(sig, "rigidbody")


def test_a_dead_vertical_sensor_is_refused(case1):
    sig = measured(case1)
    sig.data["acc_sideframe_z_b2r"] = 0.0
    with pytest.raises(SignalError, match="'acc_sideframe_z_b2r' is constant"):
        inverse.invert(sig, "full2d")


def test_quiet_lateral_channels_of_a_symmetric_excitation_only_warn(case1):
    """Case 1 excites no lateral motion: its lateral channels are constant, which is right."""
    *_, warnings = inverse.prepare(measured(case1), "rigidbody")
    assert any("every lateral acceleration is constant" in w for w in warnings)


def test_a_lateral_channel_inconsistent_with_its_group_is_refused(case2):
    sig = measured(case2)
    sig.data["acc_sideframe_y_b1l"] = sig.data["acc_sideframe_y_b1l"] * 0.01
    with pytest.raises(SignalError, match="acc_sideframe_y_b1l.*times below the other"):
        inverse.invert(sig, "rigidbody")


def test_a_clipped_channel_is_warned_about(case1):
    sig = measured(case1)
    a = sig.data["acc_carbody_z_b1l"].to_numpy()
    top = 0.5 * a.max()
    sig.data["acc_carbody_z_b1l"] = np.minimum(a, top)
    *_, warnings = inverse.prepare(sig, "rigidbody")
    assert any("'acc_carbody_z_b1l' looks clipped" in w for w in warnings)


@pytest.mark.parametrize("method", ["kalman", "equilibrium", "full2d"])
def test_an_inverted_carbody_sensor_is_refused(case2, method):
    """A car-body accelerometer mounted upside down: the four no longer fit a rigid car body."""
    sig = measured(case2)
    sig.data["acc_carbody_z_b2r"] = -sig.data["acc_carbody_z_b2r"]
    with pytest.raises(SignalError, match=r"^'acc_carbody_z_b2r' reads inverted: .* the car "
                                          r"body fit rigid motions within [0-9.]+ % so "
                                          r"corrected, against [0-9.]+ % as given"):
        inverse.prepare(sig, method)


def test_an_inverted_sensor_of_a_symmetric_excitation_names_both_candidates(case1):
    """Case 1 moves the left and right corners alike: b1l and b1r reversed explain it equally."""
    sig = measured(case1)
    sig.data["acc_carbody_z_b1l"] = -sig.data["acc_carbody_z_b1l"]
    with pytest.raises(SignalError, match="one of: 'acc_carbody_z_b1l' reads inverted; "
                                          "'acc_carbody_z_b1r' reads inverted"):
        inverse.prepare(sig, "kalman")


@pytest.mark.parametrize("column", ["acc_sideframe_z_b1r", "acc_axlebox_z_w4l"])
def test_an_inverted_sideframe_or_axlebox_is_refused_by_the_other_two(case2, column):
    sig = measured(case2)
    sig.data[column] = -sig.data[column]
    with pytest.raises(SignalError, match=f"'{column}' reads inverted: .* sideframe b[12][lr] "
                                          "and its axleboxes"):
        inverse.prepare(sig, "equilibrium")


def test_a_sideframe_swapped_with_an_axlebox_of_another_bogie_is_refused(case2):
    sig = measured(case2)
    a, b = "acc_sideframe_z_b1l", "acc_axlebox_z_w3r"
    sig.data[a], sig.data[b] = sig.data[b].to_numpy().copy(), sig.data[a].to_numpy().copy()
    with pytest.raises(SignalError, match=f"'{a}' and '{b}' look swapped: .* sideframe b1l and "
                                          "its axleboxes and sideframe b2r and its axleboxes"):
        inverse.prepare(sig, "kalman")


@pytest.mark.parametrize("method", ["rigidbody", "full2d"])
def test_bogie_labels_swapped_are_warned_of_by_the_axleboxes_the_method_does_not_read(case2,
                                                                                      method):
    """Every bogie-1 channel labelled bogie 2's and back (the axleboxes named by wheelset):
    rigidbody 3.1 %, full2d 12.5 % of Q0 off in silence before; the axleboxes in the file show
    it, though these methods do not read them."""
    sig = measured(case2)
    for a in [c for c in sig.columns if c.startswith("acc_") and "_b1" in c]:
        b = a.replace("_b1", "_b2")
        sig.data[a], sig.data[b] = sig.data[b].to_numpy().copy(), sig.data[a].to_numpy().copy()
    *_, warnings = inverse.prepare(sig, method)
    found = [w for w in warnings if w.startswith(
        f"the axlebox channels, which {method} does not read, show a wiring fault in channels "
        "it reads (its forces are wrong): ")]
    assert len(found) == 1
    assert "'acc_sideframe_z_b1l' and 'acc_sideframe_z_b2l' look swapped" in found[0]


def test_a_fault_in_an_axlebox_the_method_does_not_read_is_warned_of_not_refused(case2):
    sig = measured(case2)
    sig.data["acc_axlebox_z_w4l"] = -sig.data["acc_axlebox_z_w4l"]
    *_, warnings = inverse.prepare(sig, "rigidbody")
    assert [w for w in warnings if "wiring fault" in w] == [
        w for w in warnings if w.startswith(
            "a wiring fault in the axlebox channels, which rigidbody does not read (its forces "
            "are unaffected): 'acc_axlebox_z_w4l' reads inverted")]
    assert any("wiring fault" in w for w in warnings)
    with pytest.raises(SignalError, match="'acc_axlebox_z_w4l' reads inverted"):
        inverse.prepare(sig, "kalman")


def test_an_inverted_sideframe_is_refused_by_the_rails(case2):
    """rigidbody reads no axleboxes: the rails it is given show the sign."""
    sig = measured(case2)
    sig.data["acc_sideframe_z_b2l"] = -sig.data["acc_sideframe_z_b2l"]
    with pytest.raises(SignalError, match=r"'acc_sideframe_z_b2l' reads inverted: .* correlates "
                                          r"at -0\.9"):
        inverse.prepare(sig, "rigidbody")


def test_a_noisy_fra_record_is_not_taken_for_an_inverted_one(fra_run):
    """0.1 m/s² of white noise on every channel of a class 4 record at 20 km/h, where the
    motion below 22 Hz is small: no reversal is called."""
    sig = fra_run(duration_s=12.0, speed_kmh=20.0)
    rng = np.random.default_rng(0)
    for c in sig.columns:
        if c.startswith("acc_"):
            sig.data[c] = sig.data[c] + 0.1 * rng.standard_normal(len(sig.data))
    for method in ("kalman", "rigidbody", "equilibrium"):
        inverse.prepare(sig, method)


def test_a_measurement_without_load_is_not_inverted_as_loaded(quiet_run):
    with pytest.raises(ScenarioError, match="load state unknown.*--load"):
        inverse.invert(quiet_run(load=None), "simplified")
    res = inverse.invert(quiet_run(load=None), "simplified", wagon=WagonParameters(load="empty"))
    assert res.info["load"] == "empty"


@pytest.mark.parametrize("speed", [200.1, 2000.0])
def test_speed_above_the_model_s_range_is_refused(quiet_run, speed):
    with pytest.raises(SignalError, match=f"speed_kmh = {speed:g}: above the 200 km/h"):
        inverse.invert(quiet_run(speed_kmh=speed), "simplified")


def test_a_five_sample_record_is_refused(quiet_run):
    with pytest.raises(SignalError, match="spans 0.004 s: need at least 1 s"):
        inverse.invert(quiet_run(duration_s=0.004), "simplified")


def test_a_diverged_result_is_an_error_naming_wheel_and_time(quiet_run, wagon):
    """A result with a wheel load of thousands of kN (as full2d gave on long Class 3 runs at
    10-20 km/h) is refused, naming the wheel and the time; a sound one passes."""
    res = inverse.invert(quiet_run(), "simplified_nominal")
    forces = {n: res.forces[n].copy() for n in ch.FORCE_WR_Z}
    assert inverse.checks.check_result(forces, res.forces.time, wagon, "x") == []
    i = int(np.searchsorted(res.forces.time, 1.5))
    forces["force_wr_z_w3l"][i] = 1.6e8
    with pytest.raises(InversionError, match=r"'x' diverged: wheel load 1.6e\+05 kN at w3l, "
                                          r"time 1.5 s, beyond 10 x the static 127.4 kN; check "
                                          r"the record there .* \(kalman, equilibrium\)"):
        inverse.checks.check_result(forces, res.forces.time, wagon, "x")
    # a solution that runs away names where it left the physical range, too
    forces["force_wr_z_w1r"][i - 300] = 2e6
    with pytest.raises(InversionError, match=r"at w3l, time 1.5 s, .* \(first beyond it: w1r "
                                          r"at 1.2 s\)"):
        inverse.checks.check_result(forces, res.forces.time, wagon, "x")


def test_a_non_finite_bogie_model_names_the_wheel_and_the_time(wagon):
    """The 28-DoF model fed a NaN force of nest b2r from 0.5 s: refused, naming the wheels of
    that bogie (only), the time into the record and what to do."""
    x_in = np.zeros((1000, bogie.N_IN))
    x_in[:, :4] = wagon.static_nest_load
    x_in[500:, 3] = np.nan
    with pytest.raises(ScenarioError, match=r"diverged \(rk4, .*: its forces at w3l, w3r, w4l, w4r are not finite "
                                         r"from 0.(49|50)\d* s into the record; check the record "
                                         r"there .* \(kalman, equilibrium\)"):
        bogie.simulate_bogies(x_in, 1e-3, wagon, 60 / 3.6, "rk4")


def test_a_non_finite_force_is_refused_naming_channel_and_time(quiet_run, wagon):
    """A NaN is no larger than any number: it must not slip past the divergence check."""
    res = inverse.invert(quiet_run(), "simplified_nominal")
    forces = {n: res.forces[n].copy() for n in ch.FORCE_WR_Z + ch.FORCE_SS_Z}
    i = int(np.searchsorted(res.forces.time, 1.25))
    forces["force_ss_z_b2l"][i:] = np.nan
    with pytest.raises(InversionError, match=r"'x' diverged: force_ss_z_b2l is not finite from "
                                          r"time 1.25 s"):
        inverse.checks.check_result(forces, res.forces.time, wagon, "x")


def test_unloading_warning_names_the_wheel_the_time_and_the_duration():
    t = np.arange(1000) * 1e-3
    forces = {n: np.full(1000, 5e4) for n in ch.FORCE_WR_Z}
    forces["force_wr_z_w2r"][400:450] = 0.0
    (w,) = inverse.checks.unloading_warnings(forces, t)
    assert w == ("a wheel unloads completely (predicted wheel load 0: the wheel lifts): w2r from "
                 "0.400 s, 0.05 s in all")


@pytest.mark.parametrize("method", ["equilibrium", "kalman"])
def test_newton_euler_wheel_loads_never_pull(fra_run, method):
    """Axlebox accelerations 8 times the rails', on the empty wagon, ask the wheelset balance
    for negative wheel loads: a wheel-rail contact cannot pull, so the loads are 0 there, and
    a warning says where the wheels lift."""
    sig = fra_run(duration_s=6.0, speed_kmh=80.0)
    sig.meta["load"] = "empty"
    for c in ch.ACC_AXLEBOX_Z:
        sig.data[c] = 8.0 * sig.data[c]
    res = inverse.invert(sig, method, **({"band_draws": 0} if method == "kalman" else {}))
    lows = [float(np.min(res.forces[c])) for c in ch.FORCE_WR_Z]
    assert min(lows) == 0.0
    assert any(w.startswith("a wheel unloads completely") for w in res.info["warnings"])


def test_an_unreachable_drift_wavelength_is_a_clear_error(quiet_run):
    sig = quiet_run(duration_s=3.0)
    rng = np.random.default_rng(0)
    for c in ch.ACCELERATIONS:
        sig.data[c] = 0.01 * rng.standard_normal(len(t := sig.time))
    assert len(t) == 3001
    for method in ("full2d", "equilibrium"):
        with pytest.raises(ScenarioError, match="longest_wavelength_m = 1e\\+09.*3 s record"):
            inverse.invert(sig, method, longest_wavelength_m=1e9)


@pytest.mark.parametrize("sensors", [{"drift_rms": 0.02}, {"noise_rms": 0.1},
                                     {"noise_rms": 0.05, "bias": 0.05},
                                     {"sample_rate_hz": 200.0},
                                     {"quantisation": 0.01, "noise_rms": 0.02}])
def test_a_sound_installation_is_neither_refused_nor_warned_of_a_fault(case1, case2_empty,
                                                                       sensors):
    """The sensor errors a real installation has (drift, noise, bias, 200 Hz, quantisation)
    on sound records: no check calls a fault. Case 1's sideframes do not move sideways, and
    with a 0.02 m/s² drift the lateral pair check refused it (the drifts' slow waves
    correlated at -0.69) before it judged above 0.5 Hz only."""
    from scenarios.sensors import SensorModel
    from validation.pipeline import measured_inputs

    benign = ("acceleration is constant", "accelerometers drift")
    for truth in (case1, case2_empty):
        for seed in (1, 2):
            sig = measured_inputs(SensorModel(seed=seed, **sensors).apply(truth))
            *_, warnings = inverse.prepare(sig, "kalman")
            assert [w for w in warnings if not any(b in w for b in benign)] == []


def test_a_channel_s_summary_is_numpy_s_mean_std_and_its_plateau_count():
    """column_summary's two passes against np.mean, np.std and runs_at at the top and the
    bottom value, on short series of few levels (runs at both ends, single samples, ties)."""
    from inverse.checks import column_summary, runs_at

    rng = np.random.default_rng(0)
    for _ in range(300):
        x = rng.integers(-2, 3, size=int(rng.integers(1, 60))).astype(float)
        mean, std, plateaus = column_summary(x)
        assert plateaus == max(runs_at(x, x.max()), runs_at(x, x.min()))
        assert mean == pytest.approx(np.mean(x), abs=1e-12)
        assert std == pytest.approx(np.std(x), abs=1e-12)
