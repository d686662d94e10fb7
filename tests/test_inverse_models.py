"""The inverse models on problems with known answers (no truth model needed)."""
import math

import numpy as np
import pytest

import inverse
from inverse import bogie, carbody, chains, integration, nest, warp
from scenarios import channels as ch
from scenarios.errors import ScenarioError
from scenarios.wagon import WagonParameters


V = 60 / 3.6


@pytest.mark.parametrize("method", ["full2d", "rigidbody", "equilibrium"])
@pytest.mark.parametrize("load", ["loaded", "empty"])
def test_standing_wagon_gives_static_loads(method, load, quiet_run):
    w = WagonParameters(load=load)
    f = inverse.invert(quiet_run(load=load), method).forces
    for n in ch.FORCE_SS_Z:
        np.testing.assert_allclose(f[n], w.static_nest_load, rtol=1e-9)
    for n in ch.FORCE_PS_Z:
        np.testing.assert_allclose(f[n], w.static_primary_load, rtol=1e-9)
    for n in ch.FORCE_WR_Z:
        np.testing.assert_allclose(f[n], w.static_wheel_load, rtol=1e-9)


def test_eq13_as_printed_misses_the_static_nest_load(wagon):
    """Eq. (13) at rest gives 0.125 (M_c + J_cy/L_c²) g = 159.2 kN per nest; the nest carries
    (M_c/4 + m_b/2) g = 237.8 kN: the printed formula is 33 % low (loaded)."""
    f13 = carbody.eq13(np.zeros((1, 4)), wagon, "paper")[0, 0]
    assert f13 == pytest.approx(159.17e3, rel=1e-3)
    assert wagon.static_nest_load == pytest.approx(237.76e3, rel=1e-3)
    assert f13 / wagon.static_nest_load - 1 == pytest.approx(-0.331, abs=1e-3)
    assert carbody.eq13(np.zeros((1, 4)), wagon, "nominal")[0, 0] == pytest.approx(
        wagon.static_nest_load)


def test_simplified_model_carries_eq13_static_force_to_the_rail(wagon, quiet_run):
    res = inverse.invert(quiet_run(), "simplified")
    f13 = 0.5 * wagon.equivalent_mass * wagon.gravity
    expect = f13 / 2 + (wagon.sideframe.mass + wagon.wheelset.mass) * wagon.gravity / 2
    for n in ch.FORCE_WR_Z:
        np.testing.assert_allclose(res.forces[n], expect, rtol=1e-9)
    assert any("eq. (13)" in w for w in res.warnings)


def test_equivalent_wedge_damping_balances_energy(wagon):
    """Over one cycle of x = X sin(ω_b t), the damper c ẋ and the wedge friction μ_w F0 sign(ẋ)
    dissipate the same energy: both integrated numerically over the motion (not the closed
    form rearranged)."""
    x_amp = 0.01
    c = nest.equivalent_wedge_damping(wagon, amplitude_m=x_amp)
    omega = 2 * math.pi * wagon.bounce_frequency
    t = np.linspace(0.0, 2 * math.pi / omega, 200001)
    v = x_amp * omega * np.cos(omega * t)
    friction = wagon.wedge_friction_ratio * wagon.static_nest_load
    e_damper = np.trapezoid(c * v * v, t)
    e_wedge = np.trapezoid(friction * np.abs(v), t)
    assert e_damper == pytest.approx(e_wedge, rel=1e-6)
    assert nest.equivalent_wedge_damping(wagon, 2 * x_amp) == pytest.approx(c / 2)


def test_kelvin_voigt_recovers_a_known_nest_deflection(wagon):
    dt, f, x = 1e-3, 2.0, 0.01
    t = np.arange(8001) * dt
    om = 2 * math.pi * f
    ramp = np.clip(t / 1.0, 0, 1)            # start at rest, then a steady 2 Hz oscillation
    dz = x * ramp ** 3 * np.sin(om * t)
    acc = np.gradient(np.gradient(dz, dt), dt)
    acc_cb = np.column_stack([acc] * 4)
    acc_sf = np.zeros_like(acc_cb)
    c = 1e5
    for cutoff, tol in ((None, 2e-3), (0.4, 1.5e-2)):
        out = nest.kelvin_voigt(acc_cb, acc_sf, dt, wagon, cutoff, "viscous", c_eq=c)
        expect = (wagon.static_nest_load - nest.nest_stiffness(wagon) * dz
                  - c * np.gradient(dz, dt))
        dyn = np.max(np.abs(expect - wagon.static_nest_load))
        mid = slice(1500, -1500)
        assert np.max(np.abs(out["z"][mid, 0] - expect[mid])) < tol * dyn


