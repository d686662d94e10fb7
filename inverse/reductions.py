"""Column reductions of tall (n, k) arrays with numpy's own numbers, in one compiled pass.

numpy reduces a C-contiguous (n, k) array along its first axis row by row (``out[j] +=
x[i, j]``, in order: its inner loop runs over the k columns), so on a few columns it spends far
more on the loop than on the additions (``np.std(x, axis=0)`` of 91 000 × 2 samples: 6 ms).
These kernels add in the same order and divide as numpy does, so their results are numpy's to
the last bit on the numpy they were written against (2.4; ``tests/test_reductions.py`` allows
a few units in the last place, should a later numpy order its additions otherwise), for the
shapes where that order is numpy's: C
contiguous with at least two columns (a single column, or a Fortran-ordered array, numpy sums
pairwise; those fall back to numpy here)."""
from __future__ import annotations

import math

import numpy as np
from numba import njit


def sequential(x: np.ndarray) -> bool:
    """Whether numpy reduces ``x`` along its first axis in row order (the kernels' order)."""
    return (x.ndim == 2 and x.shape[1] >= 2 and x.shape[0] >= 1 and x.dtype == np.float64
            and x.flags.c_contiguous)


def column_mean(x: np.ndarray) -> np.ndarray | float:
    """``x.mean(axis=0)``, the same numbers (compiled where numpy sums in row order)."""
    if not sequential(x):
        return x.mean(axis=0)
    out = np.empty(x.shape[1])
    _column_mean(x, out)
    return out


def centred_std(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``c = x - x.mean(axis=0)`` and ``np.std(c, axis=0)`` of ``np.ascontiguousarray(x)``,
    the same numbers (c C-contiguous), without that copy: x (n, k ≥ 2) may be a view of a
    wider table's columns (the kernel's order does not depend on the layout)."""
    if not (x.ndim == 2 and x.shape[1] >= 2 and x.shape[0] >= 1 and x.dtype == np.float64):
        x = np.ascontiguousarray(x)
        c = x - x.mean(axis=0)
        return c, np.std(c, axis=0)
    c = np.empty(x.shape)
    std = np.empty(x.shape[1])
    _centred_std(x, c, std)
    return c, std


def column_energies(f: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``np.sum(f ** 2, axis=0)``, ``np.sum(r ** 2, axis=0)`` and ``np.sum(f * r, axis=0)`` of
    two arrays of one shape (n, k), the same numbers (each product formed in a temporary, as
    there, so the sums run over C-contiguous (n, k) arrays: row order for k ≥ 2)."""
    if f.shape != r.shape or f.ndim != 2 or f.shape[1] < 2 or f.shape[0] < 1:
        return np.sum(f ** 2, axis=0), np.sum(r ** 2, axis=0), np.sum(f * r, axis=0)
    out = np.empty((3, f.shape[1]))
    _column_energies(np.asarray(f, dtype=float), np.asarray(r, dtype=float), out)
    return out[0], out[1], out[2]


def cumulative_row_energy(x: np.ndarray) -> np.ndarray:
    """``np.concatenate([[0.0], np.cumsum(np.sum(x ** 2, axis=1))])`` of x (n, k), the same
    numbers: a row of k < 8 numpy sums in order (from 8 on it sums pairwise: numpy there)."""
    if x.ndim != 2 or not 1 <= x.shape[1] < 8:
        return np.concatenate([[0.0], np.cumsum(np.sum(x ** 2, axis=1))])
    out = np.empty(x.shape[0] + 1)
    _cumulative_row_energy(np.asarray(x, dtype=float), out)
    return out


@njit(cache=True)
def _column_mean(x, out):
    n, k = x.shape
    for j in range(k):
        out[j] = x[0, j]
    for i in range(1, n):
        for j in range(k):
            out[j] += x[i, j]
    for j in range(k):
        out[j] = out[j] / n


@njit(cache=True)
def _centred_std(x, c, std):
    n, k = x.shape
    if k == 2:          # the sync check's pairs: the sums in locals (the same order)
        _centred_std_2(x, c, std)
        return
    mean = np.empty(k)
    _column_mean(x, mean)
    for i in range(n):
        for j in range(k):
            c[i, j] = x[i, j] - mean[j]
    # np.std: the mean of c (not exactly zero) taken off again, the squares summed in order
    mean_c = np.empty(k)
    _column_mean(c, mean_c)
    sq = np.empty(k)
    for j in range(k):
        d = c[0, j] - mean_c[j]
        sq[j] = d * d
    for i in range(1, n):
        for j in range(k):
            d = c[i, j] - mean_c[j]
            sq[j] += d * d
    for j in range(k):
        std[j] = math.sqrt(sq[j] / n)


@njit(cache=True)
def _centred_std_2(x, c, std):
    n = x.shape[0]
    s0, s1 = x[0, 0], x[0, 1]
    for i in range(1, n):
        s0 += x[i, 0]
        s1 += x[i, 1]
    m0, m1 = s0 / n, s1 / n
    for i in range(n):
        c[i, 0] = x[i, 0] - m0
        c[i, 1] = x[i, 1] - m1
    s0, s1 = c[0, 0], c[0, 1]
    for i in range(1, n):
        s0 += c[i, 0]
        s1 += c[i, 1]
    m0, m1 = s0 / n, s1 / n
    d0, d1 = c[0, 0] - m0, c[0, 1] - m1
    q0, q1 = d0 * d0, d1 * d1
    for i in range(1, n):
        d0, d1 = c[i, 0] - m0, c[i, 1] - m1
        q0 += d0 * d0
        q1 += d1 * d1
    std[0] = math.sqrt(q0 / n)
    std[1] = math.sqrt(q1 / n)


def detrended(a: np.ndarray, slope: np.ndarray) -> np.ndarray:
    """``a - a.mean(axis=0) - np.multiply.outer(k, slope)`` with k = arange(n) − (n − 1) / 2:
    a (n, k) less its mean and the line of slope ``slope`` (k,) about its middle, the same
    numbers in one pass (numpy's where a is not C-contiguous with two columns or more)."""
    if not sequential(a):
        k = np.arange(a.shape[0], dtype=float) - 0.5 * (a.shape[0] - 1)
        return a - a.mean(axis=0) - np.multiply.outer(k, slope)
    out = np.empty_like(a)
    mean = np.empty(a.shape[1])
    _column_mean(a, mean)
    _detrended(a, mean, np.ascontiguousarray(slope, dtype=float), out)
    return out


@njit(cache=True)
def _detrended(a, mean, slope, out):
    n, k = a.shape
    half = 0.5 * (n - 1)
    for i in range(n):
        ki = float(i) - half
        for j in range(k):
            out[i, j] = (a[i, j] - mean[j]) - ki * slope[j]


@njit(cache=True)
def _column_energies(f, r, out):
    n, k = f.shape
    for j in range(k):
        out[0, j] = f[0, j] * f[0, j]
        out[1, j] = r[0, j] * r[0, j]
        out[2, j] = f[0, j] * r[0, j]
    for i in range(1, n):
        for j in range(k):
            out[0, j] += f[i, j] * f[i, j]
            out[1, j] += r[i, j] * r[i, j]
            out[2, j] += f[i, j] * r[i, j]


@njit(cache=True)
def _cumulative_row_energy(x, out):
    n, k = x.shape
    out[0] = 0.0
    acc = 0.0
    for i in range(n):
        s = x[i, 0] * x[i, 0]
        for j in range(1, k):
            s += x[i, j] * x[i, j]
        acc = s if i == 0 else acc + s
        out[i + 1] = acc
