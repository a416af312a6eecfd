"""The vectorized sequence check gives the scalar checks' results and errors."""

from __future__ import annotations

import math

import numpy as np
import pytest

from irs_gym.validation import (
    ParameterError,
    check_finite,
    check_floats,
    check_nonnegative,
    check_positive,
)

CHECKS = [check_finite, check_positive, check_nonnegative]
SEQUENCES = [
    (),
    (0.5, 1.0, 2.0),
    (0.0, 1.0),
    (-1.0, 2.0),
    (1.0, math.nan),
    (1.0, math.inf),
    (1, 2.5),  # an int: the loop converts it
    (np.float64(1.5), 2.0),
    (1.0, True),
    (1.0, "x"),
]


def _loop(values, check):
    try:
        return tuple(check(x, "values", "s") for x in values)
    except ParameterError as exc:
        return str(exc)


def _vectorized(values, check):
    try:
        return check_floats(values, check, "values", "s")
    except ParameterError as exc:
        return str(exc)


@pytest.mark.parametrize("check", CHECKS)
@pytest.mark.parametrize("values", SEQUENCES)
def test_check_floats_equals_the_scalar_check_on_each_value(check, values):
    expected = _loop(values, check)
    got = _vectorized(values, check)
    assert got == expected
    if isinstance(got, tuple):
        assert all(type(x) is float for x in got)
