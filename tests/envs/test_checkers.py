"""Gymnasium's and Stable-Baselines3's env checkers on every id.

pytest runs with warnings as errors. One warning is expected and filtered
here: ``render_mode='human' needs an interactive matplotlib backend``:
Gymnasium's checker makes the env in every render mode, and on a headless
machine the ``"human"`` mode has no window (it warns, by design, and shows
nothing).
"""

from __future__ import annotations

import gymnasium as gym
import pytest
from gymnasium.utils.env_checker import check_env as gymnasium_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import irs_gym

HEADLESS_HUMAN = r".*render_mode='human' needs an interactive matplotlib backend"

OPTION_SETS = [
    {},
    {"history": 4, "yaw_rate_noise": 0.02, "sensor_arm": True, "speed": (2.5, 3.5)},
]


@pytest.mark.filterwarnings(f"ignore:{HEADLESS_HUMAN}:UserWarning")
@pytest.mark.parametrize("options", OPTION_SETS)
@pytest.mark.parametrize("env_id", irs_gym.ENV_IDS)
def test_gymnasium_checker_passes(env_id, options):
    env = gym.make(env_id, **options)
    gymnasium_check_env(env.unwrapped)


@pytest.mark.parametrize("options", OPTION_SETS)
@pytest.mark.parametrize("env_id", irs_gym.ENV_IDS)
def test_sb3_checker_passes(env_id, options):
    sb3_check_env(gym.make(env_id, **options), warn=True)


@pytest.mark.filterwarnings(f"ignore:{HEADLESS_HUMAN}:UserWarning")
def test_both_checkers_pass_on_the_treadmill_env_with_a_speed_ramp():
    env = gym.make("IRS/Treadmill-v1", speed_profile="ramp")
    gymnasium_check_env(env.unwrapped)
    sb3_check_env(env, warn=True)
    sb3_check_env(irs_gym.envs.TreadmillEnv(speed_profile="ramp"), warn=True)
