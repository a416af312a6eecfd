"""Smoke tests: SB3 PPO trains a few thousand steps on every id, once in subprocesses."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import SubprocVecEnv

import irs_gym

PPO_SMALL = {"n_steps": 256, "batch_size": 128, "n_epochs": 2, "seed": 0, "device": "cpu"}


@pytest.fixture(autouse=True)
def one_torch_thread():
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


@pytest.mark.slow
@pytest.mark.parametrize("env_id", irs_gym.ENV_IDS)
def test_ppo_trains_on_each_id(env_id):
    env = gym.make(env_id, episode_length=2.0)
    model = PPO("MlpPolicy", env, **PPO_SMALL)
    model.learn(total_timesteps=2048)
    obs, _ = env.reset(seed=0)
    action, _ = model.predict(obs, deterministic=True)
    assert env.action_space.contains(action)
    assert np.isfinite(model.logger.name_to_value.get("train/loss", 0.0))


@pytest.mark.slow
def test_ppo_trains_in_subprocesses_that_find_the_ids_on_their_own():
    # The child processes (forkserver/spawn) import nothing from this test:
    # the "irs_gym:" prefix makes gymnasium import irs_gym, which registers.
    vec = make_vec_env(
        "irs_gym:IRS/YawTracking-v1",
        n_envs=2,
        vec_env_cls=SubprocVecEnv,
        vec_env_kwargs={"start_method": "spawn"},
        env_kwargs={"episode_length": 2.0},
    )
    try:
        model = PPO("MlpPolicy", vec, **PPO_SMALL)
        model.learn(total_timesteps=1024)
        assert model.num_timesteps >= 1024
    finally:
        vec.close()
