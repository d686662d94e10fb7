"""The connection elements' force laws (forward/laws.py), evaluated with numpy: the same
functions the solver compiles into symbolic user functions."""
import numpy as np
import pytest

from forward import laws
from forward.detail import ModelDetail
from scenarios.wagon import WagonParameters

W = WagonParameters()
D = ModelDetail()
ZERO3 = np.zeros(3)


def test_bumpstop_force_is_zero_inside_its_clearance():
    u = np.linspace(-0.03, 0.03, 601)
    for c in (W.gib_clearance, W.primary_lateral_clearance, W.flange_clearance):
        dz = laws.dead_zone(u, c)
        inside = np.abs(u) <= c
        assert np.all(dz[inside] == 0.0)
        assert np.allclose(dz[~inside], u[~inside] - np.sign(u[~inside]) * c)


def test_gib_adds_its_stiffness_only_beyond_15_mm():
    def lateral(y):
        return laws.spring_nest([0.0, y, 0.0], ZERO3, ZERO3, ZERO3, static_compression=0.05,
                                wagon=W, detail=D)[1]

    assert lateral(0.010) == pytest.approx(W.nest_lateral_stiffness * 0.010)
    assert lateral(0.020) == pytest.approx(W.nest_lateral_stiffness * 0.020
                                           + W.gib_stiffness * 0.005)


def test_coil_bind_closes_40_mm_below_the_loaded_static_position():
    c0 = W.static_nest_load / W.nest_vertical_stiffness

    def vertical(extra):
        return -laws.spring_nest([0.0, 0.0, -extra], ZERO3, ZERO3, ZERO3, static_compression=c0,
                                 wagon=W, detail=D)[2]

    k = W.nest_vertical_stiffness
    assert vertical(0.039) == pytest.approx(k * (c0 + 0.039))
    assert vertical(0.045) == pytest.approx(k * (c0 + 0.045) + W.coil_bind_stiffness * 0.005)


def test_spring_nest_coils_push_but_never_pull():
    c0 = W.static_nest_load / W.nest_vertical_stiffness
    r = laws.spring_nest([0.0, 0.0, c0 + 0.01], ZERO3, [0.0, 0.0, 0.2], ZERO3,
                         static_compression=c0, wagon=W, detail=D)
    assert r[2] == 0.0


def test_side_bearer_is_open_until_6_mm_then_25_MN_per_m():
    def force(dz):
        return -laws.side_bearers([0.0, 0.0, dz], ZERO3, ZERO3, ZERO3, wagon=W, detail=D)[2]

    assert force(-0.0059) == 0.0
    assert force(+0.010) == 0.0        # lifted body: bearers open
    assert force(-0.008) == pytest.approx(2 * W.side_bearer_stiffness * 0.002)


def test_centre_bowl_carries_the_body_and_lets_it_lift():
    c0 = 0.5e-3
    r = laws.centre_bowl(ZERO3, ZERO3, ZERO3, ZERO3, static_compression=c0, wagon=W, detail=D)
    assert -r[2] == pytest.approx(W.centre_bowl_stiffness * c0)
    lifted = laws.centre_bowl([0.0, 0.0, 2 * c0], ZERO3, ZERO3, ZERO3, static_compression=c0,
                              wagon=W, detail=D)
    assert lifted[2] == 0.0 and lifted[3] == 0.0
    # rocking in roll: the rim point at +y lifts (force 0, not a pull), the one at -y carries
    # 3 k c0, the two on the x axis k c0 each
    rb = D.centre_bowl_radius
    rocked = laws.centre_bowl(ZERO3, [2 * c0 / rb, 0.0, 0.0], ZERO3, ZERO3,
                              static_compression=c0, wagon=W, detail=D)
    assert -rocked[2] == pytest.approx(W.centre_bowl_stiffness / 4 * 5 * c0)
    assert -rocked[3] < 0.0            # restoring moment about x


def test_hertz_force_is_exactly_zero_when_the_wheel_lifts():
    pen = np.array([-1e-3, -1e-12, 0.0, 1e-4])
    n = laws.hertz_normal_force(pen, W.hertz_coefficient)
    assert np.all(n[:3] == 0.0) and np.all(np.isfinite(n))
    assert n[3] == pytest.approx(W.hertz_coefficient * 1e-4 ** 1.5)


