"""The ``kalman`` method: no track geometry, its online (causal) form, its bands."""
import numpy as np
import pytest

import forward
import inverse
from scenarios import channels as ch
from scenarios.runs import load_run
from scenarios.signals import Signals
from scenarios.wagon import WagonParameters
from validation import metrics, pipeline


def _truth(name):
    return forward.simulate(load_run(name))


@pytest.fixture(scope="module")
def case1():
    return _truth("case1")


@pytest.fixture(scope="module")
def case2():
    return _truth("case2")


def _no_track(truth: Signals) -> Signals:
    """Car-body and sideframe accelerations only: no rail heights, no axleboxes."""
    s = pipeline.measured_inputs(truth)
    keep = ["time"] + [c for c in s.columns if c.startswith(("acc_carbody", "acc_sideframe"))]
    return Signals(s.data[keep].copy(), s.meta)


def _wr_error(truth, res):
    rows = metrics.compare(truth, res.forces, skip_s=0.5,
                           q0=WagonParameters().static_wheel_load)
    return metrics.summarise(rows)


@pytest.mark.parametrize("case, limit", [("case1", 0.010), ("case2", 0.030)])
def test_no_track_geometry_car_body_and_sideframes_only(case, limit, request):
    truth = request.getfixturevalue(case)
    res = inverse.invert(_no_track(truth), method="kalman", band_draws=0)
    s = _wr_error(truth, res)
    # the paper's limits are 1.8 % (Case 1) and 3.9 % (Case 2) with the track geometry given
    assert s["wr_peak_error_max"] <= limit
    assert s["ps_peak_error_max"] <= limit
    assert "axleboxes" not in res.info["sensors"]


def test_static_wheel_loads_are_weight_over_eight(case1):
    res = inverse.invert(_no_track(case1), method="kalman", band_draws=0,
                         band_parameters=False)
    q0 = WagonParameters().static_wheel_load
    early = res.forces.time < 0.4                 # level track before the dip
    for c in ch.FORCE_WR_Z:
        assert np.mean(res.forces[c][early]) == pytest.approx(q0, rel=2e-3)
    total = sum(np.mean(res.forces[c][early]) for c in ch.FORCE_WR_Z)
    assert total == pytest.approx(8 * q0, rel=1e-3)


@pytest.mark.parametrize("prior", ["wheelsets", "both"])
def test_online_mode_is_causal(case1, prior):
    inp = _no_track(case1)
    d = inp.data.copy()
    t_change = 3.0
    late = d["time"] >= t_change
    for c in [c for c in d.columns if c.startswith("acc_")]:
        d.loc[late, c] += 0.5
    changed = Signals(d, inp.meta)
    kw = dict(method="kalman", online=True, band_draws=0, band_parameters=False,
              track_prior=prior)
    a = inverse.invert(inp, **kw).forces
    b = inverse.invert(changed, **kw).forces
    before = a.time < t_change - 0.01               # interpolation: one reduced-rate step
    after = a.time > t_change + 0.1
    for c in ch.FORCE_WR_Z:
        assert np.array_equal(a[c][before], b[c][before])
        assert not np.allclose(a[c][after], b[c][after])


@pytest.mark.parametrize("options", [{}, {"axlebox": False, "track_prior": "both"}],
                         ids=["defaults", "no-axleboxes-both"])
def test_bands_cover_and_grow_with_noise(case1, options):
    """With the sideframes' twist through the track prior (``both``) the noise draws must be
    detrended as the data are: a draw's mean and slope over the record, which the smoother of
    a mode without signal (Case 1's twist) turns into a ramp and the prior into mm of twist,
    made the band 2.4x what the noise did."""
    from scenarios.sensors import SensorModel

    # the sensor-noise part of the band alone (the parameter part: the tests below)
    kw = dict(method="kalman", band_parameters=False, **options)
    clean = inverse.invert(_no_track(case1), **kw)
    noisy_in = _no_track(SensorModel(noise_rms=0.2, seed=3).apply(case1))
    noisy = inverse.invert(noisy_in, **kw)
    for c in ch.FORCE_WR_Z:
        assert np.all(clean.forces[f"std_{c}"] > 0)
        assert np.mean(noisy.forces[f"std_{c}"]) > np.mean(clean.forces[f"std_{c}"])
        # the band's noise part (its growth over the noise-free band) against the error the
        # noise made: the difference of the two estimates (within a factor sqrt(2): the band
        # comes from 4 draws, the error from one realisation, of slowly varying modes)
        band = np.sqrt(np.mean(noisy.forces[f"std_{c}"] ** 2 - clean.forces[f"std_{c}"] ** 2))
        made = np.std(noisy.forces[c] - clean.forces[c])
        assert 0.70 <= made / band <= 1.42
    # where the sensor noise dominates the error, the 95 % band holds 90-98 % of the truth
    s = _wr_error(case1, noisy)
    assert 0.90 <= s["wr_coverage95_min"] <= s["wr_coverage95_max"] <= 0.98


