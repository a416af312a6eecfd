"""IRS/Treadmill-v1: belt underneath, speed profiles, lateral driver."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import irs_gym
from irs_gym.dynamics.treadmill import footprint
from irs_gym.envs import (
    ConstantSpeed,
    SpeedRamp,
    SpeedSteps,
    TreadmillEnv,
    YawTrackingEnv,
    treadmill_config,
)
from irs_gym.envs.drivers import LaneChangePath, LateralPositionDriver

ZERO = np.zeros(1, np.float32)


def run(env, steps, action=0.0, seed=0):
    env.reset(seed=seed)
    infos = []
    for _ in range(steps):
        _, reward, terminated, truncated, info = env.step(np.array([action], np.float32))
        infos.append((reward, terminated, truncated, info))
        if terminated or truncated:
            break
    return infos


def test_treadmill_env_adds_belt_pose_and_target_to_the_observation():
    env = TreadmillEnv()
    layout = env.unwrapped.observation_layout
    assert layout.treadmill
    assert layout.names[-2:] == ("belt_pose", "lateral_target")
    assert env.observation_space.shape == (layout.size,)
    obs, info = env.reset(seed=0)
    np.testing.assert_array_equal(layout.read(obs, "belt_pose"), [0.0, 0.0, 0.0])
    assert info["belt_speed"] == pytest.approx(3.0)
    assert isinstance(env.unwrapped.config.driver, LateralPositionDriver)


def test_treadmill_id_is_the_yaw_tracking_env_composed_with_the_treadmill_stages():
    env = gym.make("IRS/Treadmill-v1")
    assert isinstance(env.unwrapped, TreadmillEnv)
    assert isinstance(env.unwrapped, YawTrackingEnv)
    stages = env.unwrapped.core.stages
    assert stages.world is not None and stages.driver is not None  # noqa: PT018
    plain = gym.make("IRS/YawTracking-v1").unwrapped.core.stages
    assert not plain.active


def test_lateral_driver_follows_the_lane_changes_and_the_belt_holds_the_car():
    env = gym.make("IRS/Treadmill-v1", driver_options={"path": "lane_change"})
    out = run(env, 1000)
    assert not any(term for _, term, _, _ in out)
    info = [i for _, _, _, i in out]
    target = np.array([i["lateral_target"] for i in info])
    y = np.array([i["belt_y"] for i in info])
    assert np.max(np.abs(target)) == pytest.approx(0.25)
    # The car follows the 0.5 m lane changes within 4 cm and settles in each lane.
    assert np.max(np.abs(y - target)) < 0.04
    t = np.arange(1, 1001) * 0.01
    holds = (t % 3.0 > 0.0) & (t % 3.0 < 0.9) & (t > 3.0)  # the end of each hold
    assert np.max(np.abs(y[holds] - target[holds])) < 0.01
    # The position servo keeps the car near its longitudinal set point.
    assert np.max(np.abs([i["belt_x"] for i in info])) < 0.02
    assert info[-1]["belt_y"] == pytest.approx(info[-1]["lateral_position"])


def test_speed_follows_the_profile_and_the_reference_follows_the_speed():
    profile = SpeedSteps(times=(0.0, 1.0), speeds=(3.0, 3.6))
    env = gym.make("IRS/Treadmill-v1", speed_profile=profile, episode_length=2.0)
    out = run(env, 200)
    info = [i for _, _, _, i in out]
    speeds = np.array([i["speed"] for i in info])
    # info["speed"] is the speed of the period just simulated, steps k = 0..199.
    np.testing.assert_allclose(speeds, profile.at(np.arange(200) * 0.01))
    scale = {round(i["speed"], 2): i["yaw_rate_scale"] for i in info}
    assert scale[3.6] > scale[3.0]
    assert env.unwrapped.core.plant.speeds[0] == pytest.approx(3.6)
    # The belt follows the car's speed change.
    assert info[-1]["belt_speed"] == pytest.approx(3.6, abs=0.05)
    assert max(abs(i["belt_x"]) for i in info) < 0.05
    assert min(i["belt_speed"] for i in info) >= 0.0


def test_ramp_profile_is_rounded_to_its_resolution():
    ramp = SpeedRamp(start_speed=2.5, end_speed=3.5, start_time=1.0, duration=2.0)
    t = np.arange(0, 5, 0.01)
    v = ramp.at(t)
    assert v[0] == 2.5
    assert v[-1] == 3.5
    np.testing.assert_allclose(v, np.round((2.5 + np.clip((t - 1) / 2, 0, 1)) / 0.01) * 0.01)
    assert ramp.bounds == (2.5, 3.5)
    assert ConstantSpeed(3.2).at(t[:3]).tolist() == [3.2, 3.2, 3.2]


def test_leaving_the_belt_terminates_with_the_off_belt_penalty():
    # A path that stays on the belt but a driver too slow to stop a strong
    # rear steer: the car drifts off sideways.
    env = gym.make(
        "IRS/Treadmill-v1",
        driver_options={"path": LaneChangePath(offset=0.0), "natural_frequency": 0.05},
        off_belt_penalty=2.0,
    )
    out = run(env, 1000, action=0.5)
    reward, terminated, truncated, info = out[-1]
    assert terminated
    assert not truncated
    assert info["off_belt"]
    assert info["edge_margin"] < 0
    steps_left = 1000 - len(out)
    assert info["reward_off_belt"] == pytest.approx(-2.0 * steps_left)
    assert reward == pytest.approx(
        info["reward_tracking"] + info["reward_effort"] + info["reward_rate"] - 2.0 * steps_left
    )
    # Off exactly when a corner of the footprint passes an edge.
    corners = footprint.body_corners(
        irs_gym.get_vehicle("irs2").body,
        np.array([[info["belt_x"], info["belt_y"], info["belt_heading"]]]),
    )
    assert np.max(np.abs(corners[0, :, 1])) > 0.61
    assert all(not i["off_belt"] for _, _, _, i in out[:-1])


def test_sensor_arm_pose_is_what_the_driver_and_the_observation_see():
    env = gym.make("IRS/Treadmill-v1", sensor_arm=1024, driver_options={"path": "lane_change"})
    layout = env.unwrapped.observation_layout
    env.reset(seed=0)
    for _ in range(200):
        obs, _, _, _, info = env.step(ZERO)
    pose = layout.read(obs, "belt_pose")
    true = np.array([info["belt_x"], info["belt_y"], info["belt_heading"]])
    bound = 3 * 1.05 * np.pi / 1024 * 2 + 0.01  # a few counts over the arm's lever
    assert np.max(np.abs(pose[:2] - true[:2])) < bound
    assert not np.array_equal(pose.astype(float), true)


def test_treadmill_env_passes_its_options_and_rejects_bad_ones():
    env = TreadmillEnv(speed_profile=3.3, off_belt_penalty=1.0, belt={"length": 3.0})
    cfg = env.unwrapped.config.treadmill
    assert cfg.speed_profile == ConstantSpeed(3.3)
    assert cfg.belt.length == 3.0
    with pytest.raises(ValueError, match="already on the treadmill"):
        treadmill_config(env.config)
    with pytest.raises(ValueError, match="IRS/Treadmill-v1 option"):
        TreadmillEnv(sped_profile=3.0)
    with pytest.raises(ValueError, match="needs a treadmill configuration"):
        TreadmillEnv(config=YawTrackingEnv().config)
    with pytest.raises(ValueError, match="takes no treadmill"):
        YawTrackingEnv(config=env.config)
    with pytest.raises(ValueError, match="top speed"):
        TreadmillEnv(speed_profile=7.0)
    with pytest.raises(ValueError, match="'lateral' or a LateralPositionDriver"):
        TreadmillEnv(driver="sine")
    with pytest.raises(ValueError, match="speed_profile must be"):
        gym.make("IRS/Treadmill-v1", speed_profile="zigzag")
    with pytest.raises(ValueError, match="IRS/Treadmill-v1 option"):
        gym.make("IRS/Treadmill-v1", sped=3.0)
    with pytest.raises(ValueError, match="beyond the belt's half width"):
        gym.make("IRS/Treadmill-v1", driver_options={"path": LaneChangePath(offset=0.9)}).reset(
            seed=0
        )


def test_treadmill_episodes_repeat_to_the_bit():
    a = run(gym.make("IRS/Treadmill-v1", speed_profile="ramp", yaw_rate_noise=0.01), 120, 0.2)
    b = run(gym.make("IRS/Treadmill-v1", speed_profile="ramp", yaw_rate_noise=0.01), 120, 0.2)
    assert [x[0] for x in a] == [x[0] for x in b]
    assert [x[3]["belt_y"] for x in a] == [x[3]["belt_y"] for x in b]