def test_rigid_body_bounce_loads_every_nest_with_a_quarter_car_and_half_a_bolster(wagon):
    dt = 1e-3
    t = np.arange(3001) * dt
    a = 1.5 * np.sin(2 * math.pi * 2 * t)
    out = carbody.rigid_body(np.column_stack([a] * 4), wagon, dt, bolster_compliance=False)
    expect = (wagon.carbody.mass / 4 + wagon.bolster.mass / 2) * (a + wagon.gravity)
    for m in range(4):
        np.testing.assert_allclose(out["z"][:, m], expect, rtol=1e-12)
    # at 2 Hz the bolster's motion on the centre bowl changes nothing that matters
    out2 = carbody.rigid_body(np.column_stack([a] * 4), wagon, dt)
    np.testing.assert_allclose(out2["z"][5:-5], out["z"][5:-5], rtol=5e-5)


def test_rigid_body_pitch_and_roll_follow_newton_euler(wagon):
    dt = 1e-3
    n = 2001
    alpha, phidd = 0.2, 0.3                       # pitch [rad/s², front up] and roll [rad/s²]
    lc, yn = wagon.bogie_semi_distance, wagon.sideframe_y
    a = np.zeros((n, 4))
    a[:, 0] = lc * alpha + yn * phidd
    a[:, 1] = lc * alpha - yn * phidd
    a[:, 2] = -lc * alpha + yn * phidd
    a[:, 3] = -lc * alpha - yn * phidd
    f = carbody.rigid_body(a, wagon, dt, bolster_compliance=False)["z"]
    cb, bol = wagon.carbody, wagon.bolster
    s1, s2 = f[:, 0] + f[:, 1], f[:, 2] + f[:, 3]
    # moment about the car-body centre: J α = L_c (P1 - P2), P = S - m_b (a_b + g)
    p1 = s1 - bol.mass * (lc * alpha + wagon.gravity)
    p2 = s2 - bol.mass * (-lc * alpha + wagon.gravity)
    np.testing.assert_allclose(lc * (p1 - p2), cb.iyy * alpha, rtol=1e-9)
    roll = yn * ((f[:, 0] - f[:, 1]) + (f[:, 2] - f[:, 3]))
    np.testing.assert_allclose(roll, (cb.ixx + 2 * bol.ixx) * phidd, rtol=1e-9)
    np.testing.assert_allclose(s1 + s2, (cb.mass + 2 * bol.mass) * wagon.gravity, rtol=1e-9)


def dip_inputs(wagon, n=3001, dt=1e-3, depth=0.02, length=7.0, start=20.0, speed=V):
    t = np.arange(n) * dt
    x = np.zeros((n, bogie.N_IN))
    x[:, :4] = wagon.static_nest_load
    for k, ax in enumerate(wagon.axle_x):
        u = (speed * t - ax - start) / length
        z = np.where((u >= 0) & (u <= 1), -0.5 * depth * (1 - np.cos(2 * np.pi * u)), 0.0)
        x[:, 8 + 2 * k] = z
        x[:, 9 + 2 * k] = z
    return x


def test_zhai_and_newmark_converge_to_the_same_answer(wagon):
    x = dip_inputs(wagon)
    ref, _ = bogie.simulate_bogies(x, 1e-3, wagon, V, "zhai", step=1e-5)
    zhai, info = bogie.simulate_bogies(x, 1e-3, wagon, V, "zhai")
    assert info["step_s"] <= 3.5e-5 and info["h_omega_max"] < 2
    errors = []
    for step in (5e-4, 2.5e-4, 1.25e-4):
        nm, _ = bogie.simulate_bogies(x, 1e-3, wagon, V, "newmark", step=step)
        errors.append(np.max(np.abs(nm[:, 16:24] - ref[:, 16:24])))
    assert np.max(np.abs(zhai[:, 16:24] - ref[:, 16:24])) < 20.0          # N, of 127 kN
    assert errors[2] < 100.0
    assert errors[0] / errors[1] > 2.5 and errors[1] / errors[2] > 2.5    # second order
    # at the default 1 ms the implicit step misses only the lightly damped wheelset ringing
    from scipy.signal import butter, sosfiltfilt

    nm1, _ = bogie.simulate_bogies(x, 1e-3, wagon, V, "newmark")
    sos = butter(4, 50 / 500, output="sos")
    assert np.max(np.abs(sosfiltfilt(sos, nm1 - ref, axis=0)[:, 16:24])) < 50.0


