"""The inverse's compiled kernels against independent implementations: the Zhai sub-stepping
loop, the warp's root search and table interpolation, the cached zero-phase filters (all
columns in one pass against scipy channel by channel), the fixed-gain Kalman recursions and
the sideframe/wheelset Newton–Euler."""
import math

import numpy as np
import pytest
from numba import njit
from scipy import signal as sps

from inverse import equilibrium, estimator, integration, warp
from inverse.inputs import detrend_linear
from scenarios import channels as ch
from scenarios.wagon import WagonParameters

OMEGA = 2 * math.pi * 7.0          # the test oscillator's natural frequency [rad/s]


@njit
def _oscillator(q, v, u, p, acc, rec):
    """A unit mass on a spring ω² driven by the input force u[0]; records the spring force."""
    acc[0] = u[0] - p[0] * q[0]
    rec[0] = -p[0] * q[0]


def _zhai_by_hand(force, n, nsub, dt, k):
    """Zhai's formulas written out for one degree of freedom under a constant force."""
    h = dt / nsub
    q = v = a_prev = 0.0
    a = force - k * q
    out = [-k * q]
    for i in range(n - 1):
        for m in range(nsub):
            psi = 0.0 if (i == 0 and m == 0) else 0.5
            q, v = (q + h * v + (0.5 + psi) * h * h * a - psi * h * h * a_prev,
                    v + (1 + psi) * h * a - psi * h * a_prev)
            a_prev = a
            a = force - k * q
        out.append(-k * q)
    return np.array(out)


@pytest.mark.parametrize("exact", [False, True])
def test_zhai_substeps_equals_the_formulas_and_converges_to_the_exact_response(exact):
    dt, nsub, n, force = 1e-3, 7, 400, 3.0
    k = OMEGA ** 2
    t = np.arange(n) * dt
    x_in = np.full((n, 1), force)
    out, _, _ = integration.zhai_substeps(_oscillator, x_in, nsub, dt, np.array([k]),
                                          np.zeros(1), 0.5, 0.5, 1, exact)
    np.testing.assert_allclose(out[:, 0], _zhai_by_hand(force, n, nsub, dt, k), rtol=1e-12,
                               atol=1e-12)
    # a step force on a spring at rest: q = F (1 − cos ωt) / ω²
    spring = -force * (1 - np.cos(OMEGA * t))
    assert np.max(np.abs(out[:, 0] - spring)) < 1e-4 * force


@njit
def _damped(q, v, u, p, acc, rec):
    """A unit mass on a spring ω² and a damper 2σ driven by the input force u[0]."""
    acc[0] = u[0] - p[0] * q[0] - p[1] * v[0]
    rec[0] = q[0]
    rec[1] = v[0]


def _damped_step_response(t, force, k, c):
    """q(t) of a unit mass on k and c from rest under a constant force switched on at t = 0."""
    omega = math.sqrt(k)
    zeta = c / (2 * omega)
    wd = omega * math.sqrt(1 - zeta ** 2)
    return force / k * (1 - np.exp(-zeta * omega * t)
                        * (np.cos(wd * t) + zeta * omega / wd * np.sin(wd * t)))


