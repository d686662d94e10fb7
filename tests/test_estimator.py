"""The steady-state Kalman filter and RTS smoother on linear systems with known answers."""
import math
import warnings

import numpy as np
import pytest

from inverse import estimator
from scenarios.errors import ScenarioError


def test_random_walk_gain_is_the_closed_form():
    # x+ = x + w (var q), y = x + v (var r): P = (q + sqrt(q^2 + 4 q r)) / 2, K = P / (P + r)
    q, r = 0.3, 2.0
    ss = estimator.steady_state([[1.0]], [[1.0]], [[q]], [[r]])
    p = 0.5 * (q + math.sqrt(q * q + 4 * q * r))
    assert ss.P_pred[0, 0] == pytest.approx(p, rel=1e-10)
    assert ss.K[0, 0] == pytest.approx(p / (p + r), rel=1e-10)
    assert ss.P_filt[0, 0] == pytest.approx(p * r / (p + r), rel=1e-10)
    # smoother: G = Pf / P; Ps = Pf + G^2 (Ps - P)  =>  Ps = (Pf - G^2 P) / (1 - G^2)
    pf = p * r / (p + r)
    g = pf / p
    assert ss.G[0, 0] == pytest.approx(g, rel=1e-10)
    assert ss.P_smooth[0, 0] == pytest.approx((pf - g * g * p) / (1 - g * g), rel=1e-10)


def _simulate(ss, n, rng):
    dim, m = ss.A.shape[0], ss.C.shape[0]
    lq, lr = np.linalg.cholesky(ss.Q + 1e-15 * np.eye(dim)), np.linalg.cholesky(ss.R)
    x = np.zeros((n, dim))
    for k in range(1, n):
        x[k] = ss.A @ x[k - 1] + lq @ rng.standard_normal(dim)
    y = x @ ss.C.T + rng.standard_normal((n, m)) @ lr.T
    return x, y


def test_smoother_beats_filter_and_both_match_their_covariance():
    # a damped oscillator (position, velocity) seen through its position
    h, w, z = 0.01, 2 * math.pi, 0.1
    A = np.array([[1.0, h], [-w * w * h, 1.0 - 2 * z * w * h]])
    ss = estimator.steady_state(A, [[1.0, 0.0]], np.diag([1e-6, 1e-2]), [[1e-3]])
    x, y = _simulate(ss, 40_000, np.random.default_rng(1))
    xf = estimator.run_filter(ss, y)
    xs = estimator.run_smoother(ss, xf)
    ef = np.mean((xf[1000:] - x[1000:]) ** 2, axis=0)
    es = np.mean((xs[1000:-1000] - x[1000:-1000]) ** 2, axis=0)
    assert np.all(es < 0.8 * ef)
    # the empirical error variances agree with the Riccati / Lyapunov covariances
    assert ef == pytest.approx(np.diag(ss.P_filt), rel=0.1)
    assert es == pytest.approx(np.diag(ss.P_smooth), rel=0.1)


def test_filter_is_causal_and_batched():
    ss = estimator.steady_state([[1.0]], [[1.0]], [[0.1]], [[1.0]])
    y = np.random.default_rng(0).standard_normal((200, 1, 3))
    xf = estimator.run_filter(ss, y)
    y2 = y.copy()
    y2[150:] += 5.0
    xf2 = estimator.run_filter(ss, y2)
    assert np.array_equal(xf[:150], xf2[:150])
    assert not np.allclose(xf[150:], xf2[150:])
    assert np.allclose(estimator.run_filter(ss, y[:, :, 1]), xf[:, :, 1])


