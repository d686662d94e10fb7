"""Integrators on problems with known answers: constant acceleration, a linear oscillator (with
the explicit method's stability limit h ω < 2), a chirp, drift control."""
import math

import numpy as np
import pytest

from inverse.integration import (double_integrate, drift_cutoff_hz, highpass,
                                 integrate_acceleration, newmark_step, substeps, zhai_step)
from scenarios.errors import ScenarioError


@pytest.mark.parametrize("scheme", ["newmark", "zhai"])
def test_constant_acceleration_is_integrated_exactly(scheme):
    dt, a = 1e-3, 2.5
    t = np.arange(2001) * dt
    u, v = integrate_acceleration(np.full(t.size, a), dt, scheme, u0=0.1, v0=-0.3)
    np.testing.assert_allclose(v, -0.3 + a * t, atol=1e-12)
    np.testing.assert_allclose(u, 0.1 - 0.3 * t + 0.5 * a * t ** 2, atol=1e-12)


def oscillator_zhai(omega, h, n, psi=0.5, phi=0.5):
    """x'' = -ω² x, x(0) = 1, v(0) = 0 with Zhai's method (the kernel the models use)."""
    u, v = 1.0, 0.0
    a = -omega ** 2 * u
    a_prev = a
    xs = [u]
    for k in range(n):
        p, f = (0.0, 0.0) if k == 0 else (psi, phi)
        u, v = zhai_step(u, v, a, a_prev, h, p, f)
        a_prev, a = a, -omega ** 2 * u
        xs.append(u)
    return np.array(xs)


def oscillator_newmark(omega, h, n):
    """Implicit Newmark (γ = ½, β = ¼), the end acceleration solved exactly (linear)."""
    u, v = 1.0, 0.0
    a = -omega ** 2 * u
    xs = [u]
    for _ in range(n):
        # a₊ = -ω² (u + h v + h² (a + a₊)/4)
        a_new = -omega ** 2 * (u + h * v + h * h * a / 4) / (1 + omega ** 2 * h * h / 4)
        u, v = newmark_step(u, v, a, a_new, h)
        a = a_new
        xs.append(u)
    return np.array(xs)


def test_zhai_matches_analytic_oscillator_with_second_order_convergence():
    omega = 2 * math.pi * 5.0
    errors = []
    for h in (1e-3, 5e-4, 2.5e-4):
        n = int(round(1.0 / h))
        x = oscillator_zhai(omega, h, n)
        errors.append(np.max(np.abs(x - np.cos(omega * np.arange(n + 1) * h))))
    assert errors[0] < 0.05
    assert 3.0 < errors[0] / errors[1] < 5.0 and 3.0 < errors[1] / errors[2] < 5.0


def test_newmark_matches_analytic_oscillator():
    omega = 2 * math.pi * 5.0
    h = 2.5e-4
    x = oscillator_newmark(omega, h, 4000)
    assert np.max(np.abs(x - np.cos(omega * np.arange(4001) * h))) < 1e-3


@pytest.mark.parametrize("h_omega", [0.5, 1.5, 1.9])
def test_zhai_is_stable_below_its_limit(h_omega):
    x = oscillator_zhai(1.0, h_omega, 5000)
    assert np.max(np.abs(x)) < 3.0


@pytest.mark.parametrize("h_omega", [2.05, 2.5])
def test_zhai_is_unstable_above_h_omega_two(h_omega):
    with np.errstate(all="ignore"):
        x = oscillator_zhai(1.0, h_omega, 2000)
        assert not np.all(np.isfinite(x)) or np.max(np.abs(x)) > 1e6


@pytest.mark.parametrize("h_omega", [2.5, 10.0, 100.0])
def test_newmark_is_stable_at_any_step(h_omega):
    x = oscillator_newmark(1.0, h_omega, 2000)
    assert np.max(np.abs(x)) <= 1.0 + 1e-9


def chirp(t, f0=0.5, f1=20.0, amp=0.01):
    """Displacement amp·sin(θ(t)) with θ = 2π(f0 t + k t²/2), and its exact acceleration."""
    k = (f1 - f0) / t[-1]
    th = 2 * math.pi * (f0 * t + 0.5 * k * t ** 2)
    w = 2 * math.pi * (f0 + k * t)
    u = amp * np.sin(th)
    v = amp * w * np.cos(th)
    a = amp * (2 * math.pi * k * np.cos(th) - w ** 2 * np.sin(th))
    return u, v, a


