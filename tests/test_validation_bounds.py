"""The bounded checks of ``irs_gym.validation``: sizes, float ranges, numpy scalars, actions."""

from __future__ import annotations

import numpy as np
import pytest

from irs_gym.validation import (
    ParameterError,
    check_action,
    check_floats_in_range,
    check_in_range,
    check_positive_int,
    check_size,
)


def test_check_size_names_the_bound_and_takes_numpy_integers() -> None:
    assert check_size(np.int64(4), "n", 10) == 4
    assert type(check_size(np.int32(4), "n", 10)) is int
    for bad in (11, 0, 10**12, True, np.True_, 4.0, np.float64(4.0), "4"):
        with pytest.raises(ParameterError, match=r"n must be an integer in \[1, 10\]"):
            check_size(bad, "n", 10)
    assert check_size(0, "h", 5, low=0) == 0


def test_scalar_checks_take_numpy_reals_and_refuse_bools() -> None:
    assert check_in_range(np.float32(0.5), "x", 0.0, 1.0) == 0.5
    assert check_positive_int(np.int64(3), "k") == 3
    for bad in (True, np.True_, np.bool_(False)):
        with pytest.raises(ParameterError, match="real number"):
            check_in_range(bad, "x", 0.0, 1.0)
        with pytest.raises(ParameterError):
            check_positive_int(bad, "k")


def test_check_floats_in_range_equals_the_scalar_check() -> None:
    assert check_floats_in_range((0.1, 0.2), "a", 0.0, 1.0) == (0.1, 0.2)
    assert check_floats_in_range((np.float32(0.5), 1), "a", 0.0, 1.0) == (0.5, 1.0)
    with pytest.raises(ParameterError, match=r"a must be in \[0, 1\], got 2.0"):
        check_floats_in_range((0.1, 2.0), "a", 0.0, 1.0)
    with pytest.raises(ParameterError, match="a must be in"):
        check_floats_in_range((0.1, float("nan")), "a", 0.0, 1.0)


def test_check_action_skips_the_ignored_entries_but_not_their_type() -> None:
    skip = np.array([True, False])
    np.testing.assert_array_equal(check_action([[np.nan], [0.5]], 2, skip=skip), [0.0, 0.5])
    with pytest.raises(ParameterError, match="finite"):
        check_action([[0.5], [np.nan]], 2, skip=skip)
    with pytest.raises(ParameterError, match="dtype complex") as err:
        check_action(np.array([[1j], [0.0]]), 2, skip=skip)
    assert "\n" not in str(err.value)
