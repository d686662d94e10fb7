"""The elasto-plastic friction wedges (``ModelDetail.wedge_law = "elastoplastic"``, the
default): the law's known hysteresis loop, one nest in Exudyn sliding at each friction level,
never reversing at a stop, holding a constant wedge's load whichever way it moves; the wagon
converged in its step."""
import math

import numpy as np
import pytest

from forward import ModelDetail, laws
from forward.simulation import WedgeAnchors
from scenarios.errors import ScenarioError
from scenarios.wagon import WagonParameters


def _loop(u, levels, k):
    """The law driven through the displacements u [m] step by step as in a run: the force of
    each step with the anchor of the step before, then the return mapping."""
    z, out = 0.0, []
    for x in u:
        out.append(laws.wedge_friction(x, 0.0, z, 1.0, levels=levels, stiffness=k,
                                       damping=0.0, M=laws.FLOAT))
        z = laws.wedge_anchor(x, z, levels, k)
    return np.array(out)


def test_elastoplastic_wedge_loop_is_the_parallelogram_of_coulomb_friction():
    """u = A sin(2 pi t) in coarse steps: the force sits at +up while u rises, at -down while
    it falls, and between them changes along the stick stiffness only; the loop's area, the
    energy taken per cycle, is (down + up) (2 A - (down + up) / k)."""
    k, levels, amp = 5e7, (24e3, 16e3), 2e-3
    t = np.arange(0.0, 2.0, 1e-3)
    u = amp * np.sin(2 * np.pi * t)
    f = _loop(u, levels, k)
    rising, falling = np.diff(u, prepend=0.0) > 0, np.diff(u, prepend=0.0) < 0
    assert f.max() == pytest.approx(levels[1], rel=1e-12)
    assert f.min() == pytest.approx(-levels[0], rel=1e-12)
    assert np.all(f[falling] < levels[1] + 1e-6) and np.all(f[rising] > -levels[0] - 1e-6)
    # never faster than the stick stiffness: no jump at a reversal
    assert np.all(np.abs(np.diff(f)) <= k * np.abs(np.diff(u)) * (1 + 1e-9) + 1e-6)
    second = t >= 1.0                      # one full cycle after the first loading
    work = np.sum(0.5 * (f[second][1:] + f[second][:-1]) * np.diff(u[second]))
    total = sum(levels)
    assert work == pytest.approx(total * (2 * amp - total / k), rel=2e-3)


def _single_nest(levels, step, duration, load):
    """A bolster of one nest's static load on its nest (coils and elastoplastic wedges,
    ``laws.spring_nest_with_wedges``) over a fixed sideframe, pushed up by load(t) [N],
    at the wagon's solver settings. Returns time, u, v and the wedges' r_z contribution
    (the element's force less the coils' law)."""
    import exudyn as exu
    from exudyn import itemInterface as ii
    from exudyn.advancedUtilities import CreateSymbolicUserFunction
    from exudyn.rigidBodyUtilities import RigidBodyInertia

    from forward.simulation import _settings

    es = exu.symbolic
    wagon, detail = WagonParameters(), ModelDetail(wedge_law="elastoplastic")
    c0 = wagon.static_nest_load / wagon.nest_vertical_stiffness
    mass = wagon.static_nest_load / wagon.gravity
    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    body = mbs.CreateRigidBody(inertia=RigidBodyInertia(mass=mass, inertiaTensor=np.eye(3) * 50.0),
                               referencePosition=[0.0, 0.0, 0.0],
                               gravity=[0.0, 0.0, -wagon.gravity],
                               nodeType=exu.NodeType.RotationRxyz)
    m0 = mbs.AddMarker(ii.MarkerBodyRigid(bodyNumber=mbs.CreateGround(), localPosition=[0, 0, 0]))
    m1 = mbs.AddMarker(ii.MarkerBodyRigid(bodyNumber=body, localPosition=[0, 0, 0]))
    anchor, on = es.Real("anchor_test", 0.0), es.Real("on_test", 1.0)
    o = mbs.AddObject(ii.ObjectConnectorRigidBodySpringDamper(
        markerNumbers=[m0, m1], stiffness=np.zeros((6, 6)), damping=np.zeros((6, 6))))

    def UF(mbs_, t, item, u, rot, v, w, k, d, rotJ0, rotJ1, offset):
        return laws.spring_nest_with_wedges(u, rot, v, w, anchor, on, static_compression=c0,
                                            constant_levels=levels, wagon=wagon,
                                            detail=detail, M=laws.symbolic())

    sf = CreateSymbolicUserFunction(mbs, UF, "springForceTorqueUserFunction", o)
    mbs.SetObjectParameter(o, "springForceTorqueUserFunction", sf)
    mbs.CreateForce(itemNumber=body, loadVector=[0, 0, 0], loadVectorUserFunction=(
        lambda mbs_, t, vector: [0.0, 0.0, load(t)]))
    OV = exu.OutputVariableType
    sensors = [mbs.AddSensor(ii.SensorObject(objectNumber=o, storeInternal=True,
                                             writeToFile=False, outputVariableType=ov))
               for ov in (OV.DisplacementLocal, OV.VelocityLocal, OV.ForceLocal)]
    mbs.Assemble()
    anchors = WedgeAnchors([o], [anchor], lambda u: levels, detail.wedge_sticking_stiffness,
                           on)

    def pre_step(mbs_, t):
        anchors.update(mbs_, t)
        return True

    mbs.SetPreStepUserFunction(pre_step)
    ss = _settings(detail, step, duration, step)
    mbs.SolveDynamic(ss, solverType=exu.DynamicSolverType.GeneralizedAlpha)
    u, v, f = (np.asarray(mbs.GetSensorStoredData(s)) for s in sensors)
    coils = laws.spring_nest(u[:, 1:].T, np.zeros((3, len(u))), v[:, 1:].T,
                             np.zeros((3, len(u))), static_compression=c0, wagon=wagon,
                             detail=detail)[2]
    SC.Reset()
    return u[:, 0], u[:, 3], v[:, 3], f[:, 3] - coils


