"""The truth model's variants: the paper-assumption secondary suspension (the inverse's own
Kelvin-Voigt nest, where full2d must reach the paper's accuracy) and the flexible track."""
import functools
import math

import numpy as np
import pytest

import forward
import inverse
from forward import laws
from forward.detail import ModelDetail
from forward.model import build_model, track_column
from forward.simulation import static_state
from scenarios import suspension
from scenarios.errors import ScenarioError
from scenarios.runs import load_run, parse_run
from validation import metrics
from validation.pipeline import SKIP_S, measured_inputs, nominal_wagon

KV = ModelDetail(secondary="kelvin_voigt")


@functools.lru_cache(maxsize=None)
def _kv_truth(kind):
    run = load_run(kind)
    truth = forward.simulate(run, detail=KV)
    return run, truth, measured_inputs(run.build_sensors().apply(truth))


def _full2d_errors(kind, method="full2d", **options):
    run, truth, inputs = _kv_truth(kind)
    res = inverse.invert(inputs, method=method, wagon=nominal_wagon(run), **options)
    q0 = run.build_wagon().static_wheel_load
    return metrics.summarise(metrics.compare(truth, res.forces, skip_s=SKIP_S, q0=q0))


def test_full2d_on_paper_assumption_truth_case1_within_one_percent():
    s = _full2d_errors("case1")
    assert s["wr_peak_error_max"] <= 0.01
    assert s["ps_peak_error_max"] <= 0.01
    assert s["ss_peak_error_max"] <= 0.01


def test_simplified_eq13_on_paper_assumption_truth_case1_within_paper_accuracy():
    """Case 1 moves the car body in bounce and pitch only, the motions eq. (12) lumps into
    M_e; with the static nest load (eq13_static="nominal") eq. (13) is within the paper's
    1.8 %."""
    s = _full2d_errors("case1", method="simplified", eq13_static="nominal")
    assert s["wr_peak_error_max"] <= 0.018
    assert s["ss_peak_error_max"] <= 0.018


def test_full2d_on_paper_assumption_truth_case2_within_two_percent():
    s = _full2d_errors("case2")
    assert s["wr_peak_error_max"] <= 0.02
    assert s["ps_peak_error_max"] <= 0.02
    assert s["ss_peak_error_max"] <= 0.02
    exact = _full2d_errors("case2", drift="none")      # noise-free: integrate from rest
    assert exact["ps_peak_error_max"] <= 0.01
    assert exact["wr_peak_error_max"] <= 0.02
    # the high-pass alone removes the part of the nests' warp below its cut-off
    plain = _full2d_errors("case2", drift_anchor=False)
    assert plain["ps_peak_error_max"] > 2 * s["ps_peak_error_max"]


def test_kelvin_voigt_nest_is_the_inverse_spring_and_damper(wagon):
    k, c = suspension.nest_stiffness(wagon), suspension.equivalent_wedge_damping(wagon)
    f0 = wagon.static_nest_load
    assert k == pytest.approx(4.36e6 + 2 * 240e3)
    # c = 4 mu F0 / (pi omega_b X), by hand: 0.1, 237.76 kN, 2.10 Hz, 10 mm
    omega = math.sqrt(4 * 4.36e6 / 95617.0)
    assert c == pytest.approx(4 * 0.1 * f0 / (math.pi * omega * 0.01))
    for dz, dv in ((0.0, 0.0), (-0.012, 0.0), (0.02, -0.1), (0.08, 0.3)):   # may pull: linear
        r = laws.kelvin_voigt_nest([0, 0, dz], [0, 0, 0], [0, 0, dv], [0, 0, 0], static_load=f0,
                                   stiffness=k, damping=c, wagon=wagon, detail=KV)
        assert -r[2] == pytest.approx(f0 - k * dz - c * dv)


