"""The inverted-sensor test (scenarios/polarity.py) on rigid motions with known answers."""
import numpy as np
import pytest

from scenarios import polarity

DT = 1e-3
NAMES = ("b1l", "b1r", "b2l", "b2r")


def _band_noise(rng, n, m, cut_hz=5.0):
    from scipy import signal as sps

    sos = sps.butter(2, cut_hz * 2 * DT, output="sos")
    return sps.sosfilt(sos, rng.standard_normal((n, m)), axis=0)


def _corners(n=20000, seed=0, flex=0.0, noise=0.0):
    """Vertical readings at the corners of a rigid body bouncing, pitching and rolling at random
    (band-limited), plus a torsion of relative size ``flex`` and white noise [m/s²]."""
    rng = np.random.default_rng(seed)
    q = _band_noise(rng, n, 4)
    y = q[:, :3] @ polarity.rectangle_design().T
    y += flex * np.outer(q[:, 3], [1.0, -1.0, -1.0, 1.0])
    return y + noise * rng.standard_normal(y.shape)


def test_rigid_readings_as_given_pass():
    assert polarity.find_inversion(_corners(), polarity.rectangle_design(), NAMES, DT) is None


@pytest.mark.parametrize("j", range(4))
def test_the_inverted_corner_is_named(j):
    y = _corners(seed=j)
    y[:, j] *= -1.0
    found = polarity.find_inversion(y, polarity.rectangle_design(), NAMES, DT)
    assert found is not None and found.columns == (NAMES[j],)
    assert found.residual_reversed < 1e-9 < 0.25 <= found.residual_as_given


def test_a_symmetric_motion_names_both_sides():
    """Bounce and pitch only (left = right): reversing b1l or b1r fits equally well."""
    y = _corners()
    y[:, 1] = y[:, 0]
    y[:, 3] = y[:, 2]
    y[:, 0] *= -1.0
    found = polarity.find_inversion(y, polarity.rectangle_design(), NAMES, DT)
    assert found is not None and set(found.columns) == {"b1l", "b1r"}
    assert "one of 'b1l', 'b1r' reads inverted" in found.describe("the car body")


def test_flexure_and_noise_are_not_taken_for_an_inversion():
    """A torsion half as large as the rigid motion, or noise as large as the motion, leaves
    every reversal worse than the readings as given."""
    for kw in ({"flex": 0.5}, {"noise": 3.0}, {"flex": 0.5, "noise": 3.0}):
        for seed in range(5):
            y = _corners(seed=seed, **kw)
            assert polarity.find_inversion(y, polarity.rectangle_design(), NAMES, DT) is None


def test_noise_alone_is_not_an_inversion():
    y = np.random.default_rng(1).standard_normal((20000, 4))
    assert polarity.find_inversion(y, polarity.rectangle_design(), NAMES, DT) is None


def test_a_body_without_redundancy_is_not_checked():
    """Three corners determine bounce, pitch and roll exactly: nothing to compare."""
    y = _corners()[:, :3]
    y[:, 0] *= -1.0
    assert polarity.find_inversion(y, polarity.rectangle_design()[:3], NAMES[:3], DT) is None


def test_the_sideframe_and_its_axleboxes():
    rng = np.random.default_rng(4)
    q = _band_noise(rng, 20000, 2)
    y = q @ polarity.sideframe_axlebox_design().T
    names = ("sf", "front", "rear")
    assert polarity.find_inversion(y, polarity.sideframe_axlebox_design(), names, DT) is None
    for j in range(3):
        z = y.copy()
        z[:, j] *= -1.0
        found = polarity.find_inversion(z, polarity.sideframe_axlebox_design(), names, DT)
        assert found is not None and found.columns == (names[j],)
