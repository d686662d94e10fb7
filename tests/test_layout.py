"""Sensor layouts: parsing, and a rotated, offset accelerometer round-tripping to the same
channels and forces."""
import math

import numpy as np
import pandas as pd
import pytest

import forward
import inverse
from scenarios import channels as ch
from scenarios.errors import ScenarioError, SignalError
from scenarios.layout import STANDARD_GRAVITY, SensorLayout
from scenarios.runs import load_run
from scenarios.wagon import WagonParameters
from validation import pipeline


@pytest.fixture(scope="module")
def case1():
    return forward.simulate(load_run("case1"))


def _layout_dict(name="paper"):
    from scenarios.tomlio import read_toml
    from scenarios.layout import resolve_layout

    return read_toml(resolve_layout(f"layout_{name}"))


def test_shipped_layouts_read_and_name_their_channels():
    paper = SensorLayout.load_toml("layout_paper")
    minimal = SensorLayout.load_toml("layout_minimal")
    assert set(paper.required_channels()) == set(ch.ACC_CARBODY_Z + ch.ACC_CARBODY_Y
                                                 + ch.ACC_SIDEFRAME_Z + ch.ACC_SIDEFRAME_Y
                                                 + ch.ACC_AXLEBOX_Z)
    assert set(minimal.required_channels()) == set(ch.ACC_CARBODY_Z + ch.ACC_SIDEFRAME_Z)


@pytest.mark.parametrize("change, message", [
    ({"body": "roof"}, "body"), ({"units": "mg"}, "units"), ({"position_m": [1, 2]}, "position_m"),
    ({"noise_rms": -1}, "noise_rms"), ({"axes": [{"column": "a", "direction": "up"}]}, "direction"),
])
def test_bad_layout_is_one_line_naming_the_field(change, message):
    d = _layout_dict("minimal")
    d["accelerometer"][0].update(change)
    with pytest.raises(ScenarioError, match=message):
        SensorLayout.from_dict(d)


@pytest.mark.parametrize("speed, names", [
    ({"value_kmh": 30.0, "column": "speed_kmh"}, ["speed.value_kmh = 30.0", "speed.column"]),
    ({"value_kmh": 30.0, "units": "m/s"}, ["speed.value_kmh = 30.0", "speed.units"]),
    ({"units": "m/s"}, ["speed.units = 'm/s' without speed.column"]),
])
def test_a_speed_given_both_as_a_constant_and_a_column_is_refused(speed, names):
    """value_kmh won over the column without a word."""
    d = _layout_dict("minimal")
    d["speed"] = speed
    with pytest.raises(ScenarioError) as err:
        SensorLayout.from_dict(d)
    assert all(n in str(err.value) for n in names), err.value
    SensorLayout.from_dict({**d, "speed": {"column": "speed_kmh", "units": "m/s"}})
    SensorLayout.from_dict({**d, "speed": {"value_kmh": 30.0}})


@pytest.mark.parametrize("value", [True, False, float("inf"), "60"])
def test_a_constant_speed_that_is_no_number_is_refused(value):
    """speed.value_kmh = true was taken for 1 km/h (and a minute's run for an hour's)."""
    d = _layout_dict("minimal")
    d["speed"] = {"value_kmh": value}
    with pytest.raises(ScenarioError, match=r"speed.value_kmh = .*must be a number > 0"):
        SensorLayout.from_dict(d)


def test_a_speed_column_passes_where_the_layout_names_no_speed(fra_run):
    """A file's speed_kmh column (a braking run's speed per sample) was dropped by a layout
    without a [speed] table, and the methods took the metadata's mean speed (equilibrium on a
    braking record 80 -> 40 km/h: 4.5 -> 5.3 % of Q0 off); a file without the metadata speed
    was refused as having none. It passes now, as the rail heights do; a layout's own speed
    source is read where the file has no such column (beside one: refused, below)."""
    sig = fra_run(duration_s=4.0)
    df = sig.data.copy()
    df["speed_kmh"] = np.linspace(70.0, 50.0, len(df))
    meta = {k: v for k, v in sig.meta.items() if k != "speed_kmh"}
    got = SensorLayout.load_toml("layout_paper").apply(df, meta)
    np.testing.assert_array_equal(got.data["speed_kmh"], df["speed_kmh"])
    d = _layout_dict("paper")
    d["speed"] = {"value_kmh": 60.0}
    got = SensorLayout.from_dict(d).apply(df.drop(columns=["speed_kmh"]), meta)
    assert "speed_kmh" not in got.data and got.meta["speed_kmh"] == 60.0


