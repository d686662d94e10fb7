"""Bad input gets a clear error before any work, and the CLI writes nothing and exits != 0."""
import re

import numpy as np
import pytest

import inverse
from scenarios import channels as ch
from scenarios.errors import ScenarioError, SignalError
from scenarios.wagon import WagonParameters
from validation.cli import main



def test_unknown_method_is_named(quiet_run):
    with pytest.raises(ScenarioError, match="method = 'fancy'.*full2d"):
        inverse.invert(quiet_run(), "fancy")


def test_unknown_option_is_named(quiet_run):
    with pytest.raises(ScenarioError, match="option 'stpe'"):
        inverse.invert(quiet_run(), "full2d", stpe=1e-4)


@pytest.mark.parametrize("method, option, value", [
    ("rigidbody", "warp", "plastic"), ("full2d", "ss_damping", "magic"),
    ("full2d", "step_s", -1.0), ("equilibrium", "longest_wavelength_m", 0.0),
    ("simplified", "lowpass_hz", float("nan")), ("rigidbody", "creep", "yes"),
    ("kalman", "lowpass_hz", 0.5), ("rigidbody", "lowpass_hz", 2.0),
    ("kalman", "band_draws", 100_000),
])
def test_bad_option_value_is_named(method, option, value, quiet_run):
    with pytest.raises(ScenarioError, match=f"option {option} = "):
        inverse.invert(quiet_run(), method, **{option: value})


def _numeric_options():
    """(method, option description) of every numeric option of every method."""
    return [(m, d) for m in inverse.METHODS for d in inverse.options_of(m).describe()
            if d["kind"] in ("float", "int")]


@pytest.mark.parametrize("method, desc", _numeric_options(),
                         ids=[f"{m}-{d['name']}" for m, d in _numeric_options()])
def test_every_numeric_option_is_range_checked(method, desc):
    """No number is taken unchecked: each option has a lower bound, and NaN, infinity, a value
    below the bound and one above an upper bound are each refused naming the option."""
    name = desc["name"]
    assert desc["gt"] is not None or desc["ge"] is not None, f"{method}.{name}: no lower bound"
    low = desc["gt"] if desc["gt"] is not None else desc["ge"]
    kind = float if desc["kind"] == "float" else int
    bad = [low - 1] + ([low] if desc["gt"] is not None else [])
    bad += [desc["le"] + 1] if desc["le"] is not None else []
    bad += [float("nan"), float("inf")] if kind is float else [1.5]
    cls = inverse.options_of(method)
    for value in bad:
        value = kind(value) if not (kind is int and isinstance(value, float)) else value
        with pytest.raises(ScenarioError, match=f"option {name} = "):
            cls.from_kwargs(method, **{name: value})
    if desc["le"] is not None:
        cls.from_kwargs(method, **{name: kind(desc["le"])})        # the bound itself is taken


@pytest.mark.parametrize("option, value, message", [
    ("band_wedge_friction", 15.0, "must be <= 2.0 (a fraction, 0.15 for 15 %"),
    ("band_carbody_mass", 5.0, "must be <= 2.0"),
    ("band_nest_stiffness", -0.05, "must be >= 0"),
    ("band_centre_bowl_radius", float("nan"), "must be a finite number"),
    ("band_primary_vertical_stiffness", 40.0, "must be <= 2.0"),
    ("band_primary_roll_factor", 0.7, "must be >= 1"),
    ("band_primary_roll_factor", 1e4, "must be <= 100"),
    ("band_speed", 2.0, "must be <= 0.5 (a fraction, 0.01 for 1 %"),
    ("band_sensor_position_m", 10.0, "must be <= 1.0 m"),
    ("band_draws", -1, "must be >= 0"),
    ("drift_bandwidth_hz", 1e4, "must be <= 0.5 Hz"),
    ("drift_bandwidth_hz", 0.0, "must be > 0"),
    ("track_class", 9, "must be <= 6 (the FRA track classes)"),
])
def test_a_band_option_out_of_its_range_is_named(option, value, message):
    """The bands' stated uncertainties had no upper bound: a percentage given as a number
    (``band_wedge_friction = 15`` for 15 %) made a band a hundred times wide without a word,
    ``band_primary_roll_factor = 1e9`` one of 5e12 N, ``drift_bandwidth_hz = 1e4`` took the
    car body's motion for the sensors' drift."""
    with pytest.raises(ScenarioError, match=f"option {option} = .*: {re.escape(message)}"):
        inverse.options_of("kalman").from_kwargs("kalman", **{option: value})


