"""Linear-Gaussian state estimation with steady-state gains: Kalman filter and RTS smoother.

The model is the time-invariant discrete system::

    x[k+1] = A x[k] + w[k],   w ~ N(0, Q)
    y[k]   = C x[k] + v[k],   v ~ N(0, R)

For a long record of a time-invariant model the Kalman gain and the Rauch–Tung–Striebel
smoother gain settle within a few time constants; using their limits from the start costs only
a short warm-up and turns both passes into fixed linear recursions (no per-sample matrix
inversion). The limits come from the discrete algebraic Riccati equation
(:func:`scipy.linalg.solve_discrete_are`, a maintained, numerically careful solver; `filterpy`
would add a dependency for a per-sample loop we do not need) and, for the smoother's error
covariance, the discrete Lyapunov equation (:func:`scipy.linalg.solve_discrete_lyapunov`).

The recursions run over many independent channels that share the model at once (the batch axis
of ``y``), compiled with numba.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit
from scipy import linalg

from scenarios.errors import ScenarioError

from .integration import output_array


@dataclass(frozen=True)
class SteadyState:
    """Steady-state quantities of a time-invariant model (all arrays).

    Attributes
    ----------
    A, C, Q, R : the model
    K : gain of the filter, x_f = x_p + K (y − C x_p)
    P_pred : error covariance of the one-step prediction x_p
    P_filt : error covariance of the filtered state x_f
    G : smoother gain, x_s[k] = x_f[k] + G (x_s[k+1] − A x_f[k])
    P_smooth : error covariance of the smoothed state
    """

    A: np.ndarray
    C: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    K: np.ndarray
    P_pred: np.ndarray
    P_filt: np.ndarray
    G: np.ndarray
    P_smooth: np.ndarray


def steady_state(A, C, Q, R) -> SteadyState:
    """Steady-state Kalman and RTS gains and covariances of ``(A, C, Q, R)``.

    Raises :class:`ScenarioError` if the Riccati equation has no stabilising solution (the
    model is not detectable from its measurements or not stabilisable by its noise)."""
    A, C, Q, R = (np.atleast_2d(np.asarray(m, dtype=float)) for m in (A, C, Q, R))
    n = A.shape[0]
    if A.shape != (n, n) or C.shape[1] != n or Q.shape != (n, n) or R.shape != (C.shape[0],) * 2:
        raise ScenarioError(f"estimator model: inconsistent shapes A{A.shape} C{C.shape} "
                            f"Q{Q.shape} R{R.shape}")
    try:
        P = linalg.solve_discrete_are(A.T, C.T, Q, R)
    except (np.linalg.LinAlgError, ValueError):
        # the Schur method gives up on badly scaled models (delay lines of a slow process
        # measured through its second difference): the doubling algorithm does not reorder
        # anything and converges quadratically where a stabilising solution exists
        P = riccati_doubling(A, C, Q, R)
    P = 0.5 * (P + P.T)
    S = C @ P @ C.T + R
    K = linalg.solve(S, C @ P, assume_a="pos").T
    Pf = (np.eye(n) - K @ C) @ P
    if not (np.all(np.isfinite(P)) and
            np.max(np.abs(np.linalg.eigvals((np.eye(n) - K @ C) @ A))) < 1.0):
        raise ScenarioError("estimator model: no stabilising steady-state Kalman gain (the model "
                            "is not detectable from its measurements)")
    Pf = 0.5 * (Pf + Pf.T)
    try:
        G = linalg.solve(P, A @ Pf, assume_a="pos").T
    except (np.linalg.LinAlgError, ValueError):
        # a state known exactly from its past (a delay line measured precisely): P is
        # singular, the pseudo-inverse gives the same smoother on its range
        G = (Pf @ A.T) @ linalg.pinvh(P)
    Ps = linalg.solve_discrete_lyapunov(G, Pf - G @ P @ G.T)
    Ps = 0.5 * (Ps + Ps.T)
    return SteadyState(A, C, Q, R, K, P, Pf, G, Ps)


def riccati_doubling(A, C, Q, R, tol: float = 1e-12, max_iter: int = 100) -> np.ndarray:
    """Prediction covariance of the filter DARE P = A P Aᵀ − A P Cᵀ (C P Cᵀ + R)⁻¹ C P Aᵀ + Q by
    the structured doubling algorithm (Chu, Fan, Lin, Wang 2004)."""
    n = A.shape[0]
    Ak = A.T.copy()
    Gk = C.T @ linalg.solve(R, C)
    Hk = Q.copy()
    eye = np.eye(n)
    # an undetectable model makes the iterates grow without bound: that is detected below and
    # reported as such, so numpy's overflow warnings on the way there say nothing more
    with np.errstate(over="ignore", invalid="ignore"):
        for _ in range(max_iter):
            try:
                W = eye + Gk @ Hk
                WA = linalg.solve(W, Ak)
                WG = linalg.solve(W, Gk)
            except (np.linalg.LinAlgError, ValueError):     # singular, or no longer finite
                break
            H_new = Hk + Ak.T @ Hk @ WA
            Gk = Gk + Ak @ WG @ Ak.T
            Ak = Ak @ WA
            done = np.linalg.norm(H_new - Hk) <= tol * max(1.0, np.linalg.norm(H_new))
            Hk = 0.5 * (H_new + H_new.T)
            if done:
                return Hk
            if not np.all(np.isfinite(Hk)):
                break
    raise ScenarioError("estimator model: no steady-state Kalman gain (the Riccati equation "
                        "did not converge: the model is not detectable from its measurements)")


def _sparse(A: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A's non-zero entries by rows (indptr, indices, values): a delay line's transition is a
    shift, a few entries where a dense product would take dim² per sample."""
    rows, cols = np.nonzero(A)
    indptr = np.searchsorted(rows, np.arange(A.shape[0] + 1)).astype(np.int64)
    return indptr, cols.astype(np.int64), np.ascontiguousarray(A[rows, cols], dtype=float)


