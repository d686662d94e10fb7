"""Self-calibration (inverse.calibration, ``wagon-inverse calibrate``): known answers on records
made by the inverse's own models, the truth's primary roll and payload from a wheel-load
record, the wagon TOML round trip, the command's errors."""

import numpy as np
import pandas as pd
import pytest

from inverse import calibration as cal
from scenarios import channels as ch
from scenarios.errors import ScenarioError, SignalError
from scenarios.signals import Signals
from scenarios.track import fra_track
from scenarios.wagon import WagonParameters
from validation.cli import main


def _record(wagon, duration_s=12.0, speed_kmh=60.0, seed=4, forces=False):
    """A record made by the calibration's own car-body model: rails from an FRA class 4 track,
    the sideframes at the mean of their wheels, the car body of ``wagon`` on its wedge nests."""
    rate = 1000.0
    t = np.arange(int(duration_s * rate) + 1) / rate
    v = speed_kmh / 3.6
    track = fra_track(4, length=v * duration_s + 20.0, seed=seed, start=20.0)
    data = {"time": t}
    for j, x in enumerate(wagon.axle_x):
        left, right = track.heights(v * t + x)
        data[f"track_z_w{j + 1}l"], data[f"track_z_w{j + 1}r"] = left, right
    rails = np.column_stack([data[c] for c in ch.TRACK_Z])
    zsf = cal.sideframe_from_track(rails)
    for m, c in enumerate(ch.ACC_SIDEFRAME_Z):
        data[c] = np.gradient(np.gradient(zsf[:, m], t), t)
    acc = cal.carbody_response(zsf, 1.0 / rate, wagon)
    for m, c in enumerate(ch.ACC_CARBODY_Z):
        data[c] = acc[:, m]
    return Signals(pd.DataFrame(data), {"speed_kmh": speed_kmh, "load": wagon.load})


def test_dynamics_recovers_the_wedge_friction_of_its_own_model(wagon):
    true = wagon.replace(wedge_friction_ratio=0.13)
    res = cal.calibrate([_record(true)], wagon, rails="given")
    e = res.estimates["wedge_friction_ratio"]
    assert e.identified and e.criterion == "dynamics"
    assert abs(e.factor - 1.3) < max(3 * e.se_factor, 1e-2), e
    assert res.wagon.wedge_friction_ratio == pytest.approx(e.value)
    # what the car body cannot see is said so and left nominal
    for name in ("carbody_mass", "primary_roll_stiffness"):
        assert not res.estimates[name].identified
        assert res.estimates[name].note
    assert res.wagon.carbody.mass == wagon.carbody.mass
    assert res.wagon.primary_roll_stiffness == wagon.primary_roll_stiffness
    # the narrowed band: the calibrated standard error in place of the stated 15 %
    assert res.band_options() == {"band_wedge_friction": pytest.approx(e.se_relative)}


def test_dynamics_sees_mass_only_as_mass_over_stiffness(wagon):
    """Every term of the car body's equation scales with k / m: a heavier car body on stiffer
    nests in the same ratio gives the same accelerations (why the payload is not identified
    from accelerations)."""
    rec = _record(wagon, duration_s=4.0)
    zsf = cal.sideframe_from_track(rec.data[list(ch.TRACK_Z)].to_numpy())
    heavy = cal.calibrated_wagon(wagon, {"carbody_mass": 1.1}).replace(
        nest_vertical_stiffness=1.1 * wagon.nest_vertical_stiffness,
        wedge_control_stiffness=1.1 * wagon.wedge_control_stiffness)
    a0 = cal.carbody_response(zsf, 1e-3, wagon)
    a1 = cal.carbody_response(zsf, 1e-3, heavy)
    # the bolsters do not scale with the payload: equal to their mass share
    scale = np.sqrt(np.mean(a0 ** 2))
    assert np.sqrt(np.mean((a1 - a0) ** 2)) < 0.03 * scale


def test_forces_recover_payload_and_primary_roll_of_the_inverse_itself(wagon):
    """Wheel loads made by the inverse (rigidbody) with a known wagon: the criterion finds it."""
    import inverse

    true = cal.calibrated_wagon(wagon, {"carbody_mass": 1.04, "primary_roll_stiffness": 2.5})
    rec = _record(wagon, duration_s=6.0)
    f = inverse.invert(rec, method="rigidbody", wagon=true).forces
    for c in ch.FORCE_WR_Z:
        rec.data[c] = f[c]
    res = cal.calibrate([rec], wagon, rails="given", criteria=("forces",),
                        names=("carbody_mass", "primary_roll_stiffness"))
    m, r = res.estimates["carbody_mass"], res.estimates["primary_roll_stiffness"]
    assert m.identified and r.identified
    assert m.factor == pytest.approx(1.04, rel=1e-3)
    assert r.factor == pytest.approx(2.5, rel=1e-2)