def test_band_options_a_calibration_writes_are_within_the_options_bounds():
    """A calibration pins a parameter at the edge of its range with a relative standard error
    of up to about 2 (a primary pad stiffness at x0.1): it is capped at what the option takes,
    as the factor band is, so that its wagon file is never refused by the invert it is for."""
    from inverse import calibration as cal
    from inverse.methods import kalman as method

    assert cal.BAND_FACTOR_CAP == method.MAX_BAND_FACTOR
    est = {n: cal.Estimate(n, 1.0, 0.1, 50.0, p.prior_sigma, True, "test")
           for n, p in cal.PARAMETERS.items()}
    bands = cal.Calibration(WagonParameters(), est, ["r"]).band_options()
    assert bands["band_primary_vertical_stiffness"] == method.MAX_BAND_RELATIVE
    assert bands["band_primary_roll_factor"] == method.MAX_BAND_FACTOR
    inverse.options_of("kalman").from_kwargs("kalman", **bands)


@pytest.mark.parametrize("method, column", [
    ("full2d", "acc_carbody_z_b2l"), ("full2d", "acc_sideframe_z_b1r"),
    ("full2d", "track_z_w3l"), ("simplified", "acc_carbody_z_b1l"),
    ("simplified", "track_z_w4r"), ("rigidbody", "track_z_w1l"),
    ("equilibrium", "acc_axlebox_z_w2r"),
])
def test_missing_column_is_named(method, column, quiet_run):
    sig = quiet_run()
    sig.data = sig.data.drop(columns=[column])
    with pytest.raises(SignalError, match=f"'{column}' is missing"):
        inverse.invert(sig, method)


def test_equilibrium_needs_no_track(quiet_run):
    sig = quiet_run(columns=ch.ACCELERATIONS)
    res = inverse.invert(sig, "equilibrium")
    assert set(ch.FORCE_WR_Z) <= set(res.forces.columns)


def test_non_finite_sample_is_named_with_its_time(quiet_run):
    sig = quiet_run()
    sig.data.loc[500, "acc_sideframe_z_b2r"] = np.nan
    with pytest.raises(SignalError, match="acc_sideframe_z_b2r.*non-finite.*row 500"):
        inverse.invert(sig, "full2d")


def test_non_uniform_time_base(quiet_run):
    sig = quiet_run()
    sig.data.loc[700:, "time"] += 0.0005
    with pytest.raises(SignalError, match="not uniform"):
        inverse.invert(sig, "full2d")


def test_too_low_a_sample_rate(quiet_run):
    with pytest.raises(SignalError, match="too low.*200"):
        inverse.invert(quiet_run(rate_hz=100.0), "simplified")


@pytest.mark.parametrize("speed", [None, 0.0, -10.0])
def test_missing_or_non_positive_speed(speed, quiet_run):
    with pytest.raises(SignalError, match="speed_kmh"):
        inverse.invert(quiet_run(speed_kmh=speed), "full2d")


def test_bad_load_in_metadata(quiet_run):
    with pytest.raises(ScenarioError, match="load = 'half'"):
        inverse.invert(quiet_run(load="half"), "full2d")


def test_zhai_step_beyond_the_stability_limit_is_refused(quiet_run):
    with pytest.raises(ScenarioError, match="h ω_max < 2"):
        inverse.invert(quiet_run(), "full2d", step_s=1e-3)


def test_cli_writes_predicted_forces(tmp_path, quiet_run):
    run = tmp_path / "run.parquet"
    quiet_run().write(run)
    out = tmp_path / "pred.parquet"
    assert main(["invert", str(run), "--method", "rigidbody", "--out", str(out)]) == 0
    from scenarios.signals import Signals

    pred = Signals.read(out)
    assert set(ch.FORCE_SS_Z + ch.FORCE_PS_Z + ch.FORCE_WR_Z) <= set(pred.columns)
    np.testing.assert_allclose(pred["time"], quiet_run()["time"])


