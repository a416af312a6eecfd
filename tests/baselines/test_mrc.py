import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from baselines.errors import (
    CausalityError,
    CommonFactorError,
    InfeasibleDesignError,
    ModelFollowingError,
    UnstableCancellationError,
    UnstableClosedLoopError,
)
from baselines.mrc import mrc_design, solve_diophantine, split_zeros, sylvester_matrix
from baselines.polynomial import poly_from_roots

coeffs = st.lists(st.floats(-5, 5, allow_nan=False), min_size=1, max_size=5)


@given(a=coeffs, b=coeffs, x=coeffs, y=coeffs)
@settings(max_examples=50, deadline=None)
def test_sylvester_matrix_times_coefficients_is_numpy_polynomial_arithmetic(a, b, x, y):
    a, b = np.array([1.0, *a]), np.array([2.0, *b])
    x, y = np.array(x), np.array(y)
    M = sylvester_matrix(a, b, x.size - 1, y.size - 1)
    expected = np.polyadd(np.polymul(a, x), np.polymul(b, y))
    got = M @ np.concatenate([x, y])
    n = max(expected.size, got.size)
    pad = lambda v: np.concatenate([np.zeros(n - v.size), v])  # noqa: E731
    np.testing.assert_allclose(pad(got), pad(expected), atol=1e-9)


def test_sylvester_matrix_is_singular_exactly_for_common_roots():
    a = np.poly([-1.0, -2.0, -3.0])
    coprime = np.poly([-4.0, -5.0])
    shared = np.poly([-2.0, -5.0])
    assert abs(np.linalg.det(sylvester_matrix(a, coprime, 1, 2))) > 1e-6
    assert abs(np.linalg.det(sylvester_matrix(a, shared, 1, 2))) < 1e-9


@given(
    roots_a=st.lists(st.floats(-20, -0.5), min_size=2, max_size=4),
    roots_b=st.lists(st.floats(0.5, 20), min_size=0, max_size=2),
    roots_c=st.lists(st.floats(-30, -0.5), min_size=6, max_size=7),
)
@settings(max_examples=50, deadline=None)
def test_diophantine_solution_satisfies_the_equation(roots_a, roots_b, roots_c):
    a = np.poly(roots_a)
    b = 3.0 * np.poly(roots_b) if roots_b else np.array([3.0])
    c = np.poly(roots_c)
    x, y = solve_diophantine(a, b, c)
    assert x.size - 1 == c.size - a.size
    assert y.size - 1 == a.size - 2
    lhs = np.polyadd(np.polymul(a, x), np.polymul(b, y))
    # Compare at points on the scale of the roots (coefficients span decades).
    for s in (0.3j, 1.0 + 2.0j, 7.0j, -3.0 + 10.0j):
        assert np.polyval(lhs, s) == pytest.approx(np.polyval(c, s), rel=1e-7)


def test_diophantine_known_solution():
    # (s + 1)(s + 2) x + (s + 5) y = (s + 1)(s + 2)^2 has x = s + 2 - y1, y constant.
    a, b = np.array([1.0, 3.0, 2.0]), np.array([1.0, 5.0])
    c = np.polymul([1.0, 1.0], [1.0, 4.0, 4.0])
    x, y = solve_diophantine(a, b, c)
    np.testing.assert_allclose(x, [1.0, 2.0], atol=1e-12)
    np.testing.assert_allclose(y, [0.0, 0.0], atol=1e-12)


def test_diophantine_refuses_common_and_near_common_factors():
    a = np.poly([-1.0, -2.0])
    with pytest.raises(CommonFactorError, match="share"):
        solve_diophantine(a, np.poly([-2.0]), np.poly([-3.0] * 3))
    with pytest.raises(CommonFactorError):
        solve_diophantine(a, np.poly([-2.0001]), np.poly([-3.0] * 3))
    solve_diophantine(a, np.poly([-2.1]), np.poly([-3.0] * 3))  # outside the tolerance


