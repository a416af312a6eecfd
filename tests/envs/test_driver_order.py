"""The open-loop driver evaluates a vector env's envs grouped by driver kind: the same commands."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

import irs_gym  # noqa: F401  (registers the envs)

N = 64


def _vec(**kwargs):
    return gym.make_vec(
        "IRS/YawTracking-v1", num_envs=N, vectorization_mode="vector_entry_point", **kwargs
    )


def test_a_random_driver_orders_the_envs_by_kind_after_each_reset():
    vec = _vec(episode_length=0.05)  # (the default driver: random kinds per episode)
    core = vec.unwrapped.core
    vec.reset(seed=0)
    for _ in range(60):  # (autoresets draw new kinds)
        vec.step(np.zeros((N, 1), np.float32))
        order = core._driver_order
        kinds = core.streams.params[order, 0]
        np.testing.assert_array_equal(np.sort(order), np.arange(N))
        assert np.all(np.diff(kinds) >= 0)
        assert len(np.unique(kinds)) > 1  # (mixed: the order is not the identity's)
    assert not np.array_equal(core._driver_order, np.arange(N))


def test_the_kind_order_gives_the_steps_of_the_env_order_to_the_bit():
    sorted_vec, plain = _vec(episode_length=0.05), _vec(episode_length=0.05)
    plain.unwrapped.core._mixed_kinds = False  # (evaluated in env order: 0, 1, ...)
    actions = np.random.default_rng(1).uniform(-1, 1, (70, N, 1)).astype(np.float32)
    a, b = sorted_vec.reset(seed=5)[0], plain.reset(seed=5)[0]
    np.testing.assert_array_equal(a, b)
    for action in actions:
        out_a, out_b = sorted_vec.step(action), plain.step(action)
        for x, y in zip(out_a[:4], out_b[:4], strict=True):
            np.testing.assert_array_equal(x, y)
        np.testing.assert_array_equal(out_a[4]["front_cmd"], out_b[4]["front_cmd"])
    assert np.array_equal(plain.unwrapped.core._driver_order, np.arange(N))


def test_a_fixed_driver_keeps_the_env_order():
    vec = _vec(driver="sine")
    vec.reset(seed=0)
    vec.step(np.zeros((N, 1), np.float32))
    np.testing.assert_array_equal(vec.unwrapped.core._driver_order, np.arange(N))
