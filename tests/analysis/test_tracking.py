"""The NRMSE against hand computations: plain, masked, zero reference, all axes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from irs_gym.analysis.tracking import nrmse, rms


def test_nrmse_is_the_rms_error_over_the_rms_reference() -> None:
    rng = np.random.default_rng(0)
    r = rng.normal(size=(200, 3))
    y = r + 0.1 * rng.normal(size=(200, 3))
    expected = np.sqrt(((y - r) ** 2).mean(axis=0)) / np.sqrt((r**2).mean(axis=0))
    np.testing.assert_allclose(nrmse(y, r), expected, rtol=1e-12)
    whole = nrmse(y, r, axis=None)
    assert isinstance(whole, float)
    assert whole == pytest.approx(np.sqrt(((y - r) ** 2).mean()) / np.sqrt((r**2).mean()))


def test_a_step_masked_in_either_input_is_left_out_of_both() -> None:
    y = np.ma.masked_array([1.1, 1.1, 50.0], mask=[False, False, True])
    r = np.array([1.0, 1.0, 7.0])  # its third step is not the masked one's pair
    assert nrmse(y, r) == pytest.approx(0.1)
    assert nrmse(
        np.array([1.1, 1.1, 50.0]), np.ma.masked_array(r, mask=[0, 0, 1])
    ) == pytest.approx(0.1)


def test_without_a_reference_or_a_step_there_is_no_nrmse() -> None:
    assert math.isnan(nrmse(np.ones(4), np.zeros(4)))
    nothing = np.ma.masked_array(np.ones((3, 2)), mask=True)
    assert np.isnan(nrmse(nothing, nothing)).all()
    assert np.isnan(rms(nothing)).all()