@njit(cache=True)
def _sparse_product(indptr, indices, values, x, out):
    """out = A x for A by rows (:func:`_sparse`) and x, out (dim, batch)."""
    nb = x.shape[1]
    for i in range(indptr.shape[0] - 1):
        for b in range(nb):
            out[i, b] = 0.0
        for p in range(indptr[i], indptr[i + 1]):
            a = values[p]
            j = indices[p]
            for b in range(nb):
                out[i, b] += a * x[j, b]


@njit(cache=True)
def _filter_pass(indptr, indices, values, C, K, Y, X):
    """x_f[k] = x_p + K (y[k] − C x_p), x_p = A x_f[k−1], from x_f[−1] = 0, for Y (n, m,
    batch), into X (n, dim, batch): fixed-gain loops (the batch innermost), nothing allocated
    per sample. The caller allocates X (:func:`output_array`)."""
    n, m, nb = Y.shape
    dim = K.shape[0]
    x = np.zeros((dim, nb))
    xp = np.empty((dim, nb))
    e = np.empty((m, nb))
    for k in range(n):
        _sparse_product(indptr, indices, values, x, xp)
        for r in range(m):
            for b in range(nb):
                e[r, b] = Y[k, r, b]
            for j in range(dim):
                c = C[r, j]
                for b in range(nb):
                    e[r, b] -= c * xp[j, b]
        for i in range(dim):
            for b in range(nb):
                x[i, b] = xp[i, b]
            for r in range(m):
                g = K[i, r]
                for b in range(nb):
                    x[i, b] += g * e[r, b]
        X[k] = x


@njit(cache=True)
def _smoother_pass(indptr, indices, values, G, Xf, keep, out):
    """x_s[k] = x_f[k] + G (x_s[k+1] − A x_f[k]) backwards from x_s[n−1] = x_f[n−1]; writes
    the states ``keep`` of x_s into ``out`` (n, len(keep), batch). The full smoothed state of
    the next sample is all the recursion needs, so only the kept states are stored."""
    n, dim, nb = Xf.shape
    nxt = np.empty((dim, nb))        # x_s[k + 1]
    cur = np.empty((dim, nb))        # x_s[k]
    for i in range(dim):
        for b in range(nb):
            nxt[i, b] = Xf[n - 1, i, b]
    for q in range(keep.shape[0]):
        for b in range(nb):
            out[n - 1, q, b] = nxt[keep[q], b]
    ax = np.empty((dim, nb))
    d = np.empty((nb, dim))          # by batch: G's rows meet it contiguously
    for k in range(n - 2, -1, -1):
        _sparse_product(indptr, indices, values, Xf[k], ax)
        for i in range(dim):
            for b in range(nb):
                d[b, i] = nxt[i, b] - ax[i, b]
        for i in range(dim):
            for b in range(nb):
                v = Xf[k, i, b]
                for j in range(dim):
                    v += G[i, j] * d[b, j]
                cur[i, b] = v
        for q in range(keep.shape[0]):
            for b in range(nb):
                out[k, q, b] = cur[keep[q], b]
        nxt, cur = cur, nxt


