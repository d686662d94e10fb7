"""The compiled column reductions give numpy's numbers (to the last bit on the numpy these were
written against, which reduces a C-contiguous array's first axis row by row; a later numpy
that orders its additions otherwise may differ by rounding, which :func:`_same` allows)."""
import numpy as np
import pytest

from inverse import reductions as R


def _same(got, want):
    """Equal to a few units in the last place of the array's scale: numpy's order of
    additions, not the kernels', may move by rounding between numpy versions."""
    got, want = np.asarray(got), np.asarray(want)
    assert got.shape == want.shape
    scale = np.max(np.abs(want), initial=0.0)
    np.testing.assert_allclose(got, want, rtol=0,
                               atol=64 * np.finfo(float).eps * max(scale, 1e-300))


def _arrays(seed):
    rng = np.random.default_rng(seed)
    for n in (1, 2, 7, 8, 9, 1000, 91_003):
        for k in (1, 2, 3, 4, 8, 9):
            scale = 10.0 ** rng.uniform(-6, 4, size=k)
            yield rng.standard_normal((n, k)) * scale + rng.uniform(-3, 3, size=k) * scale


@pytest.mark.parametrize("seed", [0, 1])
def test_centred_std_is_numpys(seed):
    for x in _arrays(seed):
        views = (x, np.column_stack([x[:, j] for j in range(x.shape[1])]), np.asfortranarray(x),
                 x[:, :2], x[:, -2:], x[::2])       # the numbers of numpy on a C copy
        for a in views:
            c, s = R.centred_std(a)
            copy = np.ascontiguousarray(a)
            ref = copy - copy.mean(axis=0)
            _same(c, ref)
            _same(s, np.std(ref, axis=0))


