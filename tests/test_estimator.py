"""The steady-state Kalman filter and RTS smoother on linear systems with known answers."""
import math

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


def test_undetectable_model_is_refused():
    # an unstable mode that is not measured has no steady state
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