def test_single_nest_slides_at_each_friction_level_and_does_not_reverse_at_a_stop():
    """Constant-friction levels, down 24 kN and up 16 kN, at h = 1e-3 s under a 60 kN push:
    sliding down the wedges carry exactly 24 kN, sliding up 16 kN; at each stop the force
    leaves its level along the stick stiffness and damping (Exudyn's bristle switch applied
    it reversed for a step there)."""
    detail = ModelDetail(wedge_law="elastoplastic")
    levels, step = (24e3, 16e3), 1e-3
    t, u, v, s = _single_nest(levels, step, 3.0, lambda t: 60e3 * math.sin(math.pi * t))
    # sliding: moved one way over the last 40 steps by more than a sticking wedge can (the
    # elastic range (down + up) / k), still moving
    k, d = detail.wedge_sticking_stiffness, detail.wedge_sticking_damping(WagonParameters())
    n = 40
    win = np.lib.stride_tricks.sliding_window_view(np.diff(u), n)
    travel = u[n:] - u[:-n]
    reach = sum(levels) / k
    down = np.r_[np.zeros(n, bool), np.all(win < 0, axis=1) & (travel < -reach)] & (v < -1e-3)
    up = np.r_[np.zeros(n, bool), np.all(win > 0, axis=1) & (travel > reach)] & (v > 1e-3)
    assert down.sum() > 30 and up.sum() > 30
    np.testing.assert_allclose(s[down], -levels[0], rtol=1e-6)
    np.testing.assert_allclose(s[up], levels[1], rtol=1e-6)
    bound = k * np.abs(np.diff(u)) + d * (np.abs(v[1:]) + np.abs(v[:-1])) + 1.0
    assert np.all(np.abs(np.diff(s)) <= bound)
    stops = np.flatnonzero(np.diff(np.sign(v)) != 0)
    assert len(stops) >= 4                # it comes to rest and turns at least 4 times


def test_constant_wedge_holds_a_load_between_its_levels_whichever_way_the_nest_moves():
    """Constant (control-spring) wedges, down 24 kN and up 16 kN: the column's normal force,
    and so the friction limit, follows from the control spring's force and the direction of
    the friction force, F_c / (tan a -/+ mu_c), not from the direction of motion. The bolster
    is pushed down slowly by 21.7 kN, then rocked by +-3 kN at 1 Hz (its velocity changes sign
    every half second): the wedges carry k_s / (k_s + k_coils) of the push, 20 kN, more than
    the up level, and never slip (the anchor stays where it was; a level picked from the sign
    of the velocity would let them slide at 16 kN while the bolster moves up)."""
    wagon, detail = WagonParameters(), ModelDetail(wedge_law="elastoplastic")
    levels, push, rock = (24e3, 16e3), 21.7e3, 3e3
    ks, kc = detail.wedge_sticking_stiffness, wagon.nest_vertical_stiffness

    def load(t):
        ramp = 0.5 * (1.0 - math.cos(math.pi * min(t, 1.0)))      # 0 -> 1 over 1 s
        return -push * ramp + (rock * math.sin(2 * math.pi * (t - 1.0)) if t > 1.0 else 0.0)

    t, u, v, s = _single_nest(levels, 1e-3, 4.0, load)
    rocking = t > 1.5
    assert np.any(v[rocking] > 1e-4) and np.any(v[rocking] < -1e-4)   # it moves both ways
    expected = ks / (ks + kc) * np.array([load(x) for x in t])
    np.testing.assert_allclose(s[rocking], expected[rocking], rtol=0, atol=0.4e3)
    assert s[rocking].min() < -levels[1] - 3e3        # beyond the up level, still stuck


