import numpy as np
import pytest

from baselines.errors import ModelFollowingError
from baselines.polynomial import (
    add_rational,
    cancel_common_roots,
    common_roots,
    exact_divide,
    scale_variable,
    trim,
)


def test_scale_variable_round_trip_and_meaning():
    p = np.array([2.0, -3.0, 5.0])
    assert np.polyval(scale_variable(p, 7.0), 0.5) == pytest.approx(np.polyval(p, 3.5))
    np.testing.assert_allclose(scale_variable(scale_variable(p, 7.0), 1 / 7.0), p)


def test_exact_divide_and_its_error():
    quotient = exact_divide(np.poly([-1.0, 2.0, -300.0]), [1.0, -2.0], "test")
    np.testing.assert_allclose(quotient, np.poly([-1.0, -300.0]))
    with pytest.raises(ModelFollowingError):
        exact_divide(np.poly([-1.0, -3.0]), [1.0, -2.0], "test")


def test_cancel_common_roots_keeps_the_transfer_function():
    num = 3.0 * np.poly([-1.0, 2.0, -5.0 + 1j, -5.0 - 1j])
    den = 2.0 * np.poly([2.0, -7.0, -5.0 + 1j, -5.0 - 1j, -9.0])
    n, d = cancel_common_roots(num, den)
    assert n.size == 2
    assert d.size == 3
    assert d[0] == 1.0
    for s in (0.1j, 2.0j, 30.0j):
        assert np.polyval(n, s) / np.polyval(d, s) == pytest.approx(
            np.polyval(num, s) / np.polyval(den, s), rel=1e-9
        )


def test_add_rational_uses_the_least_common_denominator():
    n, d = add_rational([1.0], np.poly([-1.0, -2.0]), [3.0], np.poly([-2.0, -4.0]))
    assert d.size == 4  # (s + 1)(s + 2)(s + 4): degree 3, not 4
    for s in (0.2j, 3.0j, 1.0 + 1j):
        expected = 1 / np.polyval(np.poly([-1.0, -2.0]), s) + 3 / np.polyval(
            np.poly([-2.0, -4.0]), s
        )
        assert np.polyval(n, s) / np.polyval(d, s) == pytest.approx(expected, rel=1e-10)


def test_common_roots_tolerance_is_relative():
    assert common_roots(np.poly([-100.0]), np.poly([-100.05]), 1e-3).size == 1
    assert common_roots(np.poly([-100.0]), np.poly([-100.5]), 1e-3).size == 0


def test_trim_drops_only_exact_zeros_by_default():
    np.testing.assert_array_equal(trim([0.0, 0.0, 1e-20, 1.0]), [1e-20, 1.0])
    np.testing.assert_array_equal(trim([0.0, 0.0]), [0.0])
