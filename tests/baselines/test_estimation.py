import numpy as np
import pytest
import scipy.signal

import irs_gym
from baselines.estimation import (
    bicycle_parameters,
    regressor,
    rls_update,
    state_variable_filter,
)
from irs_gym.dynamics import bicycle_matrices

IRS2 = irs_gym.get_vehicle("irs2")


def test_bicycle_parameters_are_the_yaw_rate_polynomials():
    theta = bicycle_parameters(IRS2, 3.0)
    A, B = bicycle_matrices(IRS2, 3.0)
    # D(s) = det(sI - A_2x2): d1 = -trace, d0 = det.
    assert theta[0] == pytest.approx(-np.trace(A[:2, :2]))
    assert theta[1] == pytest.approx(np.linalg.det(A[:2, :2]))
    assert theta[2] == pytest.approx(B[1, 0])  # nf1 = a Cf / Iz
    assert theta[4] == pytest.approx(B[1, 1])  # nr1 = -b Cr / Iz
    assert theta[2] > 0 > theta[4]


def test_state_variable_filter_matches_the_continuous_filter_at_low_frequency():
    lam, dt = 15.0, 0.01
    svf = state_variable_filter(lam, dt)
    for w in (0.5, 3.0, 10.0):
        s = 1j * w
        got = svf.frequency_response([w])[0, :, 0]
        expected = np.array([s * s, s, 1.0]) / (s + lam) ** 2
        np.testing.assert_allclose(got, expected, rtol=0.02)


def test_regression_holds_on_simulated_bicycle_signals():
    # Simulate the bicycle model from smooth steer angles; the SVF regression
    # z = phi @ theta then holds up to the filters' discretization error.
    dt, n = 0.01, 600
    t = np.arange(n) * dt
    delta_f = 0.05 * np.sin(2.1 * t) + 0.03 * np.sin(5.3 * t + 1.0)
    delta_r = 0.02 * np.sin(3.7 * t + 0.4)
    A, B = bicycle_matrices(IRS2, 3.0)
    sys = scipy.signal.StateSpace(A[:2, :2], B[:2], [[0.0, 1.0]], [[0.0, 0.0]])
    _, r, _ = scipy.signal.lsim(sys, np.stack([delta_f, delta_r], 1), t, interp=True)
    svf = state_variable_filter(15.0, dt)
    xs = [np.zeros((1, 2)) for _ in range(3)]
    theta = bicycle_parameters(IRS2, 3.0)
    errors, scale = [], []
    for k in range(n):
        outs = []
        for j, sig in enumerate((r, delta_f, delta_r)):
            y, xs[j] = svf.step(xs[j], np.array([[sig[k]]]))
            outs.append(y)
        z, phi = regressor(*outs)
        errors.append(z[0] - phi[0] @ theta)
        scale.append(z[0])
    errors, scale = np.array(errors[200:]), np.array(scale[200:])
    assert np.sqrt(np.mean(errors**2)) < 0.01 * np.sqrt(np.mean(scale**2))


def test_rls_recovers_a_linear_model_and_caps_the_covariance():
    rng = np.random.default_rng(0)
    truth = np.array([[2.0, -1.0, 0.5]])
    theta, cov = np.zeros((1, 3)), np.eye(3)[None] * 100.0
    for _ in range(300):
        phi = rng.standard_normal((1, 3))
        theta, cov, _ = rls_update(theta, cov, phi, phi @ truth[0], 0.99, 1e4)
    np.testing.assert_allclose(theta, truth, atol=1e-4)
    # Without excitation the forgetting stops at the trace cap.
    for _ in range(3000):
        theta, cov, _ = rls_update(theta, cov, np.zeros((1, 3)), np.zeros(1), 0.99, 1e4)
    assert np.trace(cov[0]) <= 1e4
    np.testing.assert_allclose(theta, truth, atol=1e-4)