@pytest.mark.parametrize("load", ["loaded", "empty"])
def test_forces_recover_the_centre_plate_radius_of_the_inverse_itself(load):
    """The centre plate's rocking radius (assumed) from wheel loads made by the inverse
    (rigidbody, rails given) with a plate 20 % larger: found, and the calibrated wagon has it;
    the accelerations alone leave it nominal and say why."""
    import inverse

    nominal = WagonParameters().with_load(load)
    true = cal.calibrated_wagon(nominal, {"centre_bowl_radius": 1.2})
    assert true.centre_bowl_radius == pytest.approx(1.2 * nominal.centre_bowl_radius)
    rec = _record(nominal, duration_s=6.0)
    f = inverse.invert(rec, method="rigidbody", wagon=true).forces
    for c in ch.FORCE_WR_Z:
        rec.data[c] = f[c]
    res = cal.calibrate([rec], nominal, rails="given", criteria=("forces",),
                        names=("centre_bowl_radius",))
    e = res.estimates["centre_bowl_radius"]
    assert e.identified and e.criterion == "forces"
    assert e.factor == pytest.approx(1.2, rel=1e-3)
    assert res.wagon.centre_bowl_radius == pytest.approx(e.value)
    assert res.band_options() == {"band_centre_bowl_radius": pytest.approx(e.se_relative)}
    acc = cal.calibrate([rec], nominal, rails="given", criteria=("dynamics",),
                        names=("centre_bowl_radius",), choose_wedge=False)
    e = acc.estimates["centre_bowl_radius"]
    assert not e.identified and "wheel loads" in e.note
    assert acc.wagon.centre_bowl_radius == nominal.centre_bowl_radius


def _own_wheel_loads(wagon, true, duration_s=6.0):
    """A record whose wheel loads are the inverse's own (rigidbody, rails given) with the
    ``true`` wagon."""
    import inverse

    rec = _record(wagon, duration_s=duration_s)
    f = inverse.invert(rec, method="rigidbody", wagon=true).forces
    for c in ch.FORCE_WR_Z:
        rec.data[c] = f[c]
    return rec


@pytest.mark.parametrize("true_factor", [-0.2, 0.0, 1.0])
def test_primary_roll_of_zero_is_identified_at_its_bound(wagon, true_factor):
    """Wheel-load records of the inverse's own model. k_pr = 0 (a wagon without primary roll
    stiffness): found ≈ 0 and identified. "−0.2": the wheel loads, which are affine in k_pr,
    extrapolated past k_pr = 0 (as a truth whose other differences push the fit below zero):
    the estimate sits at the bound f = 0, its one-sided 2σ upper limit is far below the
    prior's plausible ×1/3, so it is identified at 0 (before: 'not identified', nominal
    kept). The nominal k_pr: the two-sided verdict finds ≈ 1."""
    rec = _own_wheel_loads(wagon, cal.calibrated_wagon(
        wagon, {"primary_roll_stiffness": max(true_factor, 0.0)}))
    if true_factor < 0:
        one = _own_wheel_loads(wagon, wagon)
        for c in ch.FORCE_WR_Z:
            rec.data[c] += true_factor * (one.data[c] - rec.data[c])
    res = cal.calibrate([rec], wagon, rails="given", criteria=("forces",),
                        names=("primary_roll_stiffness",))
    e = res.estimates["primary_roll_stiffness"]
    assert e.identified, e
    assert e.factor == pytest.approx(max(true_factor, 0.0), abs=1e-2)
    assert res.wagon.primary_roll_stiffness == pytest.approx(
        e.factor * wagon.primary_roll_stiffness)
    if true_factor < 0:
        assert e.factor == 0.0 and res.wagon.primary_roll_stiffness == 0.0
        assert e.limit is not None and 0.0 <= e.limit < 0.1, e
        assert "upper limit" in e.note
        assert np.isfinite(e.se_factor) and e.se_factor > 0
    else:
        assert e.limit is None and e.se_factor < 0.01, e


