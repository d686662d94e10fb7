"""The inverse reads the user's columns in place and its numerics are unchanged by the speed
work: read-only and non-contiguous columns give the same forces as the table itself; the
likelihood search on blocks of a long record picks what the whole record picks; the bands'
moving RMS equals the convolution it replaced."""
import numpy as np
import pandas as pd
import pytest

from inverse import api, invert, kalman
from scenarios import channels as ch
from scenarios.signals import Signals


def _strided_read_only(sig: Signals) -> Signals:
    """The same table held as one (n, k) C-order array that nobody may write: every column a
    strided, read-only view of it."""
    values = np.ascontiguousarray(sig.data.to_numpy(dtype=float))
    values.flags.writeable = False
    data = pd.DataFrame(values, columns=list(sig.data.columns), copy=False)
    return Signals(data, dict(sig.meta))


@pytest.mark.parametrize("method, options", [
    ("equilibrium", {}),
    ("kalman", {"band_draws": 1, "band_parameters": False}),
])
def test_read_only_non_contiguous_columns_give_the_same_forces(case1, method, options):
    strided = _strided_read_only(case1)
    col = strided.data[ch.ACC_CARBODY_Z[0]].to_numpy(copy=False)
    assert not col.flags.c_contiguous and not col.flags.writeable      # what is tested
    ref = invert(case1, method, **options).forces.data
    got = invert(strided, method, **options).forces.data
    assert list(got.columns) == list(ref.columns)
    np.testing.assert_array_equal(got.to_numpy(), ref.to_numpy())


def test_inputs_are_read_only_views_of_the_table(case1):
    strided = _strided_read_only(case1)
    spec, _, inputs, _, _ = api.prepare(strided, "equilibrium")
    table = strided.data.to_numpy(copy=False)
    for name in spec.required:
        col = inputs.columns[name]
        assert np.shares_memory(col, table), name                      # no copy
        assert not col.flags.writeable, name
        with pytest.raises(ValueError):
            col[0] = 0.0


def test_a_non_finite_value_in_a_view_is_still_named(case1):
    data = case1.data.copy()
    name = ch.ACC_SIDEFRAME_Z[2]
    data.loc[123, name] = np.inf
    with pytest.raises(Exception, match=f"{name}.*non-finite.*row 123"):
        invert(Signals(data, dict(case1.meta)), "equilibrium")


def test_force_table_holds_time_forces_then_bands_in_channel_order():
    n = 5
    forces = {ch.FORCE_WR_Z[1]: np.arange(n) + 1.0, ch.FORCE_SS_Z[0]: np.full(n, 2.0),
              ch.STD_PREFIX + ch.FORCE_SS_Z[0]: np.full(n, 0.5)}
    block = np.arange(2.0 * n).reshape(n, 2)          # a strided column, as Estimate holds
    forces[ch.FORCE_PS_Z[0]] = block[:, 1]
    table = api._force_table(np.linspace(0, 1, n), forces)
    assert list(table.columns) == ["time", ch.FORCE_SS_Z[0], ch.FORCE_PS_Z[0],
                                   ch.FORCE_WR_Z[1], ch.STD_PREFIX + ch.FORCE_SS_Z[0]]
    np.testing.assert_array_equal(table[ch.FORCE_PS_Z[0]].to_numpy(), block[:, 1])
    np.testing.assert_array_equal(table["time"].to_numpy(), np.linspace(0, 1, n))


def test_search_segments_whole_short_record_blocks_of_a_long_one():
    assert kalman.search_segments(4546) == [(slice(0, 4546), 90)]
    n = 600_001
    parts = kalman.search_segments(n)
    assert len(parts) == kalman.SEARCH_BLOCKS
    length = kalman.SEARCH_SAMPLES // kalman.SEARCH_BLOCKS
    assert all(p.stop - p.start == length and skip == length // 8 for p, skip in parts)
    assert parts[0][0].start == 0 and parts[-1][0].stop == n          # spread over the record
    assert all(a.stop <= b.start for (a, _), (b, _) in zip(parts, parts[1:]))


@pytest.mark.parametrize("ratio", [1e2, 1e6, 1e10])
def test_likelihood_search_on_blocks_picks_the_whole_records_jerk_intensity(ratio):
    """A long record of an integrated random walk (jerk intensity ``ratio`` times the noise
    variance per s⁵) measured with unit white noise: the blocks pick the grid value the whole
    record picks, and it is the true one."""
    dt, n = 1e-3, 300_000
    rng = np.random.default_rng(7)
    jerk = rng.standard_normal(n) * np.sqrt(ratio * dt)
    acc = np.cumsum(np.cumsum(jerk) * dt)
    y = (acc + rng.standard_normal(n))[:, None]
    on_blocks = kalman.smooth_accelerations(y, dt, np.ones(1))["models"][0]
    grid = tuple(kalman._irw_unit(dt, r) for r in kalman._RATIO_GRID)
    whole = kalman.estimator.innovation_log_likelihood(grid, y, np.ones(1), skip=n // 50)
    assert on_blocks is grid[int(np.argmax(whole[:, 0]))]
    assert on_blocks is kalman._irw_unit(dt, kalman._RATIO_GRID[
        int(np.argmin(np.abs(np.log10(kalman._RATIO_GRID) - np.log10(ratio))))])


@pytest.mark.parametrize("window", [2, 3, 100, 101])
def test_moving_rms_equals_the_centred_convolution(window):
    rng = np.random.default_rng(window)
    var = rng.random((2345, 3)) ** 8 * 1e8
    var[1000] = 1e12                                  # a spike leaves the window again
    ref = np.sqrt(np.apply_along_axis(
        lambda c: np.convolve(c, np.ones(window) / window, mode="same"), 0, var))
    got = kalman._moving_rms(var, window)
    np.testing.assert_allclose(got, ref, rtol=1e-9, atol=1e-6)


@pytest.mark.parametrize("layouts", ["CCC", "FFF", "CFC"])
def test_band_term_accumulation_in_place_equals_numpy(layouts):
    rng = np.random.default_rng(3)
    arrays = [np.asarray(rng.standard_normal((500, 8)) * 1e4, order=o) for o in layouts]
    total, changed, nominal = arrays
    expected = total + (changed - nominal) ** 2 / 3.0
    kalman._add_squared_change(total, changed, nominal, 3)
    np.testing.assert_array_equal(total, expected)           # in place, the same numbers
