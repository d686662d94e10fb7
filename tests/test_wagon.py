"""Derived wagon values come from Appendix 1, not typed in."""
import math

import pytest

from scenarios.errors import ScenarioError
from scenarios.wagon import Body, WagonParameters


def test_static_wheel_load_is_weight_over_eight_loaded(wagon):
    # Appendix 1: 95617 + 2*665 + 4*481.75 + 4*1256.5 = 103 900 kg
    assert wagon.total_mass == pytest.approx(103_900.0)
    assert wagon.static_wheel_load == pytest.approx(103_900 * 9.81 / 8)
    assert wagon.static_wheel_load / 1e3 == pytest.approx(127.4, abs=0.05)


def test_static_wheel_load_is_weight_over_eight_empty(empty_wagon):
    # Appendix 1 empty car body 11 770 kg gives 20 053 kg in all, so Q0 = 24.59 kN.
    # (wagon-data.md quotes 36.0 kN, which would need 29.36 t: inconsistent with Appendix 1.)
    assert empty_wagon.total_mass == pytest.approx(20_053.0)
    assert empty_wagon.static_wheel_load / 1e3 == pytest.approx(24.59, abs=0.01)


def test_static_nest_load_and_deflection(wagon):
    assert wagon.static_nest_load == pytest.approx((95617 / 4 + 665 / 2) * 9.81)
    assert wagon.nest_static_deflection * 1e3 == pytest.approx(54.5, abs=0.5)  # wagon-data ≈ 54 mm


def test_geometry_derived_from_axles(wagon):
    assert wagon.bogie_x == pytest.approx((-0.89, -12.86))
    assert wagon.half_wheelbase == pytest.approx(0.89)
    assert wagon.bogie_semi_distance == pytest.approx(5.985)
    assert wagon.carbody_x == pytest.approx(-6.875)


def test_equivalent_mass_of_equation_12(wagon):
    lc = 5.985
    assert wagon.equivalent_mass == pytest.approx(0.25 * (95617 + 1224438 / lc ** 2))


def test_hertz_static_values_match_wagon_data(wagon):
    assert wagon.hertz_static_compression * 1e3 == pytest.approx(0.13, abs=0.005)
    assert wagon.hertz_static_stiffness / 1e9 == pytest.approx(1.5, abs=0.05)


def test_loaded_bounce_about_two_hertz(wagon):
    assert 1.8 < wagon.bounce_frequency < 2.4


def test_parameter_set_round_trips_through_toml(tmp_path, wagon):
    w = wagon.replace(nest_vertical_stiffness=4.0e6, wedge_type="constant").with_load("empty")
    path = tmp_path / "w.toml"
    w.save_toml(path)
    assert WagonParameters.load_toml(path) == w


def test_partial_toml_keeps_other_defaults(tmp_path):
    path = tmp_path / "w.toml"
    path.write_text('load = "empty"\n[carbody_empty]\nmass = 12000.0\n')
    w = WagonParameters.load_toml(path)
    assert w.carbody.mass == 12000.0 and w.carbody.iyy == 150722.0
    assert w.bolster == WagonParameters().bolster


@pytest.mark.parametrize("text, field", [
    ("load = 'half'\n", "wagon.load"),
    ("nest_vertical_stiffness = -1.0\n", "nest_vertical_stiffness"),
    ("nest_stiffness = 1.0\n", "nest_stiffness"),
    ("nest_vertical_stiffness = 'stiff'\n", "nest_vertical_stiffness"),
    ("[wheelset]\nmass = 0.0\n", "wheelset.mass"),
    ("[wheelset]\nmas = 1.0\n", "wheelset.mas"),
])
def test_bad_parameter_file_names_the_field(tmp_path, text, field):
    path = tmp_path / "w.toml"
    path.write_text(text)
    with pytest.raises(ScenarioError, match=field.replace(".", r"\.")):
        WagonParameters.load_toml(path)


def test_unknown_parameter_in_replace_is_an_error(wagon):
    with pytest.raises(ScenarioError, match="nest_stifness"):
        wagon.replace(nest_stifness=1.0)


def test_parameters_are_frozen(wagon):
    with pytest.raises(Exception):
        wagon.nest_vertical_stiffness = 1.0
    assert isinstance(wagon.carbody, Body) and math.isclose(wagon.carbody.z, 1.98)