@pytest.mark.parametrize("dense", [False, True])
def test_two_state_passes_are_the_general_passes_number_for_number(dense):
    """The written-out passes of a two-state model with one measurement (step 1's integrated
    random walk; a full transition too) give the general sparse passes' numbers exactly."""
    h = 1e-3
    A = (np.array([[0.999, h], [-0.4, 0.998]]) if dense else np.array([[1.0, h], [0.0, 1.0]]))
    ss = estimator.steady_state(A, [[1.0, 0.0]], np.diag([1e-7, 1e-3]), [[1e-2]])
    y = np.random.default_rng(3).standard_normal((5000, 1, 3))
    general = np.empty((5000, 2, 3))
    estimator._filter_pass(*estimator._sparse(ss.A), np.ascontiguousarray(ss.C),
                           np.ascontiguousarray(ss.K), y, general)
    xf = estimator.run_filter(ss, y)
    assert np.array_equal(xf, general)
    for keep in ([0], [1, 0]):
        k = np.array(keep, dtype=np.int64)
        smoothed = np.empty((5000, len(keep), 3))
        estimator._smoother_pass(*estimator._sparse(ss.A), np.ascontiguousarray(ss.G), xf, k,
                                 smoothed)
        assert np.array_equal(estimator.run_smoother(ss, xf, states=keep), smoothed)


def test_undetectable_model_is_refused():
    # an unstable mode that is not measured has no steady state: one clear error, and no
    # numpy overflow warnings from the diverging Riccati iterates before it
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ScenarioError, match="estimator model"):
            estimator.steady_state(np.diag([1.1, 0.5]), [[0.0, 1.0]], np.eye(2), [[1.0]])


def test_doubling_agrees_with_the_schur_solver():
    rng = np.random.default_rng(3)
    A = np.diag([0.99, 0.9, 0.5]) + 0.05 * rng.standard_normal((3, 3))
    C = rng.standard_normal((2, 3))
    Q, R = np.diag([1.0, 0.1, 0.01]), np.diag([0.5, 2.0])
    from scipy import linalg

    ref = linalg.solve_discrete_are(A.T, C.T, Q, R)
    assert np.allclose(estimator.riccati_doubling(A, C, Q, R), ref, rtol=1e-8, atol=1e-10)


def _prior_spectrum(omega, component, track_class, speed, lmin, lmax):
    """The FRA spectrum the track prior stands for (independent of its state-space form): the
    vertical's Ω² made Ω² + Ω_0², both times the rail band's roll-off (ω_u / (jω + ω_u))²."""
    from scenarios import fra

    s = fra.fra_psd(omega, track_class, component)
    if component == "vertical":
        w0 = 2 * math.pi / lmax
        s = s * omega ** 2 / (omega ** 2 + w0 ** 2)
    wu = 2 * math.pi * speed / lmin
    return s * (wu ** 2 / ((speed * omega) ** 2 + wu ** 2)) ** 2


def _prior_variance(component, speed, lmin, lmax):
    from scipy import integrate

    return sum(integrate.quad(_prior_spectrum, lo, hi, args=(component, 3, speed, lmin, lmax),
                              limit=400)[0]
               for lo, hi in ((0.0, 0.1), (0.1, 10.0), (10.0, np.inf)))


@pytest.mark.parametrize("component", ["crosslevel", "vertical"])
@pytest.mark.parametrize("speed", [2.8, 22.0])
def test_track_prior_variance_is_the_spectrum_integral(component, speed):
    from scipy import linalg

    from inverse import kalman

    lmin, lmax = 1.5, 40.0
    A, Q, C, scale = kalman._height_model(1e-3, speed, component, 3, lmax, lmin)
    # stationary variance of the sampled model's height state
    var = linalg.solve_discrete_lyapunov(A, Q)[0, 0] * scale[0] ** 2
    assert var == pytest.approx(_prior_variance(component, speed, lmin, lmax), rel=1e-4)