def test_runge_kutta_is_fourth_order_and_equals_zhai_on_the_dip(wagon):
    """The Runge–Kutta integrator against Zhai's method at a tiny step on the 20 mm dip: within
    0.2 % of Q0 (PS and WR, vertical and lateral) at its default step, the error falling
    ≈ 2⁴ (here 14 times) when the step halves."""
    x = dip_inputs(wagon)
    ref, _ = bogie.simulate_bogies(x, 1e-3, wagon, V, "zhai", step=1e-5)
    rk, info = bogie.simulate_bogies(x, 1e-3, wagon, V, "rk4")
    assert info["substeps"] == 3
    q0 = wagon.static_wheel_load
    assert np.max(np.abs(rk - ref)) < 2e-3 * q0
    # 6 steps per sample; halving again reaches the reference's own error (≈ 0.3 N)
    half, _ = bogie.simulate_bogies(x, 1e-3, wagon, V, "rk4", step=bogie.RK4_STEP / 2)
    assert np.max(np.abs(rk - ref)) / np.max(np.abs(half - ref)) > 10


def test_runge_kutta_keeps_the_frequency_of_the_undamped_wheelset_bounce(wagon):
    """No primary damping, no creep, every rail stepped up by 0.1 mm: the wheelsets ring on
    their Hertz contacts at ≈ 246 Hz. The Runge–Kutta method's spectral peak converges to that of
    Zhai's method at 1e-5 s as its step falls: 1.8 % high at its default 3.3e-4 s (h ω = 0.52;
    with no damping the ringing never dies out, so this is the worst case for it), 0.65 % at
    2.5e-4 s, 0.03 % at 1.25e-4 s."""
    wagon = wagon.replace(primary_vertical_damping=0.0)
    x = np.zeros((2001, bogie.N_IN))
    x[:, :4] = wagon.static_nest_load
    x[5:, 8:16] = 1e-4

    def ringing(integrator, step):
        rec, _ = bogie.simulate_bogies(x, 1e-3, wagon, V, integrator, step=step, creep=False)
        y = rec[100:, 16] - rec[100:, 16].mean()
        spec = np.abs(np.fft.rfft(y * np.hanning(y.size), 16 * y.size))
        return np.fft.rfftfreq(16 * y.size, 1e-3)[np.argmax(spec)]

    f_ref = ringing("zhai", 1e-5)
    assert 200.0 < f_ref < 300.0
    assert ringing("rk4", None) == pytest.approx(f_ref, rel=0.025)
    assert ringing("rk4", 2.5e-4) == pytest.approx(f_ref, rel=0.01)
    assert ringing("rk4", 1.25e-4) == pytest.approx(f_ref, rel=0.001)


def test_runge_kutta_step_follows_the_creep_damping_at_low_speed(wagon):
    """Below ≈ 70 km/h the fastest eigenvalue is the wheelset yaw's creep damping
    2 f11 B² / (V J_z) ∝ 1/V: at 10 km/h the default step shrinks to keep h ρ ≤ 2.6 and the
    answer stays Zhai's; a step beyond that bound is refused, naming it."""
    v_slow = 10 / 3.6
    sigma = bogie.creep_rate(wagon, v_slow)
    b = wagon.contact_half_distance
    assert sigma == pytest.approx(2 * wagon.creep_longitudinal * b * b
                                  / (v_slow * wagon.wheelset.izz))
    stable = bogie.rk4_stable_step(wagon, v_slow)
    assert stable * sigma * 2 ** (2 / 3) == pytest.approx(2.6)
    x = dip_inputs(wagon, n=11500, depth=0.01, length=3.5, start=14.0, speed=v_slow)
    rk, info = bogie.simulate_bogies(x, 1e-3, wagon, v_slow, "rk4")
    assert info["step_s"] <= stable < bogie.RK4_STEP
    ref, _ = bogie.simulate_bogies(x, 1e-3, wagon, v_slow, "zhai", step=1e-5)
    assert np.max(np.abs(rk - ref)) < 2e-3 * wagon.static_wheel_load
    with pytest.raises(ScenarioError, match="step = 0.0005 s: the Runge–Kutta integrator"):
        bogie.simulate_bogies(x, 1e-3, wagon, v_slow, "rk4", step=5e-4)
    # the force law divides by V (creepages) without zero-division checks: a speed <= 0 is
    # refused up front, naming the field, for every integrator
    for integrator in bogie.INTEGRATORS:
        with pytest.raises(ScenarioError, match="speed_ms = 0.0: the creepages"):
            bogie.simulate_bogies(x[:10], 1e-3, wagon, 0.0, integrator)


