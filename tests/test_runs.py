"""Run and sweep files: the shipped paper runs, and every bad input named by field."""
import pytest

from scenarios.errors import ScenarioError
from scenarios.runs import load_any, load_run, load_sweep, parse_run, parse_sweep


def test_shipped_case1_is_the_paper_case():
    r = load_run("case1")
    assert r.track.kind == "case1" and r.track.length_m == 7.0 and r.track.depth_mm == 20.0
    assert r.speed_kmh == 60.0 and r.wagon.load == "loaded"
    assert r.speed == pytest.approx(60 / 3.6)


def test_shipped_case2_is_the_paper_case():
    r = load_run("case2.toml")
    assert r.track.kind == "case2" and r.track.length_m == 6.0 and r.track.depth_mm == 10.0


def test_case_defaults_follow_the_paper_when_not_given():
    assert parse_run({"track": {"kind": "case2"}}).track.depth_mm == 10.0
    assert parse_run({"track": {"kind": "case1"}}).track.length_m == 7.0


def test_table1_sweep_is_class3_one_track_eight_speeds():
    s = load_sweep("table1")
    runs = s.runs()
    assert [r.speed_kmh for _, r in runs] == [10, 20, 30, 40, 50, 60, 70, 80]
    assert {r.track.seed for _, r in runs} == {3}
    assert all(r.track.fra_class == 3 and r.wagon.load == "loaded" for _, r in runs)


def test_duration_covers_the_last_axle_past_the_defect():
    r = load_run("case1")
    # last axle at -13.75 m reaches the end of the dip (37 m) after 50.75 m
    assert r.resolved_duration() == pytest.approx(50.75 / (60 / 3.6) + r.solver.settle_s)


def test_config_hash_changes_with_content():
    a, b = parse_run({}), parse_run({"speed_kmh": 40.0})
    assert a.config_hash() == parse_run({}).config_hash() != b.config_hash()


def test_with_changes_sets_dotted_fields():
    r = parse_run({"track": {"kind": "fra"}}).with_changes(**{"track.seed": 9, "speed_kmh": 30.0})
    assert r.track.seed == 9 and r.speed_kmh == 30.0


def test_sweep_seeds_derive_from_the_sweep_seed():
    data = {"sweep": {"seed": 5}, "base": {"track": {"kind": "fra", "length_m": 100.0}},
            "axes": {"speed_kmh": [20.0, 40.0]}}
    s1, s2 = parse_sweep(data).runs(), parse_sweep(data).runs()
    assert [r.track.seed for _, r in s1] == [r.track.seed for _, r in s2]
    assert s1[0][1].track.seed != s1[1][1].track.seed
    data["sweep"]["seed"] = 6
    assert parse_sweep(data).runs()[0][1].track.seed != s1[0][1].track.seed


@pytest.mark.parametrize("wagon, message", [
    # a number for a table or the axle list: an internal TypeError in the truth model before
    ({"overrides": {"axle_x": 3.0}}, r"wagon\.overrides\.axle_x: not a scalar wagon parameter"),
    ({"overrides": {"carbody_loaded": 3.0}}, r"wagon\.overrides\.carbody_loaded: not a scalar"),
    # a scale in per cent: a nest 110 times stiffer, simulated without a word
    ({"scales": {"nest_vertical_stiffness": 110.0}},
     r"wagon\.scales\.nest_vertical_stiffness = 110: a factor outside 0\.1 … 10 .*per cent"),
    ({"scales": {"primary_roll_stiffness": 300.0}}, r"primary_roll_stiffness = 300: a factor"),
    # a scaled value a wagon file may not give: a wedge angle beyond 90°, a fraction above 1
    ({"scales": {"wedge_angle": 3.0}}, r"wagon\.scales\.wedge_angle = 1\.9.*: must be in \(0, "),
    ({"scales": {"wedge_friction_ratio": 9.0, "friction_coefficient": 5.0}},
     r"wagon\.scales\.friction_coefficient = 1\.5: .*per cent"),
])
def test_wagon_overrides_and_scales_held_to_a_wagon_files_checks(wagon, message):
    with pytest.raises(ScenarioError, match=message):
        parse_run({"wagon": wagon}, where="r.toml")
    # the robustness suite's factors and another wagon's friction: as given
    w = parse_run({"wagon": {"scales": {"primary_roll_stiffness": 0.3,
                                        "wedge_friction_ratio": 1.3}}}).build_wagon()
    assert w.primary_roll_stiffness == pytest.approx(3e5)


