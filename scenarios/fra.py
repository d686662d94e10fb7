"""FRA track-geometry spectra (Hamid et al., FRA/ORD-83/03) and their synthesis.

Spectra are one-sided in angular wavenumber Ω [rad/m]. The published constants are in cm² rad/m
and the PSDs in cm²/(rad/m); the functions here return SI, m²/(rad/m). A profile synthesised by
:func:`synthesise` over a band has variance ∫ S(Ω) dΩ over that band exactly (random phases on a
periodic grid), which the tests check against :func:`band_variance`.
"""
from __future__ import annotations

import numpy as np
from scipy import integrate

from .errors import ScenarioError

K = 0.25
OMEGA_C = 0.8245  # rad/m
CM2_TO_M2 = 1e-4

# class: (A_v, A_a, Omega_s) in cm² rad/m, cm² rad/m, rad/m (wagon-data.md)
FRA_CLASSES: dict[int, tuple[float, float, float]] = {
    1: (1.2107, 3.3634, 0.6046),
    2: (1.0181, 1.2107, 0.9308),
    3: (0.6816, 0.4128, 0.8520),
    4: (0.5376, 0.3027, 1.1312),
    5: (0.2095, 0.0762, 0.8209),
    6: (0.0339, 0.0339, 0.4380),
}
COMPONENTS = ("vertical", "crosslevel", "alignment")
WAVELENGTH_VALID = (1.524, 304.8)  # m, where the FRA fits hold


def _constants(fra_class: int) -> tuple[float, float, float]:
    if fra_class not in FRA_CLASSES:
        raise ScenarioError(f"track.fra_class = {fra_class!r}: must be one of 1..6")
    return FRA_CLASSES[fra_class]


def fra_psd(omega, fra_class: int, component: str = "vertical") -> np.ndarray:
    """One-sided PSD of an FRA class.

    Parameters
    ----------
    omega : array_like  Angular wavenumber [rad/m], > 0
    fra_class : int  FRA track class 1..6
    component : str  "vertical" (profile), "crosslevel" (height difference of the rails) or
        "alignment"

    Returns
    -------
    numpy.ndarray  PSD [m²/(rad/m)]
    """
    a_v, a_a, omega_s = _constants(fra_class)
    w = np.asarray(omega, dtype=float)
    w2, wc2 = w * w, OMEGA_C ** 2
    with np.errstate(divide="ignore"):
        if component == "vertical":
            s = K * a_v * wc2 / (w2 * (w2 + wc2))
        elif component == "alignment":
            s = K * a_a * wc2 / (w2 * (w2 + wc2))
        elif component == "crosslevel":
            s = 4 * K * a_v * wc2 / ((w2 + wc2) * (w2 + omega_s ** 2))
        else:
            raise ScenarioError(f"component = {component!r}: must be one of {COMPONENTS}")
    return s * CM2_TO_M2


def band_variance(fra_class: int, component: str, wavelength_min: float,
                  wavelength_max: float) -> float:
    """∫ S(Ω) dΩ over the band of wavelengths [m²]."""
    lo, hi = 2 * np.pi / wavelength_max, 2 * np.pi / wavelength_min
    val, _ = integrate.quad(lambda w: float(fra_psd(w, fra_class, component)), lo, hi,
                            limit=200)
    return val


def synthesise(length: float, dx: float, fra_class: int, component: str,
               wavelength_min: float, wavelength_max: float,
               rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A random profile of one component on a uniform grid.

    The grid period is ``length`` (rounded up to a whole number of ``dx``); harmonics lie at
    Ω_k = 2πk/period and only those inside the band are kept, each with amplitude
    sqrt(2 S(Ω_k) ΔΩ) and a uniform random phase.

    Returns
    -------
    (x, z) : distance [m] and height [m], ``len(x) = ceil(length/dx) + 1``
    """
    n = int(np.ceil(length / dx))
    if n < 8:
        raise ScenarioError(f"track.length_m = {length!r}: too short for dx = {dx} m")
    period = n * dx
    k = np.arange(n // 2 + 1)
    omega = 2 * np.pi * k / period
    d_omega = 2 * np.pi / period
    lo, hi = 2 * np.pi / wavelength_max, 2 * np.pi / wavelength_min
    keep = (omega >= lo) & (omega <= hi) & (k > 0)
    amp = np.zeros_like(omega)
    amp[keep] = np.sqrt(2.0 * fra_psd(omega[keep], fra_class, component) * d_omega)
    phase = rng.uniform(0.0, 2 * np.pi, size=omega.size)
    spectrum = amp * np.exp(1j * phase) * (n / 2.0)
    z = np.fft.irfft(spectrum, n=n)
    x = np.arange(n + 1) * dx
    return x, np.append(z, z[0])  # periodic: close the last sample