def test_auto_integrator_takes_the_one_with_fewer_force_evaluations(wagon):
    """``auto`` runs rk4 where its 4 evaluations per step cost less than Zhai's one per paper
    step (60 km/h at 1 kHz: 12 against 29) and Zhai's method where the creep damping has shrunk
    rk4's step (10 km/h: 40 against 29), with the same answer as the integrator it chose."""
    for speed_kmh, chosen in ((60.0, "rk4"), (10.0, "zhai")):
        v = speed_kmh / 3.6
        name, counts = bogie.cheaper_explicit(1e-3, wagon, v)
        assert name == chosen
        assert counts["zhai"] == math.ceil(1e-3 / bogie.PAPER_STEP - 1e-9)
        x = dip_inputs(wagon, n=1500, depth=0.01, length=3.5, start=2.0, speed=v)
        auto, info = bogie.simulate_bogies(x, 1e-3, wagon, v, "auto")
        explicit, _ = bogie.simulate_bogies(x, 1e-3, wagon, v, chosen)
        assert info["integrator"] == chosen and "auto" in info["integrator_choice"]
        np.testing.assert_array_equal(auto, explicit)


def test_quasi_static_nest_load_reaches_the_rails_with_the_roll_lever(wagon):
    """A slow extra load ΔF on nest b1l: each of its axleboxes takes ΔF/2, and the wheelset's
    roll balance sends ΔQ_l = ΔF/4 (1 + y_p/B) to the left wheel, the rest to the right (flat
    treads: with a cone angle the unequal wheel loads also push the wheelset sideways)."""
    wagon = wagon.replace(conicity=0.0)
    n, dt, dF = 4001, 1e-3, 20e3
    x = np.zeros((n, bogie.N_IN))
    x[:, :4] = wagon.static_nest_load
    t = np.arange(n) * dt
    x[:, 0] += dF * 0.5 * (1 - np.cos(np.pi * np.clip(t / 3.0, 0, 1)))
    rec, _ = bogie.simulate_bogies(x, dt, wagon, V, "newmark", creep=False)
    ratio = wagon.sideframe_y / wagon.contact_half_distance
    assert rec[-1, 0] - wagon.static_primary_load == pytest.approx(dF / 2, rel=2e-3)
    assert rec[-1, 16] - wagon.static_wheel_load == pytest.approx(dF / 4 * (1 + ratio), rel=2e-3)
    assert rec[-1, 17] - wagon.static_wheel_load == pytest.approx(dF / 4 * (1 - ratio),
                                                                  abs=0.01 * dF)


def test_simplified_chains_follow_a_slow_nest_force(wagon):
    n, dt = 3001, 1e-3
    t = np.arange(n) * dt
    fss = np.full((n, 4), wagon.static_nest_load) + 10e3 * np.sin(2 * math.pi * 0.5 * t)[:, None]
    ps, wr, info = chains.simulate_chains(fss, np.zeros((n, 8)), dt, wagon)
    expect = fss[:, 0] / 2 + (wagon.sideframe.mass + wagon.wheelset.mass) * wagon.gravity / 2
    assert np.max(np.abs(wr[:, 0] - expect)) < 100.0
    assert info["step_s"] <= chains.SIMPLIFIED_STEP


def test_simplified_chains_put_each_nest_on_its_own_sideframe_s_wheels(wagon):
    """Four different nest forces (b1l, b1r, b2l, b2r) at rest: each wheel carries half of the
    nest over its sideframe (w1l and w2l under b1l, w1r and w2r under b1r, …) plus half the
    sideframe and wheelset weights (an earlier version put b1l on w1r)."""
    n, dt = 2001, 1e-3
    nests = np.array([200e3, 260e3, 230e3, 290e3])
    fss = np.tile(nests, (n, 1))
    _, wr, _ = chains.simulate_chains(fss, np.zeros((n, 8)), dt, wagon)
    half_masses = (wagon.sideframe.mass + wagon.wheelset.mass) * wagon.gravity / 2
    over = {"w1l": 0, "w2l": 0, "w1r": 1, "w2r": 1, "w3l": 2, "w4l": 2, "w3r": 3, "w4r": 3}
    for k, wheel in enumerate(ch.WHEELS):
        np.testing.assert_allclose(wr[-1, k], nests[over[wheel]] / 2 + half_masses, rtol=1e-6)


