"""The one-step maps' block structure holds up to rounding (``randomize=0.9`` resets)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import irs_gym  # noqa: F401  (registers the envs)
from irs_gym.catalogue import get_vehicle
from irs_gym.dynamics import ChainConfig, plant_row
from irs_gym.dynamics import period as kernel


def test_rounding_outside_the_structure_is_zeroed_and_real_entries_raise() -> None:
    rows = kernel.chain_parameter_rows([(get_vehicle("irs2"), 3.0)], ChainConfig())
    phi = rows[:, kernel.PHI : kernel.PHI + 64].reshape(1, 8, 8).copy()
    gamma = rows[:, kernel.GAMMA : kernel.GAMMA + 16].reshape(1, 8, 2).copy()
    rounded = phi.copy()
    assert plant_row._PHI_ZERO[4, 6]  # front servo row, rear servo column: structurally zero
    rounded[0, 4, 6] = 3e-17
    plant_row._check_structure(rounded, gamma.copy())
    assert rounded[0, 4, 6] == 0.0
    np.testing.assert_array_equal(rounded[:, ~plant_row._PHI_ZERO], phi[:, ~plant_row._PHI_ZERO])
    wrong = phi.copy()
    wrong[0, 4, 6] = 1e-3
    with pytest.raises(RuntimeError, match="block structure"):
        plant_row._check_structure(wrong, gamma.copy())


def test_randomize_0_9_resets_at_seed_189() -> None:
    # Seed 189 used to trip the exact != 0 check on 1e-16 rounding of the matrix exponential.
    env = gym.make("IRS/YawTracking-v1", randomize=0.9)
    obs, _ = env.reset(seed=189)
    assert env.observation_space.contains(obs)


def test_randomize_0_9_resets_on_3000_seeds() -> None:
    # Reset only (the structure is checked when the episode's car is built): a few seconds.
    env = gym.make("IRS/YawTracking-v1", randomize=0.9)
    for seed in range(3000):
        obs, _ = env.reset(seed=seed)
        assert np.isfinite(obs).all()