def test_noise_and_bias_cost_at_most_half_the_noise_free_error(case1):
    from scenarios.sensors import SensorModel

    # issue 11's goal: 0.05 m/s² white noise + 0.05 m/s² bias, default options, WR peak error
    # <= 1.5x the noise-free one (the roll and twist modes carry no motion in a symmetric dip:
    # smoothed sensor by sensor, with the bounce's bandwidth, the noise gave 2.8x)
    clean = _wr_error(case1, inverse.invert(_no_track(case1), method="kalman", band_draws=0))
    noisy_in = _no_track(SensorModel(noise_rms=0.05, bias=0.05, seed=1).apply(case1))
    noisy = _wr_error(case1, inverse.invert(noisy_in, method="kalman", band_draws=0))
    assert noisy["wr_peak_error_max"] <= 1.5 * clean["wr_peak_error_max"]


NO_PARAMETERS = dict(band_carbody_mass=0.0, band_primary_roll_factor=1.0, band_wedge_friction=0.0,
                     band_nest_stiffness=0.0, band_centre_bowl_radius=0.0,
                     band_primary_vertical_stiffness=0.0, band_speed=0.0,
                     band_sensor_position_m=0.0,
                     band_sideframe_inertia=False)


def test_parameter_band_payload_share_and_quadrature_sum(case1):
    from scenarios.wagon import GRAVITY

    inp = _no_track(case1)

    def std(**kw):
        res = inverse.invert(inp, method="kalman", band_draws=0, **{**NO_PARAMETERS, **kw})
        return np.column_stack([res.forces[f"std_{c}"] for c in ch.FORCE_WR_Z]), res

    s0, r0 = std()
    s_mass, _ = std(band_carbody_mass=0.04)
    s_speed, _ = std(band_speed=0.03)
    s_both, r_both = std(band_carbody_mass=0.04, band_speed=0.03)
    assert r0.info["band"]["parameters"] == []
    assert r_both.info["band"]["parameters"] == ["band_carbody_mass", "band_speed"]
    # at rest on the level track before the dip a payload error moves each wheel load by its
    # eighth of the car body's weight (hand calculation: 0.04 x 95 617 kg x 9.81 / 8)
    t = r0.forces.time
    rest = (t > 0.15) & (t < 0.35)
    extra = np.sqrt(s_mass[rest] ** 2 - s0[rest] ** 2)
    mc = WagonParameters().carbody.mass
    assert np.allclose(extra, 0.04 * mc * GRAVITY / 8, rtol=2e-3)
    assert s_speed.max() > s0.max()
    # independent contributions add in quadrature (variances, then the same moving RMS)
    assert np.allclose(s_both ** 2, s_mass ** 2 + s_speed ** 2 - s0 ** 2, rtol=1e-6,
                       atol=1.0)


def test_plate_radius_band_term_needs_a_roll_moment(case1, case2):
    """The centre plate's radius (assumed) enters only where a roll moment rocks the bolster on
    its plate: on Case 1's symmetric dip its band term adds nothing, on Case 2's cross level it
    adds more than 0.5 % of the static wheel load (the loaded plates' rims lift there)."""
    q0 = WagonParameters().static_wheel_load
    for truth, lo, hi in ((case1, 0.0, 1.0), (case2, 0.005 * q0, 0.05 * q0)):
        inp = _no_track(truth)
        out = []
        for sigma in (0.0, 0.1):
            res = inverse.invert(inp, method="kalman", band_draws=0,
                                 **{**NO_PARAMETERS, "band_centre_bowl_radius": sigma})
            out.append(np.column_stack([res.forces[f"std_{c}"] for c in ch.FORCE_WR_Z]))
        assert res.info["band"]["parameters"] == ["band_centre_bowl_radius"]
        extra = np.sqrt(np.maximum(out[1] ** 2 - out[0] ** 2, 0.0)).max()
        assert lo <= extra <= hi if lo > 0 else extra <= hi, extra


