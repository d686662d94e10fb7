"""``scenarios.delay.read_late``: a channel read late or early by any number of samples."""
import numpy as np
import pytest

from scenarios.delay import read_late


def test_an_integer_shift_moves_the_samples_exactly_and_holds_the_ends():
    x = np.random.default_rng(1).standard_normal(500)
    np.testing.assert_array_equal(read_late(x, 7)[:-7], x[7:])
    np.testing.assert_array_equal(read_late(x, 7)[-7:], x[-1])
    np.testing.assert_array_equal(read_late(x, -3)[3:], x[:-3])
    np.testing.assert_array_equal(read_late(x, -3)[:3], x[0])
    np.testing.assert_array_equal(read_late(x, 0.0), x)


@pytest.mark.parametrize("f_hz", [2.0, 50.0, 190.0, 400.0])
def test_a_fractional_shift_keeps_a_sine_to_0_4_of_the_rate(f_hz):
    """At 1 kHz a wheelset's ring on its contact (~190 Hz) read 18.8 samples late: the sine at
    t + 18.8 ms within 1e-4 of its amplitude (a straight line between samples: 0.11)."""
    t = np.arange(4000) * 1e-3
    y = read_late(np.sin(2 * np.pi * f_hz * t), 18.8)
    inner = slice(50, -50)
    np.testing.assert_allclose(y[inner], np.sin(2 * np.pi * f_hz * (t + 0.0188))[inner],
                               atol=1e-4)
    back = read_late(y, -18.8)
    np.testing.assert_allclose(back[inner], np.sin(2 * np.pi * f_hz * t)[inner], atol=2e-4)


def test_a_constant_stays_constant():
    np.testing.assert_allclose(read_late(np.full(100, 2.5), 3.25), 2.5, rtol=1e-12)
