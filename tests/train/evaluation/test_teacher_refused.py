"""A run whose actor reads the privileged entry (a teacher) is not evaluated as a controller."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3 import PPO

import irs_gym  # noqa: F401  (registration)
from irs_gym.validation import ParameterError
from train.evaluation.learned import LearnedPolicy


def test_a_multi_input_teacher_is_refused_with_a_pointer_to_its_student():
    env = gym.make("IRS/YawTracking-v1", privileged=True)
    model = PPO("MultiInputPolicy", env, n_steps=64, batch_size=64, seed=0, device="cpu")
    with pytest.raises(ParameterError, match=r"privileged entry.*distilled student"):
        LearnedPolicy(model, None)
    env.close()


def test_an_asymmetric_critic_run_is_evaluated_on_the_documented_observation():
    from train.training.asymmetric import AsymmetricActorCriticPolicy

    env = gym.make("IRS/YawTracking-v1", privileged=True)
    model = PPO(AsymmetricActorCriticPolicy, env, n_steps=64, batch_size=64, seed=0, device="cpu")
    policy = LearnedPolicy(model, None)
    plain = gym.make("IRS/YawTracking-v1")
    obs, _ = plain.reset(seed=0)
    action, _ = policy.predict(obs)
    assert action.shape == (1,)
    assert np.all(np.isfinite(action))
    env.close()
    plain.close()