@pytest.mark.parametrize("case", ["case1", "case2"])
def test_noise_free_band_covers_with_the_stated_parameter_uncertainty(case, request):
    truth = request.getfixturevalue(case)
    inp = _no_track(truth)
    bare = _wr_error(truth, inverse.invert(inp, method="kalman", band_parameters=False))
    full = _wr_error(truth, inverse.invert(inp, method="kalman"))
    # without the parameters the model's own error is outside the band most of the time;
    # with the stated uncertainties (payload ±5 % dominating) the nominal truth is inside
    assert bare["wr_coverage95_max"] < 0.90
    assert full["wr_coverage95_min"] >= 0.95


def test_sideframe_inertia_band_is_the_other_readings_change_and_grows_at_an_impact(case1):
    from inverse.kalman import BAND_WINDOW_S, _moving_rms

    # a rail impact rings the primary: the axleboxes swing by ±100 m/s², the sideframe by a
    # third of it. Here: the measured sideframe accelerations given a 190 Hz ring of 30 m/s²
    # decaying over 20 ms at 2.0 s, the wheelsets' own left as they are (so the bounded
    # reading takes it for a nest-side kick and keeps little of it)
    inp = pipeline.measured_inputs(case1)
    d = inp.data.copy()
    t = d["time"].to_numpy()
    ring = np.where(t >= 2.0, 30.0 * np.sin(2 * np.pi * 190.0 * (t - 2.0))
                    * np.exp(-(t - 2.0) / 0.02), 0.0)
    for c in ch.ACC_SIDEFRAME_Z:
        d[c] = d[c] + ring
    rung = Signals(d, inp.meta)
    kw = dict(method="kalman", band_draws=0, **{**NO_PARAMETERS})
    off = inverse.invert(rung, **kw)
    on = inverse.invert(rung, **{**kw, "band_sideframe_inertia": True})
    assert on.info["band"]["parameters"] == ["band_sideframe_inertia"]
    bare = {**kw, "band_parameters": False}
    readings = {r: inverse.invert(rung, **{**bare, "sideframe_inertia": r}).forces
                for r in ("bounded", "wheelsets", "measured")}
    assert np.array_equal(inverse.invert(rung, **bare).forces["force_wr_z_w1l"],
                          readings["bounded"]["force_wr_z_w1l"])      # the default
    window = int(round(BAND_WINDOW_S / (t[1] - t[0])))
    for c in ch.FORCE_WR_Z:
        est = np.asarray(readings["bounded"][c])
        change = np.maximum(np.abs(np.asarray(readings["wheelsets"][c]) - est),
                            np.abs(np.asarray(readings["measured"][c]) - est))
        extra = on.forces[f"std_{c}"] ** 2 - off.forces[f"std_{c}"] ** 2
        # the term is the other readings' larger change, squared, in the band's moving RMS
        assert np.allclose(extra, _moving_rms(change[:, None] ** 2, window)[:, 0] ** 2,
                           rtol=1e-6, atol=1.0)
        # where the sideframe moves with its wheelsets (level track before the dip) it adds
        # nothing; at the ring it carries about a quarter of m_sf x 30 m/s² (each wheelset
        # takes half of its sideframe's inertia, each wheel half of that)
        rest = (t > 0.15) & (t < 0.35)
        assert np.sqrt(extra[rest]).max() < 0.001 * WagonParameters().static_wheel_load
        assert change.max() > 0.2 * WagonParameters().sideframe.mass * 30.0


def test_bounded_sideframe_keeps_what_the_wheelsets_drive_and_cuts_a_nest_kick():
    from inverse.kalman import bounded_sideframe

    dt = 1e-3
    t = np.arange(200) * dt
    # a rail impact: the wheelsets ring by 150 m/s², the sideframe by 30 (its relative
    # acceleration -120, within twice the wheelsets' own): kept as measured
    aw = 150.0 * np.sin(2 * np.pi * 190.0 * t) * np.exp(-t / 0.02)
    asf = 0.2 * aw
    assert np.allclose(bounded_sideframe(asf[:, None], aw[:, None], dt)[:, 0], asf)
    # a nest kick: one sample of -95 m/s² on the sideframe, the wheelsets at -2: cut to
    # within twice their largest acceleration over ±3 ms
    aw2 = np.full(200, -2.0)
    asf2 = aw2.copy()
    asf2[100] = -95.0
    out = bounded_sideframe(asf2[:, None], aw2[:, None], dt)[:, 0]
    assert out[100] == pytest.approx(-2.0 - 4.0)
    assert np.array_equal(np.delete(out, 100), np.delete(asf2, 100))


