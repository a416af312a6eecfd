"""gymnasium.make's registered TimeLimit cutting a longer episode_length is not silent."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest

import irs_gym  # noqa: F401


def _episodes(env: gym.Env, count: int) -> list[int]:
    lengths = []
    for e in range(count):
        env.reset(seed=e)
        steps = 0
        while True:
            steps += 1
            *_, terminated, truncated, _ = env.step(np.zeros(1, np.float32))
            if terminated or truncated:
                break
        lengths.append(steps)
    env.reset(seed=count)
    return lengths


def _warnings(make) -> tuple[list[int], list[str]]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        lengths = _episodes(make(), 2)
    return lengths, [str(w.message) for w in caught if "TimeLimit" in str(w.message)]


@pytest.mark.parametrize("env_id", ["IRS/YawTracking-v1", "IRS/Treadmill-v1"])
def test_a_longer_episode_cut_by_the_registered_time_limit_warns_once(env_id: str) -> None:
    lengths, caught = _warnings(lambda: gym.make(env_id, episode_length=12.0))
    assert lengths == [1000, 1000]  # the registered limit, not the 1200 steps asked for
    assert len(caught) == 1
    assert "pass max_episode_steps=1200 to gymnasium.make" in caught[0]


def test_whole_episodes_do_not_warn() -> None:
    longer = lambda: gym.make("IRS/YawTracking-v1", episode_length=12.0, max_episode_steps=1200)  # noqa: E731
    assert _warnings(longer) == ([1200, 1200], [])
    assert _warnings(lambda: gym.make("IRS/YawTracking-v1"))[1] == []
    assert _warnings(lambda: gym.make("IRS/YawTracking-v1", episode_length=5.0)) == ([500, 500], [])


def test_an_env_made_from_an_unregistered_spec_resets() -> None:
    from gymnasium.envs.registration import EnvSpec

    spec = EnvSpec(id="MyYaw-v0", entry_point="irs_gym.envs.yaw_tracking:YawTrackingEnv",
                   max_episode_steps=500)  # fmt: skip
    assert _warnings(lambda: gym.make(spec)) == ([500, 500], [])