@njit(cache=True)
def _irw_filter_pass(A, C, K, Y, X):
    """:func:`_filter_pass` of a two-state model with one measurement (step 1's integrated
    random walk), its products written out with the same operations in the same order (the
    same numbers): Y (n, 1, batch) -> x_f into X (n, 2, batch)."""
    n, _, nb = Y.shape
    a00, a01, a10, a11 = A[0, 0], A[0, 1], A[1, 0], A[1, 1]
    c0, c1, k0, k1 = C[0, 0], C[0, 1], K[0, 0], K[1, 0]
    x0 = np.zeros(nb)
    x1 = np.zeros(nb)
    for k in range(n):
        for b in range(nb):
            p0 = a00 * x0[b] + a01 * x1[b]
            p1 = a10 * x0[b] + a11 * x1[b]
            e = Y[k, 0, b] - c0 * p0 - c1 * p1
            x0[b] = p0 + k0 * e
            x1[b] = p1 + k1 * e
            X[k, 0, b] = x0[b]
            X[k, 1, b] = x1[b]


@njit(cache=True)
def _irw_smoother_pass(A, G, Xf, keep, out):
    """:func:`_smoother_pass` of a two-state model, written out likewise."""
    n, _, nb = Xf.shape
    a00, a01, a10, a11 = A[0, 0], A[0, 1], A[1, 0], A[1, 1]
    g00, g01, g10, g11 = G[0, 0], G[0, 1], G[1, 0], G[1, 1]
    s0 = np.empty(nb)
    s1 = np.empty(nb)
    for b in range(nb):
        s0[b] = Xf[n - 1, 0, b]
        s1[b] = Xf[n - 1, 1, b]
        for q in range(keep.shape[0]):
            out[n - 1, q, b] = s0[b] if keep[q] == 0 else s1[b]
    for k in range(n - 2, -1, -1):
        for b in range(nb):
            f0 = Xf[k, 0, b]
            f1 = Xf[k, 1, b]
            d0 = s0[b] - (a00 * f0 + a01 * f1)
            d1 = s1[b] - (a10 * f0 + a11 * f1)
            s0[b] = f0 + g00 * d0 + g01 * d1
            s1[b] = f1 + g10 * d0 + g11 * d1
            for q in range(keep.shape[0]):
                out[k, q, b] = s0[b] if keep[q] == 0 else s1[b]


@njit(cache=True)
def _innovation_sse(A, K, C, Y, skip):
    """Sum over k ≥ skip of the squared innovations y[k] − C A x_f[k−1] of each model (A[r],
    K[r], C[r]: stacked steady-state filters of dimension d, scalar measurement) on each row
    of Y (m, n). Returns (models, m)."""
    nr, d = K.shape
    m, n = Y.shape
    out = np.zeros((nr, m))
    if d == 2:
        # the integrated random walk's filters, all models of a row side by side: each
        # model's recursion is a chain of dependent multiply-adds, the models' chains are
        # independent, so the innermost loop over them runs in parallel lanes
        a00, a01, a10, a11 = (np.ascontiguousarray(A[:, 0, 0]), np.ascontiguousarray(A[:, 0, 1]),
                              np.ascontiguousarray(A[:, 1, 0]), np.ascontiguousarray(A[:, 1, 1]))
        k0, k1 = np.ascontiguousarray(K[:, 0]), np.ascontiguousarray(K[:, 1])
        c0, c1 = np.ascontiguousarray(C[:, 0]), np.ascontiguousarray(C[:, 1])
        x0 = np.empty(nr)
        x1 = np.empty(nr)
        acc = np.empty(nr)
        for j in range(m):
            x0[:] = 0.0
            x1[:] = 0.0
            acc[:] = 0.0
            for k in range(n):
                y = Y[j, k]
                counted = k >= skip
                for r in range(nr):
                    p0 = a00[r] * x0[r] + a01[r] * x1[r]
                    p1 = a10[r] * x0[r] + a11[r] * x1[r]
                    e = y - c0[r] * p0 - c1[r] * p1
                    x0[r] = p0 + k0[r] * e
                    x1[r] = p1 + k1[r] * e
                    if counted:
                        acc[r] += e * e
            for r in range(nr):
                out[r, j] = acc[r]
        return out
    x = np.empty(d)
    xp = np.empty(d)
    for r in range(nr):
        for j in range(m):
            x[:] = 0.0
            acc = 0.0
            for k in range(n):
                for i in range(d):
                    v = 0.0
                    for l in range(d):
                        v += A[r, i, l] * x[l]
                    xp[i] = v
                e = Y[j, k]
                for i in range(d):
                    e -= C[r, i] * xp[i]
                for i in range(d):
                    x[i] = xp[i] + K[r, i] * e
                if k >= skip:
                    acc += e * e
            out[r, j] = acc
    return out