def test_without_axleboxes_the_band_carries_the_sideframes_ring_for_their_wheelsets(case1):
    from inverse.kalman import BAND_WINDOW_S, _moving_rms

    # the wheelsets' ring after a rail impact is not seen without axleboxes; the sideframes,
    # on the stiff primary, ring at least as much, and the band takes that for the wheelsets
    inp = _no_track(case1)
    d = inp.data.copy()
    t = d["time"].to_numpy()
    ring = np.where(t >= 2.0, 30.0 * np.sin(2 * np.pi * 190.0 * (t - 2.0))
                    * np.exp(-(t - 2.0) / 0.02), 0.0)
    for c in ch.ACC_SIDEFRAME_Z:
        d[c] = d[c] + ring
    kw = dict(method="kalman", band_draws=0, **NO_PARAMETERS)
    plain = inverse.invert(inp, **kw)
    rung = inverse.invert(Signals(d, inp.meta), **kw)
    window = int(round(BAND_WINDOW_S / (t[1] - t[0])))
    expected = _moving_rms((0.5 * WagonParameters().wheelset.mass * ring[:, None]) ** 2,
                           window)[:, 0]
    at = np.argmax(expected)
    for c in ch.FORCE_WR_Z:
        extra = np.sqrt(rung.forces[f"std_{c}"] ** 2 - plain.forces[f"std_{c}"] ** 2)
        assert 0.8 <= extra[at] / expected[at] <= 1.25
        # before the ring the bands differ only by what the ring moved in the record-wide
        # fits (the noise level, the jerk intensities)
        assert extra[t < 1.8].max() < 0.25 * extra[at]


def test_band_coverage_counts_by_hand():
    true = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    pred = np.array([0.0, 1.5, 2.0, 0.0, 4.0])
    std = np.array([0.1, 0.2, 0.0, 1.0, 1.0])
    # inside |true - pred| <= 1.96 std: sample 0 (0 <= 0.196), 2 (0 <= 0, edge), 4; out: 1
    # (0.5 > 0.392) and 3 (3 > 1.96)
    assert metrics.band_coverage(true, pred, std) == pytest.approx(3 / 5)
    # z = 2.6: sample 1 comes in (0.5 <= 0.52), sample 3 stays out (3 > 2.6)
    assert metrics.band_coverage(true, pred, std, z=2.6) == pytest.approx(4 / 5)


def test_calibration_table_sets_the_parameter_bands(tmp_path, case1):
    from inverse.methods import kalman as method
    from scenarios.errors import ScenarioError

    path = tmp_path / "wagon.toml"
    path.write_text("load = \"loaded\"\n[calibration]\nrecord = \"case1\"\n"
                    "carbody_mass_std = 0.004\nprimary_roll_stiffness_std = 0.2\n")
    opts = method.band_options_from_file(path)
    assert opts == {"band_carbody_mass": 0.004, "band_primary_roll_factor": pytest.approx(1.2)}
    with pytest.raises(ScenarioError, match=r"calibration\.payload_std: unknown"):
        method.band_options({"payload_std": 0.01})
    with pytest.raises(ScenarioError, match=r"carbody_mass_std = -0.1: must be a number >= 0"):
        method.band_options({"carbody_mass_std": -0.1})
    # a percentage given as a number: the band option's own bound, the file's key named
    with pytest.raises(ScenarioError, match=r"calibration\.wedge_friction_ratio_std = 15: a "
                                            r"relative standard error; it sets option "
                                            r"band_wedge_friction = 15, which must be <= 2"):
        method.band_options({"wedge_friction_ratio_std": 15})
    with pytest.raises(ScenarioError, match=r"calibration\.band_options\.band_speed = 3.0: "
                                            r"must be <= 0.5 .*\(it sets option band_speed\)"):
        method.band_options({"band_options": {"band_speed": 3.0}})
    # a weighed payload narrows the band at rest to its own share (hand calculation as above)
    from scenarios.wagon import GRAVITY

    res = inverse.invert(_no_track(case1), method="kalman", band_draws=0,
                         **{**NO_PARAMETERS, "band_carbody_mass": 0.0})
    cal = inverse.invert(_no_track(case1), method="kalman", band_draws=0,
                         **{**NO_PARAMETERS, "band_carbody_mass": opts["band_carbody_mass"]})
    t = res.forces.time
    rest = (t > 0.15) & (t < 0.35)
    c = ch.FORCE_WR_Z[0]
    extra = np.sqrt(cal.forces[f"std_{c}"][rest] ** 2 - res.forces[f"std_{c}"][rest] ** 2)
    mc = WagonParameters().carbody.mass
    assert np.allclose(extra, 0.004 * mc * GRAVITY / 8, rtol=5e-3)


