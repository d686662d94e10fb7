"""Case 1 and Case 2 shapes, measured tracks from CSV."""
import numpy as np
import pytest

from scenarios.errors import ScenarioError
from scenarios.track import CrossLevel, TopSurfaceDip, read_track_csv


def test_case1_dip_depth_length_and_both_rails():
    t = TopSurfaceDip()
    s = np.linspace(0, 60, 60001)
    left, right = t.heights(s)
    np.testing.assert_array_equal(left, right)
    assert left.min() == pytest.approx(-0.020, abs=1e-9)
    assert s[np.argmin(left)] == pytest.approx(30 + 3.5, abs=1e-3)
    nonzero = s[left < -1e-12]
    assert nonzero[0] == pytest.approx(30.0, abs=2e-3) and nonzero[-1] == pytest.approx(37.0, abs=2e-3)
    assert left.max() <= 0.0


def test_case2_left_dips_right_rises_same_shape():
    t = CrossLevel()
    s = np.linspace(0, 60, 60001)
    left, right = t.heights(s)
    np.testing.assert_allclose(left, -right)
    assert left.min() == pytest.approx(-0.010, abs=1e-9)
    assert right.max() == pytest.approx(0.010, abs=1e-9)
    nonzero = s[np.abs(left) > 1e-12]
    assert nonzero[-1] - nonzero[0] == pytest.approx(6.0, abs=4e-3)


@pytest.mark.parametrize("shape", ["cosine", "half_sine", "triangle"])
def test_shapes_have_the_given_depth(shape):
    left, _ = TopSurfaceDip(length=5.0, depth=0.01, start=0.0, shape=shape).heights(
        np.linspace(-1, 6, 7001))
    assert left.min() == pytest.approx(-0.01, abs=1e-6)


@pytest.mark.parametrize("kwargs, field", [
    (dict(depth=-0.02), "depth_mm"), (dict(depth=0.0), "depth_mm"), (dict(length=0.0), "length_m"),
    (dict(shape="square"), "shape"),
])
def test_bad_defect_is_an_error(kwargs, field):
    with pytest.raises(ScenarioError, match=field):
        TopSurfaceDip(**kwargs)


def test_measured_track_is_interpolated(tmp_path):
    p = tmp_path / "t.csv"
    p.write_text("distance_m,left_m,right_m\n0,0,0\n1,0.002,-0.002\n2,0,0\n")
    t = read_track_csv(p)
    left, right = t.heights(np.array([0.5, 1.0, 1.5, 5.0]))
    np.testing.assert_allclose(left, [0.001, 0.002, 0.001, 0.0])
    np.testing.assert_allclose(right, [-0.001, -0.002, -0.001, 0.0])


@pytest.mark.parametrize("body, message", [
    ("distance_m,left_m,right_m\n0,0,0\n2,0,0\n1,0,0\n", "increase"),
    ("distance_m,left_m,right_m\n0,0,0\n0.5,nan,0\n1,0,0\n", "left.*non-finite"),
    ("distance_m,left_m,right_m\n0,0,0\n0.5,abc,0\n1,0,0\n", "left.*non-finite"),
    ("distance_m,left_m,right_m\n0,0,0\n0.5,0,0\n5,0,0\n", "gap"),
    ("distance_m,left_m\n0,0\n1,0\n", "right_m"),
])
def test_bad_measured_track_is_an_error(tmp_path, body, message):
    p = tmp_path / "t.csv"
    p.write_text(body)
    with pytest.raises(ScenarioError, match=message):
        read_track_csv(p)


def test_missing_track_file_is_an_error(tmp_path):
    with pytest.raises(ScenarioError, match="no such file"):
        read_track_csv(tmp_path / "nope.csv")


def _gap_at_bottom(track, radius):
    """How far a wheel of ``radius`` resting in the defect stays above the deepest rail point
    (0 when it reaches it), from the circle itself: the lowest centre height whose circle does
    not cut the rail, minus radius, minus the rail's lowest height."""
    x0 = track.start + track.length / 2
    s = np.linspace(-radius, radius, 200_001)
    z = track.heights(x0 + s)[0]
    return float(np.max(z + np.sqrt(radius ** 2 - s ** 2)) - radius - z[s.size // 2])


@pytest.mark.parametrize("shape", ["cosine", "triangle"])
def test_a_defect_too_short_for_the_wheel_is_refused_where_the_wheel_spans_it(shape):
    """The point contact puts the wheel at the rail height under its centre; a real wheel spans
    a short dip. The refused lengths are those where the wheel, checked as a circle, cannot
    reach the dip's bottom (cosine: by any amount; triangle: by more than 1 % of the depth)."""
    import re

    from scenarios.track import BRIDGED_FRACTION

    radius, depth = 0.4575, 0.020
    with pytest.raises(ScenarioError, match="track.length_m = 0.2: .*use length_m >= ") as e:
        TopSurfaceDip(length=0.2, depth=depth, shape=shape).check_followable(radius)
    shortest = float(re.search(r"length_m >= ([0-9.e+-]+)", str(e.value)).group(1))
    tolerated = 1e-7 if shape == "cosine" else BRIDGED_FRACTION * depth
    ok = TopSurfaceDip(length=1.02 * shortest, depth=depth, shape=shape)
    ok.check_followable(radius)
    assert _gap_at_bottom(ok, radius) <= tolerated
    short = TopSurfaceDip(length=0.95 * shortest, depth=depth, shape=shape)
    with pytest.raises(ScenarioError, match="does not hold there"):
        short.check_followable(radius)
    assert _gap_at_bottom(short, radius) > tolerated
    # the paper's defects pass
    TopSurfaceDip(length=7.0, depth=0.020).check_followable(radius)
    CrossLevel(length=6.0, depth=0.010).check_followable(radius)


def test_a_measured_track_in_millimetres_is_refused_as_too_sharp(tmp_path):
    """The same cosine dip, 7 m and 20 mm, written in metres passes; written in millimetres
    (the rails bend 1000 times more sharply than any wheel follows) it is refused."""
    from scenarios.track import fra_track

    x = np.arange(0.0, 20.0, 0.25)
    dip = TopSurfaceDip(length=7.0, depth=0.020, start=5.0).heights(x)[0]
    for scale, ok in ((1.0, True), (1e3, False)):
        p = tmp_path / f"t{scale:g}.csv"
        rows = "\n".join(f"{xi},{zi * scale},{zi * scale}" for xi, zi in zip(x, dip))
        p.write_text("distance_m,left_m,right_m\n" + rows + "\n")
        t = read_track_csv(p)
        if ok:
            t.check_followable(0.4575)
        else:
            with pytest.raises(ScenarioError, match="left rail bends with curvature .* "
                                                    "heights in metres"):
                t.check_followable(0.4575)
    fra_track(1, 500.0, seed=2).check_followable(0.4575)   # the roughest FRA class passes
