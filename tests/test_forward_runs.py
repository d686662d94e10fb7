"""The Exudyn truth model end to end: static equilibrium, the paper's Case 1 and Case 2,
convergence in the time step, body frequencies, the friction wedges and a lifting wheel.

Case 1, Case 2 and Case 2 empty are simulated once per test session (tests/conftest.py),
for this file and the inverse tests."""
import dataclasses
import numpy as np
import pytest

from forward import ModelDetail, simulate
from forward.model import build_model, wedge_friction_levels
from forward.simulation import simulate_model, static_state
from scenarios import channels
from scenarios.errors import SimulationError
from scenarios.runs import load_run
from scenarios.wagon import WagonParameters


def wr_z(sig):
    return sig.data[list(channels.FORCE_WR_Z)].to_numpy()


@pytest.fixture
def case1(case1_model):
    """(model, signals) of Case 1, simulated once per session (conftest)."""
    return case1_model


@pytest.fixture
def case2(case2_model):
    return case2_model


@pytest.fixture(scope="module")
def case1_half_step():
    run = load_run("case1")
    return simulate(run.with_changes(**{"solver.step_s": run.solver.step_s / 2}))


# --- static equilibrium --------------------------------------------------------------------
@pytest.mark.parametrize("load", ["loaded", "empty"])
def test_static_wheel_load_is_weight_over_eight(load):
    import exudyn as exu

    wagon = WagonParameters(load=load)
    model = build_model(wagon, speed=60 / 3.6)
    static_state(model)
    for pos, _, _ in model.wheels:
        q = -model.mbs.GetObjectOutput(model.elements[f"wheel_rail_{pos}"],
                                       exu.OutputVariableType.ForceLocal)[2]
        assert q == pytest.approx(wagon.total_mass * wagon.gravity / 8, rel=1e-3)
    for pos, _, _ in model.nests:
        f = -model.mbs.GetObjectOutput(model.elements[f"spring_nest_{pos}"],
                                       exu.OutputVariableType.ForceLocal)[2]
        assert f == pytest.approx(wagon.static_nest_load, rel=1e-3)


def test_signals_start_from_the_static_loads(case1):
    _, sig = case1
    wagon = load_run("case1").build_wagon()
    first = sig.data.iloc[0]
    for c in channels.FORCE_WR_Z:
        assert first[c] == pytest.approx(wagon.static_wheel_load, rel=1e-3)
    for c in channels.FORCE_SS_Z:
        assert first[c] == pytest.approx(wagon.static_nest_load, rel=1e-3)
    for c in channels.FORCE_PS_Z:
        assert first[c] == pytest.approx(wagon.static_primary_load, rel=1e-3)
    for c in channels.ACCELERATIONS:           # kinematic acceleration: no gravity at rest
        assert abs(first[c]) < 1e-6


# --- the signals table --------------------------------------------------------------------
def test_signals_carry_every_channel_uniform_time_and_metadata(case1):
    _, sig = case1
    run = load_run("case1")
    assert list(sig.columns) == list(channels.ALL)
    assert sig.check_time_base() == pytest.approx(1e-3)
    assert sig.time[-1] == pytest.approx(run.resolved_duration(), abs=1e-3)
    sig.require(sig.columns)                        # all finite
    for key in ("scenario", "speed_kmh", "load", "seed", "sample_rate_hz", "step_s", "wagon",
                "config", "config_hash", "code_version", "track_kind", "static_wheel_load_N"):
        assert key in sig.meta
    assert sig.meta["config_hash"] == run.config_hash()
    assert sig.meta["speed_kmh"] == 60.0 and sig.meta["load"] == "loaded"
    assert sig.meta["track_kind"] == "case1"


def test_track_channels_are_the_rail_heights_under_each_wheel(case1):
    _, sig = case1
    run = load_run("case1")
    track, wagon = run.build_track(), run.build_wagon()
    left, _ = track.heights(run.speed * sig.time + wagon.axle_x[2])
    assert np.allclose(sig["track_z_w3l"], left)
    assert sig["track_z_w1l"].min() == pytest.approx(-0.020, abs=1e-4)


# --- the paper's cases ----------------------------------------------------------------------
def test_case1_left_and_right_wheels_agree(case1):
    _, sig = case1
    for j in range(1, 5):
        ql, qr = sig[f"force_wr_z_w{j}l"], sig[f"force_wr_z_w{j}r"]
        assert np.max(np.abs(ql - qr)) <= 0.005 * np.max(ql)


