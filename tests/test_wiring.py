"""The wiring-fault test (scenarios/wiring.py) on rigid motions with known answers."""
import numpy as np
import pytest

from scenarios import wiring

DT = 1e-3
NAMES = ("b1l", "b1r", "b2l", "b2r")
SF = ("sf", "front", "rear")


def _band_noise(rng, n, m, cut_hz=5.0):
    from scipy import signal as sps

    sos = sps.butter(2, cut_hz * 2 * DT, output="sos")
    return sps.sosfilt(sos, rng.standard_normal((n, m)), axis=0)


def _corners(n=20000, seed=0, flex=0.0, noise=0.0):
    """Vertical readings at the corners of a rigid body bouncing, pitching and rolling at random
    (band-limited), plus a torsion of relative size ``flex`` and white noise [m/s²]."""
    rng = np.random.default_rng(seed)
    q = _band_noise(rng, n, 4)
    y = q[:, :3] @ wiring.rectangle_design().T
    y += flex * np.outer(q[:, 3], [1.0, -1.0, -1.0, 1.0])
    return y + noise * rng.standard_normal(y.shape)


def _find(y, names=NAMES, design=None):
    design = wiring.rectangle_design() if design is None else design
    return wiring.find_fault(dict(zip(names, y.T)), [wiring.Relation("the body", names, design)],
                             DT)


def test_rigid_readings_as_given_pass():
    assert _find(_corners()) is None


@pytest.mark.parametrize("j", range(4))
def test_the_inverted_corner_is_named(j):
    y = _corners(seed=j)
    y[:, j] *= -1.0
    found = _find(y)
    assert found is not None and found.candidates == ((NAMES[j],),)
    assert found.residual_fixed < 1e-9 < 0.25 <= found.residual_as_given
    assert found.describe().startswith(f"{NAMES[j]!r} reads inverted: below 22 Hz the "
                                       "readings of the body fit rigid motions within 0.0 %")


@pytest.mark.parametrize("swap, other", [((0, 2), (1, 3)), ((0, 1), (2, 3)), ((1, 3), (0, 2))])
def test_two_swapped_corners_are_named_with_the_mirror_swap(swap, other):
    """A front/rear (or left/right) swap of one side's corners reads like a rigid body mirrored
    with the other side's pair swapped: both are named."""
    a, b = swap
    y = _corners(seed=a + 10 * b)
    y[:, [a, b]] = y[:, [b, a]]
    found = _find(y)
    assert found is not None
    assert set(found.candidates) == {(NAMES[a], NAMES[b]), tuple(NAMES[k] for k in other)}
    assert f"{NAMES[a]!r} and {NAMES[b]!r} look swapped" in found.describe()


def test_a_diagonal_swap_is_beyond_the_test():
    """b1l with b2r: the rectangle's one residual (1, −1, −1, 1) does not change, so the readings
    still fit a rigid body (a limit of the test, stated in the docs)."""
    y = _corners(seed=3)
    y[:, [0, 3]] = y[:, [3, 0]]
    assert _find(y) is None


def test_a_symmetric_motion_names_both_sides():
    """Bounce and pitch only (left = right): reversing b1l or b1r fits equally well."""
    y = _corners()
    y[:, 1] = y[:, 0]
    y[:, 3] = y[:, 2]
    y[:, 0] *= -1.0
    found = _find(y)
    assert found is not None and set(found.candidates) == {("b1l",), ("b1r",)}
    assert found.describe().startswith("one of: 'b1l' reads inverted; 'b1r' reads inverted")


def test_flexure_and_noise_are_not_taken_for_a_fault():
    """A torsion half as large as the rigid motion, or noise as large as the motion, leaves
    every candidate worse than the readings as given."""
    for kw in ({"flex": 0.5}, {"noise": 3.0}, {"flex": 0.5, "noise": 3.0}):
        for seed in range(5):
            assert _find(_corners(seed=seed, **kw)) is None