@pytest.mark.parametrize("scheme, tol", [("newmark", 5e-3), ("zhai", 1e-2)])
def test_chirp_is_double_integrated(scheme, tol):
    # up to 20 Hz at 1 kHz; Zhai's explicit extrapolation of a is the less accurate of the two
    dt = 1e-3
    t = np.arange(10001) * dt
    u, v, a = chirp(t)
    ui, vi = integrate_acceleration(a, dt, scheme, u0=u[0], v0=v[0])
    assert np.max(np.abs(ui - u)) < tol * np.max(np.abs(u))
    assert np.max(np.abs(vi - v)) < tol * np.max(np.abs(v))


def test_highpass_keeps_the_chirp_band_and_removes_a_bias():
    dt = 1e-3
    t = np.arange(20001) * dt
    u, v, a = chirp(t, f0=2.0, f1=20.0)
    cut = 0.3
    ud, _ = double_integrate(a + 0.05, dt, cut)          # an accelerometer bias of 0.05 m/s²
    raw, _ = integrate_acceleration(a + 0.05, dt)
    mid = slice(2000, -2000)
    assert np.max(np.abs(raw[mid] - u[mid])) > 1.0     # undamped drift: metres
    assert np.max(np.abs(ud[mid] - u[mid])) < 0.01 * np.max(np.abs(u))


def test_anchor_keeps_the_part_below_the_cutoff_that_the_highpass_removes():
    # u = slow + fast: the slow part (0.1 Hz, a quasi-static deflection) lies below the
    # cut-off; given it as the anchor the drift control returns the whole u, with a bias on
    # the acceleration still removed; without it the slow part is lost
    dt = 1e-3
    t = np.arange(40001) * dt
    slow = 0.004 * np.sin(2 * math.pi * 0.1 * t)
    fast, _, a_fast = chirp(t, f0=2.0, f1=20.0)
    a = a_fast - 0.004 * (2 * math.pi * 0.1) ** 2 * np.sin(2 * math.pi * 0.1 * t) + 0.05
    cut = 0.3
    mid = slice(4000, -4000)
    plain, _ = double_integrate(a, dt, cut)
    anchored, v = double_integrate(a, dt, cut, anchor=slow)
    u = slow + fast
    assert np.max(np.abs(plain[mid] - u[mid])) > 0.8 * 0.004
    assert np.max(np.abs(anchored[mid] - u[mid])) < 0.01 * np.max(np.abs(u))
    v_true = 0.004 * 2 * math.pi * 0.1 * np.cos(2 * math.pi * 0.1 * t) + chirp(t, 2.0, 20.0)[1]
    assert np.max(np.abs(v[mid] - v_true[mid])) < 0.01 * np.max(np.abs(v_true))
    with pytest.raises(ScenarioError, match="anchor"):
        double_integrate(a, dt, cut, anchor=slow[:-1])


def test_columns_at_once_equal_one_column_at_a_time():
    # the nests' drift filters run over all columns in one pass (kelvin_voigt): each column
    # must come out as if it were filtered alone, anchor and all (to round-off)
    dt = 1e-3
    t = np.arange(6001) * dt
    rng = np.random.default_rng(3)
    acc = np.column_stack([chirp(t, 1.0 + m, 15.0)[2] + 0.02 * rng.standard_normal(t.size)
                           for m in range(4)])
    anchor = 0.003 * np.sin(2 * math.pi * 0.2 * t)[:, None] * np.arange(1, 5)
    u, v = double_integrate(acc, dt, 0.4, anchor=anchor)
    for m in range(4):
        um, vm = double_integrate(acc[:, m], dt, 0.4, anchor=anchor[:, m])
        assert np.max(np.abs(u[:, m] - um)) <= 1e-9 * np.max(np.abs(um))
        assert np.max(np.abs(v[:, m] - vm)) <= 1e-9 * np.max(np.abs(vm))


def test_drift_cutoff_follows_speed_and_is_capped_below_bounce():
    assert drift_cutoff_hz(10 / 3.6, 2.0) == pytest.approx(10 / 3.6 / 40)
    assert drift_cutoff_hz(80 / 3.6, 2.0) == pytest.approx(0.4)
    with pytest.raises(ScenarioError):
        drift_cutoff_hz(0.0, 2.0)
    with pytest.raises(ScenarioError):
        highpass(np.zeros(100), 1e-3, 600.0)


def test_substeps_land_on_input_samples():
    assert substeps(1e-3, 3.5e-5) == 29
    assert substeps(1e-3, 1e-3) == 1
    assert substeps(1e-3, 5e-3) == 1