def test_case1_dip_unloads_and_overloads_the_wheels(case1):
    _, sig = case1
    q0 = sig.meta["static_wheel_load_N"]
    q = wr_z(sig)
    assert q.min() < 0.95 * q0 and q.max() > 1.05 * q0


def test_case2_is_antisymmetric_like_the_track(case2):
    _, sig = case2
    q0 = sig.meta["static_wheel_load_N"]
    assert np.allclose(sig["track_z_w1l"], -sig["track_z_w1r"])
    for j in range(1, 5):
        dl = sig[f"force_wr_z_w{j}l"] - q0
        dr = sig[f"force_wr_z_w{j}r"] - q0
        # the right wheel's dynamic load mirrors the left's; the symmetric remainder comes from
        # the centre bowl rocking on its rim (which lifts the body) and the side bearers
        # (about half the antisymmetric amplitude at its largest)
        assert np.corrcoef(dl, dr)[0, 1] < -0.9
        assert np.max(np.abs(dl + dr) / 2) < 0.75 * np.max(np.abs(dl - dr) / 2)


@pytest.fixture(scope="module")
def case2_mirrored(tmp_path_factory):
    """Case 2 with the rails swapped (left rises, right dips), as a track file."""
    run = load_run("case2")
    frame = run.build_track().to_frame(dx=0.01, margin=5.0)
    frame = frame.rename(columns={"left_m": "right_m", "right_m": "left_m"})
    path = tmp_path_factory.mktemp("mirror") / "case2_mirrored.csv"
    frame[["distance_m", "left_m", "right_m"]].to_csv(path, index=False)
    mirrored = run.with_changes(**{"track": {"kind": "file", "path": str(path)},
                                   "duration_s": run.resolved_duration()})
    return simulate(mirrored)


def test_case2_mirrored_track_gives_the_mirrored_response(case2, case2_mirrored):
    _, sig = case2
    q0 = sig.meta["static_wheel_load_N"]
    for j in range(1, 5):
        a, b = sig[f"force_wr_z_w{j}l"], case2_mirrored[f"force_wr_z_w{j}r"]
        assert np.max(np.abs(a - b)) < 0.005 * q0
        ya, yb = sig[f"force_wr_y_w{j}l"], case2_mirrored[f"force_wr_y_w{j}r"]
        assert np.max(np.abs(ya + yb)) < 0.005 * q0          # lateral flips sign
    for p in ("b1", "b2"):
        assert np.allclose(sig[f"acc_carbody_y_{p}"], -case2_mirrored[f"acc_carbody_y_{p}"],
                           atol=0.01)


def test_halving_the_time_step_changes_wheel_rail_peaks_by_under_one_percent(case1,
                                                                           case1_half_step):
    _, sig = case1
    q, q_half = wr_z(sig), wr_z(case1_half_step)
    for stat in (np.max, np.min):
        assert stat(q) == pytest.approx(stat(q_half), rel=0.01)
    assert np.max(np.abs(q.max(axis=0) - q_half.max(axis=0))) < 0.01 * q.max()


# --- frequencies --------------------------------------------------------------------------
def _body_frequencies(load):
    # linearised: wedges free (slipping), springs only; the bristle wedges are separate
    # elements that can be switched off (the elasto-plastic ones are part of the nests')
    model = build_model(WagonParameters(load=load), speed=60 / 3.6,
                        detail=ModelDetail(wedge_law="bristle"))
    static_state(model)
    assert model.wedge_data_nodes
    for pos in model.wedge_data_nodes:
        model.mbs.SetObjectParameter(model.elements[f"friction_wedges_{pos}"],
                                     "activeConnector", False)
    ev, vec = model.mbs.ComputeODE2Eigenvalues(computeComplexEigenvalues=False,
                                               useAbsoluteValues=True)
    ev, vec = np.asarray(ev), np.abs(np.asarray(vec))
    idx = model.mbs.systemData.GetObjectLTGODE2(model.bodies["carbody"])
    share = vec ** 2 / np.sum(vec ** 2, axis=0)
    f = np.sqrt(np.abs(ev)) / (2 * np.pi)
    return f[np.argmax(share[idx[2]])], f[np.argmax(share[idx[4]])]