@pytest.mark.parametrize("seed", [2, 3])
def test_column_energies_are_numpys(seed):
    for x in _arrays(seed):
        if x.shape[0] < 2:
            continue
        m = max(1, x.shape[1] // 2)
        # views of one array, as the speed check's are (its columns' halves: not contiguous)
        for f, r in ((x[:-1], x[1:] * 0.7), (x[:-1, :m], x[1:, x.shape[1] - m:])):
            got = R.column_energies(f, r)
            want = np.sum(f ** 2, axis=0), np.sum(r ** 2, axis=0), np.sum(f * r, axis=0)
            for g, w in zip(got, want):
                _same(g, w)


@pytest.mark.parametrize("seed", [4, 5])
def test_cumulative_row_energy_is_numpys(seed):
    for x in _arrays(seed):
        for a in (x, x[:, : max(1, x.shape[1] // 2)]):     # contiguous and a column slice
            want = np.concatenate([[0.0], np.cumsum(np.sum(a ** 2, axis=1))])
            _same(R.cumulative_row_energy(a), want)


def test_sequential_shapes():
    assert R.sequential(np.zeros((5, 2)))
    assert not R.sequential(np.zeros((5, 1)))
    assert not R.sequential(np.asfortranarray(np.zeros((5, 3))))
    assert not R.sequential(np.zeros((5, 3), dtype=np.float32))


@pytest.mark.parametrize("columns", [1, 2])
def test_lagged_products_by_column_are_the_blocks(columns):
    """The sync and speed checks' lagged products of one or two columns (1-D transforms per
    column) are the block path's numbers to the last bit."""
    from inverse import checks

    rng = np.random.default_rng(columns)
    for n, k_lo, k_hi in ((91_000, -500, 500), (40_000, 0, 2873), (3_000, -40, 900),
                          (20_000, 5, 17_000)):
        x = rng.standard_normal((n, 2 * columns))
        a, b = x[:, :columns], x[:, columns:]
        want = checks._lagged_products_blocks(a, b, k_lo, k_hi)
        _same(checks.lagged_products(a, b, k_lo, k_hi), want)
        if columns == 1:
            _same(checks.lagged_products(a[:, 0], b[:, 0], k_lo, k_hi), want)


@pytest.mark.parametrize("columns", [1, 2, 3, 4, 5, 7, 8, 9, 12, 16, 19])
def test_section_passes_are_the_sections_loop(columns):
    """The one-section filter pass with its states in locals, 8/4/2/1 columns at a time, is
    the generic sections' loop to the last bit, forwards and backwards."""
    from inverse import integration

    rng = np.random.default_rng(columns)
    x = rng.standard_normal((5_000, columns)).cumsum(axis=0)
    for btype, wn in (("lowpass", 0.08), ("highpass", 0.0008)):
        sos, zi = integration._butterworth(2, wn, btype)
        for reverse in (False, True):
            want, got = x.copy(), x.copy()
            integration._sos_pass(sos, zi, want, reverse)
            integration._section_passes(sos, zi, got, reverse)
            assert np.array_equal(got, want)


@pytest.mark.parametrize("seed", [6, 7])
def test_detrended_is_numpys(seed):
    from inverse.integration import line_slope
    from inverse.inputs import detrend_linear

    for x in _arrays(seed):
        for a in (x, x[:, 0], np.asfortranarray(x)):
            k = np.arange(a.shape[0], dtype=float) - 0.5 * (a.shape[0] - 1)
            want = a - a.mean(axis=0) - np.multiply.outer(k, line_slope(a))
            _same(detrend_linear(a), want)


def test_turn_channels_is_to_track_plane():
    """The lateral forces turned channel by channel are the stacked groups' numbers."""
    from inverse.track_plane import to_track_plane, turn_channels
    from scenarios import channels as ch

    rng = np.random.default_rng(8)
    n = 3_000
    names = ch.FORCE_SS_Z + ch.FORCE_SS_Y + ch.FORCE_PS_Z + ch.FORCE_PS_Y
    forces = {c: rng.standard_normal(n) * 1e4 for c in names}
    wheel_z = rng.standard_normal((n, 8)) * 1e-3
    groups = {g: np.column_stack([forces[c] for c in g])
              for g in (ch.FORCE_SS_Z, ch.FORCE_SS_Y, ch.FORCE_PS_Z, ch.FORCE_PS_Y)}
    want = to_track_plane(groups, wheel_z, 1.0)
    got = turn_channels(forces, wheel_z, 1.0)
    assert set(got) == set(ch.FORCE_SS_Y + ch.FORCE_PS_Y)
    for g in (ch.FORCE_SS_Y, ch.FORCE_PS_Y):
        for j, c in enumerate(g):
            assert np.array_equal(got[c], want[g][:, j])
    del forces[ch.FORCE_PS_Z[3]]           # a group without its vertical partner: left as is
    assert set(turn_channels(forces, wheel_z, 1.0)) == set(ch.FORCE_SS_Y)


@pytest.mark.parametrize("band", [(2.0, 40.0), (0.1, 1.0), (0.5, 5.0), (0.5, 20.0)])
def test_zero_phase_band_is_two_zero_phase_filters(band):
    """The band-pass in one padded buffer is the low-pass then the high-pass, to the bit; a
    record too short for them is refused alike."""
    from inverse.integration import zero_phase, zero_phase_band
    from scenarios.errors import ScenarioError

    rng = np.random.default_rng(9)
    for shape in ((4_000, 3), (4_000,), (10, 2), (11, 1)):
        x = rng.standard_normal(shape).cumsum(axis=0)
        want = zero_phase(zero_phase(x, 1e-3, band[1]), 1e-3, band[0], btype="highpass")
        assert np.array_equal(zero_phase_band(x, 1e-3, band), want)
        if x.ndim == 2:         # the columns stacked straight into the padded buffer
            assert np.array_equal(zero_phase_band(list(x.T), 1e-3, band), want)
    with pytest.raises(ScenarioError, match="zero-phase filter"):
        zero_phase_band(np.zeros(9), 1e-3, band)
    with pytest.raises(ScenarioError, match="zero-phase filter"):
        zero_phase_band([np.zeros(9), np.ones(9)], 1e-3, band)