def test_track_prior_reverts_where_the_data_carry_nothing():
    from inverse import kalman

    dt, v, n = 1e-3, 5.0, 60_000
    t = np.arange(n) * dt
    rng = np.random.default_rng(2)
    sigma = 0.05
    lmax = 40.0
    # a 5 mm cross level at 2 Hz, well above the noise in acceleration (0.79 m/s^2)
    cross = 0.005 * np.sin(2 * math.pi * 2.0 * t)
    acc_cross = -(2 * math.pi * 2.0) ** 2 * cross
    acc = np.column_stack([0.5 * acc_cross, -0.5 * acc_cross]) + sigma * rng.standard_normal((n, 2))
    est = kalman.HeightEstimator(dt, v, acc, sigma, 3, lmax, online=False)
    z = est.heights(acc)
    mid = slice(5000, n - 5000)
    got = (z[:, 0] - z[:, 1])[mid]
    basis = np.sin(2 * math.pi * 2.0 * t[mid])
    assert (got @ basis) / (basis @ basis) == pytest.approx(0.005, rel=0.02)
    # what remains is the low-frequency cross level the noise hides: within its error std
    assert np.std(got - cross[mid]) <= 1.5 * est.crosslevel_std
    # noise alone: the estimate stays near level track and its error std is the prior's
    noise = sigma * rng.standard_normal((n, 2))
    est0 = kalman.HeightEstimator(dt, v, noise, 1e3 * sigma, 3, lmax, online=False)
    prior = math.sqrt(_prior_variance("crosslevel", v, 1.5, lmax))
    assert est0.crosslevel_std == pytest.approx(prior, rel=0.02)
    z0 = est0.heights(noise)
    assert np.std(z0[:, 0] - z0[:, 1]) < 0.05 * prior


def _prior_cross_level_acc(dt, v, n, seed, level=1.0):
    """A cross level drawn from the track prior's own model (:func:`_height_model`): its
    height and its acceleration (n,), the spectrum scaled by ``level``."""
    from inverse import kalman

    A, Q, C, scale = kalman._height_model(dt, v, "crosslevel", 3, 40.0, 1.5)
    w = np.random.default_rng(seed).multivariate_normal(np.zeros(4), Q, size=n)
    x = np.zeros(4)
    h, a = np.empty(n), np.empty(n)
    for k in range(n):
        x = A @ x + w[k]
        h[k], a[k] = scale[0] * x[0], (C @ x)[0]
    return math.sqrt(level) * h, math.sqrt(level) * a


def _pair(acc_cross, drift, seed):
    """Left/right accelerations of a cross level with each sensor's own drift of RMS
    ``drift`` at 0.05 Hz (the sensor model's)."""
    from scenarios.sensors import _coloured

    rng = np.random.default_rng(seed)
    n = len(acc_cross)
    d = [drift * _coloured(rng, n, 1e3, 0.05) for _ in range(2)]
    return np.column_stack([0.5 * acc_cross + d[0], -0.5 * acc_cross + d[1]])


@pytest.mark.parametrize("level", [0.1, 1.0, 10.0])
def test_drift_fit_finds_none_on_track_of_any_roughness(level):
    """A track smoother or rougher than its class is no drift (at most the grid's least,
    0.001 m/s², of no consequence: a 20th of the drift the suite's row adds): the track's
    level is fitted with it."""
    from inverse import kalman

    dt, v, n = 1e-3, 10 / 3.6, 150_000
    _, a = _prior_cross_level_acc(dt, v, n, seed=4, level=level)
    acc = _pair(a, 0.0, seed=5)
    assert kalman.HeightEstimator.fit_drift(acc, dt, v, 1e-4, 3, 40.0) <= 0.001


@pytest.mark.parametrize("drift", [0.005, 0.02, 0.05])
def test_drift_fit_finds_the_sensors_drift(drift):
    from inverse import kalman

    dt, v, n = 1e-3, 10 / 3.6, 150_000
    _, a = _prior_cross_level_acc(dt, v, n, seed=4)
    got = kalman.HeightEstimator.fit_drift(_pair(a, drift, seed=6), dt, v, 1e-4, 3, 40.0)
    grid = kalman.DRIFT_GRID_M_S2
    i = grid.index(drift)
    assert got in grid[i - 1:i + 2]          # the drift's value or a neighbour on the grid