def test_verdict_at_a_bound_is_one_sided():
    """At the lower bound: identified when f + 2 se is below the prior's plausible
    exp(-2 σ) (×1/3 for the primary roll), else not, the limit reported either way; inside
    the bounds the two-sided rule (se below half the prior)."""
    p = cal.PARAMETERS["primary_roll_stiffness"]
    low = np.exp(-cal.PRIOR_RANGE_SIGMAS * p.prior_sigma)
    assert low == pytest.approx(1 / 3)
    ok, f, limit, _ = cal._verdict(p, 0.0, 0.1, -1)
    assert ok and f == 0.0 and limit == pytest.approx(0.2)
    ok, f, limit, note = cal._verdict(p, 0.0, 0.2, -1)
    assert not ok and limit == pytest.approx(0.4) and "not below" in note
    # the same standard error inside the bounds: the two-sided rule
    assert cal._verdict(p, 0.5, 0.2, 0)[:3] == (True, 0.5, None)
    assert not cal._verdict(p, 0.5, 0.3, 0)[0]
    # at the upper bound the lower limit must exceed the plausible ×3
    assert cal._verdict(p, 99.9, 10.0, 1)[:2] == (True, 100.0)
    assert not cal._verdict(p, 100.0, 60.0, 1)[0]


def test_inverse_warnings_logged_once_per_calibration(wagon, caplog):
    """The record has no lateral accelerations: the inverse warns that every lateral
    acceleration is constant; the calibration evaluates it many times, the log says it
    once."""
    import logging

    rec = _own_wheel_loads(wagon, wagon, duration_s=4.0)
    for c in ch.ACC_CARBODY_Y + ch.ACC_SIDEFRAME_Y:
        rec.data[c] = 0.0
    with caplog.at_level(logging.WARNING, logger="inverse"):
        res = cal.calibrate([rec], wagon, rails="given", criteria=("forces",),
                            names=("carbody_mass",))
    assert res.criteria["forces"]["evaluations"] >= 2
    lateral = [r for r in caplog.records if "lateral acceleration is constant" in r.getMessage()]
    assert len(lateral) == 1, [r.getMessage() for r in caplog.records]


def test_autocorrelation_time_of_an_ar1_series():
    """AR(1) with coefficient φ: τ = (1 + φ) / (1 − φ)."""
    rng = np.random.default_rng(0)
    phi, n = 0.8, 200_000
    e = np.empty(n)
    e[0] = 0.0
    w = rng.standard_normal(n)
    for k in range(1, n):
        e[k] = phi * e[k - 1] + w[k]
    assert cal.integrated_autocorrelation_time(e) == pytest.approx((1 + phi) / (1 - phi),
                                                                   rel=0.1)


def test_toml_round_trip(tmp_path, wagon):
    res = cal.calibrate([_record(wagon.replace(wedge_friction_ratio=0.08), duration_s=6.0)],
                        wagon, rails="given")
    path = tmp_path / "calibrated_wagon.toml"
    res.save_toml(path)
    back = WagonParameters.load_toml(path)
    assert back == res.wagon
    prov = cal.read_provenance(path)
    assert prov["records"] == ["record 1"]
    assert prov["parameters"]["wedge_friction_ratio"]["estimate"] == pytest.approx(
        back.wedge_friction_ratio)
    assert cal.band_options_of(path) == pytest.approx(res.band_options())


def test_bad_records(wagon):
    rec = _record(wagon, duration_s=4.0)
    no_rails = Signals(rec.data.drop(columns=list(ch.TRACK_Z)), dict(rec.meta))
    with pytest.raises(SignalError, match="track_z_w1l.*rails none"):
        cal.prepare_record(no_rails, "r.parquet", "given")
    with pytest.raises(SignalError, match="speed_kmh"):
        cal.prepare_record(Signals(rec.data, {"load": "loaded"}), "r.parquet", "none")
    short = Signals(rec.data.iloc[:1500].copy(), dict(rec.meta))
    with pytest.raises(SignalError, match="at least"):
        cal.prepare_record(short, "r.parquet", "none")
    bad = rec.data.copy()
    bad.loc[100, "acc_carbody_z_b1r"] = np.nan
    with pytest.raises(SignalError, match="acc_carbody_z_b1r.*non-finite"):
        cal.prepare_record(Signals(bad, dict(rec.meta)), "r.parquet", "none")
    with pytest.raises(ScenarioError, match="criterion 'forces'"):
        cal.calibrate([rec], wagon, criteria=("forces",))
    with pytest.raises(ScenarioError, match="unknown"):
        cal.calibrate([rec], wagon, names=("nest_stiffness",))


