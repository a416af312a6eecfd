import math

import control
import numpy as np
import pytest
import scipy.signal

import irs_gym
from irs_gym.dynamics import ChainConfig, chain_matrices
from irs_gym.dynamics.zoh import history_length, lift, substep_sources, zoh


def random_system(rng, n=5, m=2):
    A = rng.normal(size=(n, n)) - 2.0 * np.eye(n)
    B = rng.normal(size=(n, m))
    return A, B


@pytest.mark.parametrize("dt", [0.001, 0.01, 0.1])
def test_zoh_equals_scipy_cont2discrete(dt):
    A, B = chain_matrices(irs_gym.get_vehicle("irs2"), 3.0, ChainConfig())
    phi, gamma = zoh(A, B, dt)
    ref = scipy.signal.cont2discrete((A, B, np.eye(8), np.zeros((8, 2))), dt, method="zoh")
    np.testing.assert_allclose(phi, ref[0], rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(gamma, ref[1], rtol=1e-10, atol=1e-16)


def test_zoh_equals_python_control_c2d():
    A, B = chain_matrices(irs_gym.get_vehicle("irs3"), 2.0, ChainConfig())
    sys = control.c2d(control.ss(A, B, np.eye(8), np.zeros((8, 2))), 0.001, method="zoh")
    phi, gamma = zoh(A, B, 0.001)
    np.testing.assert_allclose(phi, sys.A, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(gamma, sys.B, rtol=1e-10, atol=1e-16)


def test_batched_zoh_equals_one_at_a_time():
    rng = np.random.default_rng(0)
    systems = [random_system(rng) for _ in range(4)]
    A = np.stack([s[0] for s in systems])
    B = np.stack([s[1] for s in systems])
    phi, gamma = zoh(A, B, 0.01)
    for i, (a, b) in enumerate(systems):
        p, g = zoh(a, b, 0.01)
        np.testing.assert_allclose(phi[i], p, rtol=1e-13, atol=1e-15)
        np.testing.assert_allclose(gamma[i], g, rtol=1e-13, atol=1e-15)


def test_substep_sources_for_the_testbed_delay():
    # 15 ms delay, 10 ms control period: plant steps 0-4 of a period still see
    # the command of two periods ago, steps 5-9 the previous one.
    assert substep_sources(15, 10) == [2, 2, 2, 2, 2, 1, 1, 1, 1, 1]
    assert history_length(15, 10) == 2
    assert substep_sources(0, 10) == [0] * 10
    assert history_length(0, 10) == 0
    assert substep_sources(10, 10) == [1] * 10
    assert substep_sources(15, 1) == [15]


@pytest.mark.parametrize("delay", [0, 3, 10, 15, 23])
@pytest.mark.parametrize("substeps", [1, 4, 10])
def test_substep_sources_are_the_exact_sample_shift(delay, substeps):
    # Plant step j of period k runs at plant time t = kP + j and must see the
    # command issued at control step floor((t - D) / P).
    k = 7
    for j, src in enumerate(substep_sources(delay, substeps)):
        issued = math.floor((k * substeps + j - delay) / substeps)
        assert k - src == issued
    assert max(substep_sources(delay, substeps)) <= history_length(delay, substeps)


@pytest.mark.parametrize("delay", [0, 3, 10, 15, 23])
@pytest.mark.parametrize("substeps", [1, 4, 10])
def test_lift_equals_plant_step_by_plant_step_with_a_delay_line(delay, substeps):
    rng = np.random.default_rng(delay * 100 + substeps)
    A, B = random_system(rng)
    dt = 0.001
    maps = lift(A, B, dt, substeps, delay)
    phi, gamma = zoh(A, B, dt)
    n_periods = 12
    commands = rng.normal(size=(n_periods, 2))
    held = np.repeat(commands, substeps, axis=0)
    delayed = np.vstack([np.zeros((delay, 2)), held])[: len(held)]
    # Reference: one plant step at a time.
    x = np.zeros(5)
    reference = [x]
    for u in delayed:
        x = phi @ x + gamma @ u
        reference.append(x)
    reference = np.array(reference)
    # Lifted: one control period at a time, stacked commands most recent first.
    hist = history_length(delay, substeps)
    x = np.zeros(5)
    for k in range(n_periods):
        stack = [commands[k - i] if k - i >= 0 else np.zeros(2) for i in range(hist + 1)]
        z = np.concatenate(stack)
        x_samples = maps.phi_samples @ x + maps.gamma_samples @ z
        np.testing.assert_allclose(
            x_samples, reference[k * substeps + 1 : (k + 1) * substeps + 1], rtol=1e-10, atol=1e-12
        )
        x_next = maps.phi_period @ x + maps.gamma_period @ z
        np.testing.assert_allclose(x_next, x_samples[-1], rtol=1e-13, atol=1e-15)
        x = x_next


def test_lift_period_map_is_the_plant_step_map_to_the_power_p():
    A, B = chain_matrices(irs_gym.get_vehicle("irs2"), 3.0, ChainConfig())
    maps = lift(A, B, 0.001, 10, 15)
    np.testing.assert_allclose(
        maps.phi_period, np.linalg.matrix_power(maps.phi, 10), rtol=1e-12, atol=1e-15
    )
    # With a 15 ms delay the current command does not act within its own period.
    np.testing.assert_array_equal(maps.gamma_period[:, :2], 0.0)
    # ... and the one-step map is the exact ZOH over 10 ms for a constant input.
    phi10, gamma10 = zoh(A, B, 0.01)
    stacked = maps.gamma_period.reshape(8, 3, 2).sum(axis=1)
    np.testing.assert_allclose(maps.phi_period, phi10, rtol=1e-11, atol=1e-14)
    np.testing.assert_allclose(stacked, gamma10, rtol=1e-10, atol=1e-14)
    assert maps.sources == tuple(substep_sources(15, 10))


def test_lift_is_batched_over_leading_axes():
    rng = np.random.default_rng(3)
    systems = [random_system(rng) for _ in range(3)]
    A = np.stack([s[0] for s in systems])
    B = np.stack([s[1] for s in systems])
    batched = lift(A, B, 0.002, 5, 7)
    for i, (a, b) in enumerate(systems):
        single = lift(a, b, 0.002, 5, 7)
        np.testing.assert_allclose(batched.gamma_samples[i], single.gamma_samples, rtol=1e-12)
        np.testing.assert_allclose(batched.phi_samples[i], single.phi_samples, rtol=1e-12)
