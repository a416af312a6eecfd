"""The ``privileged=True`` option: a Dict of the usual observation and the true car's factors."""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces
from gymnasium.vector import AutoresetMode

import irs_gym  # noqa: F401  (registration)
from irs_gym.catalogue import get_vehicle
from irs_gym.envs.privileged import PRIVILEGED_FIELDS, car_from_factors
from irs_gym.envs.randomization import Randomization
from irs_gym.validation import ParameterError

OPTIONS = {"randomize": "as_built", "sensor_arm": True, "yaw_rate_noise": 0.01}


def _expected(car, nominal, speed):
    # The factors the docs promise, from the car the plant simulates.
    factors = Randomization.factors_of(car, nominal)
    row = [factors[name] for name in Randomization.FIELDS] + [speed / nominal.design_speed]
    return np.array(row, dtype=np.float32)


def test_default_off_and_option_validated():
    env = gym.make("IRS/YawTracking-v1")
    assert isinstance(env.observation_space, spaces.Box)
    assert env.unwrapped.config.privileged is False
    with pytest.raises(ParameterError, match="privileged must be a bool"):
        gym.make("IRS/YawTracking-v1", privileged=1)


def _far_car(mass_factor: float):
    # The IRS car with its mass scaled (the nominal stays the IRS car).
    irs2 = get_vehicle("irs2")
    chassis = dataclasses.replace(irs2.chassis, mass=irs2.chassis.mass * mass_factor)
    return irs2, dataclasses.replace(irs2, chassis=chassis)


def test_a_car_whose_factors_could_leave_the_space_is_rejected_when_made():
    nominal, heavy = _far_car(60.0)
    env = gym.make("IRS/YawTracking-v1", privileged=True, plant_vehicle=heavy)  # 60x: inside
    obs, _ = env.reset(seed=0)
    assert obs["privileged"][PRIVILEGED_FIELDS.index("mass")] == np.float32(60.0)
    assert env.observation_space.contains(obs)
    # 60x times the top of a (0.5, 2.0) range is 120x: beyond the bound of 100x
    with pytest.raises(ParameterError, match=r"mass can reach 120 x .* bound of 100 x"):
        gym.make(
            "IRS/YawTracking-v1",
            privileged=True,
            plant_vehicle=heavy,
            randomize={"mass": (0.5, 2.0)},
        )
    with pytest.raises(ParameterError, match=r"mass can reach 150 x"):
        gym.make("IRS/YawTracking-v1", privileged=True, plant_vehicle=_far_car(150.0)[1])
    gym.make("IRS/YawTracking-v1", plant_vehicle=_far_car(150.0)[1])  # (no privileged: no bound)
    slow = dataclasses.replace(nominal, design_speed=0.5)
    with pytest.raises(ParameterError, match=r"highest speed, 60 m/s, is 120 x .* design speed"):
        gym.make(
            "IRS/YawTracking-v1", privileged=True, vehicle=slow, plant_vehicle=slow, speed=60.0
        )


def test_space_and_field_order():
    env = gym.make("IRS/YawTracking-v1", privileged=True)
    space = env.observation_space
    assert isinstance(space, spaces.Dict)
    plain = gym.make("IRS/YawTracking-v1").observation_space
    assert space["observation"] == plain
    assert space["privileged"].shape == (len(PRIVILEGED_FIELDS),) == (15,)
    assert PRIVILEGED_FIELDS[:3] == ("mass", "yaw_inertia", "cg_to_front")
    assert PRIVILEGED_FIELDS[-2:] == ("delay", "speed")
    # Every name is in the env's docs table, in order.
    doc = type(env.unwrapped).__doc__
    positions = [doc.index(f"``{name}``", doc.index("## Privileged")) for name in PRIVILEGED_FIELDS]
    assert positions == sorted(positions)


