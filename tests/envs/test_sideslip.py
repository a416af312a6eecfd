"""The ``sideslip_limit`` option: episodes end when the car spins out.

With saturating tires at low friction the constant-speed bicycle model slides
to sideslips it no longer describes; ``sideslip_limit`` terminates the
episode there and ``sideslip_penalty`` makes spinning out cost the rewards
of the steps it skips.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from irs_gym.envs.stages import SideslipRule

SLIDING = {
    "tire_model": "brush",
    "friction_coefficient": 0.3,
    "speed": 4.5,
    "driver": "sine",
    "driver_options": {"amplitude": 1.0, "frequency": 0.3},
}
"""A maneuver that slides the IRS car past 1 rad of sideslip (about 70 deg)."""

SIDESLIP_INFO = SideslipRule.info_floats + SideslipRule.info_bools
"""The info entries of the sideslip rule."""


def _run(env: gym.Env, seed: int = 0, steps: int = 1000):
    # Rewards, infos and the last flags of one episode with zero rear action.
    _, info = env.reset(seed=seed)
    rewards, infos = [], [info]
    terminated = truncated = False
    for _ in range(steps):
        _, reward, terminated, truncated, info = env.step(np.zeros(1, np.float32))
        rewards.append(reward)
        infos.append(info)
        if terminated or truncated:
            break
    return np.array(rewards), infos, terminated, truncated


def test_without_a_limit_the_sliding_car_runs_the_whole_episode():
    rewards, infos, terminated, truncated = _run(gym.make("IRS/YawTracking-v1", **SLIDING))
    assert truncated
    assert not terminated
    assert len(rewards) == 1000
    assert not set(SIDESLIP_INFO) & set(infos[-1])
    # It did slide: the limit below is crossed.
    sideslip = [abs(math.atan2(i["lateral_velocity"], i["speed"])) for i in infos]
    assert max(sideslip) > 0.35


def test_the_episode_terminates_on_the_step_the_sideslip_passes_the_limit():
    limit = 0.35
    env = gym.make("IRS/YawTracking-v1", sideslip_limit=limit, **SLIDING)
    rewards, infos, terminated, truncated = _run(env)
    assert terminated
    assert not truncated
    last = infos[-1]
    assert last["spun"]
    assert abs(last["sideslip"]) > limit
    assert last["sideslip"] == math.atan2(last["lateral_velocity"], last["speed"])
    before = infos[1:-1]
    assert all(not i["spun"] and abs(i["sideslip"]) <= limit for i in before)
    assert all(i["reward_spin"] == 0.0 for i in before)
    # The penalty: 10 per step left, in the reward of the last step.
    left = 1000 - len(rewards)
    assert last["reward_spin"] == -10.0 * left
    rest = last["reward_tracking"] + last["reward_effort"] + last["reward_rate"]
    assert rewards[-1] == pytest.approx(rest + last["reward_spin"], rel=1e-12)
    # Up to the spin the episode is the one without a limit, to the bit.
    free, free_infos, _, _ = _run(gym.make("IRS/YawTracking-v1", **SLIDING))
    np.testing.assert_array_equal(rewards[:-1], free[: len(rewards) - 1])
    assert [i["yaw_rate"] for i in infos] == [i["yaw_rate"] for i in free_infos[: len(infos)]]


def test_spinning_out_costs_ten_per_step_left():
    # A policy that tracks at a cost below the penalty per step (here the
    # paper's sine at 3 m/s with linear tires, which never spin) loses by
    # spinning out: the penalty of the steps left exceeds their rewards.
    rewards, _, _, _ = _run(gym.make("IRS/YawTracking-v1", driver="sine"))
    assert rewards.min() > -10.0
    spun, infos, _, _ = _run(gym.make("IRS/YawTracking-v1", sideslip_limit=0.35, **SLIDING))
    left = 1000 - len(spun)
    assert infos[-1]["reward_spin"] < rewards[len(spun) :].sum()
    assert infos[-1]["reward_spin"] == -10.0 * left


def test_a_limit_the_car_never_reaches_changes_nothing():
    limited, infos, terminated, _ = _run(gym.make("IRS/YawTracking-v1", sideslip_limit=0.5))
    free, free_infos, _, _ = _run(gym.make("IRS/YawTracking-v1"))
    assert not terminated
    np.testing.assert_array_equal(limited, free)
    for a, b in zip(infos, free_infos, strict=True):
        assert {k: v for k, v in a.items() if k not in SIDESLIP_INFO}.keys() == b.keys()
        assert a["yaw_rate"] == b["yaw_rate"]
        assert not a["spun"]


def test_vector_env_spins_out_as_the_single_envs_do():
    n, options = 3, {"sideslip_limit": 0.35, **SLIDING}
    venv = gym.make_vec(
        "IRS/YawTracking-v1", num_envs=n, vectorization_mode="vector_entry_point", **options
    )
    venv.reset(seed=[0, 1, 2])
    single = [_run(gym.make("IRS/YawTracking-v1", **options), seed=s) for s in range(n)]
    ends = [len(s[0]) for s in single]
    for k in range(max(ends)):
        _, reward, terminated, _, info = venv.step(np.zeros((n, 1), np.float32))
        for i in range(n):
            if k < ends[i]:
                assert reward[i] == single[i][0][k]
                assert terminated[i] == (k == ends[i] - 1)
                assert info["sideslip"][i] == single[i][1][k + 1]["sideslip"]


@pytest.mark.parametrize("env_id", ["IRS/YawTracking-v1", "IRS/BicycleYaw-v1", "IRS/Treadmill-v1"])
def test_env_checker_passes_with_a_limit(env_id):
    check_env(gym.make(env_id, sideslip_limit=0.3).unwrapped, skip_render_check=True)


@pytest.mark.parametrize("value", [0.0, -0.1, 2.0, math.nan, math.inf, "big"])
def test_bad_limits_raise_naming_the_option(value):
    with pytest.raises(ValueError, match="sideslip_limit"):
        gym.make("IRS/YawTracking-v1", sideslip_limit=value)


@pytest.mark.parametrize("value", [-1.0, math.nan])
def test_bad_penalties_raise_naming_the_option(value):
    with pytest.raises(ValueError, match="sideslip_penalty"):
        gym.make("IRS/YawTracking-v1", sideslip_limit=0.3, sideslip_penalty=value)