def _sideframe_kicks(wedge_type: str, law: str) -> tuple[float, float]:
    """Case 1 with wedges of ``wedge_type`` and the wedge law ``law``: the largest RMS and the
    largest magnitude of the sideframes' vertical accelerations after the first second
    [m/s²]."""
    from scenarios.runs import load_run
    from validation.robustness import _simulate

    run = load_run("case1")
    sig = _simulate(run, run.build_wagon().replace(wedge_type=wedge_type), {"wedge_law": law})
    a = sig.data[[c for c in sig.columns if c.startswith("acc_sideframe_z")]].to_numpy()
    a = a[sig.time > 1.0]
    return float(np.sqrt(np.mean(a ** 2, axis=0)).max()), float(np.abs(a).max())


@pytest.mark.parametrize("law", ["elastoplastic",
                                 pytest.param("bristle", marks=pytest.mark.slow)])
def test_constant_wedges_do_not_kick_the_sideframes(law):
    """The wagon with constant wedges shakes its sideframes about as much as with variable
    ones (Case 1: 0.48-0.52 against 0.38-0.40 m/s² RMS, 4.0 against 3.9 m/s² peak, both
    laws). The bristle elements' level was once picked from the sign of the nest's velocity,
    which let stuck wedges slide whenever the bolster moved up: 2.8-3.3 m/s² RMS, 40 m/s²."""
    rms_c, peak_c = _sideframe_kicks("constant", law)
    rms_v, peak_v = _sideframe_kicks("variable", law)
    assert rms_c < 1.5 * rms_v
    assert peak_c < 1.5 * peak_v


def test_anchor_history_drops_the_calls_of_a_failed_step():
    """A step to 0.3 s fails and is cut: its call is superseded by the retried calls to 0.25
    and 0.3 s; a sample at 0.3 s sees the anchors of the retry."""
    class _Var:
        def __init__(self):
            self.v = 0.0

        def Evaluate(self):
            return self.v

    a = WedgeAnchors([], [_Var()], None, 1.0)
    for t, z in ((0.1, 1.0), (0.2, 2.0), (0.3, 9.0), (0.25, 2.5), (0.3, 3.0), (0.4, 4.0)):
        a.log_t.append(t)
        a.log_z.append([z])
    times, z = a.history()
    np.testing.assert_allclose(times, [0.1, 0.2, 0.25, 0.3, 0.4])
    np.testing.assert_allclose(z[:, 0], [1.0, 2.0, 2.5, 3.0, 4.0])
    var_id = id(a.vars[0])
    np.testing.assert_allclose(a.values_at(np.array([0.0, 0.1, 0.25, 0.3, 0.35]), 0.05)[var_id],
                               [0.0, 1.0, 2.5, 3.0, 3.0])


def test_elastoplastic_detail_rejects_a_regularised_wedge_and_unknown_laws():
    with pytest.raises(ScenarioError, match="detail.wedge_regularisation_velocity"):
        ModelDetail(wedge_law="elastoplastic", wedge_regularisation_velocity=0.01)
    with pytest.raises(ScenarioError, match="detail.wedge_law"):
        ModelDetail(wedge_law="dahl")


VERTICAL = {"WR": "force_wr_z_", "PS": "force_ps_z_", "SS": "force_ss_z_"}


def _vertical_peaks(sig) -> dict:
    """Per force family (WR, PS, SS vertical) the channels' maxima and minima [N]."""
    out = {}
    for fam, prefix in VERTICAL.items():
        f = sig.data[[c for c in sig.columns if c.startswith(prefix)]].to_numpy()
        out[fam] = (f.max(axis=0), f.min(axis=0))
    return out


def _worst_peak_error(sig, ref) -> float:
    """Largest change of a channel's maximum (minimum) over ref's largest maximum (smallest
    minimum), over the three families [1/1] (``benchmarks/truth_convergence.py``)."""
    a, b = _vertical_peaks(sig), _vertical_peaks(ref)
    return max(max(np.max(np.abs(a[f][0] - b[f][0])) / np.max(b[f][0]),
                   np.max(np.abs(a[f][1] - b[f][1])) / np.min(b[f][1])) for f in VERTICAL)


def _quarter_step(run):
    from forward import simulate

    return simulate(run.with_changes(**{"solver.step_s": run.solver.step_s / 4}))