def twisted_sideframes(n, twist_m):
    """Sideframe heights with bogie 1 rolled by ``twist_m`` left-up relative to bogie 2."""
    z = np.zeros((n, 4))
    z[:, 0] = 0.5 * twist_m
    z[:, 1] = -0.5 * twist_m
    return z


def test_rocking_warp_is_elastic_while_the_bowls_hold(wagon):
    n = 5
    z = twisted_sideframes(n, 0.01)
    big = np.full(n, 1e9)                        # a bowl that never lets the bolster tip
    w = warp.rocking_warp(z, np.zeros(n), big, big, wagon, bowl_compliance=False)
    expect = nest.nest_stiffness(wagon) * 0.01
    np.testing.assert_allclose(w, expect, rtol=1e-6)
    np.testing.assert_allclose(warp.track_warp_force(
        np.repeat(z, 2, axis=1)[:, [0, 2, 1, 3, 4, 6, 5, 7]], wagon), expect, rtol=1e-12)
    # the centre plate's own roll stiffness k_cb r²/2 in series with the nests' 2 k y²
    w = warp.rocking_warp(z, np.zeros(n), big, big, wagon)
    k_roll = 2 * nest.nest_stiffness(wagon) * wagon.sideframe_y ** 2
    k_bowl = warp.bowl_roll_stiffness(wagon)
    np.testing.assert_allclose(w, expect * k_bowl / (k_roll + k_bowl), rtol=1e-6)


def test_centre_plate_softens_once_its_rim_lifts_and_tips_at_load_times_radius(wagon):
    """Ring of compression-only springs: linear up to T = P r / 2, softer beyond, and it never
    carries more than P r (there it tips on its edge)."""
    from inverse.warp import _RING_G, _RING_RHO, _bowl_moment
    kb, r, load = wagon.centre_bowl_stiffness, wagon.centre_bowl_radius, 4.0e5
    beta_lift = load / (kb * r)
    for beta in (0.5 * beta_lift, beta_lift):
        assert _bowl_moment(beta, load, kb, r, _RING_G, _RING_RHO) == pytest.approx(
            0.5 * kb * r * r * beta)
    m = [_bowl_moment(f * beta_lift, load, kb, r, _RING_G, _RING_RHO) for f in (1.0, 1.01,
                                                                               2, 10, 1000)]
    assert m[1] == pytest.approx(m[0], rel=0.02)                  # continuous at the lift
    assert all(b > a for a, b in zip(m, m[1:]))
    assert m[2] < 0.5 * kb * r * r * 2 * beta_lift                # softer than linear
    assert m[-1] < load * r and m[-1] > 0.99 * load * r


