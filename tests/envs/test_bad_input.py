"""Bad options and actions get one clear error that names them (and memory stays bounded)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import irs_gym
from irs_gym.envs.config import MAX_EPISODE_LENGTH, MAX_HISTORY, MAX_SPEED
from irs_gym.validation import ParameterError


@pytest.mark.parametrize(
    ("option", "value", "message"),
    [
        ("episode_length", 1e12, r"episode_length must be in \(0, 86400\]"),
        ("history", 10**9, r"history must be an int in \[0, 1000\]"),
        ("speed", 1e4, r"speed must be in \(0, 100\]"),
        ("speed", (2.0, 1e4), r"speed\[1\] must be in \(0, 100\]"),
        ("control_period", 5.0, r"control_period must be in \(0, 1\]"),
        ("driver_options", [1, 2], "driver_options must be a dict"),
    ],
)
def test_out_of_range_options_are_refused_naming_the_option_and_its_range(option, value, message):
    with pytest.raises(ParameterError, match=message):
        gym.make("IRS/YawTracking-v1", **{option: value})


def test_the_option_bounds_are_the_documented_ones():
    assert (MAX_EPISODE_LENGTH, MAX_HISTORY, MAX_SPEED) == (86400.0, 1000, 100.0)
    doc = irs_gym.envs.YawTrackingEnv.__doc__
    assert "(0, 86400]" in doc and "[0, 1000]" in doc and "(0, 100]" in doc  # noqa: PT018


def test_a_long_episode_allocates_no_signal_table():
    env = gym.make("IRS/YawTracking-v1", episode_length=3600.0, max_episode_steps=360_000)
    streams = env.unwrapped.core.streams
    assert sum(a.nbytes for a in streams) <= 1024  # a few numbers per env, not 360k steps
    env.reset(seed=0)
    for _ in range(2100):  # past what an old block held: the stream has no end
        obs, *_ = env.step(np.zeros(1, np.float32))
    assert np.isfinite(obs).all()


@pytest.mark.parametrize(
    ("action", "message"),
    [
        (None, "got None"),
        (np.array([0.1 + 0.5j]), "real numbers"),
        (np.array(["0.1"]), "real numbers"),
        (np.array([object()], dtype=object), "real numbers"),
        ([[0.1], [0.2, 0.3]], "real numbers"),
        (np.array([np.nan], np.float32), "finite"),
        (np.zeros(2, np.float32), r"shape \(1, 1\) or \(1,\)"),
    ],
)
def test_bad_actions_are_refused_with_a_clear_error(action, message):
    env = gym.make("IRS/YawTracking-v1").unwrapped
    env.reset(seed=0)
    with pytest.raises(ParameterError, match=message):
        env.step(action)


def test_a_vector_env_refuses_a_step_before_reset_like_the_single_env():
    vec = gym.make_vec("IRS/YawTracking-v1", num_envs=3, vectorization_mode="vector_entry_point")
    with pytest.raises(gym.error.ResetNeeded, match=r"never reset"):
        vec.step(np.zeros((3, 1), np.float32))
    vec.reset(seed=0, options={"reset_mask": np.array([True, False, True])})
    with pytest.raises(gym.error.ResetNeeded, match=r"envs \[1\]"):
        vec.step(np.zeros((3, 1), np.float32))
    vec.reset(seed=0)
    vec.step(np.zeros((3, 1), np.float32))
    single = gym.make("IRS/YawTracking-v1")
    with pytest.raises(gym.error.ResetNeeded):
        single.step(np.zeros(1, np.float32))


@pytest.mark.parametrize(("option", "value"), [("speed_profile", 10.0), ("speed", 8.0)])
def test_a_speed_above_the_belt_names_the_option_given(option: str, value: float) -> None:
    with pytest.raises(ParameterError, match=rf"^{option} must stay within the belt's top speed"):
        gym.make("IRS/Treadmill-v1", **{option: value})