def test_standard_channels_the_layout_does_not_read_are_named_not_dropped_in_silence(case1):
    """layout_minimal (car body and sideframes, vertical) on a file with every channel: its
    lateral and axlebox channels were left out without a word. They are still left out (the
    layout states the installation), and a method that would read them says which."""
    got = SensorLayout.load_toml("layout_minimal").apply(case1.data, case1.meta)
    unread = ch.ACC_CARBODY_Y + ch.ACC_SIDEFRAME_Y + ch.ACC_AXLEBOX_Z
    assert got.meta["layout_unread_channels"] == list(unread)       # in channels.md's order
    assert not any(c in got.data for c in unread)
    res = inverse.invert(got, method="kalman", band_draws=0, band_parameters=False)
    said = [w for w in res.warnings if "not in the sensor layout 'minimal'" in w]
    assert len(said) == 1 and said[0].startswith("acc_carbody_y_b1, acc_carbody_y_b2, "), said
    assert "and 8 more" in said[0] and "[[accelerometer]]" in said[0]
    # simplified reads no lateral nor axlebox channel: nothing to say; every channel read: none
    assert not any("sensor layout" in w for w in
                   inverse.invert(got, method="simplified").warnings)
    full = SensorLayout.load_toml("layout_paper").apply(case1.data, case1.meta)
    assert "layout_unread_channels" not in full.meta


def test_a_channel_both_in_the_file_and_given_by_the_layout_is_refused_naming_both(case1):
    """A layout that reads its own column names (CB1Z …) for the car body, on a file that also
    has acc_carbody_z_b1l: the layout's channel replaced the file's in silence."""
    d = _layout_dict("minimal")
    df = case1.data.copy()
    for a in d["accelerometer"]:
        if a["body"] == "carbody":
            col = a["axes"][0]["column"]
            a["axes"][0]["column"] = "CB_" + col[-3:]
            df["CB_" + col[-3:]] = df[col]
    with pytest.raises(SignalError, match=r"column 'acc_carbody_z_b1l' and the layout's "
                                          r"acc_carbody_z_b1l \(from its columns 'CB_b1l', .*"
                                          r"two sources of one channel \(3 more"):
        SensorLayout.from_dict(d).apply(df, case1.meta)
    got = SensorLayout.from_dict(d).apply(df.drop(columns=list(ch.ACC_CARBODY_Z)), case1.meta)
    np.testing.assert_allclose(got.data["acc_carbody_z_b1l"], case1.data["acc_carbody_z_b1l"])


def test_a_speed_column_beside_the_layouts_own_speed_source_is_refused_naming_both(fra_run):
    sig = fra_run(duration_s=4.0)
    df = sig.data.copy()
    df["speed_kmh"] = np.linspace(70.0, 50.0, len(df))
    df["v"] = df["speed_kmh"] / 3.6
    for speed, source in (({"value_kmh": 60.0}, "speed.value_kmh = 60"),
                          ({"column": "v", "units": "m/s"}, "speed.column = 'v'")):
        d = _layout_dict("paper")
        d["speed"] = speed
        with pytest.raises(SignalError, match=f"column 'speed_kmh' and the layout's {source}: "
                                              "two sources of the speed"):
            SensorLayout.from_dict(d).apply(df, sig.meta)
        got = SensorLayout.from_dict(d).apply(df.drop(columns=["speed_kmh"]), sig.meta)
        assert got.speed_kmh == pytest.approx(60.0, rel=0.01)
    d["speed"] = {"column": "speed_kmh"}            # the layout reads that column itself
    np.testing.assert_allclose(SensorLayout.from_dict(d).apply(df, sig.meta).data["speed_kmh"],
                               df["speed_kmh"])