def test_nominal_car_at_design_speed_is_all_ones():
    env = gym.make("IRS/YawTracking-v1", privileged=True)
    obs, _ = env.reset(seed=3)
    assert obs["privileged"].dtype == np.float32
    np.testing.assert_array_equal(obs["privileged"], np.ones(15, np.float32))
    obs, *_ = env.step(np.array([0.3], np.float32))
    np.testing.assert_array_equal(obs["privileged"], np.ones(15, np.float32))
    off = gym.make("IRS/YawTracking-v1", privileged=True, speed=3.5)
    obs, _ = off.reset(seed=0)
    np.testing.assert_array_equal(obs["privileged"][:14], np.ones(14, np.float32))
    assert obs["privileged"][14] == np.float32(3.5 / 3.0)


@pytest.mark.parametrize("env_id", ["IRS/YawTracking-v1", "IRS/BicycleYaw-v1"])
def test_single_env_observation_bit_equal_and_factors_of_the_simulated_car(env_id):
    kwargs = {**OPTIONS, "speed": (2.0, 4.5), "episode_length": 0.3}
    if env_id == "IRS/BicycleYaw-v1":
        kwargs.pop("sensor_arm")
    priv = gym.make(env_id, privileged=True, **kwargs)
    plain = gym.make(env_id, **kwargs)
    rng = np.random.default_rng(0)
    cars = set()
    for episode in range(4):
        seed = 10 + episode if episode % 2 == 0 else None
        o1, _ = priv.reset(seed=seed)
        o2, _ = plain.reset(seed=seed)
        done = False
        while True:
            np.testing.assert_array_equal(o1["observation"], o2)
            assert o1["observation"].dtype == o2.dtype
            u = priv.unwrapped
            car = u.core.plant.vehicles[0]
            expected = _expected(car, u.config.vehicle, u.current_speed)
            np.testing.assert_array_equal(o1["privileged"], expected)
            cars.add(tuple(o1["privileged"][:14].tolist()))
            if done:
                break
            a = rng.uniform(-1, 1, 1).astype(np.float32)
            o1, r1, t1, tr1, _ = priv.step(a)
            o2, r2, t2, tr2, _ = plain.step(a)
            assert (r1, t1, tr1) == (r2, t2, tr2)
            done = t1 or tr1
    assert len(cars) == 4  # a new car every episode


def test_factors_describe_the_car_the_plant_simulates():
    # A plain env built on the car the privileged entry describes runs the same episode.
    env = gym.make("IRS/YawTracking-v1", privileged=True, randomize="as_built_ood")
    obs, _ = env.reset(seed=5)
    simulated = env.unwrapped.plant_vehicle
    nominal = env.unwrapped.config.vehicle
    car = car_from_factors(nominal, obs["privileged"])
    for name in Randomization.CHASSIS_FIELDS:
        assert getattr(car.chassis, name) == pytest.approx(getattr(simulated.chassis, name), 1e-6)
    for axle in ("front_steer", "rear_steer"):
        for name in Randomization.ACTUATOR_FIELDS:
            assert getattr(getattr(car, axle), name) == pytest.approx(
                getattr(getattr(simulated, axle), name), rel=1e-6
            )
    assert car.delay == pytest.approx(simulated.delay, abs=1e-12)
    assert car.delay != nominal.delay  # this seed draws a longer delay
    twin = gym.make("IRS/YawTracking-v1", plant_vehicle=simulated, randomize=None)
    o2, _ = twin.reset(seed=5)
    np.testing.assert_array_equal(obs["observation"], o2)
    for k in range(50):
        a = np.array([0.5 * np.sin(0.1 * k)], np.float32)
        obs, *_ = env.step(a)
        o2, *_ = twin.step(a)
        np.testing.assert_array_equal(obs["observation"], o2)
    assert car_from_factors(nominal, np.ones(15)) is nominal


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_vector_env_bit_equal_across_autoresets(mode):
    kwargs = {**OPTIONS, "speed": (2.0, 4.5), "episode_length": 0.1, "autoreset_mode": mode}
    make = dict(num_envs=3, vectorization_mode="vector_entry_point")
    priv = gym.make_vec("IRS/YawTracking-v1", privileged=True, **make, **kwargs)
    plain = gym.make_vec("IRS/YawTracking-v1", **make, **kwargs)
    assert isinstance(priv.single_observation_space, spaces.Dict)
    o1, _ = priv.reset(seed=7)
    o2, _ = plain.reset(seed=7)
    rng = np.random.default_rng(1)
    seen = set()
    for _ in range(35):
        np.testing.assert_array_equal(o1["observation"], o2)
        u = priv.unwrapped
        for i in range(3):
            car = u.core.plant.vehicles[i]
            expected = _expected(car, u.config.vehicle, float(u.core.speed[i]))
            np.testing.assert_array_equal(o1["privileged"][i], expected)
            seen.add(tuple(o1["privileged"][i, :14].tolist()))
        a = rng.uniform(-1, 1, (3, 1)).astype(np.float32)
        o1, r1, t1, tr1, i1 = priv.step(a)
        o2, r2, t2, tr2, i2 = plain.step(a)
        np.testing.assert_array_equal(r1, r2)
        np.testing.assert_array_equal(tr1, tr2)
        np.testing.assert_array_equal(t1, t2)
        if mode is AutoresetMode.SAME_STEP and "final_obs" in i1:
            for i in np.flatnonzero(i1["_final_obs"]):
                np.testing.assert_array_equal(i1["final_obs"][i]["observation"], i2["final_obs"][i])
                assert i1["final_obs"][i]["privileged"].shape == (15,)
    assert len(seen) >= 9  # 3 envs, 3 episodes each at least: every autoreset draws a car
    assert priv.observation_space.contains(o1)