def test_drift_fit_on_short_or_fast_records_is_none():
    """Fewer than DRIFT_FIT_BINS bins below the fit's band: the record's straight line is all a
    drift can be, and the fit makes none."""
    from inverse import kalman

    dt, v = 1e-3, 80 / 3.6
    _, a = _prior_cross_level_acc(dt, v, 1_500, seed=4)     # 1.5 s: 3 bins below 2.2 Hz
    assert kalman.HeightEstimator.fit_drift(_pair(a, 0.05, seed=6), dt, v, 1e-4, 3,
                                            40.0) == 0.0


def test_heights_with_the_drift_state_stay_within_their_error_std():
    """A 0.02 m/s² drift at 10 km/h: integrated twice as track it puts the cross level
    decimetres off; with the drift as a state the error stays within its (wider) std."""
    from inverse import kalman

    dt, v, n = 1e-3, 10 / 3.6, 150_000
    h, a = _prior_cross_level_acc(dt, v, n, seed=4)
    acc = _pair(a, 0.02, seed=6)
    mid = slice(10_000, n - 10_000)
    errors = {}
    for drift in (0.0, 0.02):
        est = kalman.HeightEstimator(dt, v, acc, 1e-4, 3, 40.0, online=False, drift_rms=drift)
        z = est.heights(acc)
        errors[drift] = (np.std((z[:, 0] - z[:, 1] - h)[mid]), est.crosslevel_std)
    err, std = errors[0.02]
    assert err <= 1.5 * std
    assert errors[0.0][0] > 3 * err           # the drift taken for track
    assert std > errors[0.0][1]               # and the band carries the drift


def test_drift_fit_finds_none_on_a_single_defect():
    """Case 2's shape: a 6 m, 10 mm cosine cross-level dip at 60 km/h in a 4.5 s record. Its
    acceleration's spectrum rises steeply, and the Hann taper leaks a quarter of a bin's power
    into the bin below: against the bare spectrum that read as a 0.01 m/s² drift; against the
    expected (tapered) periodogram it is none."""
    from inverse import kalman

    dt, v, n = 1e-3, 60 / 3.6, 4_500
    t = np.arange(n) * dt
    x = v * (t - 1.5)
    length = 6.0
    inside = (x >= 0) & (x <= length)
    cross = np.where(inside, 0.005 * (1 - np.cos(2 * math.pi * x / length)), 0.0)
    acc_cross = np.gradient(np.gradient(cross, dt), dt)
    # four wheelsets over it (the axleboxes' four pairs), each 1.78 m or more behind the last
    delays = [0, 1780, 10_000, 11_780]                    # mm of the wagon's axle spacing
    acc = np.hstack([np.column_stack([0.5 * c, -0.5 * c]) for c in
                     (np.roll(acc_cross, int(round(d / 1000 / v / dt))) for d in delays)])
    assert kalman.HeightEstimator.fit_drift(acc, dt, v, 1e-4, 3, 40.0) == 0.0
    # the same record with every sensor drifting 0.05 m/s²: seen
    drifting = acc + np.hstack([_pair(0 * acc_cross, 0.05, seed=6 + j) for j in range(4)])
    assert kalman.HeightEstimator.fit_drift(drifting, dt, v, 1e-4, 3, 40.0) > 0.0


def test_expected_periodogram_of_white_noise_is_flat_and_of_a_line_the_kernel():
    from inverse import kalman

    bins = np.arange(1, 20)
    flat = kalman._expected_periodogram(bins, 10.0, lambda g: np.full_like(g, 3.0))
    np.testing.assert_allclose(flat, 3.0, rtol=2e-3)
    # a spectrum at one bin only (a line between grid points is the kernel itself)
    spike = kalman._expected_periodogram(bins, 10.0, lambda g: np.where(
        np.abs(g - 0.5) < 1e-9, 1.0, 0.0))
    assert spike[3] == pytest.approx(spike[5])
    assert spike[3] / spike[4] == pytest.approx(0.25)       # the Hann kernel one bin off
    assert spike[2] == pytest.approx(0.0, abs=1e-12)         # and zero two bins off