def test_wheel_loads_at_another_level_than_the_static_load_are_refused(wagon):
    rec = _record(wagon, duration_s=4.0)
    d = rec.data.copy()
    for c in ch.FORCE_WR_Z:
        d[c] = wagon.static_wheel_load / 1000.0        # written in kN
    with pytest.raises(SignalError, match=r"force_wr_z_\*: mean wheel load .*x0\.001.*kN"):
        cal.calibrate([Signals(d, dict(rec.meta))], wagon)


def test_one_wheel_s_load_cell_reversed_is_refused_naming_it(wagon):
    # the mean over all wheels is 3/4 of the static load: only the wheel's own mean shows it
    rec = _record(wagon, duration_s=4.0)
    d = rec.data.copy()
    for c in ch.FORCE_WR_Z:
        d[c] = wagon.static_wheel_load
    d["force_wr_z_w1l"] *= -1.0
    with pytest.raises(SignalError, match=r"force_wr_z_w1l: mean wheel load .*x-1\b.*polarity"):
        cal.calibrate([Signals(d, dict(rec.meta))], wagon)


def test_a_metadata_speed_of_true_is_refused(wagon):
    rec = _record(wagon, duration_s=4.0)
    with pytest.raises(SignalError, match="speed_kmh = True"):
        cal.prepare_record(Signals(rec.data, {**rec.meta, "speed_kmh": True}), "r", "none")


def test_the_same_record_given_twice_is_refused(tmp_path, capsys, wagon):
    path = tmp_path / "rec.parquet"
    _record(wagon, duration_s=4.0).write(path)
    (tmp_path / "link.parquet").symlink_to(path)
    for twice in (path, tmp_path / "link.parquet"):
        out = tmp_path / "cal.toml"
        rc, _, err = _cli(["calibrate", path, twice, "--out", out], capsys)
        _refused(rc, err, "RECORD", "given twice")
        assert not out.exists()


def test_a_parameter_the_criterion_barely_sees_is_not_identified():
    # two parameters; the residuals move with the second at 1e-11 of the first (the primary
    # roll on a left-right symmetric record): the second's standard error is infinite, where
    # a pseudo-inverse of J^T J gave it 0 ("identified")
    rng = np.random.default_rng(1)
    base = rng.standard_normal(400)

    def fun(x):
        return [base * 0.01 + (x[0] - 0.2) * np.linspace(1, 2, 400)
                + 1e-11 * x[1] * np.linspace(-1, 1, 400)]

    names = ("carbody_mass", "wedge_friction_ratio")
    x, se, _ = cal._fit(fun, names, np.zeros(2), 1e-3)
    assert np.isfinite(se[0]) and se[0] < 0.01
    assert se[1] == np.inf


def _cli(args, capsys):
    rc = main([str(a) for a in args])
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def _refused(rc, err, *names):
    assert rc == 2, err
    assert "Traceback" not in err
    lines = [x for x in err.splitlines() if x.strip()]
    assert len(lines) == 1, err
    for n in names:
        assert str(n) in lines[0], err


def test_cli_calibrate_and_invert_with_the_wagon(tmp_path, capsys, wagon):
    rec = _record(wagon.replace(wedge_friction_ratio=0.12), duration_s=6.0)
    path = tmp_path / "rec.parquet"
    rec.write(path)
    out = tmp_path / "cal.toml"
    rc, text, err = _cli(["calibrate", path, "--out", out, "--rails", "given"], capsys)
    assert rc == 0, err
    assert "wedge_friction_ratio" in text and "identified (dynamics)" in text
    w = WagonParameters.load_toml(out)
    assert w.wedge_friction_ratio == pytest.approx(0.12, rel=0.05)
    pred = tmp_path / "pred.parquet"
    rc, text, err = _cli(["invert", path, "--method", "kalman", "--wagon", out, "--out", pred,
                          "--band-draws", "0", "--info", tmp_path / "info.json"], capsys)
    assert rc == 0, err
    import json

    info = json.loads((tmp_path / "info.json").read_text())
    assert info["options"]["band_wedge_friction"] == pytest.approx(
        cal.band_options_of(out)["band_wedge_friction"])


