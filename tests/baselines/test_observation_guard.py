"""Huge finite observations: the classic laws refuse impossible speeds, else stay finite."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import baselines
import irs_gym  # noqa: F401  (registers the envs)
from baselines.policy import OBSERVATION_LIMIT
from irs_gym.validation import ParameterError

CLASSIC = ("open_loop", "p", "p_tuned", "feedforward", "feedforward_filtered", "yaw_feedback")
SPEED_LAWS = ("feedforward", "feedforward_filtered", "yaw_feedback")


@pytest.fixture(scope="module")
def env() -> gym.Env:
    return gym.make("IRS/YawTracking-v1", history=2)


def _obs(env: gym.Env, **entries: float) -> np.ndarray:
    layout = env.unwrapped.observation_layout
    obs = np.zeros(layout.size)
    obs[layout.slices["speed"]] = 3.0
    for name, value in entries.items():
        obs[layout.slices[name]] = value
    return obs


@pytest.mark.parametrize("name", SPEED_LAWS)
@pytest.mark.parametrize("speed", [1e154, 1e155, 1e300, 101.0])
def test_speed_laws_refuse_a_speed_no_env_has_in_one_line(env, name, speed) -> None:
    # 1e154 gave a NaN action from feedforward, 1e155 from yaw_feedback, and
    # feedforward(_filtered) raised OverflowError from 1e155 on.
    policy = baselines.make_policy(name, env)
    obs = _obs(env, speed=speed, front_cmd=0.4, yaw_rate=0.5)
    with pytest.raises(ParameterError, match=r"speed must be in \(0, 100\]") as err:
        policy.predict(obs)
    assert "\n" not in str(err.value)


@pytest.mark.parametrize("name", CLASSIC)
@pytest.mark.parametrize("size", [1e154, 1e300, 1.7e308])
def test_huge_finite_entries_give_finite_saturated_actions(env, name, size) -> None:
    policy = baselines.make_policy(name, env)
    layout = env.unwrapped.observation_layout
    state = None
    for sign in (1.0, -1.0):
        for entry in layout.names:
            if entry == "speed":
                continue
            obs = _obs(env, **{entry: sign * size})
            for _ in range(3):  # dynamic laws: let the state take it in
                action, state = policy.predict(obs, state)
                assert np.isfinite(action).all(), (entry, sign)
                assert np.all(np.abs(action) <= 1.0)
        everything = _obs(env)
        everything[layout.slices["yaw_rate"]] = sign * size
        everything[layout.slices["front_cmd"]] = -sign * size
        everything[layout.slices["yaw_rate_ref"]] = -sign * size
        for _ in range(3):
            action, state = policy.predict(everything, state)
            assert np.isfinite(action).all()


def test_the_guard_leaves_ordinary_observations_alone(env) -> None:
    policy = baselines.make_policy("feedforward", env)
    obs = _obs(env, front_cmd=0.4)
    a, _ = policy.predict(obs)
    clipped = np.clip(obs, -OBSERVATION_LIMIT, OBSERVATION_LIMIT)
    b, _ = policy.predict(clipped)
    assert a == b
    assert np.array_equal(obs, _obs(env, front_cmd=0.4))  # predict changes nothing given


def test_a_bad_speed_in_a_large_batch_gives_one_line_naming_the_env(env) -> None:
    policy = baselines.make_policy("feedforward", env)
    batch = np.tile(_obs(env, front_cmd=0.4), (64, 1))
    batch[37, env.unwrapped.observation_layout.slices["speed"]] = 1e154
    with pytest.raises(ParameterError, match=r"got 1e\+154 in env 37") as err:
        policy.predict(batch)
    assert "\n" not in str(err.value)