def test_track_class_outside_the_fra_classes_is_refused(case1):
    from scenarios.errors import ScenarioError

    with pytest.raises(ScenarioError, match=r"option track_class = 7: must be <= 6 \(the FRA "
                                            r"track classes\)"):
        inverse.invert(_no_track(case1), method="kalman", track_class=7)


def test_a_wedge_kick_on_a_sideframe_is_internal_to_nest_and_sideframe(case1):
    # a wedge breaking away kicks the sideframe (one sample of tens of m/s²) by a friction
    # step inside the nest, which the car body's nest force does not contain: taken as the
    # sideframe's inertia it would put m_sf a / 2 on each of its axleboxes; the sideframe
    # moves with its wheelsets (the axleboxes here), and its heights are theirs, so the
    # kick's sampled area (a 0.04 m/s velocity step) does not integrate into a twist
    s = pipeline.measured_inputs(case1)
    kicked = Signals(s.data.copy(), s.meta)
    i = int(np.searchsorted(kicked.time, 0.8))
    kicked.data.loc[i, "acc_sideframe_z_b1l"] += 40.0
    wagon = WagonParameters()
    kw = dict(band_draws=0, band_parameters=False)
    base = inverse.invert(s, method="kalman", **kw).forces
    moved = inverse.invert(kicked, method="kalman", **kw).forces
    change = max(np.max(np.abs(moved[c] - base[c])) for c in ch.FORCE_WR_Z)
    assert change < 0.005 * wagon.static_wheel_load
    old = inverse.invert(kicked, method="kalman", sideframe_inertia="measured", **kw).forces
    step = old["force_wr_z_w1l"][i] - base["force_wr_z_w1l"][i]
    # the front wheel of that sideframe gets about half the kick's m_sf a (the rest of the
    # pitch and roll split among the other wheels)
    assert abs(step) > 0.25 * wagon.sideframe.mass * 40.0


def _warp(forces) -> np.ndarray:
    """W = (F_1l − F_1r) − (F_2l − F_2r) of the nest forces [N]."""
    d = [np.asarray(forces[f"force_ss_z_{b}l"]) - np.asarray(forces[f"force_ss_z_{b}r"])
         for b in ch.BOGIES]
    return d[0] - d[1]


@pytest.mark.parametrize("case, share", [("case2", 0.33), ("case2_empty", 0.4)])
def test_sideframe_twist_through_the_track_prior_keeps_the_warp(case, share, request):
    # without axleboxes the sideframes' twist sets the nests' warp; integrated twice with the
    # drift high-pass it loses the twist's long waves, which the nests feel as much as the
    # short ones (Case 2 loaded: 15.3 kN RMS off a 27.9 kN RMS warp). Through the track
    # prior on the sideframes' rail band it keeps them (4.2 kN); on the sideframe's whole
    # band the wedge kicks and its ring on the primary, counted as measurement noise, put
    # level track in their place (5.5 kN loaded, 6.8 of 8.2 kN empty)
    truth = request.getfixturevalue(case)
    load = truth.meta.get("load", "loaded")
    kw = dict(wagon=WagonParameters().with_load(load), band_draws=0, band_parameters=False)
    true = _warp(truth)
    skip = int(0.5 / (truth.time[1] - truth.time[0]))

    def error(**opts):
        res = inverse.invert(_no_track(truth), method="kalman", **kw, **opts)
        return float(np.sqrt(np.mean((_warp(res.forces) - true)[skip:] ** 2)))

    assert error(track_prior="both") < share * error(track_prior="off")