def test_static_wheel_has_static_load_and_no_creep():
    r = laws.wheel_rail(ZERO3, ZERO3, ZERO3, 0.0, +1, speed=16.7, wagon=W, detail=D,
                        q_ref=W.static_wheel_load)
    assert -r[2] == pytest.approx(W.static_wheel_load, rel=1e-12)
    assert r[0] == 0.0
    assert -r[1] == pytest.approx(-W.conicity * W.static_wheel_load)   # tread tilt only


def test_johnson_vermeulen_follows_equation_8_and_saturates_at_mu_n():
    beta = np.array([1e-6, 0.5, 1.0, 2.0, 2.999, 3.0, 4.0, 10.0])
    ratio = laws.johnson_vermeulen_factor(beta) * beta          # fbar / (mu N)
    b = np.minimum(beta, 3.0)
    eq8 = b - b ** 2 / 3 + b ** 3 / 27
    assert np.allclose(ratio, np.where(beta <= 3, eq8, 1.0), rtol=1e-6)


def test_creep_force_is_kalker_linear_for_small_creepage():
    q0 = W.static_wheel_load
    pen0 = (q0 / W.hertz_coefficient) ** (2 / 3)
    ex, ey = 1e-6, -2e-6
    fx, fy = laws.creep_forces(ex, ey, pen0, W, q0, D.creep_force_floor)
    assert fx == pytest.approx(-W.creep_longitudinal * ex, rel=1e-3)
    assert fy == pytest.approx(-W.creep_lateral * ey, rel=1e-3)


def test_creep_coefficients_scale_with_load_to_the_two_thirds():
    q0 = W.static_wheel_load
    ex = 1e-6
    for load in (0.25 * q0, 2.0 * q0):
        pen = (load / W.hertz_coefficient) ** (2 / 3)
        fx, _ = laws.creep_forces(ex, 0.0, pen, W, q0, D.creep_force_floor)
        assert fx == pytest.approx(-W.creep_longitudinal * (load / q0) ** (2 / 3) * ex, rel=1e-3)


def test_creep_force_never_exceeds_mu_n_and_vanishes_on_a_lifted_wheel():
    q0 = W.static_wheel_load
    pen = (q0 / W.hertz_coefficient) ** (2 / 3)
    fx, fy = laws.creep_forces(np.array([0.05, 0.0]), np.array([0.05, 0.3]), pen, W, q0,
                               D.creep_force_floor)
    assert np.all(np.hypot(fx, fy) <= W.friction_coefficient * q0 * (1 + 1e-9))
    assert np.allclose(np.hypot(fx, fy), W.friction_coefficient * q0, rtol=1e-3)
    fx0, fy0 = laws.creep_forces(0.01, 0.01, -1e-4, W, q0, D.creep_force_floor)
    assert fx0 == 0.0 and fy0 == 0.0


def test_flange_contact_is_a_lateral_bumpstop_at_9_5_mm():
    def lateral(y, side):
        r = laws.wheel_rail([0.0, y, 0.0], ZERO3, ZERO3, 0.0, side, speed=16.7, wagon=W,
                            detail=D.replace(include_normal_force_tilt=False),
                            q_ref=W.static_wheel_load)
        return -r[1]

    assert lateral(0.009, +1) == 0.0 and lateral(-0.009, -1) == 0.0
    assert lateral(0.012, +1) == pytest.approx(-W.flange_stiffness * 0.0025)
    assert lateral(-0.012, -1) == pytest.approx(+W.flange_stiffness * 0.0025)
    assert lateral(-0.012, +1) == 0.0


def test_primary_lateral_stop_beyond_5_mm_clearance():
    def lateral(y):
        return laws.primary([0.0, y, 0.0], ZERO3, ZERO3, ZERO3, static_load=1e5, wagon=W,
                            detail=D)[1]

    ks = D.primary_lateral_shear_stiffness
    assert lateral(0.004) == pytest.approx(ks * 0.004)
    assert lateral(0.007) == pytest.approx(ks * 0.007 + W.primary_lateral_stiffness * 0.002)