def test_rk4_substeps_is_fourth_order_on_a_damped_oscillator():
    """A damped unit oscillator under a constant force (exact between samples): the error
    against the analytic response falls by 2⁴ when the step halves."""
    k, c, force = OMEGA ** 2, 0.1 * OMEGA, 3.0
    errors = []
    for dt in (0.02, 0.01, 0.005):                  # h ω = 0.88, 0.44, 0.22
        n = int(round(0.6 / dt)) + 1
        out, _, _ = integration.rk4_substeps(_damped, np.full((n, 1), force), 1, dt,
                                             np.array([k, c]), np.zeros(1), 2)
        t = np.arange(n) * dt
        errors.append(np.max(np.abs(out[:, 0] - _damped_step_response(t, force, k, c))))
    assert errors[0] / errors[1] > 12 and errors[1] / errors[2] > 12
    # sub-steps land on the samples: 4 steps of 5e-3 s per 0.02 s sample give the 5e-3 s answer
    sub, _, _ = integration.rk4_substeps(_damped, np.full((31, 1), force), 4, 0.02,
                                         np.array([k, c]), np.zeros(1), 2)
    np.testing.assert_allclose(sub, out[::4], rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("h_sigma, stable", [(integration.RK4_REACH, True), (2.9, False)])
def test_rk4_substeps_is_stable_on_a_stiff_decay_within_its_reach(h_sigma, stable):
    """A fast real decay σ (the creep damping of a wheelset at low speed) under a constant
    force: the velocity settles at F/σ for h σ up to integration.RK4_REACH, and grows beyond
    the method's real-axis limit 2.785."""
    dt, force = 1e-3, 2.0
    sigma = h_sigma / dt
    out, _, v = integration.rk4_substeps(_damped, np.full((300, 1), force), 1, dt,
                                         np.array([0.0, sigma]), np.zeros(1), 2)
    settled = abs(v[0] - force / sigma) < 1e-9 * force / sigma
    assert settled == stable
    if not stable:
        assert abs(out[-1, 1]) > 1e3 * force / sigma


def test_input_interpolation_is_exact_for_a_ramp_between_samples():
    x = np.column_stack([np.arange(10.0), 2.0 - 0.5 * np.arange(10.0)])
    u = np.empty(2)
    for pos in (1.0, 1.25, 4.5, 7.999):
        integration.interp_rows(x, pos, u)
        np.testing.assert_allclose(u, [pos, 2.0 - 0.5 * pos], rtol=1e-14)


def _root(g, lo, hi, guess, slope):
    state = warp._root_start(lo, hi, guess, slope)
    evaluations = 0
    while state[warp._RS_DONE] == 0.0:
        state = warp._root_step(state, g(state[warp._RS_X]))
        evaluations += 1
    return state[warp._RS_X], evaluations


@pytest.mark.parametrize("root", [-3.7, 0.0, 1e-9, 2.5, 41.0])
def test_root_search_finds_kinked_and_smooth_roots_to_round_off(root):
    """A piecewise-linear function with a kink (stiff stick, soft slide), and a cubic."""
    def kinked(x):
        return np.where(x < root + 1.0, 1000.0 * (x - root), 1000.0 + (x - root - 1.0))

    x, evals = _root(lambda x: float(kinked(x)), -100.0, 100.0, root + 30.0, 1.0)
    assert x == pytest.approx(root, abs=4e-15 * max(1.0, abs(root)))
    assert evals < 20
    x, _ = _root(lambda x: (x - root) ** 3 + (x - root), -100.0, 100.0, 0.3, 1.0)
    assert x == pytest.approx(root, abs=1e-14 * max(1.0, abs(root)))


def test_root_search_bisects_where_the_secant_would_leave_the_bracket():
    """A step function seen through its bracket: the secant overshoots, bisection holds."""
    x, _ = _root(lambda x: -1.0 if x < 0.3 else 1.0, 0.0, 1.0, 0.9, 1e-6)
    assert x == pytest.approx(0.3, abs=1e-15)


def test_warp_roots_equal_a_plain_bisection_of_the_same_compatibility(wagon):
    """The warp's per-sample T_1 against the code this search replaced: 64 halvings of the
    bracket, on a twist that comes and goes (the wedges stick, slide and lock) under a rolling
    car body, bowls light enough for the bolsters to reach the side bearers."""
    n = 150
    shape = np.sin(np.linspace(0, math.pi, n)) ** 2
    twist = 0.02 * shape
    z = np.zeros((n, 4))
    z[:, 0], z[:, 1] = 0.5 * twist, -0.5 * twist
    roll = 4e4 * np.sin(np.linspace(0, 6 * math.pi, n))
    s = np.full(n, 2 * wagon.static_nest_load)
    bowl = np.full(n, 0.4 * wagon.static_nest_load)
    w, d = warp.nest_warp(z, roll, nest_sum_1=s, nest_sum_2=s, bowl_load_1=bowl,
                          bowl_load_2=bowl, wagon=wagon,
                          wedges=warp.wedge_law(wagon))
    yn, k = wagon.sideframe_y, warp.nest_stiffness(wagon)
    par = (yn, wagon.static_nest_load, k, wagon.wedge_sticking_stiffness,
           warp.wedge_law(wagon), wagon.centre_bowl_stiffness, wagon.centre_bowl_radius,
           wagon.side_bearer_clearance / wagon.side_bearer_y,
           wagon.side_bearer_stiffness * wagon.side_bearer_y ** 2, warp._RING_G, warp._RING_RHO)
    c, f = np.zeros(4), np.zeros(4)
    reached_bearers = False
    for i in range(n):
        span = abs(d[i]) + 2 * k * yn * yn * (twist[i] / (2 * yn)
                                              + warp.WARP_BRACKET_TWIST_RAD) + 1.0
        lo, hi = -span, span
        for _ in range(64):
            mid = 0.5 * (lo + hi)
            if warp._compatibility(mid, d[i], s[i], s[i], bowl[i], bowl[i], c, f,
                                   *par) > twist[i] / (2 * yn):
                hi = mid
            else:
                lo = mid
        t1 = 0.5 * (lo + hi)
        assert (2 * t1 - d[i]) / yn == pytest.approx(w[i], rel=1e-12, abs=1e-6)
        for m, fm in enumerate((0.5 * (s[i] + t1 / yn), 0.5 * (s[i] - t1 / yn),
                                0.5 * (s[i] + (d[i] - t1) / yn),
                                0.5 * (s[i] - (d[i] - t1) / yn))):
            c[m], f[m] = warp._nest_compression(fm, c[m], f[m], *par[1:5])
        beta = abs(warp._bolster_roll(t1, bowl[i], *par[5:]))
        reached_bearers |= beta > par[7]
    assert reached_bearers


@pytest.mark.parametrize("direction", [1.0, -1.0])
def test_monotonic_table_interpolation_equals_numpy(direction):
    xs = np.cumsum(np.random.default_rng(1).uniform(0.1, 1.0, 50))
    ys = np.sin(xs)
    if direction < 0:
        xs = xs[::-1].copy()
        ys = ys[::-1].copy()
    order = np.argsort(xs)
    for x in np.linspace(xs.min() - 1, xs.max() + 1, 97):
        expect = np.interp(x, xs[order], ys[order])
        assert warp._interp_monotonic(x, xs, ys, direction) == pytest.approx(expect, rel=1e-12,
                                                                            abs=1e-12)


def test_cached_highpass_equals_scipy_filtfilt():
    rng = np.random.default_rng(2)
    x = np.cumsum(rng.standard_normal(3000))
    sos, zi = integration._butterworth(2, 0.01, "highpass")
    np.testing.assert_array_equal(integration._filtfilt(sos, zi, x),
                                  sps.sosfiltfilt(sps.butter(2, 0.01, btype="highpass",
                                                             output="sos"), x, padtype=None))



def _records(n=3000, k=5, seed=3):
    """k random-walk records with a trend and an offset each (n, k)."""
    rng = np.random.default_rng(seed)
    t = np.arange(n)[:, None]
    return np.cumsum(rng.standard_normal((n, k)), axis=0) + 0.01 * t * rng.standard_normal(k)


@pytest.mark.parametrize("btype,padtype", [("lowpass", "even"), ("highpass", "odd")])
def test_zero_phase_of_all_columns_equals_scipy_channel_by_channel(btype, padtype):
    x = _records()
    y = integration.zero_phase(x, 1e-3, 25.0, 2, btype, padtype)
    sos = sps.butter(2, 25.0 / 500.0, btype=btype, output="sos")
    for m in range(x.shape[1]):
        np.testing.assert_allclose(y[:, m], sps.sosfiltfilt(sos, x[:, m], padtype=padtype),
                                   rtol=0, atol=1e-12 * np.max(np.abs(x[:, m])))
    np.testing.assert_array_equal(integration.lowpass(x, 1e-3, 25.0),
                                  integration.zero_phase(x, 1e-3, 25.0))


def test_drift_filters_of_all_columns_equal_the_per_channel_ones():
    # equal to round-off (a line fit of all columns at once sums in another order; the
    # double integral's high-passes amplify it to ~1e-11 of the record)
    x = _records()
    hp = integration.highpass(x, 1e-3, 0.4)
    u, v = integration.double_integrate(x, 1e-3, 0.4)
    for m in range(x.shape[1]):
        np.testing.assert_allclose(hp[:, m], integration.highpass(x[:, m], 1e-3, 0.4),
                                   rtol=0, atol=1e-10 * np.max(np.abs(x[:, m])))
        um, vm = integration.double_integrate(x[:, m], 1e-3, 0.4)
        np.testing.assert_allclose(u[:, m], um, rtol=0, atol=1e-10 * np.max(np.abs(um)))
        np.testing.assert_allclose(v[:, m], vm, rtol=0, atol=1e-10 * np.max(np.abs(vm)))
    u0, _ = integration.double_integrate(x, 1e-3, None)
    np.testing.assert_array_equal(u0[:, 2], integration.double_integrate(x[:, 2], 1e-3,
                                                                         None)[0])


def test_closed_form_detrend_equals_scipy():
    x = _records(n=1001)
    np.testing.assert_allclose(detrend_linear(x), sps.detrend(x, axis=0, type="linear"),
                               rtol=0, atol=1e-9 * np.max(np.abs(x)))


def test_fixed_gain_recursions_equal_the_textbook_filter_and_smoother():
    # a damped oscillator seen through its position and velocity, three records at once
    h, w = 0.01, 2 * math.pi
    A = np.array([[1.0, h], [-w * w * h, 0.98]])
    C = np.array([[1.0, 0.0], [0.0, 1.0]])
    ss = estimator.steady_state(A, C, np.diag([1e-6, 1e-2]), np.diag([1e-3, 1e-2]))
    y = np.random.default_rng(4).standard_normal((300, 2, 3))
    xf = estimator.run_filter(ss, y)
    xs = estimator.run_smoother(ss, xf)
    for b in range(3):
        x = np.zeros(2)
        f = np.empty((300, 2))
        for k in range(300):
            xp = A @ x
            x = xp + ss.K @ (y[k, :, b] - C @ xp)
            f[k] = x
        s = f.copy()
        for k in range(298, -1, -1):
            s[k] = f[k] + ss.G @ (s[k + 1] - A @ f[k])
        np.testing.assert_allclose(xf[:, :, b], f, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(xs[:, :, b], s, rtol=1e-12, atol=1e-12)
    # only some states stored: the same numbers, in the order asked for
    np.testing.assert_array_equal(estimator.run_smoother(ss, xf, states=[1, 0]), xs[:, ::-1])
    np.testing.assert_array_equal(estimator.run_smoother(ss, xf[:, :, 0], states=[0]),
                                  xs[:, :1, 0])


def test_compiled_equilibrium_equals_the_equations_by_hand():
    wagon = WagonParameters()
    rng = np.random.default_rng(5)
    n = 7
    fz, asz, aab = (rng.normal(1e5, 1e4, (n, 4)), rng.normal(0, 3, (n, 4)),
                    rng.normal(0, 5, (n, 8)))
    fy, asy, zab = (rng.normal(0, 1e4, (n, 4)), rng.normal(0, 1, (n, 4)),
                    rng.normal(0, 1e-3, (n, 8)))
    out = equilibrium.bogie_equilibrium(fz, asz, aab, wagon, fy, asy, zab)
    sf, ws, g = wagon.sideframe, wagon.wheelset, wagon.gravity
    lw, yp, bc = wagon.half_wheelbase, wagon.sideframe_y, wagon.contact_half_distance
    # wheelset 1 (w1l, w1r) under nests b1l (front wheel w1l) and b1r (front wheel w1r)
    assert ch.NEST_WHEEL_INDEX[0] == (0, 2) and ch.NEST_WHEEL_INDEX[1] == (1, 3)
    ps_l = 0.5 * (fz[:, 0] + sf.mass * (asz[:, 0] + g)) + sf.iyy * (aab[:, 0] - aab[:, 2]) / (
        4 * lw ** 2)
    ps_r = 0.5 * (fz[:, 1] + sf.mass * (asz[:, 1] + g)) + sf.iyy * (aab[:, 1] - aab[:, 3]) / (
        4 * lw ** 2)
    phi = [(zab[:, 2 * k] - zab[:, 2 * k + 1]) / (2 * yp) for k in range(2)]
    roll = 2 * wagon.primary_roll_stiffness * (0.5 * (phi[0] + phi[1]) - phi[0])
    psy = 0.5 * (fy[:, 0] + sf.mass * asy[:, 0]) + 0.5 * (fy[:, 1] + sf.mass * asy[:, 1])
    creep = psy + ws.mass * 0.5 * (asy[:, 0] + asy[:, 1])
    total = ps_l + ps_r + ws.mass * (0.5 * (aab[:, 0] + aab[:, 1]) + g)
    diff = (ws.ixx * (aab[:, 0] - aab[:, 1]) / (2 * yp) + yp * (ps_l - ps_r)
            - wagon.wheel_radius * creep - roll) / bc
    q_l = 0.5 * (total + diff)
    np.testing.assert_allclose(out["ps_z"][:, 0], ps_l, rtol=1e-12)
    np.testing.assert_allclose(out["ps_z"][:, 1], ps_r, rtol=1e-12)
    np.testing.assert_allclose(out["wr_z"][:, 0], q_l, rtol=1e-12)
    # the rails' whole lateral force (the balance's) less the tread's tilt of the two normal
    # forces, shared equally, plus this wheel's tilt: ½ (ΣF_y − λ (Q_l + Q_r))
    np.testing.assert_allclose(out["wr_y"][:, 0], 0.5 * (creep - wagon.conicity * total),
                               rtol=1e-9, atol=1e-6)
    # the wheelset's own lateral acceleration given: in its balance instead of its sideframes'
    ay = rng.normal(0, 2, (n, 4))
    own = equilibrium.bogie_equilibrium(fz, asz, aab, wagon, fy, asy, zab, wheelset_y=ay)
    creep = psy + ws.mass * ay[:, 0]
    diff = (ws.ixx * (aab[:, 0] - aab[:, 1]) / (2 * yp) + yp * (ps_l - ps_r)
            - wagon.wheel_radius * creep - roll) / bc
    np.testing.assert_allclose(own["wr_z"][:, 0], 0.5 * (total + diff), rtol=1e-12)
    np.testing.assert_allclose(own["wr_y"][:, 0] + own["wr_y"][:, 1], creep, rtol=1e-9,
                               atol=1e-6)
    # and without lateral signals it is the wheelset's whole lateral force
    alone = equilibrium.bogie_equilibrium(fz, asz, aab, wagon, axlebox_z=zab, wheelset_y=ay)
    diff = (ws.ixx * (aab[:, 0] - aab[:, 1]) / (2 * yp) + yp * (ps_l - ps_r)
            - wagon.wheel_radius * ws.mass * ay[:, 0] - roll) / bc
    np.testing.assert_allclose(alone["wr_z"][:, 0], 0.5 * (total + diff), rtol=1e-12)
    plain = equilibrium.bogie_equilibrium(fz, asz, aab, wagon)
    assert set(plain) == {"ps_z", "wr_z"}
    np.testing.assert_allclose(plain["ps_z"], out["ps_z"], rtol=1e-12)


def test_likelihood_of_two_state_filters_equals_the_general_loop():
    # an integrated random walk's filter, and the same with a third state it never sees:
    # the register loop of d = 2 and the general loop of d = 3 give the same innovations
    dt = 1e-3
    A = np.array([[1.0, dt], [0.0, 1.0]])
    ss = estimator.steady_state(A, [[1.0, 0.0]], 1e4 * np.array([[dt ** 3 / 3, dt ** 2 / 2],
                                                                 [dt ** 2 / 2, dt]]), [[1.0]])
    A3 = np.zeros((3, 3))
    A3[:2, :2], A3[2, 2] = A, 0.5
    big = estimator.SteadyState(A3, np.array([[1.0, 0.0, 0.0]]), None, ss.R,
                                np.vstack([ss.K, [[0.0]]]), np.pad(ss.P_pred, (0, 1)), None,
                                None, None)
    y = np.cumsum(np.random.default_rng(6).standard_normal((2000, 3)), axis=0)
    two = estimator.innovation_log_likelihood([ss], y, np.ones(3), skip=10)
    three = estimator.innovation_log_likelihood([big], y, np.ones(3), skip=10)
    np.testing.assert_allclose(two, three, rtol=1e-12)
    x = estimator.run_filter(ss, y[:, None, :])          # the innovations by hand
    e = y[10:] - (x[9:-1, 0, :] + dt * x[9:-1, 1, :])
    s = float((ss.C @ ss.P_pred @ ss.C.T)[0, 0]) + 1.0
    np.testing.assert_allclose(two[0], -0.5 * (1990 * np.log(s) + np.sum(e ** 2, axis=0) / s),
                               rtol=1e-9)
