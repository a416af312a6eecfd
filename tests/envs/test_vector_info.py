"""The native vector env's info: a snapshot per step, masks that cannot be changed."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import irs_gym  # noqa: F401 (registers the envs)

N = 3


def _vec() -> gym.vector.VectorEnv:
    return gym.make_vec(
        "IRS/YawTracking-v1",
        num_envs=N,
        vectorization_mode="vector_entry_point",
        driver="sine",
        episode_length=0.2,
    )


def test_an_info_is_not_changed_by_later_steps_or_resets():
    vec = _vec()
    vec.reset(seed=0)
    action = np.full((N, 1), 0.9, np.float32)
    _, _, _, _, info = vec.step(action)
    kept = {key: np.array(value, copy=True) for key, value in info.items()}
    for _ in range(30):  # past an autoreset
        vec.step(action)
    vec.reset(seed=1, options={"reset_mask": np.array([True, False, True])})
    for key, value in kept.items():
        np.testing.assert_array_equal(info[key], value, err_msg=key)


def test_pairs_are_per_env_front_rear_columns():
    vec = _vec()
    vec.reset(seed=0)
    _, _, _, _, info = vec.step(np.full((N, 1), 0.9, np.float32))
    core = vec.unwrapped.core
    col = core.info_columns
    rows = core.info[[col["front_saturated"], col["rear_saturated"]]].T
    np.testing.assert_array_equal(info["saturated"], rows != 0.0)
    rows = core.info[[col["front_rate_limited"], col["rear_rate_limited"]]].T
    np.testing.assert_array_equal(info["rate_limited"], rows)
    assert info["saturated"].shape == info["rate_limited"].shape == (N, 2)
    assert info["saturated"].dtype == bool
    assert info["rate_limited"].dtype == np.float64


def test_all_true_masks_are_read_only():
    vec = _vec()
    _, info = vec.reset(seed=0)
    _, _, _, _, info = vec.step(np.zeros((N, 1), np.float32))
    mask = info["_yaw_rate"]
    assert mask.dtype == bool
    assert mask.shape == (N,)
    assert mask.all()
    with pytest.raises(ValueError, match="read-only"):
        mask[0] = False


def test_partial_reset_masks_name_the_reset_envs():
    vec = _vec()
    vec.reset(seed=0)
    vec.step(np.zeros((N, 1), np.float32))
    rows = np.array([False, True, False])
    _, info = vec.reset(options={"reset_mask": rows})
    np.testing.assert_array_equal(info["_yaw_rate"], rows)
    assert info["yaw_rate_scale"][0] == 0.0
    assert info["yaw_rate_scale"][1] > 0.0
    # ... and the next full step's masks are all true again.
    _, _, _, _, info = vec.step(np.zeros((N, 1), np.float32))
    assert info["_yaw_rate"].all()