def test_paper_assumption_truth_has_no_wedges_and_keeps_static_loads(wagon):
    m = build_model(wagon, 10.0, KV)
    assert not any(n.startswith("friction_wedges") for n in m.elements)
    static_state(m)
    import exudyn as exu
    for pos, _, _ in m.wheels:
        q = -np.asarray(m.mbs.GetObjectOutput(m.elements[f"wheel_rail_{pos}"],
                                              exu.OutputVariableType.ForceLocal))[2]
        assert q == pytest.approx(wagon.total_mass * wagon.gravity / 8, rel=1e-3)


def test_flexible_track_static_deflection_matches_closed_form(wagon):
    """Winkler beam under one wheel load Q: deflection Q β / (2 u), u = k_s / a the foundation
    modulus of rail seats of series stiffness k_s at spacing a, β = (u / 4EI)^¼; the lumped
    track shares that deflection between pad, ballast and subgrade as 1/k_i."""
    d = ModelDetail(track="flexible")
    m = build_model(wagon, 10.0, d)
    static_state(m)
    q0 = wagon.total_mass * wagon.gravity / 8
    ks = 1 / (1 / 65e6 + 1 / 137.75e6 + 1 / 77.5e6)
    u = ks / 0.6
    beta = (u / (4 * 6.625e6)) ** 0.25
    expected = q0 * beta / (2 * u)
    assert expected == pytest.approx(1.57e-3, rel=0.01)          # about 80 MN/m per wheel
    import exudyn as exu
    for pos, _, _ in m.wheels:
        z = {}
        for layer in ("rail", "sleeper", "ballast"):
            node = m.mbs.GetObject(m.track_bodies[f"{layer}_{pos}"])["nodeNumber"]
            q = np.atleast_1d(m.mbs.GetNodeOutput(node, exu.OutputVariableType.Coordinates))
            z[layer] = float(q[2] if layer == "rail" else q[0])
        assert -z["rail"] == pytest.approx(expected, rel=1e-3)
        # subgrade, ballast, pad in series: each carries Q
        assert -z["ballast"] == pytest.approx(expected * ks / 77.5e6, rel=1e-3)
        assert -(z["sleeper"] - z["ballast"]) == pytest.approx(expected * ks / 137.75e6, rel=1e-3)
    # the wheelsets sink with the rails
    disp = m.mbs.GetNodeOutput(m.nodes["wheelset1"], exu.OutputVariableType.Displacement)
    assert -disp[2] == pytest.approx(expected, rel=1e-3)
    col = track_column(d)
    assert sum(v[0] for v in col.values()) > 0


def test_run_file_detail_table_reaches_the_truth_and_is_checked():
    run = parse_run({"track": {"kind": "case1"}, "detail": {"secondary": "kelvin_voigt"}})
    assert ModelDetail().replace(**run.detail).secondary == "kelvin_voigt"
    assert "detail" not in parse_run({}).resolved()            # old hashes stay
    with pytest.raises(ScenarioError, match="detail.secondary"):
        ModelDetail(secondary="maxwell")
    bad = parse_run({"detail": {"no_such": 1.0}, "duration_s": 0.1})
    with pytest.raises(ScenarioError, match="detail.no_such"):
        forward.simulate(bad)


def test_twist_keeps_equilibrium_and_mirrors(wagon):
    from forward.twist import twist_rails, wheel_loads

    plus = wheel_loads(wagon, twist_rails("bogie_centres", 0.005))
    minus = wheel_loads(wagon, {k: -v for k, v in twist_rails("bogie_centres", 0.005).items()})
    weight = wagon.total_mass * wagon.gravity
    assert sum(plus.values()) == pytest.approx(weight, rel=1e-6)
    for j in range(1, 5):                      # a mirrored twist mirrors the wheel loads
        assert plus[f"w{j}l"] == pytest.approx(minus[f"w{j}r"], rel=1e-4)
    # the twisted bogie pair: what one wheel loses its partner gains; unloading at the rear
    # bogie's left wheel (diagonal to the raised front-left rail)
    assert plus["w3l"] < wagon.static_wheel_load < plus["w3r"]
