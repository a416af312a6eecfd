"""Rendering: RGB frames of the documented shape; nothing kept when not rendering."""

from __future__ import annotations

import gymnasium as gym
import matplotlib
import numpy as np
import pytest

import irs_gym
from irs_gym.envs.rendering import FRAME_SHAPE


@pytest.mark.parametrize("env_id", irs_gym.ENV_IDS)
def test_rgb_array_render_returns_a_uint8_frame_of_the_documented_shape(env_id):
    env = gym.make(env_id, render_mode="rgb_array")
    env.reset(seed=0)
    for _ in range(30):
        env.step(np.array([0.3], np.float32))
    frame = env.render()
    assert frame.shape == FRAME_SHAPE == (480, 640, 3)
    assert frame.dtype == np.uint8
    assert frame.std() > 10  # something is drawn
    env.step(np.array([-0.3], np.float32))
    assert not np.array_equal(env.render(), frame)  # and it moves
    env.close()


def test_treadmill_frame_shows_the_belt_and_the_car():
    env = gym.make("IRS/Treadmill-v1", render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    grey = np.all(frame == [217, 217, 217], axis=-1)  # the belt's face colour
    blue = np.all(np.abs(frame.astype(int) - [111, 143, 196]) < 30, axis=-1)  # the car body
    assert grey.mean() > 0.05
    assert blue.sum() > 50


def test_vector_env_renders_one_frame_per_env():
    vec = gym.make_vec(
        "IRS/Treadmill-v1",
        num_envs=2,
        vectorization_mode="vector_entry_point",
        render_mode="rgb_array",
    )
    vec.reset(seed=0)
    frames = vec.render()
    assert len(frames) == 2
    assert all(f.shape == FRAME_SHAPE for f in frames)
    vec.close()


def test_no_traces_are_kept_without_a_render_mode():
    env = gym.make("IRS/YawTracking-v1")
    assert env.unwrapped.core.keep_traces == 0
    assert not hasattr(env.unwrapped.core, "traces")


def test_render_without_mode_warns_and_returns_none():
    env = irs_gym.envs.YawTrackingEnv()
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="without a render_mode"):
        assert env.render() is None


@pytest.mark.skipif(
    matplotlib.get_backend().lower() not in {"agg"}, reason="a display is available"
)
def test_human_mode_headless_warns_once_and_keeps_running():
    env = gym.make("IRS/YawTracking-v1", render_mode="human")
    with pytest.warns(UserWarning, match="interactive matplotlib backend"):
        env.reset(seed=0)
    for _ in range(3):
        env.step(np.zeros(1, np.float32))
    assert env.render() is None
    env.close()
