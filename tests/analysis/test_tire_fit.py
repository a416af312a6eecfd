"""Cornering stiffness from tire-rig data: exact slopes and an independent brush tire."""

import numpy as np
import pytest

from irs_gym.analysis.tire_fit import fit_cornering_stiffness
from irs_gym.validation import ParameterError


def _brush_force(alpha, stiffness, peak):
    """Fiala brush tire, written out independently of irs_gym."""
    z = np.tan(alpha)
    zs = 3 * peak / stiffness
    f = (
        stiffness * z
        - stiffness**2 / (3 * peak) * z * np.abs(z)
        + (stiffness**3 / (27 * peak**2) * z**3)
    )
    return np.where(np.abs(z) < zs, f, peak * np.sign(alpha))


def _rig_data(noise: float, seed: int = 0):
    loads = np.array([10.0, 20.0, 30.0])  # N
    true_c = 15.0 * loads - 0.1 * loads**2  # N/rad per tire: degressive
    alpha = np.radians(np.linspace(-12.0, 12.0, 241))  # 0.1 deg steps
    rng = np.random.default_rng(seed)
    rows = []
    for fz, c in zip(loads, true_c, strict=True):
        f = _brush_force(alpha, c, 1.0 * fz) + 0.5 + rng.normal(0.0, noise * fz, alpha.size)
        rows.append((alpha, f, np.full(alpha.size, fz)))
    a, f, z = (np.concatenate(x) for x in zip(*rows, strict=True))
    return a, f, z, loads, true_c


def test_cornering_stiffness_is_exact_slope_of_a_cubic_at_zero_slip():
    alpha = np.linspace(-0.05, 0.05, 41)
    force = 2.0 + 120.0 * alpha - 300.0 * alpha**2 - 9000.0 * alpha**3
    fit = fit_cornering_stiffness(alpha, force, np.full(alpha.size, 25.0))
    assert fit.stiffness[0] == pytest.approx(120.0, rel=1e-10)
    assert fit.force_offset[0] == pytest.approx(2.0, rel=1e-10)


def test_cornering_stiffness_recovers_the_slope_of_noisy_tire_rig_data_per_load():
    a, f, z, loads, true_c = _rig_data(noise=0.01)  # 1 % of the normal load
    fit = fit_cornering_stiffness(a, f, z)
    np.testing.assert_array_equal(fit.normal_loads, loads)
    np.testing.assert_allclose(fit.stiffness, true_c, rtol=0.03)
    np.testing.assert_allclose(fit.force_offset, 0.5, atol=0.15)
    # The load fit C = p1 Fz + p2 Fz^2 follows the true law between the loads.
    between = np.array([12.0, 18.0, 25.0])
    np.testing.assert_allclose(
        fit.stiffness_at(between), 15 * between - 0.1 * between**2, rtol=0.03
    )
    np.testing.assert_allclose(fit.normalized_stiffness, true_c / loads, rtol=0.03)
    # Axle of two tires at 40 N: 2 C(20 N).
    assert fit.axle_stiffness(40.0) == pytest.approx(2 * (15.0 * 20 - 0.1 * 400), rel=0.03)


def test_cornering_stiffness_without_the_saturation_term_is_biased_on_a_brush_tire():
    a, f, z, _, true_c = _rig_data(noise=0.0)
    plain = fit_cornering_stiffness(a, f, z, saturation_term=False)
    assert np.all(plain.stiffness < 0.9 * true_c)  # a polynomial bends too early
    np.testing.assert_allclose(fit_cornering_stiffness(a, f, z).stiffness, true_c, rtol=2e-3)


def test_cornering_stiffness_needs_enough_points_near_zero_slip():
    alpha = np.radians([-10.0, -5.0, 5.0, 10.0, 0.5])
    with pytest.raises(ParameterError, match="needs at least"):
        fit_cornering_stiffness(alpha, 100 * alpha, np.full(5, 10.0))


@pytest.mark.parametrize("degree", [2.5, 0, 6, "3"])
def test_a_bad_degree_is_refused_not_truncated(degree):
    a, f, z, _, _ = _rig_data(noise=0.0)
    with pytest.raises(ParameterError, match="degree must be an int"):
        fit_cornering_stiffness(a, f, z, degree=degree)
