"""The fast deterministic action equals SB3's ``predict`` to the bit."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import irs_gym  # noqa: F401  (registers the envs)
from train.evaluation.actor import deterministic_actor
from train.training.algos import algo_class


@pytest.mark.parametrize("algo", ["ppo", "a2c", "sac", "td3"])
def test_the_fast_action_is_predict_to_the_bit(algo: str) -> None:
    env = gym.make("IRS/YawTracking-v1", episode_length=1.0)
    model = algo_class(algo)("MlpPolicy", env, seed=1, device="cpu")
    actor = deterministic_actor(model)
    assert actor is not None
    rng = np.random.default_rng(0)
    for n in (1, 7, 64):
        # Wide observations drive the Gaussian's mean past the box: the clip counts too.
        obs = (rng.normal(size=(n, *env.observation_space.shape)) * 30).astype(np.float32)
        expected, _ = model.predict(obs, deterministic=True)
        got = actor(obs)
        assert got.dtype == expected.dtype
        np.testing.assert_array_equal(got, expected)


def test_a_recurrent_policy_keeps_predict() -> None:
    pytest.importorskip("sb3_contrib")
    env = gym.make("IRS/YawTracking-v1", episode_length=1.0)
    model = algo_class("recurrentppo")("MlpLstmPolicy", env, seed=1, device="cpu")
    assert deterministic_actor(model) is None


def test_state_dependent_exploration_keeps_predict() -> None:
    env = gym.make("IRS/YawTracking-v1", episode_length=1.0)
    model = algo_class("ppo")("MlpPolicy", env, seed=1, device="cpu", use_sde=True)
    assert deterministic_actor(model) is None