@pytest.mark.parametrize("drop, extra, message", [
    ("track_z_w2l", [], "track_z_w2l"),
    ("acc_carbody_z_b1r", [], "acc_carbody_z_b1r"),
    (None, ["--method", "bogus"], "invalid choice"),
])
def test_cli_bad_input_exits_non_zero_and_writes_nothing(tmp_path, capsys, drop, extra,
                                                         message, quiet_run):
    sig = quiet_run()
    if drop:
        sig.data = sig.data.drop(columns=[drop])
    run = tmp_path / "run.parquet"
    sig.write(run)
    out = tmp_path / "pred.parquet"
    try:
        rc = main(["invert", str(run), "--out", str(out)] + extra)
    except SystemExit as exc:       # argparse rejects a bad choice itself
        rc = exc.code
    assert rc != 0
    assert not out.exists()
    assert message in capsys.readouterr().err


def test_cli_missing_speed(tmp_path, capsys, quiet_run):
    run = tmp_path / "run.csv"
    quiet_run(speed_kmh=None).write(run)
    out = tmp_path / "pred.csv"
    assert main(["invert", str(run), "--out", str(out)]) == 2
    assert not out.exists()
    assert "speed_kmh" in capsys.readouterr().err


def test_a_speed_column_stepping_faster_than_a_train_brakes_is_refused(quiet_run):
    sig = quiet_run(speed_kmh=None)
    t = sig.time
    sig.data["speed_kmh"] = np.where(t < 1.2, 60.0, 30.0)      # 60 -> 30 km/h in one sample
    with pytest.raises(SignalError, match=r"speed_kmh.*60 to 30 km/h.*t = 1\.2 s \(row 1200\)"
                                          r".*deceleration of 16\.7 m/s²"):
        inverse.invert(sig, "rigidbody")


def test_a_speed_column_of_emergency_braking_with_odometer_noise_passes():
    from inverse.inputs import SpeedChangeCheck

    t = np.arange(60_000) / 1000.0                             # 60 s at 1 kHz
    v = np.maximum(80 / 3.6 - 1.5 * t, 5.0)                    # 1.5 m/s², then steady
    v = v + np.random.default_rng(1).normal(0.0, 0.3, t.size)  # an odometer's noise [m/s]
    check = SpeedChangeCheck()
    for i in range(0, t.size, 7001):                           # blocks of a chunked read
        check.add(v[i:i + 7001], t[i:i + 7001])
    check.finish()


def test_kalman_warns_once_of_an_incomplete_set_of_axleboxes(quiet_run):
    cols = [c for c in ch.ACCELERATIONS + ch.TRACK_Z if c != "acc_axlebox_z_w2r"]
    res = inverse.invert(quiet_run(columns=cols), "kalman", band_draws=0)
    said = [w for w in res.warnings if "acc_axlebox_z_w2r missing" in w]
    assert len(said) == 1 and "7 of 8" in said[0] and "none of the" in said[0], res.warnings
    res = inverse.invert(quiet_run(columns=cols), "kalman", band_draws=0, axlebox=False)
    assert not [w for w in res.warnings if "axlebox" in w], res.warnings


def test_constant_rail_heights_under_moving_sideframes_are_warned_of(fra_run, quiet_run):
    """Every track_z_* zero (a user without rail data) with a method that reads the rails:
    rigidbody took Case 2's wheel loads 8.2 % of Q0 off in silence. Not warned: rails given,
    a method that reads none, a wagon that does not move."""
    from inverse.api import prepare

    def said(sig, method):
        return [w for w in prepare(sig, method)[-1] if "rail height track_z_* is constant" in w]

    sig = fra_run(duration_s=3.0)
    for method in ("rigidbody", "full2d", "simplified", "kalman", "equilibrium"):
        assert said(sig, method) == [], method
    for c in ch.TRACK_Z:
        sig.data[c] = 0.0
    for method in ("rigidbody", "full2d", "simplified", "simplified_nominal"):
        got = said(sig, method)
        assert len(got) == 1, method
        moving = "acc_carbody_z_*" if method.startswith("simplified") else "acc_sideframe_z_*"
        assert f"{moving} move by" in got[0] and f"Method {method} reads the rails" in got[0]
        assert "equilibrium and kalman need no rail heights" in got[0]
    for method in ("kalman", "equilibrium"):
        assert said(sig, method) == [], method
    assert said(quiet_run(), "rigidbody") == []
    res = inverse.invert(sig, "rigidbody")              # the result carries it too
    assert sum("rail height track_z_* is constant" in w for w in res.warnings) == 1