def test_friction_warp_is_elastic_without_friction_and_locks_a_twist_with_it(wagon):
    """μ_w = 0: the elastic rocking warp. With the wedges, a twist that comes and goes leaves a
    warp locked in the nests (the wedges stick on the way back), and the warp at the peak is
    larger than the elastic one."""
    n = 400
    shape = np.sin(np.linspace(0, math.pi, n)) ** 2
    z = twisted_sideframes(n, 0.012) * shape[:, None]
    big = np.full(n, 2 * wagon.static_nest_load)
    s = np.full(n, 2 * wagon.static_nest_load)
    zero = np.zeros(n)
    elastic = warp.rocking_warp(z, zero, big, big, wagon)
    free = warp.friction_warp(z, zero, s, s, big, big,
                                   wagon.replace(wedge_friction_ratio=0.0))
    np.testing.assert_allclose(free, elastic, rtol=1e-6, atol=1.0)
    locked = warp.friction_warp(z, zero, s, s, big, big, wagon)
    assert abs(locked[n // 2]) > 1.1 * abs(elastic[n // 2])
    assert abs(locked[-1]) > 5e3 and abs(elastic[-1]) < 1.0


def test_stuck_wedges_take_a_small_twist_with_the_wagons_sticking_stiffness(wagon):
    """A twist too small to break the wedges away: each stuck nest is its coils and its wedges'
    contact stiffness (k + k_s) in parallel, in series with the centre plate's roll k_cb r²/2,
    so W = θ / (y_n (1 / (2 (k + k_s) y_n²) + 2 / (k_cb r²))) with θ = twist / (2 y_n); a
    stiffer contact gives a stiffer warp: it follows k_s, not a multiple of the nest's k."""
    n = 200
    twist_m = 2e-4                               # sideframe twist [m]: wedge force ≪ μ_w F0
    z = twisted_sideframes(n, twist_m) * np.linspace(0.0, 1.0, n)[:, None]
    s = np.full(n, 2 * wagon.static_nest_load)
    bowl = np.full(n, 2 * wagon.static_nest_load)
    yn, k = wagon.sideframe_y, nest.nest_stiffness(wagon)
    k_bowl = warp.bowl_roll_stiffness(wagon)
    for ks in (wagon.wedge_sticking_stiffness, 4 * wagon.wedge_sticking_stiffness):
        w = warp.friction_warp(z, np.zeros(n), s, s, bowl, bowl,
                               wagon.replace(wedge_sticking_stiffness=ks))
        theta = twist_m / (2 * yn)
        expect = theta / (yn * (1 / (2 * (k + ks) * yn ** 2) + 1 / k_bowl))
        assert w[-1] == pytest.approx(expect, rel=1e-6)
        assert abs(w[-1]) / (2 * yn) < 0.5 * wagon.wedge_friction_ratio * wagon.static_nest_load
    soft = warp.friction_warp(z, np.zeros(n), s, s, bowl, bowl, wagon)[-1]
    assert w[-1] > 1.1 * soft


def test_friction_warp_refuses_wedges_without_a_sticking_stiffness(wagon):
    n = 3
    z, zero = twisted_sideframes(n, 1e-3), np.zeros(n)
    s = np.full(n, 2 * wagon.static_nest_load)
    with pytest.raises(ScenarioError, match="wagon.wedge_sticking_stiffness"):
        warp.friction_warp(z, zero, s, s, s, s, wagon.replace(wedge_sticking_stiffness=0.0))


def test_rocking_warp_vanishes_inside_the_side_bearer_clearance(wagon):
    """Unloaded bowls: the bolsters rock freely through the side-bearer gaps, so a twist the
    gaps can absorb (both bogies together: 2 β0 of relative roll) loads no nest."""
    n = 3
    beta0 = wagon.side_bearer_clearance / wagon.side_bearer_y
    small = 0.8 * 2 * beta0 * 2 * wagon.sideframe_y          # 80 % of what the gaps absorb
    zero = np.zeros(n)
    w = warp.rocking_warp(twisted_sideframes(n, small), zero, zero, zero, wagon)
    np.testing.assert_allclose(w, 0.0, atol=1.0)
    # beyond the gaps the side bearers take it, in series with the nests
    large = 2.0 * 2 * beta0 * 2 * wagon.sideframe_y
    w = warp.rocking_warp(twisted_sideframes(n, large), zero, zero, zero, wagon)
    k_roll = 2 * nest.nest_stiffness(wagon) * wagon.sideframe_y ** 2
    k_sb = wagon.side_bearer_stiffness * wagon.side_bearer_y ** 2
    rel = large / (2 * wagon.sideframe_y) - 2 * beta0         # roll left after the gaps close
    t = rel / (2 / k_roll + 2 / k_sb)
    np.testing.assert_allclose(w, 2 * t / wagon.sideframe_y, rtol=1e-6)


def test_primary_roll_stiffness_passes_a_moment_between_wheelsets_of_different_roll(wagon):
    """Rails rolled under the front wheelset only: its sideframes roll by half as much (they sit
    on both wheelsets' bearings), so each of the front wheelset's two axleboxes passes
    k_pr (φ_sf − φ_w) = −k_pr φ_1 / 2 to it: Q_l − Q_r changes by k_pr φ_1 / B, and the rear
    wheelset's by the opposite. Without the roll stiffness (the paper's eqs. (1)–(4)) the
    wheel loads do not change."""
    n, dt = 1501, 1e-3
    ramp = np.clip(np.arange(n) * dt / 0.8, 0, 1)
    ramp = ramp * ramp * (3 - 2 * ramp)
    rail = 2e-3
    x_in = np.zeros((n, bogie.N_IN))
    x_in[:, :4] = wagon.static_nest_load
    x_in[:, 8] = rail * ramp           # w1l up
    x_in[:, 9] = -rail * ramp          # w1r down
    phi1 = 2 * rail / (2 * wagon.contact_half_distance)
    expect = wagon.primary_roll_stiffness * phi1 / wagon.contact_half_distance
    for roll, k in ((True, 1.0), (False, 0.0)):
        rec, _ = bogie.simulate_bogies(x_in, dt, wagon, 60 / 3.6, primary_roll=roll)
        wr = rec[-200:, 16:24].mean(axis=0)
        assert wr[0] - wr[1] == pytest.approx(k * expect, rel=0.05, abs=100.0)
        assert wr[2] - wr[3] == pytest.approx(-k * expect, rel=0.05, abs=100.0)


def test_gravitational_roll_moment_loads_the_low_side_of_a_canted_wagon(wagon):
    """Both bogies' sideframes rolled left-up by θ (a cant, no twist), car body at rest: its mass
    centre, (z_c − z_n) above the nests, leans over the right nests. With elastic nests and
    plates (per-bogie roll stiffness k_b) the static balance T = −k_g φ, φ = θ − T / (2 k_b)
    gives T = −k_g θ / (1 − k_g / (2 k_b)), k_g = M_c g (z_c − z_n); without the term, T = 0."""
    n, dt = 400, 1e-3
    theta = 0.01
    ramp = np.clip(np.arange(n) / 200.0, 0, 1)
    z = np.zeros((n, 4))
    for b in range(2):
        z[:, 2 * b] = wagon.sideframe_y * theta * ramp
        z[:, 2 * b + 1] = -wagon.sideframe_y * theta * ramp
    acc = np.zeros((n, 4))
    k_roll = 2 * nest.nest_stiffness(wagon) * wagon.sideframe_y ** 2
    k_bowl = warp.bowl_roll_stiffness(wagon)
    k_b = 1.0 / (1.0 / k_roll + 1.0 / k_bowl)
    k_g = wagon.carbody.mass * wagon.gravity * (wagon.carbody.z - wagon.bolster.z)
    expect = -k_g * theta / (1.0 - k_g / (2.0 * k_b))
    out = carbody.rigid_body(acc, wagon, dt, sideframe_z=z, warp_model="elastic")["z"]
    t = wagon.sideframe_y * ((out[:, 0] - out[:, 1]) + (out[:, 2] - out[:, 3]))
    assert t[-1] == pytest.approx(expect, rel=0.02)
    assert out[-1, 1] > out[-1, 0]                       # the right (low) nests carry more
    none = carbody.rigid_body(acc, wagon, dt, sideframe_z=z, warp_model="elastic",
                                gravity_roll=False)["z"]
    np.testing.assert_allclose(none[-1, 0], none[-1, 1], atol=1.0)


@pytest.mark.parametrize("bowl_height", [None, 0.44])
def test_gravity_roll_counts_the_centre_plate_rocking_at_its_lever(wagon, bowl_height):
    """Elastic nests, no twist, a constant roll moment d0 and the car body's gravitational roll
    stiffness K_g: each bogie takes T = D / 2, the nests roll by ρ = T / (2 k y_n²), the plate
    (whole rim bearing) by β = T / k_b, and the mass centre shifts by (ρ + λ β)(z_c − z_n), so
    D = d0 / (1 − K_g (1 / (2 k y_n²) + λ / k_b) / 2), λ = (z_c − z_cb) / (z_c − z_n); a plate
    at the nests' height (λ = 1) rolls the mass centre with the whole bolster roll."""
    if bowl_height is not None:
        wagon = wagon.replace(centre_bowl_height=bowl_height)
    n = 200
    d0, load = 2.0e4, np.full(n, 4.0e5)
    cb, zn = wagon.carbody, wagon.bolster.z
    k_grav = cb.mass * wagon.gravity * (cb.z - zn)
    lam = (cb.z - wagon.centre_bowl_height) / (cb.z - zn)
    assert warp.bowl_lever(wagon) == pytest.approx(lam, rel=1e-15)
    assert lam == pytest.approx(1.0 if bowl_height is not None else 1.28 / 1.54, rel=1e-12)
    _w, d = warp.nest_warp(np.zeros((n, 4)), np.full(n, d0), nest_sum_1=2 * load,
                           nest_sum_2=2 * load, bowl_load_1=load, bowl_load_2=load, wagon=wagon,
                           wedges=warp.ELASTIC_NEST, gravity_roll_stiffness=k_grav)
    compliance = 1.0 / (2 * nest.nest_stiffness(wagon) * wagon.sideframe_y ** 2) \
        + lam / warp.bowl_roll_stiffness(wagon)
    assert d[-1] == pytest.approx(d0 / (1.0 - 0.5 * k_grav * compliance), rel=1e-9)


def test_centre_plate_above_the_mass_centre_is_refused(wagon):
    with pytest.raises(ScenarioError, match="wagon.centre_bowl_height"):
        warp.bowl_lever(wagon.replace(centre_bowl_height=2.5))


def _lifted_front_wheelset(wagon, unilateral):
    """Accelerations of the 28-DoF model in a state where bogie 1's front wheelset hangs 5 mm
    below its sideframes (its pads open: the empty pad is compressed 0.18 mm, the loaded
    1.2 mm) over rails 10 mm down (its wheels lifted); everything else static, at rest."""
    p = bogie.parameters(wagon, V, unilateral=unilateral)
    q, qd = np.zeros(bogie.NDOF), np.zeros(bogie.NDOF)
    q[7] = -5e-3                        # front wheelset (DoFs 6-9: v, w, φ, ψ) down
    u = np.zeros(bogie.N_IN)
    u[:4] = wagon.static_nest_load
    u[8:10] = -10e-3                    # the rails under the front wheelset
    acc, rec = np.zeros(bogie.NDOF), np.zeros(bogie.N_REC)
    bogie.accelerations(q, qd, u, p, acc, rec)
    return acc, rec


@pytest.mark.parametrize("load", ["loaded", "empty"])
def test_a_lifted_axlebox_hangs_free_with_compression_only_pads(load):
    """A wheelset off its rails and with its pads open is a free body: wheel loads and pad
    forces 0, its acceleration gravity's alone (0, −g, 0, 0). The paper's linear primary
    instead pulls it up (negative pad forces)."""
    wagon = WagonParameters(load=load)
    acc, rec = _lifted_front_wheelset(wagon, True)
    np.testing.assert_array_equal(rec[bogie.REC_PS_Z][:2], 0.0)
    np.testing.assert_array_equal(rec[bogie.REC_WR_Z][:2], 0.0)
    np.testing.assert_allclose(acc[6:10], [0.0, -wagon.gravity, 0.0, 0.0], rtol=1e-12,
                               atol=1e-12)
    linear, rec_lin = _lifted_front_wheelset(wagon, False)
    assert np.all(rec_lin[bogie.REC_PS_Z][:2] < -0.1 * wagon.static_primary_load)
    assert linear[7] > 10 * wagon.gravity


@pytest.mark.parametrize("integrator", ["rk4", "zhai", "newmark"])
def test_dropped_bogies_fly_ballistically_with_compression_only_pads(integrator):
    """Every rail 0.1 m down and the nests asked to pull (−10 kN) from the static state at
    rest: the preloaded pads push sideframes and wheelsets apart until they open, then every
    body flies on gravity alone (no wheel touches the rails in the 60 ms), so between 30 and
    60 ms each vertical velocity falls by exactly g Δt, pad forces and wheel loads are 0. The
    linear primary keeps the bodies bouncing on the pads, which pull."""
    wagon = WagonParameters(load="empty")
    dt = 1e-3
    x_in = np.zeros((61, bogie.N_IN))
    x_in[:, :4] = -10e3
    x_in[:, 8:] = -0.1
    p = bogie.parameters(wagon, V, unilateral=True)
    vertical = [1, 4, 15, 18, 7, 11, 21, 25]           # sideframes' and wheelsets' w
    states = []
    for n in (31, 61):
        if integrator == "rk4":
            rec, q, v = integration.rk4_substeps(bogie.accelerations, x_in[:n], 3, dt, p,
                                                 np.zeros(bogie.NDOF), bogie.N_REC)
        elif integrator == "zhai":
            rec, q, v = integration.zhai_substeps(bogie.accelerations, x_in[:n], 29, dt, p,
                                                  np.zeros(bogie.NDOF), bogie.ZHAI_PSI,
                                                  bogie.ZHAI_PHI, bogie.N_REC, False)
        else:
            rec, q, v, _ = bogie.solve_newmark(x_in[:n], 4, dt, p, 1e-13, 20)
        states.append(v)
    np.testing.assert_array_equal(rec[30:, bogie.REC_PS_Z], 0.0)
    np.testing.assert_array_equal(rec[:, bogie.REC_WR_Z], 0.0)
    np.testing.assert_allclose(states[1][vertical] - states[0][vertical], -wagon.gravity * 0.03,
                               rtol=1e-9)
    linear, _ = bogie.simulate_bogies(x_in, dt, wagon, V, integrator)
    assert linear[30:, bogie.REC_PS_Z].min() < -1e3
