"""The nest's wedge law (inverse.warp.wedge_law, _nest_compression): the constant wedges'
direction-dependent Coulomb limit on a prescribed force cycle, the load-proportional law
unchanged, the same limits in the calibration's car-body model."""
import math

import numpy as np
import pytest

from inverse import calibration, warp
from scenarios.wagon import WagonParameters


def _cycle(wagon, amplitude, n=4000, cycles=2):
    """A nest (coils + the wagon's wedges) under F = F0 + A sin(2π t), ``cycles`` periods of n
    samples each: compression c [m] and friction f [N] per sample."""
    k = warp.nest_stiffness(wagon)
    law = warp.wedge_law(wagon)
    f0 = wagon.static_nest_load
    force = f0 + amplitude * np.sin(np.linspace(0.0, 2 * math.pi * cycles, n * cycles + 1))
    c, f = np.empty_like(force), np.empty_like(force)
    cp = fp = 0.0
    for i, fi in enumerate(force):
        cp, fp = warp._nest_compression(fi, cp, fp, f0, k, wagon.wedge_sticking_stiffness, law)
        c[i], f[i] = cp, fp
    return force, c, f, k, f0


def test_constant_wedge_levels_are_barber_geometry(wagon):
    """F_down / F_up = (tan α + μ_c) / (tan α − μ_c) (Barber: the column's normal force
    F_c / (tan α ∓ μ_c)), independent of the load; the control springs' force is their
    stiffness times the loaded nest's static coil deflection."""
    w = wagon.replace(wedge_type="constant")
    mu, down, up = warp.wedge_law(w)
    ta, mu_c = math.tan(w.wedge_angle), w.wedge_column_friction
    fc = w.wedge_control_stiffness * w.static_nest_load / w.nest_vertical_stiffness
    assert mu == 0.0
    assert down == pytest.approx(2 * mu_c * fc / (ta - mu_c), rel=1e-12)
    assert up == pytest.approx(2 * mu_c * fc / (ta + mu_c), rel=1e-12)
    assert down / up == pytest.approx((ta + mu_c) / (ta - mu_c), rel=1e-12)
    assert warp.wedge_law(w.with_load("empty")) == warp.wedge_law(w)
    assert warp.wedge_law(wagon) == (wagon.wedge_friction_ratio, 0.0, 0.0)


def test_constant_wedge_nest_traces_the_hysteresis_loop_of_its_two_levels(wagon):
    """Under a force cycle well beyond the friction, the friction sits at +F_down while the
    nest compresses and at −F_up while it extends, the compression on the two sliding lines
    c = (F − F0 ∓ F_level) / k; the loop's width in force is F_down + F_up whatever the load."""
    for load in ("loaded", "empty"):
        w = wagon.replace(wedge_type="constant").with_load(load)
        _mu, down, up = warp.wedge_law(w)
        force, c, f, k, f0 = _cycle(w, amplitude=5 * down)
        # sliding: the nest moves at the coils' compliance (stuck: 1/(k + k_stick))
        dc, df = np.diff(c), np.diff(force)
        comp, ext = dc > 0.5 * np.abs(df) / k, dc < -0.5 * np.abs(df) / k
        assert comp.sum() > 1000 and ext.sum() > 1000
        np.testing.assert_allclose(f[1:][comp], down, rtol=1e-12)
        np.testing.assert_allclose(f[1:][ext], -up, rtol=1e-12)
        np.testing.assert_allclose(c[1:][comp], (force[1:][comp] - f0 - down) / k, rtol=1e-12)
        np.testing.assert_allclose(c[1:][ext], (force[1:][ext] - f0 + up) / k, rtol=1e-12)
        assert f.max() == pytest.approx(down, rel=1e-12)
        assert f.min() == pytest.approx(-up, rel=1e-12)
        # energy per cycle (second cycle): ∮ F dc, the parallelogram between the two sliding
        # lines (F_down + F_up apart) and the two stuck branches (slope k + k_s, each
        # (F_down + F_up) / k_s wide): (F_down + F_up) × (stroke − (F_down + F_up) / k_s)
        half = len(force) // 2
        work = np.sum(0.5 * (force[half + 1:] + force[half:-1]) * np.diff(c[half:]))
        stroke = c[half:].max() - c[half:].min()
        width = (down + up) / w.wedge_sticking_stiffness
        assert work == pytest.approx((down + up) * (stroke - width), rel=2e-3)


def _old_nest_compression(force, c_prev, f_prev, f0, k, ks, mu):
    """The load-proportional law as it was before the constant one joined it."""
    if mu <= 0.0:
        return (force - f0) / k, 0.0
    c = c_prev + (force - (f0 + k * c_prev) - f_prev) / (k + ks)
    f = force - f0 - k * c
    lim = mu * max(f0 + k * c, 0.0)
    if abs(f) <= lim:
        return c, f
    s = 1.0 if f > 0.0 else -1.0
    c = (force / (1.0 + mu * s) - f0) / k
    return c, force - f0 - k * c


@pytest.mark.parametrize("mu", [0.0, 0.1, 0.3])
def test_variable_wedge_law_is_unchanged_bit_for_bit(wagon, mu):
    """A random force history (sticks, slides both ways, the coils unloaded at times): every
    compression and friction equal to the last bit to the former law's."""
    w = wagon.replace(wedge_friction_ratio=mu)
    k, f0 = warp.nest_stiffness(w), w.static_nest_load
    law = warp.wedge_law(w) if mu > 0 else warp.ELASTIC_NEST
    rng = np.random.default_rng(3)
    force = f0 + np.cumsum(rng.normal(0.0, 0.05 * f0, 3000))
    a = b = (0.0, 0.0)
    for fi in force:
        a = warp._nest_compression(fi, a[0], a[1], f0, k, wagon.wedge_sticking_stiffness, law)
        b = _old_nest_compression(fi, b[0], b[1], f0, k, wagon.wedge_sticking_stiffness, mu)
        assert a == b


def test_calibration_car_body_uses_the_same_limits(wagon):
    """The calibration's car body on constant wedges, the sideframes bouncing at 3 Hz (above
    the car body's bounce: each nest slides both ways): the wedge force of each nest, the car
    body's M a / 4 less the coil's k c (rebuilt from the model's own semi-implicit Euler steps,
    one per sample at 10 kHz), reaches F_down going down and F_up going up, not a symmetric
    μ F0."""
    w = wagon.replace(wedge_type="constant")
    _mu, down, up = warp.wedge_law(w)
    dt = 1e-4
    t = np.arange(30000) * dt
    zsf = np.repeat((0.01 * np.sin(2 * math.pi * 3.0 * t))[:, None], 4, axis=1)
    acc = calibration.carbody_response(zsf, dt, w).mean(axis=1)
    mass = w.carbody.mass + 2 * w.bolster.mass
    v = np.cumsum(dt * acc)
    q_before = np.concatenate([[0.0], np.cumsum(dt * v)[:-1]])
    wedge = mass * acc / 4 - warp.nest_stiffness(w) * (zsf[:, 0] - q_before)
    late = t > 1.0
    assert wedge[late].max() == pytest.approx(down, rel=1e-3)
    assert wedge[late].min() == pytest.approx(-up, rel=1e-3)