def test_a_wagon_files_band_option_out_of_its_range_is_refused_naming_its_key(tmp_path, capsys,
                                                                              wagon):
    """A calibrated wagon file's band_options edited by hand (15 for 15 %, a factor below 1):
    refused as the --band-* flag no one had given (or, below 1, not here at all); now the
    file's key is named, before any record is read."""
    rec = _record(wagon, duration_s=2.0)
    path = tmp_path / "rec.parquet"
    rec.write(path)
    pred = tmp_path / "pred.parquet"
    for key, value, problem in (("band_wedge_friction", 15, "must be <= 2.0"),
                                ("band_primary_roll_factor", 0.5, "must be >= 1.0")):
        w = tmp_path / f"{key}.toml"
        w.write_text(f'load = "loaded"\n[calibration]\nrecords = ["r"]\n'
                     f"[calibration.band_options]\n{key} = {value}\n")
        rc, _, err = _cli(["invert", path, "--method", "kalman", "--wagon", w, "--out", pred],
                          capsys)
        _refused(rc, err, f"{w}: calibration.band_options.{key} = {float(value)}", problem,
                 f"(it sets option {key})")
        assert "--band" not in err
    assert not pred.exists()


def test_cli_calibrate_errors(tmp_path, capsys, wagon):
    rec = _record(wagon, duration_s=4.0)
    path = tmp_path / "rec.parquet"
    Signals(rec.data.drop(columns=list(ch.TRACK_Z)), dict(rec.meta)).write(path)
    out = tmp_path / "cal.toml"
    _refused(*_cli(["calibrate", path, "--out", out, "--rails", "given"], capsys)[::2],
             "track_z_w1l")
    _refused(*_cli(["calibrate", tmp_path / "missing.parquet", "--out", out], capsys)[::2],
             "missing.parquet")
    _refused(*_cli(["calibrate", path, "--out", tmp_path / "cal.csv"], capsys)[::2], "--out")
    _refused(*_cli(["calibrate", path, "--out", path], capsys)[::2], "--out")
    bad = tmp_path / "bad.toml"
    bad.write_text("calibration = 3\n")
    _refused(*_cli(["calibrate", path, "--out", out, "--wagon", bad], capsys)[::2],
             "calibration")
    assert not out.exists()


@pytest.mark.slow
def test_truth_payload_and_primary_roll_from_a_wheel_load_record():
    """A truth record (Exudyn, Class 3, 150 m at 60 km/h) with primary roll x3 and payload +5 %,
    its wheel loads measured: both recovered within three standard errors, and the wedge
    friction stays within its prior."""
    from validation import calibration_suite as cs
    from validation import robustness as rb

    run = cs.calibration_run()
    p = rb.Perturbation("roll x3, mass +5 %", "test", scales={"primary_roll_stiffness": 3.0},
                        carbody_mass=1.05)
    w = rb.truth_wagon(run, p)
    truth = rb._simulate(run, w, {})
    rec = cs.record(truth, True, w.static_wheel_load)
    nominal = WagonParameters()
    res = cal.calibrate([rec], nominal, rails="none")
    for name, true in (("carbody_mass", 1.05), ("primary_roll_stiffness", 3.0)):
        e = res.estimates[name]
        assert e.identified, e
        assert abs(e.factor - true) < 3 * e.se_factor + 0.01 * true, e


def test_wedge_type_chosen_from_a_constant_wedge_record(tmp_path, capsys, wagon):
    """A record of the car body on constant (control-spring) wedges, the nominal wagon's
    variable: the model choice prefers constant by far more than its evidence threshold and
    on every segment; the calibrated wagon file has it, μ_w is reported as not entering, and
    invert --wagon runs with it."""
    rec = _record(wagon.replace(wedge_type="constant"), duration_s=9.0)
    res = cal.calibrate([rec], wagon, rails="given")
    v = res.criteria["wedge_type"]
    assert v["nominal"] == "variable" and v["chosen"] == "constant", v
    assert v["log_evidence_ratio"] > 10 * cal.WEDGE_TYPE_EVIDENCE
    assert v["segments_preferring"] == v["segments"] >= 2
    # its own level: the truth's column friction (factor 1), the variable's far from nominal
    assert v["level_factor"]["constant"] == pytest.approx(1.0, abs=0.02)
    assert res.wagon.wedge_type == "constant"
    e = res.estimates["wedge_friction_ratio"]
    assert not e.identified and e.note == cal.CONSTANT_WEDGE_NOTE
    path = tmp_path / "rec.parquet"
    rec.write(path)
    out = tmp_path / "cal.toml"
    rc, text, err = _cli(["calibrate", path, "--out", out, "--rails", "given"], capsys)
    assert rc == 0, err
    assert "wedge_type: nominal variable, constant preferred by" in text and ": chosen" in text
    assert WagonParameters.load_toml(out).wedge_type == "constant"
    assert cal.read_provenance(out)["criteria"]["wedge_type"]["chosen"] == "constant"
    rc, text, err = _cli(["invert", path, "--method", "rigidbody", "--wagon", out, "--out",
                          tmp_path / "pred.parquet", "--info", tmp_path / "info.json"], capsys)
    assert rc == 0, err
    assert "wedge_type" not in err


