"""The synthesised rails' coherence follows from the convention left = profile + cross/2,
right = profile − cross/2 with independent profile and cross level.

Derivation (one-sided spectra S_v of the profile, S_c of the cross level, independent):
S_LL = S_RR = S_v + S_c/4 and S_LR = S_v − S_c/4 (real: no phase between the rails). With the
FRA forms, (S_c/4) / S_v = Ω² / (Ω² + Ω_s²) = r, so the coherency is
(1 − r)/(1 + r) = Ω_s² / (Ω_s² + 2Ω²) and the magnitude-squared coherence
γ² = |S_LR|² / (S_LL S_RR) is its square, [Ω_s² / (Ω_s² + 2Ω²)]². (``wagon-data.md``'s values,
0.94 at 40 m, 0.33 at 7.4 m, are the coherency, not its square.)
"""
import numpy as np
import pytest
from scipy import signal

from scenarios import fra
from scenarios.track import fra_track

DX = 0.25


def _estimate(seed=3, length=30000.0, nperseg=1024):
    tr = fra_track(3, length, seed=seed, start=0.0, dx=DX)
    left, right = np.asarray(tr.left), np.asarray(tr.right)
    n, s_lr = signal.csd(left, right, fs=1 / DX, nperseg=nperseg)
    _, s_ll = signal.welch(left, fs=1 / DX, nperseg=nperseg)
    _, s_rr = signal.welch(right, fs=1 / DX, nperseg=nperseg)
    return 2 * np.pi * n, s_lr, s_ll, s_rr


def _coherency(omega, omega_s):
    return omega_s ** 2 / (omega_s ** 2 + 2 * omega ** 2)


def test_rails_magnitude_squared_coherence_follows_convention():
    omega, s_lr, s_ll, s_rr = _estimate()
    omega_s = fra.FRA_CLASSES[3][2]
    band = (omega > 2 * np.pi / 60.0) & (omega < 2 * np.pi / 3.0)
    msc = np.abs(s_lr[band]) ** 2 / (s_ll[band] * s_rr[band])
    expected = _coherency(omega[band], omega_s) ** 2
    assert np.median(np.abs(msc - expected)) < 0.03
    assert np.max(np.abs(msc - expected)) < 0.12
    # the unsquared form is the coherency; as a γ² it is far off at short wavelengths
    short = omega[band] > 2 * np.pi / 8.0
    assert np.median(np.abs(msc[short] - _coherency(omega[band][short], omega_s))) > 0.1


def test_rails_cross_spectrum_is_real_and_changes_sign_nowhere_in_band():
    omega, s_lr, s_ll, s_rr = _estimate(seed=8)
    band = (omega > 2 * np.pi / 60.0) & (omega < 2 * np.pi / 3.0)
    coh = s_lr[band] / np.sqrt(s_ll[band] * s_rr[band])
    assert np.median(np.abs(coh.imag)) < 0.05
    expected = _coherency(omega[band], fra.FRA_CLASSES[3][2])
    assert np.median(np.abs(coh.real - expected)) == pytest.approx(0.0, abs=0.03)


def test_crosslevel_scale_scales_only_the_height_difference():
    a = fra_track(3, 400.0, seed=2)
    b = fra_track(3, 400.0, seed=2, crosslevel_scale=0.25)
    c = fra_track(3, 400.0, seed=2, crosslevel_scale=0.0)
    la, ra = np.asarray(a.left), np.asarray(a.right)
    lb, rb = np.asarray(b.left), np.asarray(b.right)
    np.testing.assert_allclose(la + ra, lb + rb, atol=1e-15)           # same profile
    np.testing.assert_allclose(0.25 * (la - ra), lb - rb, atol=1e-15)
    np.testing.assert_allclose(np.asarray(c.left), np.asarray(c.right), atol=1e-15)