def test_body_bounce_and_pitch_frequencies_lie_in_the_literature_range(record_property):
    bounce, pitch = _body_frequencies("loaded")
    record_property("loaded_bounce_hz", bounce)
    record_property("loaded_pitch_hz", pitch)
    print(f"loaded: bounce {bounce:.2f} Hz, pitch {pitch:.2f} Hz")
    assert 1.7 <= bounce <= 2.5           # wagon-data.md: about 2 Hz
    assert 2.5 <= pitch <= 4.5            # pitch above bounce (J/(M Lc²) = 0.36)
    wagon = WagonParameters()
    assert bounce < wagon.bounce_frequency    # contact and primary in series soften it
    bounce_e, pitch_e = _body_frequencies("empty")
    print(f"empty: bounce {bounce_e:.2f} Hz, pitch {pitch_e:.2f} Hz")
    assert 4.0 <= bounce_e <= 7.0


# --- friction wedges --------------------------------------------------------------------------
@pytest.fixture(scope="module")
def case1_bristle():
    """(model, signals) of Case 1 with the bristle wedge elements (``wedge_law = "bristle"``,
    the truth before the elasto-plastic law), whose force and velocity are element sensors."""
    return simulate_model(load_run("case1").with_changes(**{"detail.wedge_law": "bristle"}))


def _wedge(model, pos):
    S = {k: np.asarray(model.mbs.GetSensorStoredData(model.sensors[k]))
         for k in (f"wedge_{pos}", f"wedge_velocity_{pos}", f"nest_{pos}")}
    return (S[f"wedge_{pos}"][:, 0], S[f"wedge_{pos}"][:, 1],
            S[f"wedge_velocity_{pos}"][:, 1], -S[f"nest_{pos}"][:, 3])


def test_variable_wedges_slip_at_mu_times_the_nest_force_and_dissipate(case1_bristle):
    model, _ = case1_bristle
    mu = model.wagon.wedge_friction_ratio
    for pos, _, _ in model.nests:
        t, f, v, nest = _wedge(model, pos)
        ratio = np.abs(f) / (mu * nest)
        assert ratio.max() == pytest.approx(1.0, abs=0.01)   # Coulomb limit (one-step lag)
        sliding = ratio > 0.99
        assert sliding.sum() > 20
        # while sliding (not just at the limit while the bristle springs back), the friction on
        # the bolster (-f) opposes the relative velocity
        moving = sliding & (np.abs(v) > 2e-3)
        assert moving.sum() > 10
        assert np.mean(np.sign(f[moving]) == np.sign(v[moving])) > 0.95
        # the hysteresis loop of force against nest stroke has positive area: energy is taken
        assert np.sum(f * v) * (t[1] - t[0]) > 0


def test_constant_wedges_slip_at_the_control_spring_friction(tmp_path):
    # the wedge type is chosen in a wagon parameter file, as a user would
    WagonParameters(wedge_type="constant").save_toml(tmp_path / "constant_wedges.toml")
    run = load_run("case1").with_changes(**{
        "duration_s": 3.0, "wagon.parameters": str(tmp_path / "constant_wedges.toml"),
        "detail.wedge_law": "bristle"})
    model, sig = simulate_model(run)
    wagon = model.wagon
    assert wagon.wedge_type == "constant"
    comp, ext = wedge_friction_levels(wagon, model.detail)
    assert comp > ext > 0
    for pos, _, _ in model.nests:
        t, f, v, nest = _wedge(model, pos)
        # Coulomb limit; at a stick-to-slip switch the bristle overshoots it for a step by its
        # damping force d_s v and one step of bristle stretch k_s v h
        d_s = model.detail.wedge_sticking_damping(wagon)
        k_s = model.detail.wedge_sticking_stiffness
        overshoot = (d_s + k_s * run.solver.step_s) * np.max(np.abs(v))
        assert np.quantile(np.abs(f), 0.99) <= comp * 1.01
        assert np.max(np.abs(f)) <= comp * 1.01 + overshoot
        assert np.max(np.abs(f)) >= 0.99 * ext         # it slides at least once
        assert np.sum(np.abs(np.abs(f) - comp) < 0.01 * comp) > 10   # slides down at mu F_c/...
    assert np.all(np.isfinite(wr_z(sig)))


# --- a lifting wheel and a diverging run ---------------------------------------------------
def test_empty_wagon_over_a_deep_dip_lifts_a_wheel():
    run = load_run("case1").with_changes(**{
        "wagon.load": "empty", "track.depth_mm": 60.0, "track.length_m": 4.0,
        "speed_kmh": 80.0, "solver.settle_s": 0.5})
    sig = simulate(run)
    q = wr_z(sig)
    assert np.all(np.isfinite(sig.data.to_numpy()))
    assert q.min() == 0.0                        # exactly zero while in the air
    assert np.sum(q == 0.0) > 10
    assert np.all(q >= 0.0)
    assert np.all(sig.data[list(channels.FORCE_PS_Z)].to_numpy() >= 0.0)