def test_noise_alone_is_not_a_fault():
    assert _find(np.random.default_rng(1).standard_normal((20000, 4))) is None


def test_a_body_without_redundancy_is_not_checked():
    """Three corners determine bounce, pitch and roll exactly: nothing to compare."""
    y = _corners()[:, :3]
    y[:, 0] *= -1.0
    assert _find(y, NAMES[:3], wiring.rectangle_design()[:3]) is None


def test_the_sideframe_and_its_axleboxes():
    q = _band_noise(np.random.default_rng(4), 20000, 2)
    y = q @ wiring.sideframe_axlebox_design().T
    design = wiring.sideframe_axlebox_design()
    assert _find(y, SF, design) is None
    for j in range(3):
        z = y.copy()
        z[:, j] *= -1.0
        found = _find(z, SF, design)
        assert found is not None and found.candidates == ((SF[j],),)


def test_a_swap_across_two_relations_is_named():
    """The car body's b1l channel exchanged with a sideframe's: both relations break, and the
    swap mends both."""
    rng = np.random.default_rng(7)
    corners = _corners(seed=7)
    sf = _band_noise(rng, 20000, 2) @ wiring.sideframe_axlebox_design().T
    readings = dict(zip(NAMES, corners.T)) | dict(zip(SF, sf.T))
    readings["b1l"], readings["sf"] = readings["sf"], readings["b1l"]
    relations = [wiring.Relation("the car body", NAMES, wiring.rectangle_design()),
                 wiring.Relation("the sideframe", SF, wiring.sideframe_axlebox_design())]
    found = wiring.find_fault(readings, relations, DT)
    assert found is not None and found.candidates == (("b1l", "sf"),)
    assert found.bodies == ("the car body", "the sideframe")


# --- a channel's gain ---------------------------------------------------------------------------
def _scaling(y, names=NAMES, design=None):
    design = wiring.rectangle_design() if design is None else design
    return wiring.find_scaling(dict(zip(names, y.T)),
                               [wiring.Relation("the body", names, design)], DT)


@pytest.mark.parametrize("j, gain", [(0, 2.0), (1, 0.5), (2, 9.81), (3, 1 / 9.81), (0, 1.6)])
def test_a_channel_read_a_factor_times_its_motion_is_named_with_the_factor(j, gain):
    y = _corners(seed=j)
    y[:, j] *= gain
    found = _scaling(y)
    assert found is not None and [c for c, _ in found.candidates] == [NAMES[j]]
    assert found.candidates[0][1] == pytest.approx(gain, rel=1e-6)
    assert found.residual_fixed < 1e-9
    assert found.describe().startswith(f"{NAMES[j]!r} reads {gain:.2g} times its motion")
    assert _find(y) is None             # not a sign or a swap


def test_a_small_gain_error_flexure_and_noise_are_not_called():
    """A gain 1.2 off leaves the relation within what it holds anyway; torsion and noise are
    fixed by no single gain."""
    y = _corners(seed=4)
    y[:, 2] *= 1.2
    assert _scaling(y) is None
    for kw in ({"flex": 0.5}, {"noise": 3.0}, {"flex": 0.5, "noise": 3.0}):
        for seed in range(5):
            assert _scaling(_corners(seed=seed, **kw)) is None
    assert _scaling(np.random.default_rng(1).standard_normal((20000, 4))) is None
    assert _scaling(_corners()) is None


def test_a_symmetric_motion_names_both_sides_with_their_factors():
    y = _corners()
    y[:, 1] = y[:, 0]
    y[:, 3] = y[:, 2]
    y[:, 0] *= 2.0
    found = _scaling(y)
    assert dict(found.candidates) == pytest.approx({"b1l": 2.0, "b1r": 0.5}, rel=1e-6)
    assert found.describe().startswith("one of: 'b1l' reads 2 times its motion; 'b1r' reads "
                                       "0.5 times")