def test_primary_roll_stiffness_is_a_nominal_parameter(wagon):
    """Sideframe roll against the axle bearing, per axlebox (assumed: 100 MN/m over a ±0.1 m
    wide adapter seat); the inverse's bogie model reads it from here."""
    assert wagon.primary_roll_stiffness == pytest.approx(1.0e6)
    assert wagon.replace(primary_roll_stiffness=2e6).primary_roll_stiffness == 2e6


@pytest.mark.parametrize("data, message", [
    ({"carbody_loaded": {"mass": 95.6}}, r"carbody_loaded.mass = 95.6: .*tonnes"),
    ({"wheel_radius": 457.5}, r"wheel_radius = 457.5: .*units are m"),
    ({"nest_vertical_stiffness": 4360.0}, r"nest_vertical_stiffness = 4360: .*kN/m"),
    ({"axle_x": [0.0, -1780.0, -11970.0, -13750.0]}, r"axle_x = .*span 13750"),
    # no factor of the nominal caught these: millimetres, degrees, per cent, g
    ({"side_bearer_clearance": 6.0}, r"side_bearer_clearance = 6: .*units are m .*mm"),
    ({"coil_bind_clearance": 40.0}, r"coil_bind_clearance = 40: .*units are m"),
    ({"wedge_angle": 36.3}, r"wedge_angle = 36.3: .*radians .*degrees"),
    ({"wedge_angle": -0.6}, r"wedge_angle = -0.6: must be in \(0, "),
    ({"wedge_friction_ratio": 10.0}, r"wedge_friction_ratio = 10: .*fraction .*per cent"),
    ({"conicity": 5.0}, r"conicity = 5: .*per cent"),
    ({"gravity": 1.0}, r"gravity = 1: .*not g"),
])
def test_a_wagon_file_with_a_unit_slip_is_refused_naming_the_units(data, message):
    with pytest.raises(ScenarioError, match=message):
        WagonParameters.from_dict(data, "w.toml")
    # another wagon, well inside the factor of 10, is taken as given
    other = WagonParameters.from_dict({"carbody_loaded": {"mass": 60000.0},
                                       "nest_vertical_stiffness": 1.2e7})
    assert other.carbody_loaded.mass == 60000.0
    # constant-contact side bearers, a worn tread, another angle and latitude: as given
    other = WagonParameters.from_dict({"side_bearer_clearance": 0.0, "conicity": 0.2,
                                       "wedge_angle": 0.7, "gravity": 9.80665,
                                       "wedge_friction_ratio": 0.13})
    assert other.side_bearer_clearance == 0.0 and other.wedge_angle == 0.7


def test_a_run_files_overrides_with_a_unit_slip_are_refused():
    """[wagon] overrides replaced a parameter without the wagon file's check (the truth run
    with metres of side-bearer play)."""
    from scenarios.runs import parse_run

    run = {"name": "r", "wagon": {"overrides": {"side_bearer_clearance": 6.0}},
           "track": {"kind": "case1"}}
    with pytest.raises(ScenarioError, match=r"wagon.overrides.side_bearer_clearance = 6"):
        parse_run(run, where="r.toml")
    run["wagon"]["overrides"] = {"side_bearer_clearance": 0.012}
    assert parse_run(run, where="r.toml").build_wagon().side_bearer_clearance == 0.012


@pytest.mark.parametrize("axle_x, message", [
    # a zero wheelbase: a division by zero deep in the chunked inversion's overlaps
    ([0.0, 0.0, -11.97, -11.97], r"must decrease from the front axle"),
    # the rear axle first: taken as given, a negative wheelbase in the inverse models
    ([0.0, 1.78, 11.97, 13.75], r"must decrease from the front axle"),
    # bogies overlapping
    ([0.0, -1.78, -1.0, -2.78], r"must decrease from the front axle"),
    # the inverse models take the first bogie's wheelbase for both: the rear one's forces off
    ([0.0, -1.78, -11.97, -14.25], r"wheelbases differ \(1.78 m and 2.28 m\)"),
])
def test_axle_positions_no_wagon_has_are_refused_naming_the_file(tmp_path, axle_x, message):
    path = tmp_path / "w.toml"
    path.write_text(f"axle_x = {axle_x}\n")
    with pytest.raises(ScenarioError, match=r"w\.toml: wagon\.axle_x = .*" + message):
        WagonParameters.load_toml(path)
    with pytest.raises(ScenarioError, match=message):
        WagonParameters(axle_x=tuple(axle_x))
    # another wagon's axles, shifted or with another (common) wheelbase: as given
    w = WagonParameters.from_dict({"axle_x": [6.0, 4.0, -4.0, -6.0]})
    assert w.half_wheelbase == pytest.approx(1.0)
