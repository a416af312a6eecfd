"""The record checks the fits share: float arrays back, a clear error for each bad record."""

import numpy as np
import pytest

from irs_gym.analysis.records import check_record, check_uniform_step
from irs_gym.validation import ParameterError


def test_check_record_returns_float_arrays():
    t, x = check_record(range(8), [1] * 8, "t", "angle")
    assert t.dtype == x.dtype == np.float64
    np.testing.assert_array_equal(t, np.arange(8.0))


@pytest.mark.parametrize(
    ("t", "x", "match"),
    [
        (np.arange(7.0), np.zeros(7), "length >= 8"),
        (np.arange(8.0), np.zeros(9), r"shapes \(8,\) and \(9,\)"),
        (np.arange(8.0), [0.0] * 7 + [np.nan], "must be finite"),
        (np.r_[0.0, 2.0, 1.0, 3.0, 4.0, 5.0, 6.0, 7.0], np.zeros(8), "strictly increasing"),
    ],
)
def test_check_record_names_what_is_wrong(t, x, match):
    with pytest.raises(ParameterError, match=match):
        check_record(t, x, "t", "angle")


def test_check_uniform_step_returns_the_step_and_rejects_jitter():
    t = np.arange(100) * 0.01
    assert check_uniform_step(t, "t") == pytest.approx(0.01, rel=1e-12)
    t[50] += 1e-5
    with pytest.raises(ParameterError, match="t must be uniformly sampled"):
        check_uniform_step(t, "t")