def test_wedge_type_not_chosen_by_a_car_body_model_that_misses_the_record(monkeypatch, wagon):
    """The evidence ratio of two car-body models says which describes the record better; only
    where the better one describes most of it (:data:`MODEL_CHOICE_EXPLAINED` of the car-body
    acceleration's variance) does it say which wedge the wagon has. The car body's own model
    explains all of its own constant-wedge record (chosen); asked for more than that, the same
    record keeps the nominal and says why (the empty wagon's truth records: 17-29 %, where
    a Δln p of +42 had chosen constant wedges for variable ones)."""
    rec = _record(wagon.replace(wedge_type="constant"), duration_s=9.0)
    v = cal.calibrate([rec], wagon, rails="given", names=("wedge_friction_ratio",)
                      ).criteria["wedge_type"]
    assert v["chosen"] == "constant" and v["switched"] == 1 and v["explained"] > 0.99, v
    monkeypatch.setattr(cal, "MODEL_CHOICE_EXPLAINED", 1.0)
    res = cal.calibrate([rec], wagon, rails="given", names=("wedge_friction_ratio",))
    v = res.criteria["wedge_type"]
    assert v["chosen"] == "variable" and v["switched"] == 0, v
    assert v["log_evidence_ratio"] > 10 * cal.WEDGE_TYPE_EVIDENCE
    assert "kept variable (the car-body model explains" in v["verdict"], v["verdict"]
    assert res.wagon.wedge_type == "variable"


@pytest.mark.parametrize("truth", [{"wedge_friction_ratio": 0.13}, {"load": "empty"}])
def test_wedge_type_kept_for_variable_wedges(wagon, truth):
    """No false positive: records of load-proportional wedges (friction +30 %; the empty
    wagon, whose variable friction, 3.2 kN per nest, is a quarter of the constant wedges'
    13.5 kN going down) keep the nominal variable type, the constant one's fit worse."""
    load = truth.pop("load", "loaded")
    true = wagon.with_load(load).replace(**truth)
    res = cal.calibrate([_record(true, duration_s=6.0)], wagon.with_load(load), rails="given",
                        names=("wedge_friction_ratio",))
    v = res.criteria["wedge_type"]
    assert v["chosen"] == "variable" and v["log_evidence_ratio"] < 0, v
    assert res.wagon.wedge_type == "variable"
    assert "kept variable" in v["verdict"]


def test_wedge_type_choice_can_be_left_out(wagon):
    rec = _record(wagon.replace(wedge_type="constant"), duration_s=4.0)
    res = cal.calibrate([rec], wagon, rails="given", choose_wedge=False)
    assert "wedge_type" not in res.criteria and res.wagon.wedge_type == "variable"


@pytest.mark.parametrize("true_type", ["constant", "variable"])
def test_wedge_type_from_wheel_loads(wagon, true_type):
    """Wheel loads of the inverse's own model (rigidbody) with constant or variable wedges,
    plus 1 % of Q0 white noise: the wheel-load criterion fits each type with its own friction
    level and chooses the true one (constant: its level factor ≈ 1; variable: kept, no false
    positive)."""
    rec = _own_wheel_loads(wagon, wagon.replace(wedge_type=true_type), duration_s=4.0)
    rng = np.random.default_rng(2)
    for c in ch.FORCE_WR_Z:
        rec.data[c] += 0.01 * wagon.static_wheel_load * rng.standard_normal(len(rec.data))
    res = cal.calibrate([rec], wagon, rails="given", criteria=("forces",),
                        names=("wedge_friction_ratio",))
    v = res.criteria["wedge_type"]
    assert v["criterion"] == "forces" and v["chosen"] == true_type, v
    assert abs(v["log_evidence_ratio"]) > 10 * cal.WEDGE_TYPE_EVIDENCE
    assert v["level_factor"][true_type] == pytest.approx(1.0, abs=0.02)
    assert res.wagon.wedge_type == true_type