def test_diverging_run_raises_an_error_naming_the_time():
    run = load_run("case1")
    with pytest.raises(SimulationError, match=r"diverged at t = (1\.[89]|2\.[0-3])\d* s"):
        simulate(run, detail=ModelDetail(divergence_displacement=0.002))


def test_random_fra_track_feeds_the_tabulated_rail_heights():
    run = load_run("case1").with_changes(**{
        "track": {"kind": "fra", "fra_class": 3, "length_m": 40.0, "seed": 7, "start_m": 2.0},
        "duration_s": 2.0})
    sig = simulate(run)
    track, wagon = run.build_track(), run.build_wagon()
    s = run.speed * sig.time + wagon.axle_x[0]
    left, right = dataclasses.replace(track, interpolation="linear").heights(s)
    # the wheels see the table through a C2 spline (scenarios.track): the same values at the
    # rows, within 0.2 mm of the polygon between them
    assert np.max(np.abs(sig["track_z_w1l"] - left)) < 2e-4
    assert np.max(np.abs(sig["track_z_w1r"] - right)) < 2e-4
    assert np.allclose(track.heights(track.distance)[0], track.left, atol=1e-12)
    assert np.allclose(sig["track_z_w1l"], track.heights(s)[0])
    assert sig.meta["seed"] == 7 and sig.meta["track_kind"] == "fra"
    q = wr_z(sig)
    assert np.all(np.isfinite(q)) and q.max() > 1.02 * sig.meta["static_wheel_load_N"]


def test_random_track_wheel_loads_converge_in_the_time_step():
    """Table 1's track (FRA Class 3) at 60 km/h: a polygonal rail would excite the 200 Hz
    contact mode at every table row and the peaks would follow the step (196 / 213 / 220 kN);
    through the spline they converge."""
    from scenarios.runs import load_any

    _, run = load_any("table1").runs()[5]
    run = run.with_changes(duration_s=3.5)
    q = wr_z(simulate(run))
    q_half = wr_z(simulate(run.with_changes(**{"solver.step_s": run.solver.step_s / 2})))
    assert q.max() == pytest.approx(q_half.max(), rel=0.01)
    assert q.min() == pytest.approx(q_half.min(), rel=0.01)


def test_track_alignment_moves_the_wheelsets_laterally():
    run = load_run("case1").with_changes(**{
        "track": {"kind": "fra", "fra_class": 5, "length_m": 60.0, "seed": 1, "start_m": 2.0,
                  "include_alignment": True},
        "duration_s": 3.0})
    sig = simulate(run)
    lateral = sig.data[list(channels.FORCE_WR_Y)].to_numpy()
    net = lateral[:, 0::2] + lateral[:, 1::2]        # per axle: the tread tilt cancels
    assert np.max(np.abs(net)) > 1e3
    assert np.max(np.abs(sig.data[list(channels.ACC_CARBODY_Y)].to_numpy())) > 0.01
    assert np.all(np.isfinite(sig.data.to_numpy()))


@pytest.fixture
def case2_empty(case2_empty_model):
    return case2_empty_model


@pytest.mark.parametrize("case", ["case1", "case2", "case2_empty", "case1_bristle"])
def test_nest_force_is_the_sum_of_coils_and_wedges(case, request):
    """force_ss_z comes from the sideframe's vertical balance (PS front + PS rear - m (g + a));
    the sum of the nest's elements (coils -r_z, wedges) must give the same. At some slip
    reversals Exudyn records the wedge force already switched for the next step: the element sum
    then errs by twice the friction force for one to four samples (the empty wagon, with 3.6 kN
    of friction and frequent reversals, in about 0.3 % of its samples)."""
    from forward.simulation import nest_force_from_elements

    model, sig = request.getfixturevalue(case)
    elements = nest_force_from_elements(model)
    for pos, _, _ in model.nests:
        balance = sig[f"force_ss_z_{pos}"]
        direct = elements[pos][:len(balance)]
        miss = np.abs(direct - balance) > 0.02 * np.max(np.abs(balance - balance[0])) + 50.0
        assert np.mean(miss) < 0.005
        edges = np.flatnonzero(np.diff(np.r_[0, miss.astype(int), 0]))   # starts, ends
        assert np.max(np.diff(edges)[::2], initial=0) <= 5
        assert np.max(np.abs(sig[f"acc_sideframe_z_{pos}"])) < 20.0


