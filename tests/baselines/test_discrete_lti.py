import math

import numpy as np
import pytest
import scipy.signal

from baselines.discrete_lti import DiscreteLTI, sampled_loop_poles, tustin
from irs_gym.validation import ParameterError


@pytest.mark.parametrize(
    ("num", "den"),
    [([1.0], [1.0, 3.0]), ([2.0, 1.0, 5.0], [1.0, 4.0, 9.0]), ([3.0, 7.0], [1.0, 6.0, 11.0, 6.0])],
)
def test_tustin_matches_scipy_bilinear(num, den):
    nz, dz = tustin(num, den, 0.01)
    ref_n, ref_d, _ = scipy.signal.cont2discrete((num, den), 0.01, method="bilinear")
    np.testing.assert_allclose(nz, np.ravel(ref_n), rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(dz, ref_d, rtol=1e-10)


def test_tustin_refuses_improper_transfer_functions():
    with pytest.raises(ParameterError, match="proper"):
        tustin([1.0, 0.0, 0.0], [1.0, 1.0], 0.01)


def test_realization_has_the_transfer_functions_frequency_response():
    dt = 0.01
    n1, d = tustin([2.0, 1.0], [1.0, 4.0, 9.0], dt)
    n2, _ = tustin([0.5, 3.0, 1.0], [1.0, 4.0, 9.0], dt)
    lti = DiscreteLTI.from_transfer_functions([n1, n2], d, dt)
    w = np.array([0.1, 2.0, 30.0])
    z = np.exp(1j * w * dt)
    got = lti.frequency_response(w)
    np.testing.assert_allclose(got[:, 0, 0], np.polyval(n1, z) / np.polyval(d, z), rtol=1e-10)
    np.testing.assert_allclose(got[:, 0, 1], np.polyval(n2, z) / np.polyval(d, z), rtol=1e-10)


def test_batched_step_matches_scipy_dlsim():
    dt = 0.01
    nz, dz = tustin([1.0, 2.0], [1.0, 3.0, 5.0], dt)
    lti = DiscreteLTI.from_transfer_functions([nz], dz, dt)
    u = np.sin(np.arange(200) * 0.05)[:, None]
    x = np.zeros((2, lti.n_states))
    out = []
    for k in range(200):
        y, x = lti.step(x, np.array([[u[k, 0]], [2.0 * u[k, 0]]]))
        out.append(y[:, 0])
    out = np.array(out)
    _, ref = scipy.signal.dlsim((nz, dz, dt), u)
    np.testing.assert_allclose(out[:, 0], ref[:, 0], atol=1e-12)
    np.testing.assert_allclose(out[:, 1], 2.0 * ref[:, 0], atol=1e-12)


def test_block_diagonal_and_parallel_combine_filters():
    dt = 0.01
    a = DiscreteLTI.from_transfer_functions([[0.5, 0.0]], [1.0, -0.5], dt)
    b = DiscreteLTI.from_transfer_functions([[1.0]], [1.0, -0.9], dt)
    w = np.array([0.0, 1.0])
    both = DiscreteLTI.block_diagonal([a, b]).frequency_response(w)
    np.testing.assert_allclose(both[:, 0, 0], a.frequency_response(w)[:, 0, 0])
    np.testing.assert_allclose(both[:, 1, 1], b.frequency_response(w)[:, 0, 0])
    np.testing.assert_allclose(both[:, 0, 1], 0.0)
    summed = a.parallel(b).frequency_response(w)[:, 0, 0]
    np.testing.assert_allclose(
        summed, a.frequency_response(w)[:, 0, 0] + b.frequency_response(w)[:, 0, 0]
    )


def test_sampled_loop_pole_of_a_first_order_plant_with_p_control():
    # x' = -a x + b u, ZOH at h, u[k] = -k y[k]: pole e^{-a h} - k b (1 - e^{-a h}) / a.
    a, b, h, k = 2.0, 3.0, 0.05, 1.5
    phi = np.array([[math.exp(-a * h)]])
    gamma = np.array([b * (1 - math.exp(-a * h)) / a])
    ctrl = DiscreteLTI(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.array([[-k]]), h)
    poles = sampled_loop_poles(phi, [gamma], np.array([1.0]), ctrl, measured_input=0)
    assert poles[0].real == pytest.approx(math.exp(-a * h) - k * gamma[0])


def test_sampled_loop_poles_with_one_period_of_delay():
    # With u[k] acting one period late: z^2 - p z + k g = 0.
    p, g, k = 0.9, 0.2, 2.0
    ctrl = DiscreteLTI(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.array([[-k]]), 0.01)
    poles = sampled_loop_poles(
        np.array([[p]]), [np.array([0.0]), np.array([g])], np.array([1.0]), ctrl, 0
    )
    np.testing.assert_allclose(np.sort_complex(poles), np.sort_complex(np.roots([1.0, -p, k * g])))