def test_default_truth_converges_in_its_step_and_keeps_the_bristle_truth(case1):
    """Case 1, the default truth (elastoplastic wedges, h = 5e-4 s): static loads W/8, left =
    right, WR, PS and SS peaks within 0.1 % of the run at h/4 (measured 0.086 %, the WR
    minimum), and within 0.3 % of the bristle truth (measured 0.06 %), RMS difference 0.5 %
    of Q0."""
    from forward import simulate
    from scenarios import channels
    from scenarios.runs import load_run

    run = load_run("case1")
    assert case1.meta["model_detail"]["wedge_law"] == "elastoplastic"
    q = case1.data[list(channels.FORCE_WR_Z)].to_numpy()
    wagon = run.build_wagon()
    np.testing.assert_allclose(q[0], wagon.total_mass * wagon.gravity / 8, rtol=1e-3)
    np.testing.assert_allclose(q[:, 0::2], q[:, 1::2], rtol=0, atol=1.0)     # left = right
    assert _worst_peak_error(case1, _quarter_step(run)) < 1e-3
    bristle = simulate(run.with_changes(**{"detail.wedge_law": "bristle"}))
    assert _worst_peak_error(case1, bristle) < 3e-3
    qb = bristle.data[list(channels.FORCE_WR_Z)].to_numpy()
    assert np.max(np.sqrt(np.mean((q - qb) ** 2, axis=0))) < 5e-3 * case1.meta[
        "static_wheel_load_N"]


@pytest.mark.slow
@pytest.mark.parametrize("case, bound", [("case2", 1e-3), ("table1@60", 1e-3),
                                         ("case2_empty", 1e-2)])
def test_default_truth_converges_in_its_step_on_the_other_cases(case, bound):
    """Case 2 and Table 1's Class 3 run at 60 km/h: the default truth's WR, PS and SS peaks
    within 0.1 % of the run at h/4 (measured 0.064 and 0.084 %; the bristle truth 4.6 % on
    Table 1). The empty Case 2 misses the 0.1 %: 0.77 % on its smallest wheel load (13.94
    kN, so 0.11 kN), held within 1 % here (the bristle truth: 16.4 %)."""
    from forward import simulate
    from scenarios.runs import load_run, load_sweep

    if case.startswith("table1"):
        run = next(r for pt, r in load_sweep("table1").runs() if pt.get("speed_kmh") == 60.0)
    else:
        run = load_run("case2").with_changes(
            **{"wagon.load": "empty" if case.endswith("empty") else "loaded"})
    assert _worst_peak_error(simulate(run), _quarter_step(run)) < bound


def test_twist_locks_the_wedges_whatever_the_wedge_law():
    """A locked wedge is a spring of the sticking stiffness in both laws: the twist test
    gives the same wheel loads with the elasto-plastic detail as with the default, and
    locking them changes the loads (they are locked, not left free)."""
    from forward.twist import twist_rails, wheel_loads

    wagon, rails = WagonParameters(), twist_rails("bogie_centres", 0.005)
    plastic = wheel_loads(wagon, rails, ModelDetail(wedge_law="elastoplastic"), "locked")
    assert plastic == pytest.approx(wheel_loads(wagon, rails, None, "locked"), rel=1e-9)
    free = wheel_loads(wagon, rails, ModelDetail(wedge_law="elastoplastic"), "free")
    assert abs(free["w3l"] - plastic["w3l"]) > 1e3


def test_elastoplastic_nest_forces_after_the_run_and_element_sum_match_the_balance():
    """The empty wagon over Case 2's cross level at 1e-3 s, where the bristle element's force
    output glitches at slip reversals (``test_nest_force_is_the_sum_of_coils_and_wedges``):
    with the wedges in the nest's element, the forces evaluated after the run (the anchors of
    each step from the pre-step's table) equal the elements' outputs sample by sample, and the
    element sum equals the sideframe balance at every sample."""
    from forward.simulation import nest_force_from_elements, simulate_model
    from scenarios.runs import load_run
    from test_forward_runs import _accelerations_agree, _element_outputs_agree

    run = load_run("case2").with_changes(**{
        "wagon.load": "empty", "duration_s": 3.5, "solver.step_s": 1e-3,
        "detail.wedge_law": "elastoplastic"})
    model, sig = simulate_model(run)
    try:
        _element_outputs_agree(model)
        _accelerations_agree(model)       # the samples off the step grid after a cut too
        elements = nest_force_from_elements(model)
        # the sensors' own times: after a step cut at a wheel landing they leave the output
        # grid, to which the signals are resampled
        t = np.asarray(model.mbs.GetSensorStoredData(model.sensors["nest_b1l"]))[:, 0]
        for pos, _, _ in model.nests:
            balance = sig[f"force_ss_z_{pos}"]
            swing = np.max(np.abs(balance - balance[0]))
            np.testing.assert_allclose(np.interp(sig.time, t, elements[pos]), balance, rtol=0,
                                       atol=0.02 * swing + 50.0)
        # every wedge slipped (its anchor moved) in some steps
        moved = np.diff(model.pre_step.anchors.history()[1], axis=0) != 0
        assert np.all(moved.sum(axis=0) > 10)
    finally:
        model.close()