# --- slow checks ---------------------------------------------------------------------------
@pytest.mark.slow
def test_case1_wheel_unloading_grows_with_speed_from_20_to_100_kmh():
    run = load_run("case1")
    unloading = []
    for v in (20.0, 40.0, 60.0, 80.0, 100.0):
        sig = simulate(run.with_changes(speed_kmh=v))
        q0 = sig.meta["static_wheel_load_N"]
        q = wr_z(sig)
        assert np.all(np.isfinite(q))
        unloading.append((q0 - q.min()) / q0)
    assert np.all(np.diff(unloading) > 0)
    assert 0.0 < unloading[0] and unloading[-1] < 0.9


@pytest.mark.slow
def test_quarter_step_reference_agrees_with_the_default_step(case1):
    run = load_run("case1")
    _, sig = case1
    ref = simulate(run.with_changes(**{"solver.step_s": run.solver.step_s / 4}))
    q, qr = wr_z(sig), wr_z(ref)
    assert np.max(np.abs(q.max(axis=0) - qr.max(axis=0))) < 0.01 * qr.max()
    assert np.max(np.abs(q.min(axis=0) - qr.min(axis=0))) < 0.01 * qr.min()
    for c in channels.FORCE_SS_Z + channels.FORCE_PS_Z:
        assert np.max(np.abs(sig[c] - ref[c])) < 0.01 * np.max(ref[c])


def _element_outputs_agree(model):
    """The forces of the output channels' elements as :func:`connector_forces` evaluates them
    after the run (numpy laws on the stored body states) against Exudyn's own outputs of the
    same elements (ForceLocal sensors), sample by sample."""
    from forward.simulation import connector_forces

    S = {k: np.asarray(model.mbs.GetSensorStoredData(v)) for k, v in model.sensors.items()}
    S.update(model.pre_step.states.stored(model))
    pairs = [(f"{e}_{pos}", f"{e}_{pos}") for e in ("primary", "wheel_rail")
             for pos, _, _ in model.wheels] + [(f"spring_nest_{pos}", f"nest_{pos}")
                                                for pos, _, _ in model.nests]
    derived = connector_forces(model, [a for a, _ in pairs], S, model.pre_step)
    for name, sensor in pairs:
        ref, got = S[sensor], derived[name][:, :4]
        assert got.shape == ref.shape
        np.testing.assert_array_equal(got[:, 0], ref[:, 0])
        np.testing.assert_allclose(got[:, 1:], ref[:, 1:], rtol=0,
                                   atol=1e-9 * np.abs(ref[:, 1:]).max() + 1e-9)


def _accelerations_agree(model):
    """The accelerometers' accelerations as :func:`point_accelerations` derives them from the
    states the pre-step recorded against Exudyn's own ``SensorBody`` outputs, sample by
    sample: the same times, and within 1e-9 of the largest."""
    from forward.simulation import point_accelerations

    derived = point_accelerations(model, model.pre_step.states.stored(model))
    assert len(derived) == 18
    for name, got in derived.items():
        ref = np.asarray(model.mbs.GetSensorStoredData(model.sensors[name]))
        np.testing.assert_array_equal(model.pre_step.states.stored(model)["time"], ref[:, 0])
        np.testing.assert_allclose(got, ref[:, 1:], rtol=0,
                                   atol=1e-9 * np.abs(ref[:, 1:]).max() + 1e-12)


@pytest.mark.parametrize("case", ["case1", "case2", "case2_empty"])
def test_forces_evaluated_after_the_run_equal_the_elements_outputs(case, request):
    model, _ = request.getfixturevalue(case)
    _element_outputs_agree(model)


@pytest.mark.parametrize("case", ["case1", "case2_empty"])
def test_accelerations_from_the_recorded_states_equal_exudyns_sensors(case, request):
    model, _ = request.getfixturevalue(case)
    _accelerations_agree(model)


def test_forces_after_the_run_on_the_flexible_track_equal_the_elements_outputs():
    """The contact acts on a moving rail body there (marker 0 not on the ground); 2.5 s takes
    the wheels over Case 2's irregularity (from 30 m), so the rail inputs matter."""
    run = load_run("case2").with_changes(duration_s=2.5, detail={"track": "flexible"})
    model, sig = simulate_model(run)
    try:
        _element_outputs_agree(model)
    finally:
        model.close()
