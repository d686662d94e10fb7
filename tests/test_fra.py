"""Synthesised random track matches its FRA spectrum."""
import numpy as np
import pytest
from scipy import signal

from scenarios import fra
from scenarios.errors import ScenarioError
from scenarios.track import fra_track


def test_class3_vertical_rms_matches_wagon_data():
    # wagon-data.md: Class 3 vertical RMS over 1.524-40 m is about 8.9 mm
    rms = np.sqrt(fra.band_variance(3, "vertical", 1.524, 40.0))
    assert rms * 1e3 == pytest.approx(8.9, abs=0.1)


def test_psd_is_si_and_one_sided_in_rad_per_m():
    # S_v at Omega = Omega_c: k A_v / (2 Omega_c^2), cm² -> m²
    a_v = fra.FRA_CLASSES[3][0]
    expected = 0.25 * a_v / (2 * fra.OMEGA_C ** 2) * 1e-4
    assert fra.fra_psd(fra.OMEGA_C, 3) == pytest.approx(expected)


@pytest.mark.parametrize("fra_class", [1, 3, 6])
@pytest.mark.parametrize("component", ["vertical", "crosslevel", "alignment"])
def test_synthesised_rms_matches_spectrum_integral(fra_class, component):
    lo, hi = 1.524, 60.0
    x, z = fra.synthesise(3000.0, 0.25, fra_class, component, lo, hi, np.random.default_rng(5))
    expected = np.sqrt(fra.band_variance(fra_class, component, lo, hi))
    assert np.std(z[:-1]) == pytest.approx(expected, rel=0.03)


@pytest.mark.parametrize("component", ["vertical", "crosslevel"])
def test_welch_psd_follows_formula_in_band(component):
    dx = 0.25
    lo, hi = 2.0, 50.0
    x, z = fra.synthesise(20000.0, dx, 3, component, lo, hi, np.random.default_rng(11))
    n_cyc, s_cyc = signal.welch(z, fs=1 / dx, nperseg=2048)   # m²/(cycle/m), one-sided
    omega, s_omega = 2 * np.pi * n_cyc, s_cyc / (2 * np.pi)
    band = (omega > 2 * np.pi / 20.0) & (omega < 2 * np.pi / 2.5)
    ratio = s_omega[band] / fra.fra_psd(omega[band], 3, component)
    assert np.median(ratio) == pytest.approx(1.0, abs=0.1)
    assert np.all((ratio > 0.4) & (ratio < 2.5))


def test_track_left_right_from_profile_and_cross_level():
    t = fra_track(3, length=800, seed=2, taper=0.0)
    profile, cross = (t.left + t.right) / 2, t.left - t.right
    expected_cross = np.sqrt(fra.band_variance(3, "crosslevel", 1.524, 304.8))
    expected_profile = np.sqrt(fra.band_variance(3, "vertical", 1.524, 304.8))
    assert np.std(cross) == pytest.approx(expected_cross, rel=0.03)
    assert np.std(profile) == pytest.approx(expected_profile, rel=0.05)
    assert abs(np.corrcoef(profile, cross)[0, 1]) < 0.2


def test_same_seed_same_track_different_seed_different_track():
    a, b, c = (fra_track(3, length=300, seed=s) for s in (7, 7, 8))
    np.testing.assert_array_equal(a.left, b.left)
    assert not np.allclose(a.left, c.left)


def test_track_starts_and_ends_level():
    t = fra_track(3, length=300, seed=1, start=30.0, taper=10.0)
    left, right = t.heights(np.array([0.0, 29.0, 30.0, 331.0]))
    assert np.all(left == 0.0) and np.all(right == 0.0)


@pytest.mark.parametrize("kwargs, field", [
    (dict(fra_class=7), "fra_class"), (dict(fra_class=0), "fra_class"),
    (dict(length=-1.0), "length_m"), (dict(wavelength_min=50.0, wavelength_max=10.0), "wavelength"),
    (dict(dx=2.0), "dx_m"),
])
def test_bad_random_track_is_an_error(kwargs, field):
    with pytest.raises(ScenarioError, match=field):
        fra_track(**kwargs)


def test_random_track_is_smooth_between_grid_points():
    t = fra_track(3, length=200, seed=1, taper=0.0)
    s = np.linspace(60.0, 120.0, 24001)
    left, _ = t.heights(s)
    np.testing.assert_allclose(t.heights(t.distance[200:210])[0], t.left[200:210], atol=1e-12)
    curvature = np.diff(left, 2) / (s[1] - s[0]) ** 2
    # a C2 spline has continuous curvature: no jump between neighbouring samples
    assert np.max(np.abs(np.diff(curvature))) < 0.02 * np.max(np.abs(curvature))