def test_vector_env_equals_single_envs():
    kwargs = {"randomize": "as_built", "episode_length": 0.1, "privileged": True}
    venv = gym.make_vec(
        "IRS/YawTracking-v1", num_envs=2, vectorization_mode="vector_entry_point", **kwargs
    )
    envs = [gym.make("IRS/YawTracking-v1", **kwargs) for _ in range(2)]
    ov, _ = venv.reset(seed=[4, 9])
    singles = [env.reset(seed=s)[0] for env, s in zip(envs, (4, 9), strict=True)]
    for i in range(2):
        for key in ("observation", "privileged"):
            np.testing.assert_array_equal(ov[key][i], singles[i][key])


def test_treadmill_env_privileged_speed_follows_the_profile():
    from irs_gym.envs.speed_profiles import SpeedRamp

    profile = SpeedRamp(start_speed=2.5, end_speed=3.5, start_time=0.05, duration=0.2)
    env = gym.make("IRS/Treadmill-v1", privileged=True, speed_profile=profile)
    plain = gym.make("IRS/Treadmill-v1", speed_profile=profile)
    o1, _ = env.reset(seed=2)
    o2, _ = plain.reset(seed=2)
    speeds = set()
    for _ in range(40):
        np.testing.assert_array_equal(o1["observation"], o2)
        speed = env.unwrapped.current_speed
        speeds.add(speed)
        assert o1["privileged"][14] == np.float32(speed / env.unwrapped.config.vehicle.design_speed)
        np.testing.assert_array_equal(o1["privileged"][:14], np.ones(14, np.float32))
        o1, *_ = env.step(np.zeros(1, np.float32))
        o2, *_ = plain.step(np.zeros(1, np.float32))
    assert len(speeds) > 5  # the speed entry moved with the profile


def test_gymnasium_and_sb3_checkers_pass():
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = gym.make("IRS/YawTracking-v1", privileged=True, randomize="as_built")
    check_env(env.unwrapped, skip_render_check=True)
    sb3_check_env(gym.make("IRS/YawTracking-v1", privileged=True), warn=True)


def test_sb3_multi_input_policy_trains():
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env

    venv = make_vec_env(
        "IRS/YawTracking-v1",
        n_envs=2,
        seed=0,
        env_kwargs={"privileged": True, "randomize": "as_built", "episode_length": 0.5},
    )
    model = PPO("MultiInputPolicy", venv, n_steps=64, batch_size=64, n_epochs=1, seed=0)
    model.learn(256)
    obs = venv.reset()
    action, _ = model.predict(obs, deterministic=True)
    assert action.shape == (2, 1)