def test_diophantine_refuses_too_low_a_right_hand_side():
    with pytest.raises(CausalityError, match="too low"):
        solve_diophantine(np.poly([-1.0, -2.0]), np.array([1.0]), np.array([1.0, 1.0]))


def test_split_zeros_keeps_unstable_and_poorly_damped_zeros():
    wn = 10.0
    poorly = poly_from_roots([wn * (-0.1 + 1j * np.sqrt(0.99)), wn * (-0.1 - 1j * np.sqrt(0.99))])
    b = 2.5 * np.polymul(np.polymul([1.0, 4.0], [1.0, -3.0]), poorly)
    plus, minus = split_zeros(b, min_damping=0.5)
    np.testing.assert_allclose(plus, [1.0, 4.0])
    assert minus[0] == pytest.approx(2.5)
    np.testing.assert_allclose(np.polymul(plus, minus), b, rtol=1e-12)


def _textbook_plant():
    # Astrom & Wittenmark style: A = (s + 1)(s + 2)(s + 3), B = 2 (s + 4)(1 - s / 10).
    a = np.poly([-1.0, -2.0, -3.0])
    b = 2.0 * np.polymul([1.0, 4.0], [-0.1, 1.0])
    am = np.poly([-2.0, -2.0, -5.0])
    bm = np.polymul([-0.1, 1.0], [20.0])  # keeps the NMP zero of B; unit DC gain
    return a, b, am, bm


def test_mrc_design_matches_the_model_exactly():
    a, b, am, bm = _textbook_plant()
    a0 = np.poly([-8.0])
    d = mrc_design(a, b, am, bm, a0)
    np.testing.assert_allclose(d.b_plus, [1.0, 4.0])
    np.testing.assert_allclose(np.polymul(d.b_plus, d.b_minus), b)
    # A R + B S = B+ A0 Am, and B T / (A R + B S) = Bm / Am.
    closed = np.polyadd(np.polymul(a, d.r), np.polymul(b, d.s))
    np.testing.assert_allclose(closed, d.closed_loop, rtol=1e-9, atol=1e-9)
    for s in (0.0, 0.5j, 3.0j, 20.0j):
        lhs = np.polyval(b, s) * np.polyval(d.t, s) / np.polyval(closed, s)
        assert lhs == pytest.approx(np.polyval(bm, s) / np.polyval(am, s), rel=1e-9)
    # Causality (eq. 33): proper S/R and T/R.
    assert d.s.size <= d.r.size
    assert d.t.size <= d.r.size


def test_mrc_design_reports_each_infeasibility_with_its_own_error():
    a, b, am, bm = _textbook_plant()
    a0 = np.poly([-8.0])
    with pytest.raises(CausalityError, match="pole excess"):
        mrc_design(a, b, np.poly([-5.0]), bm, a0)
    with pytest.raises(CausalityError, match="deg A0"):
        mrc_design(a, b, np.poly([-2.0, -5.0, -5.0]), b, np.ones(1), b_plus=[1.0])
    with pytest.raises(ModelFollowingError):
        mrc_design(a, b, am, [50.0], a0)
    with pytest.raises(UnstableCancellationError):
        mrc_design(a, b, am, bm, a0, b_plus=[1.0, -10.0])
    with pytest.raises(UnstableClosedLoopError, match="observer"):
        mrc_design(a, b, am, bm, np.poly([8.0]))
    with pytest.raises(UnstableClosedLoopError, match="reference"):
        mrc_design(a, b, np.poly([2.0, -2.0, -5.0]), bm, a0)
    with pytest.raises(CommonFactorError):
        mrc_design(np.poly([-1.0, -4.0, -3.0]), b, am, bm, a0)
    for err in (CausalityError, CommonFactorError, ModelFollowingError):
        assert issubclass(err, InfeasibleDesignError)
        assert issubclass(err, ValueError)