def test_invert_with_a_layout_says_what_it_left_out_and_refuses_two_sources(tmp_path, capsys,
                                                                            fra_run):
    from validation.cli import main

    sig = fra_run(duration_s=4.0)
    src = tmp_path / "run.parquet"
    sig.write(src)
    out = tmp_path / "p.parquet"
    assert main(["invert", str(src), "--layout", "layout_minimal", "--method", "kalman",
                 "--band-draws", "0", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "warning: acc_carbody_y_b1, " in text and "not in the sensor layout" in text, text
    d = _layout_dict("minimal")
    d["speed"] = {"value_kmh": 60.0}
    lay = tmp_path / "lay.toml"
    from scenarios.tomlio import write_toml_atomic

    write_toml_atomic(lay, d)
    df = sig.data.copy()
    df["speed_kmh"] = 60.0
    from scenarios.signals import Signals

    Signals(df, sig.meta).write(src)
    out.unlink()
    assert main(["invert", str(src), "--layout", str(lay), "--method", "kalman",
                 "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "column 'speed_kmh' and the layout's speed.value_kmh = 60" in err, err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1 and not out.exists()


@pytest.mark.parametrize("column, what", [("track_z_w1l", "a rail height"),
                                          ("force_wr_z_w1l", "a measured force"),
                                          ("speed_kmh", "the speed"), ("time", "the time")])
def test_a_layout_axis_on_a_column_that_is_no_acceleration_is_refused(column, what):
    d = _layout_dict("minimal")
    d["accelerometer"][0]["axes"][0]["column"] = column
    with pytest.raises(ScenarioError, match=f"column = '{column}': the channels.md name of "
                                            f"{what}, not of an accelerometer's reading"):
        SensorLayout.from_dict(d)


def test_missing_column_is_named(case1):
    layout = SensorLayout.load_toml("layout_minimal")
    df = case1.data.drop(columns=["acc_sideframe_z_b2r"])
    with pytest.raises(SignalError, match="acc_sideframe_z_b2r"):
        layout.apply(df, case1.meta)


def test_a_lone_sensor_off_its_spot_is_refused_saying_what_to_add(case1):
    """One vertical sensor on a sideframe, 0.1 m from the nest: its reading is not the nest's
    (the sideframe pitches), and the layout cannot transfer it without the rotation."""
    d = _layout_dict("minimal")
    sf = next(a for a in d["accelerometer"] if a["body"] == "sideframe_b1l")
    sf["position_m"][0] += 0.1
    with pytest.raises(SignalError, match=r"sideframe_b1l.*cannot give acc_sideframe_z_b1l "
                                          r"at its nominal spot.*rotation is not measured"):
        SensorLayout.from_dict(d).apply(case1.data, case1.meta)


def test_rail_heights_pass_through_a_layout_for_the_methods_that_need_them(case1):
    sig = SensorLayout.load_toml("layout_paper").apply(case1.data, case1.meta)
    for c in ch.TRACK_Z:
        np.testing.assert_array_equal(sig.data[c].to_numpy(), case1.data[c].to_numpy())
    got = inverse.invert(sig, method="rigidbody").forces.data
    want = inverse.invert(case1, method="rigidbody").forces.data
    wr = [c for c in want.columns if c.startswith("force_wr_z_")]
    assert np.abs(got[wr].to_numpy() - want[wr].to_numpy()).max() < 1e-6 * 1e5


def test_measured_forces_pass_through_a_layout_for_calibrate(case1):
    from inverse import calibration

    sig = SensorLayout.load_toml("layout_minimal").apply(case1.data, case1.meta)
    for c in ch.FORCE_WR_Z:
        np.testing.assert_array_equal(sig.data[c].to_numpy(), case1.data[c].to_numpy())
    assert calibration.prepare_record(sig, "case1", "none").forces


def test_rotated_offset_sensor_in_g_round_trips_to_the_same_forces(case1):
    wagon = WagonParameters()
    d = case1.data
    # the car body is rigid: its vertical acceleration is a plane over (x, y), its lateral one
    # at height z is the lateral channel at 0.70 m minus the roll acceleration times (z - 0.70)
    (x1, x2), yl = wagon.bogie_x, wagon.sideframe_y
    zl = {p: d[f"acc_carbody_z_{p}"].to_numpy() for p in ch.BOGIE_SIDES}
    roll = 0.5 * ((zl["b1l"] - zl["b1r"]) + (zl["b2l"] - zl["b2r"])) / (2 * yl)

    def vertical(x, y):
        f = (x - x1) / (x2 - x1)
        left = zl["b1l"] + f * (zl["b2l"] - zl["b1l"])
        right = zl["b1r"] + f * (zl["b2r"] - zl["b1r"])
        return right + (y + yl) / (2 * yl) * (left - right)

    def lateral(x, z):
        f = (x - x1) / (x2 - x1)
        y1, y2 = d["acc_carbody_y_b1"].to_numpy(), d["acc_carbody_y_b2"].to_numpy()
        return y1 + f * (y2 - y1) - roll * (z - 0.70)

    # the b1l accelerometer: 0.3 m behind and 0.2 m inboard of the nest, 0.5 m higher, tilted
    # 15 degrees about x towards the left, mounted upside down and reading in g
    pos = (x1 - 0.3, yl - 0.2, 1.2)
    th = math.radians(15.0)
    n = (0.0, -math.sin(th), -math.cos(th))          # its positive axis points down-right
    reading = (n[1] * lateral(pos[0], pos[2]) + n[2] * vertical(pos[0], pos[1])) / STANDARD_GRAVITY
    user = d.drop(columns=["acc_carbody_z_b1l"]).copy()
    user["sensor_7"] = reading
    layout = _layout_dict("paper")
    first = layout["accelerometer"][0]
    first.update(position_m=list(pos), units="g",
                 axes=[{"column": "sensor_7", "direction": [0.0, math.sin(th), math.cos(th)]}])
    first["axes"][0]["direction"] = [-v for v in first["axes"][0]["direction"]]
    got = SensorLayout.from_dict(layout).apply(user, case1.meta, wagon)
    np.testing.assert_allclose(got["acc_carbody_z_b1l"], d["acc_carbody_z_b1l"],
                               atol=1e-6 * np.abs(d["acc_carbody_z_b1l"]).max() + 1e-9)
    ref = inverse.invert(pipeline.measured_inputs(case1), method="kalman", band_draws=0)
    res = inverse.invert(pipeline.measured_inputs(got), method="kalman", band_draws=0)
    for c in ch.FORCE_WR_Z:
        assert np.max(np.abs(res.forces[c] - ref.forces[c])) < 1.0    # N, on 110-145 kN


def test_an_axis_whose_direction_is_given_wrong_is_refused(case1):
    """The layout says +z, the accelerometer is mounted upside down: the car body's four
    vertical readings no longer fit one rigid motion, and the layout names the axis (Case 1 is
    symmetric: b2l or b2r); given as -z, the same reading passes."""
    user = case1.data.copy()
    user["acc_carbody_z_b2r"] = -user["acc_carbody_z_b2r"]
    layout = _layout_dict("minimal")
    with pytest.raises(SignalError, match=r"layout body 'carbody': one of: 'acc_carbody_z_b2l' "
                                          r"reads inverted; 'acc_carbody_z_b2r' reads inverted"):
        SensorLayout.from_dict(layout).apply(user, case1.meta)
    for a in layout["accelerometer"]:
        if a["axes"][0]["column"] == "acc_carbody_z_b2r":
            a["axes"][0]["direction"] = "-z"
    got = SensorLayout.from_dict(layout).apply(user, case1.meta)
    np.testing.assert_allclose(got["acc_carbody_z_b2r"], case1.data["acc_carbody_z_b2r"],
                               atol=1e-9)


def test_layout_noise_reaches_the_estimator(case1):
    layout = _layout_dict("minimal")
    for a in layout["accelerometer"]:
        a["noise_rms"] = 0.05
    got = SensorLayout.from_dict(layout).apply(case1.data, case1.meta)
    assert got.meta["channel_noise_rms"]["acc_sideframe_z_b1l"] == pytest.approx(0.05)
    res = inverse.invert(got, method="kalman", band_draws=0, band_parameters=False)
    assert res.info["noise_rms_m_s2"]["sideframe_z"] == pytest.approx([0.05] * 4)


def test_a_stated_noise_above_the_channels_own_rms_is_warned_of(case1):
    """``noise_rms = 50`` m/s² on channels that move by a fraction of that was weighed as
    stated, without a word; a stated level below the channel's RMS is not warned of, nor one
    that the method does not read (``noise_rms`` given as an option, or a method without it)."""
    layout = _layout_dict("minimal")
    for a in layout["accelerometer"]:
        a["noise_rms"] = 0.05
    layout["accelerometer"][0]["noise_rms"] = 50.0
    got = SensorLayout.from_dict(layout).apply(case1.data, case1.meta)
    column = layout["accelerometer"][0]["axes"][0]["column"]
    res = inverse.invert(got, method="kalman", band_draws=0, band_parameters=False)
    stated = [w for w in res.warnings if w.startswith("stated noise RMS above")]
    assert len(stated) == 1 and column in stated[0] and "cannot be right" in stated[0]
    # the car body's fit carries that sensor's noise into each of its channels; the
    # sideframes' stated 0.05 m/s² is below what they measure
    assert "acc_carbody_z_" in stated[0] and "acc_sideframe" not in stated[0]
    for method, options in (("kalman", {"noise_rms": 0.05}), ("rigidbody", {})):
        res = inverse.invert(got, method=method, **options,
                             **({"band_draws": 0, "band_parameters": False}
                                if method == "kalman" else {}))
        assert not any(w.startswith("stated noise RMS") for w in res.warnings), method
    layout["accelerometer"][0]["noise_rms"] = 0.05
    got = SensorLayout.from_dict(layout).apply(case1.data, case1.meta)
    res = inverse.invert(got, method="kalman", band_draws=0, band_parameters=False)
    assert not any(w.startswith("stated noise RMS") for w in res.warnings)


def test_a_stated_noise_or_drift_option_above_the_channels_own_rms_is_warned_of(case1):
    """The noise_rms and drift_rms options (--noise-rms, --drift-rms) replace every stated level
    and were taken as given: noise_rms = 50 m/s² (29 % of Q0 off on Case 2) and drift_rms =
    2 m/s² on channels that move by a fraction of that, without a word; a layout's drift_rms
    likewise. A level below the channels' RMS is not warned of."""
    base = {"band_draws": 0, "band_parameters": False}
    res = inverse.invert(case1, method="kalman", noise_rms=50.0, **base)
    (noise,) = [w for w in res.warnings if w.startswith("stated noise RMS above")]
    assert "acc_carbody_z_b1l 50 against" in noise and "noise_rms option" in noise
    assert "acc_carbody_y" not in noise      # dead on Case 1: the dead-channel check's
    res = inverse.invert(case1, method="kalman", drift_rms=2.0, **base)
    (drift,) = [w for w in res.warnings if w.startswith("stated drift RMS above")]
    assert "acc_sideframe_z_b1l 2 against" in drift and "drift_rms option" in drift
    assert "acc_carbody" not in drift        # the drift is a state of the heights' models
    res = inverse.invert(case1, method="kalman", noise_rms=0.05, drift_rms=0.02, **base)
    assert not any(w.startswith("stated ") for w in res.warnings), res.warnings
    layout = _layout_dict("minimal")
    for a in layout["accelerometer"]:
        a["drift_rms"] = 2.0 if a["body"] == "sideframe_b1l" else 0.01
    got = SensorLayout.from_dict(layout).apply(case1.data, case1.meta)
    res = inverse.invert(got, method="kalman", **base)
    (drift,) = [w for w in res.warnings if w.startswith("stated drift RMS above")]
    assert "acc_sideframe_z_b1l" in drift and "layout's drift_rms" in drift
    assert "acc_sideframe_z_b1r" not in drift


def test_layout_drift_reaches_the_estimator(case1):
    """A drift the layout states is the heights' drift state (none stated: fitted, and on a
    record as short as Case 1 none is fitted)."""
    layout = _layout_dict("minimal")
    res = inverse.invert(SensorLayout.from_dict(layout).apply(case1.data, case1.meta),
                         method="kalman", band_draws=0, band_parameters=False)
    assert res.info["drift_rms_m_s2"] == 0.0
    for a in layout["accelerometer"]:
        a["drift_rms"] = 0.02
    got = SensorLayout.from_dict(layout).apply(case1.data, case1.meta)
    assert got.meta["channel_drift_rms"]["acc_sideframe_z_b1l"] == pytest.approx(0.02)
    res = inverse.invert(got, method="kalman", band_draws=0, band_parameters=False)
    assert res.info["drift_rms_m_s2"] == pytest.approx(0.02)


def test_layout_refuses_a_negative_drift():
    layout = _layout_dict("minimal")
    layout["accelerometer"][0]["drift_rms"] = -0.01
    with pytest.raises(ScenarioError, match=r"accelerometer\[0\]\.drift_rms = -0\.01"):
        SensorLayout.from_dict(layout)


def test_a_position_outside_any_wagon_or_an_axis_given_twice_is_refused():
    from scenarios.layout import SensorLayout

    def layout(position, axes):
        return {"accelerometer": [{"body": "carbody", "position_m": position, "axes": axes}]}

    one = [{"column": "a", "direction": "+z"}]
    with pytest.raises(ScenarioError, match=r"position_m = \[-890, 812, 700\]: x = -890 m is "
                                            r"outside any wagon.*millimetres"):
        SensorLayout.from_dict(layout([-890, 812, 700], one))
    with pytest.raises(ScenarioError, match=r"z = 9 m is outside"):
        SensorLayout.from_dict(layout([-0.89, 0.812, 9.0], one))
    with pytest.raises(ScenarioError, match=r"axes\[1\]\.direction = '-z': the same axis as "
                                            r"axes\[0\] \('a'\)"):
        SensorLayout.from_dict(layout([-0.89, 0.812, 0.7],
                                      one + [{"column": "b", "direction": "-z"}]))
    ok = SensorLayout.from_dict(layout([-0.89, 0.812, 0.7],
                                       one + [{"column": "b", "direction": "+y"}]))
    assert len(ok.accelerometers[0].axes) == 2