def test_empty_wagon_case2_without_track(case2_empty):
    """The empty wagon's Case 2 from car body and sideframes alone: 18.69 % on the WR peaks
    (regression guard). Most of it is the truth's own step error (its lightly loaded wedges slip
    or not with the time step; inverse/README.md, "The empty wagon")."""
    res = inverse.invert(_no_track(case2_empty), method="kalman", band_draws=0,
                         band_parameters=False)
    rows = metrics.compare(case2_empty, res.forces, skip_s=0.5,
                           q0=WagonParameters().with_load("empty").static_wheel_load)
    assert metrics.summarise(rows)["wr_peak_error_max"] < 0.19


def test_lateral_nest_and_primary_forces_are_those_of_the_sideframe_frame(case2):
    from inverse.track_plane import to_track_plane, wheelset_rolls

    # the turn itself: F_y' = F_y + F_z φ, φ the mean roll of the bogie's wheelsets; the
    # wheel-rail forces (the rail's frame, inertial) and the inputs stay as they are
    n = 3
    z = np.zeros((n, 8))
    z[:, 0::2] = 0.0075                       # every wheelset's left wheel 15 mm above its right
    z[:, 1::2] = -0.0075
    phi = 0.015 / 1.5
    assert np.allclose(wheelset_rolls(z, 0.75), phi)
    forces = {ch.FORCE_SS_Z: np.full((n, 4), 2.0e5), ch.FORCE_SS_Y: np.zeros((n, 4)),
              ch.FORCE_PS_Z: np.full((n, 8), 1.0e5), ch.FORCE_PS_Y: np.ones((n, 8)),
              ch.FORCE_WR_Z: np.full((n, 8), 1.0e5), ch.FORCE_WR_Y: np.ones((n, 8))}
    turned = to_track_plane(forces, z, 0.75)
    assert np.allclose(turned[ch.FORCE_SS_Y], 2.0e5 * phi)
    assert np.allclose(turned[ch.FORCE_PS_Y], 1.0 + 1.0e5 * phi)
    assert turned[ch.FORCE_WR_Y] is forces[ch.FORCE_WR_Y]
    assert np.all(forces[ch.FORCE_SS_Y] == 0.0)
    # on Case 2 (a 10 mm cross level): the lateral nest and primary forces of the methods that
    # use the car body's Newton-Euler follow the truth's, whose connectors sit on the
    # sideframes; before the turn their error was -F_z φ (correlation -0.98, 0.48 kN RMS)
    d = case2.data
    late = d["time"].to_numpy() > 0.5
    rails = d[list(ch.TRACK_Z)].to_numpy()
    phi_b = wheelset_rolls(rails, WagonParameters().contact_half_distance)
    phi_b = 0.5 * (phi_b[:, 0::2] + phi_b[:, 1::2])
    for method, inputs, kw in (("rigidbody", pipeline.measured_inputs(case2), {}),
                               ("kalman", _no_track(case2), {"band_draws": 0})):
        res = inverse.invert(inputs, method=method, **kw)
        for group, vertical, bogie in ((ch.FORCE_SS_Y, ch.FORCE_SS_Z, [0, 0, 1, 1]),
                                       (ch.FORCE_PS_Y, ch.FORCE_PS_Z, [0] * 4 + [1] * 4)):
            for k, c in enumerate(group):
                err = np.asarray(res.forces[c] - d[c])[late]
                share = (d[vertical[k]].to_numpy() * phi_b[:, bogie[k]])[late]
                # without the turn (err - share): 470-530 N (nests), 260-310 N (primaries) RMS
                rms, unturned = np.sqrt(np.mean(err ** 2)), np.sqrt(np.mean((err - share) ** 2))
                assert rms < 0.65 * unturned, (method, c, rms, unturned)
                if method == "kalman" and group == ch.FORCE_SS_Y:
                    inside = np.abs(err) <= 1.96 * np.asarray(res.forces[f"std_{c}"])[late]
                    assert inside.mean() >= 0.90
    # each wheel's lateral force: the split of its wheelset's sum is not observed; its band
    # carries the creep forces' saturation, ±μ Q as ±2σ (at rest: 0.15 Q0 per wheel)
    assert res.info["band"]["lateral_wheel_split"]
    rest = (d["time"] > 0.15) & (d["time"] < 0.35)
    wagon = WagonParameters()
    for c in ch.FORCE_WR_Y:
        std = np.asarray(res.forces[f"std_{c}"])[rest.to_numpy()]
        assert np.allclose(std, 0.5 * wagon.friction_coefficient * wagon.static_wheel_load,
                           rtol=0.02)