def test_wagon_scales_and_overrides():
    r = parse_run({"wagon": {"load": "empty", "scales": {"nest_vertical_stiffness": 1.1},
                             "overrides": {"wedge_friction_ratio": 0.12}}})
    w = r.build_wagon()
    assert w.load == "empty"
    assert w.nest_vertical_stiffness == pytest.approx(4.796e6)
    assert w.wedge_friction_ratio == 0.12


@pytest.mark.parametrize("data, message", [
    ({"speed_kmh": -10.0}, r"speed_kmh = -10\.0: Input should be greater than 0"),
    ({"speed_kmh": 0.0}, r"speed_kmh = 0\.0"),
    ({"speed_kmh": 500.0}, r"speed_kmh = 500\.0: Input should be less than or equal to 200"),
    ({"speed": 60}, r"speed: unknown key; did you mean speed_kmh"),
    ({"track": {"kind": "case1", "depth": 20}}, r"track\.depth: unknown key; did you mean depth_mm"),
    ({"track": {"kind": "case1", "depth_mm": -20.0}}, r"track\.depth_mm = -20\.0"),
    ({"track": {"kind": "case3"}}, r"unknown track kind"),
    ({"track": {"kind": "fra", "fra_class": 7}}, r"track\.fra_class = 7"),
    ({"track": {"kind": "file"}}, r"track\.path: missing key"),
    ({"wagon": {"load": "half"}}, r"wagon\.load = 'half'"),
    ({"wagon": {"overrides": {"nest_stifness": 1.0}}}, r"nest_stifness"),
    ({"sensors": {"noise_rms": -0.1}}, r"sensors\.noise_rms = -0\.1"),
    ({"solver": {"step_s": 0.1}}, r"solver\.step_s = 0\.1"),
    ({"colour": "red"}, r"colour: unknown key"),
    ({"name": "a/b"}, r"name = 'a/b'"),
])
def test_bad_run_is_an_error_naming_the_field(data, message):
    with pytest.raises(ScenarioError, match=message):
        parse_run(data)


@pytest.mark.parametrize("data, message", [
    ({"axes": {"speed_kmh": [10.0, -5.0]}}, r"run 1 .*speed_kmh = -5\.0"),
    ({"axes": {"speed_kmh": []}}, r"axes\.speed_kmh: empty list"),
    ({"axes": {"speed_kmh": 10.0}}, r"axes\.speed_kmh = 10\.0: must be a list"),
    ({"axes": {"track.fra_class": [3, 9]}, "base": {"track": {"kind": "fra"}}}, r"fra_class = 9"),
    ({"sweep": {"seed": -1}}, r"seed = -1"),
    ({"sweeps": {}}, r"sweeps: unknown key"),
])
def test_bad_sweep_is_an_error_naming_the_field(data, message):
    with pytest.raises(ScenarioError, match=message):
        parse_sweep(data)


def test_unknown_run_file_lists_shipped_runs():
    with pytest.raises(ScenarioError, match="shipped runs: .*case1"):
        load_run("nonexistent_case")


def test_invalid_toml_is_an_error(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("speed_kmh = = 3")
    with pytest.raises(ScenarioError, match="not valid TOML"):
        load_any(p)


def test_file_track_is_relative_to_the_run_file(tmp_path):
    (tmp_path / "t.csv").write_text("distance_m,left_m,right_m\n0,0,0\n1,0.001,0.001\n2,0,0\n")
    (tmp_path / "run.toml").write_text('[track]\nkind = "file"\npath = "t.csv"\n')
    track = load_run(tmp_path / "run.toml").build_track()
    assert track.extent == (0.0, 2.0)


def test_a_run_on_a_defect_too_short_for_its_wheels_is_refused_before_it_starts():
    from scenarios.errors import ScenarioError
    from scenarios.runs import load_run

    run = load_run("case1").with_changes(**{"track.length_m": 0.3})
    with pytest.raises(ScenarioError, match="track.length_m = 0.3: a 20 mm cosine defect"):
        run.build_track()


def test_an_axis_of_mixed_types_is_refused_before_anything_runs():
    from scenarios.runs import parse_sweep

    data = {"sweep": {"name": "s"}, "base": {"track": {"kind": "case1"}},
            "axes": {"speed_kmh": ["40", 60.0]}}
    with pytest.raises(ScenarioError, match=r"axes\.speed_kmh = \['40', 60\.0\]: values of one "
                                            r"axis must be of one type \(here number, str\)"):
        parse_sweep(data)
    data["axes"]["speed_kmh"] = [40, 60.0]            # int and float: both numbers
    assert len(parse_sweep(data)) == 2