def innovation_log_likelihood(models, y: np.ndarray, noise: np.ndarray,
                              skip: int) -> np.ndarray:
    """Gaussian log-likelihood of the innovations of each steady-state filter in ``models``
    (scalar measurement, unit noise variance: covariances scale with σ²) on each column of
    ``y`` (n, m) with noise RMS ``noise`` (m,), the first ``skip`` samples (warm-up) left out.
    Returns (models, m)."""
    y = np.ascontiguousarray(np.asarray(y, dtype=float))
    if any(ss.C.shape[0] != 1 for ss in models):
        raise ScenarioError("estimator model: the likelihood search needs a scalar measurement")
    A = np.ascontiguousarray(np.stack([ss.A for ss in models]))
    K = np.ascontiguousarray(np.stack([ss.K[:, 0] for ss in models]))
    C = np.ascontiguousarray(np.stack([ss.C[0] for ss in models]))
    sse = _innovation_sse(A, K, C, np.ascontiguousarray(y.T), int(skip))
    s = np.array([float((ss.C @ ss.P_pred @ ss.C.T + ss.R)[0, 0]) for ss in models])
    s = s[:, None] * np.asarray(noise, dtype=float)[None, :] ** 2
    used = max(y.shape[0] - int(skip), 0)
    return -0.5 * (used * np.log(s) + sse / s)


def _batch(y: np.ndarray) -> tuple[np.ndarray, bool]:
    y = np.asarray(y, dtype=float)
    if y.ndim == 2:
        return y[:, :, None], True
    if y.ndim != 3:
        raise ScenarioError(f"estimator input: shape {y.shape}, needs (n, m) or (n, m, batch)")
    return y, False


def run_filter(ss: SteadyState, y: np.ndarray) -> np.ndarray:
    """Filtered states x_f[k] (causal: sample k uses y[0..k] only).

    ``y``: (n, m) or (n, m, batch) measurements; returns (n, dim) or (n, dim, batch).
    """
    yb, single = _batch(y)
    if yb.shape[1] != ss.C.shape[0]:
        raise ScenarioError(f"estimator input: {yb.shape[1]} measurements, the model has "
                            f"{ss.C.shape[0]}")
    X = output_array((yb.shape[0], ss.A.shape[0], yb.shape[2]))
    if ss.A.shape == (2, 2) and ss.C.shape[0] == 1:
        _irw_filter_pass(np.ascontiguousarray(ss.A), np.ascontiguousarray(ss.C),
                         np.ascontiguousarray(ss.K), np.ascontiguousarray(yb), X)
    else:
        _filter_pass(*_sparse(ss.A), np.ascontiguousarray(ss.C), np.ascontiguousarray(ss.K),
                     np.ascontiguousarray(yb), X)
    return X[:, :, 0] if single else X


def run_smoother(ss: SteadyState, xf: np.ndarray, states=None) -> np.ndarray:
    """RTS-smoothed states from the filtered ones (uses the whole record): all of them, or
    only the indices ``states`` (in that order; the others are not stored)."""
    single = xf.ndim == 2
    xb = xf[:, :, None] if single else xf
    keep = np.arange(xb.shape[1]) if states is None else np.asarray(states, dtype=np.int64)
    X = output_array((xb.shape[0], keep.shape[0], xb.shape[2]))
    xb = np.ascontiguousarray(xb, dtype=float)
    if ss.A.shape == (2, 2):
        _irw_smoother_pass(np.ascontiguousarray(ss.A), np.ascontiguousarray(ss.G), xb,
                           keep.astype(np.int64), X)
    else:
        _smoother_pass(*_sparse(ss.A), np.ascontiguousarray(ss.G), xb, keep.astype(np.int64),
                       X)
    return X[:, :, 0] if single else X


def output_std(P: np.ndarray, H: np.ndarray) -> np.ndarray:
    """Standard deviation of each output H x for a state error covariance P."""
    H = np.atleast_2d(H)
    return np.sqrt(np.maximum(np.einsum("ij,jk,ik->i", H, P, H), 0.0))