def test_step_one_smoothers_on_one_draw_are_those_on_a_batch_of_draws():
    """The bands' draws run through step 1 one at a time (the record's rows hold one draw's
    noise): each draw's smoothed noise is its column of the batched run, for the modal groups
    (sum/difference basis) and the sensor-by-sensor ones alike."""
    from inverse import kalman

    rng = np.random.default_rng(5)
    t = np.arange(6000) * 1e-3
    a = np.column_stack([np.sin(2 * np.pi * f * t) for f in (1.0, 2.5, 4.0, 7.0)])
    a += 0.02 * rng.standard_normal(a.shape)
    for basis in (kalman._hadamard(4), None):
        sm = kalman.smooth_accelerations(a, 1e-3, np.full(4, 0.02), basis=basis)
        draws = rng.standard_normal((6000, 4, 3)) * 0.02
        batched = kalman.apply_smoothers(sm, draws, online=False)
        for i in range(3):
            np.testing.assert_allclose(kalman.apply_smoothers(sm, draws[:, :, i], False),
                                       batched[:, :, i], rtol=0, atol=1e-15)


def test_a_slow_told_speed_keeps_the_rail_delay_line_bounded(fra_run):
    """The rail delay line held 100 samples per second of τ = 2 L_w / V: a told 0.001 km/h
    (a unit slip, a yard movement) asked for a dense 640 802-state model (a 3 TB matrix, an
    internal error), 0.5 km/h ran a 4.5 s record for more than 10 minutes. Its states are
    bounded now; above 4 km/h, at the usual rates, the model is the one it was."""
    from inverse import kalman

    w = WagonParameters()
    for kmh in (0.001, 0.2, 1.0):
        tau = 2 * w.half_wheelbase / (kmh / 3.6)
        assert tau / (1e-3 * kalman.rail_decimation(1e-3, tau)) <= kalman.RAIL_DELAY_STATES_MAX
    for fs in (200.0, 500.0, 1000.0, 2000.0):
        for kmh in (5.0, 10.0, 40.0, 120.0):
            tau = 2 * w.half_wheelbase / (kmh / 3.6)
            before = max(1, int(fs // max(100.0, 24.0 / tau)))
            assert kalman.rail_decimation(1.0 / fs, tau) == before
    sig = fra_run(duration_s=4.0)
    sig = Signals(sig.data[[c for c in sig.columns if not c.startswith("acc_axlebox")]],
                  dict(sig.meta, speed_kmh=0.001))
    res = inverse.invert(sig, method="kalman", band_draws=0, band_parameters=False)
    assert any("the speed looks wrong" in w for w in res.warnings), res.warnings
    assert all(np.isfinite(res.forces.data[c]).all() for c in ch.FORCE_WR_Z)


def _without_axleboxes(sig: Signals) -> Signals:
    return Signals(sig.data[[c for c in sig.columns if not c.startswith("acc_axlebox")]].copy(),
                   sig.meta)


def _forces_calls(monkeypatch, change):
    """Every force step of an estimate through ``change(kwargs, calls)`` first (``calls``: the
    keyword arguments of the calls before, as changed): the band terms' reuse of the
    estimate's wheel motion and sideframe reading switched off, or forced on."""
    from inverse import kalman

    original, calls = kalman._forces, []

    def wrapped(*args, **kw):
        kw = change(dict(kw), calls)
        calls.append(kw)
        return original(*args, **kw)

    monkeypatch.setattr(kalman, "_forces", wrapped)
    return calls


def test_band_terms_reuse_the_estimates_wheel_motion_bit_for_bit(fra_run, monkeypatch):
    """The band terms that change neither the wheelsets' nor the sideframes' accelerations,
    nor the speed, nor a wagon parameter the wheels' motion reads take the estimate's wheel
    motion and sideframe reading instead of passing over the record again: the forces and
    every band are those of each term computing its own, bit for bit (with axleboxes, and
    without: the rail estimator's wheelsets, the sideframes' within the rail band)."""
    sig = fra_run(duration_s=3.0)
    for s, kw in ((sig, {}), (_without_axleboxes(sig), {}),
                  (_without_axleboxes(sig), {"wheelsets": "sideframe"})):
        reused = inverse.invert(s, method="kalman", **kw).forces.data
        with monkeypatch.context() as m:
            calls = _forces_calls(m, lambda kw, calls: {**kw, "motion": None,
                                                        "sideframe_acc": None})
            afresh = inverse.invert(s, method="kalman", **kw).forces.data
        assert len(calls) > 20              # the estimate and its band terms
        assert list(reused.columns) == list(afresh.columns)
        assert sum(c.startswith("std_") for c in reused.columns) == 40
        for c in reused.columns:
            assert np.array_equal(reused[c].to_numpy(), afresh[c].to_numpy()), (kw, c)


@pytest.mark.parametrize("load, term, given", [
    ("loaded", {"band_speed": 0.03}, "motion"),
    ("loaded", {"band_primary_vertical_stiffness": 0.4}, "motion"),
    ("empty", {"band_carbody_mass": 0.1}, "motion"),
    ("loaded", {"band_speed": 0.03}, "sideframe_acc"),
    ("loaded", {"band_sideframe_inertia": True}, "sideframe_acc")])
def test_a_band_term_that_moves_what_the_balance_reads_computes_its_own(fra_run, monkeypatch,
                                                                      load, term, given):
    """A band term whose wheelset accelerations (the speed's: the rail estimator at the other
    speed), or a wagon parameter the wheels' motion reads (the pads' stiffness: the
    sideframe's pitch filter; the car body's mass: the empty wagon's wheel load, the creep's
    relaxation) differ from the estimate's computes its own motion, and one whose wheelsets
    or reading differ (the speed's; the sideframe inertia's other reading) its own sideframe
    reading: given the estimate's instead, its band would be another."""
    sig = _without_axleboxes(fra_run(duration_s=3.0))
    sig = Signals(sig.data, dict(sig.meta, load=load))
    kw = dict(method="kalman", band_draws=0, **{**NO_PARAMETERS, **term})

    forced_terms = []

    def nominal_motion(kw, calls):
        # the first call is the estimate's, which hands its own on where it is right
        if kw.get(given) is None and calls:
            forced_terms.append(len(calls))
            kw[given] = calls[0][given]
        return kw

    own = inverse.invert(sig, **kw)
    with monkeypatch.context() as m:
        _forces_calls(m, nominal_motion)
        forced = inverse.invert(sig, **kw)
    assert own.info["band"]["parameters"] == forced.info["band"]["parameters"] == list(term)
    assert forced_terms == [1]          # the term's own (the track prior's terms reuse it)
    assert np.array_equal(own.forces[ch.FORCE_WR_Z[0]], forced.forces[ch.FORCE_WR_Z[0]])
    std = [f"std_{c}" for c in ch.FORCE_WR_Z + ch.FORCE_WR_Y]
    assert not np.array_equal(own.forces.data[std].to_numpy(), forced.forces.data[std].to_numpy())


def test_wheel_motion_free_band_parameters_leave_it_bit_for_bit():
    """The band parameters whose terms reuse the estimate's wheel motion
    (kalman._WHEEL_MOTION_FREE) are none that :func:`inverse.equilibrium.wheel_motion`
    reads, loaded or empty, with and without the primary's lateral forces, at a constant or
    a varying speed; the others move it on one wagon at least."""
    from inverse import equilibrium, kalman

    rng = np.random.default_rng(7)
    acc_w = rng.standard_normal((3000, 8))
    moved = set()
    for load in ("loaded", "empty"):
        wagon = WagonParameters(load=load)
        for speed in (16.7, np.linspace(10.0, 20.0, acc_w.shape[0])):
            for lateral in (True, False):
                nominal = equilibrium.wheel_motion(acc_w, 1e-3, speed, wagon, lateral)
                for option, (name, kind) in kalman.PARAMETER_FIELDS.items():
                    sigma = 3.0 if kind == "factor" else 0.3
                    other = equilibrium.wheel_motion(
                        acc_w, 1e-3, speed, kalman._perturbed(wagon, option, sigma), lateral)
                    same = all(np.array_equal(other[k], nominal[k]) for k in nominal)
                    if name in kalman._WHEEL_MOTION_FREE:
                        assert same, (option, load, lateral)
                    elif not same:
                        moved.add(name)
    assert moved == set(n for n, _ in kalman.PARAMETER_FIELDS.values()) - set(
        kalman._WHEEL_MOTION_FREE)
