"""The full-size twin env: the time-scaled driver, the env mapping, the observation map."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import irs_gym
from irs_gym.analysis.pi_twin import ScaleMap
from irs_gym.dynamics.actuator import delay_steps
from irs_gym.envs.drivers import RandomDriver, SineDriver, StepDriver
from irs_gym.observation import ObservationLayout
from train.evaluation.policies import resolve_policies
from train.evaluation.rollout import rollout
from train.evaluation.scale_transfer import twin_vehicles
from train.evaluation.twin import ScaledObservationPolicy, TimeScaledDriver, twin_env_config
from train.training.envs import make_native_vector_env

IRS2 = irs_gym.get_vehicle("irs2")
BMW = irs_gym.get_vehicle("commonroad_bmw_320i")


@pytest.fixture(scope="module")
def twins():
    return twin_vehicles(IRS2, 3.0, BMW)


# ------------------------------------------------------------------ driver
@pytest.mark.parametrize(
    "driver",
    [StepDriver(amplitude=0.3, start=0.5), SineDriver(amplitude=0.3, frequency=0.5)],
)
def test_time_scaled_driver_gives_step_k_the_scale_cars_command_of_step_k(driver):
    lam, period = 1.1463, 0.01
    scaled = TimeScaledDriver(driver, lam, period)
    k = np.arange(0, 200)
    full_period = lam * period
    np.testing.assert_array_equal(scaled.command(k * full_period), driver.command(k * period))


def test_time_scaled_random_driver_draws_what_the_wrapped_driver_draws():
    scaled = TimeScaledDriver(RandomDriver(), 3.0, 0.01)
    episode = scaled.episode(np.random.default_rng(5))
    direct = RandomDriver().episode(np.random.default_rng(5))
    t = np.arange(300) * 0.01
    np.testing.assert_array_equal(episode.command(t * 3.0), direct.command(t))
    with pytest.raises(ValueError, match="episode"):
        scaled.command(t)


def test_time_scaled_driver_rejects_the_lateral_driver():
    from irs_gym.envs.drivers import LateralPositionDriver

    with pytest.raises(ValueError, match="lateral"):
        TimeScaledDriver(LateralPositionDriver(), 2.0, 0.01)


# -------------------------------------------------------------- twin env
def test_twin_env_keeps_every_count_of_steps_and_scales_every_time(twins):
    config = gym.make(
        "IRS/YawTracking-v1", yaw_rate_noise=0.02, sensor_arm=True, yaw_rate_filter=0.02
    ).unwrapped.config
    twin = twins["friction_twin"]
    twin_config, smap = twin_env_config(config, twin)
    lam = smap.time_ratio
    assert lam == pytest.approx((2.5789128 / twin.design_speed) / (0.27 / 3.0))
    assert twin_config.substeps == config.substeps == 10
    assert twin_config.max_episode_steps == config.max_episode_steps
    assert twin_config.control_period == pytest.approx(lam * 0.01)
    assert delay_steps(twin.delay, twin_config.chain.plant_step) == 15
    assert twin_config.sensor.yaw_rate_noise == pytest.approx(0.02 / lam)
    assert twin_config.sensor.yaw_rate_filter == pytest.approx(0.02 * lam)
    assert twin_config.speed == twin.design_speed
    assert twin_config.chain.tire_model == config.chain.tire_model


def test_twin_env_config_rejects_what_has_no_twin(twins):
    twin = twins["pi_twin"]
    for options, match in (
        ({"speed": (2.0, 3.0)}, "one speed"),
        ({"plant_vehicle": "irs3"}, "plant_vehicle"),
    ):
        config = gym.make("IRS/YawTracking-v1", **options).unwrapped.config
        with pytest.raises(ValueError, match=match):
            twin_env_config(config, twin)
    treadmill = gym.make("IRS/Treadmill-v1").unwrapped.config
    with pytest.raises(ValueError, match="treadmill"):
        twin_env_config(treadmill, twin)


def test_observation_map_scales_yaw_rates_and_speed_only():
    layout = ObservationLayout(delay_history=2, history=3)
    smap = ScaleMap(scale_time=0.09, full_time=0.27, length_ratio=9.0, speed_ratio=3.0)
    seen = []

    class Probe:
        def predict(self, obs, state, start, deterministic):
            seen.append(obs)
            return np.zeros((obs.shape[0], 1), np.float32), None

    obs = np.arange(1, 2 * layout.size + 1, dtype=np.float32).reshape(2, layout.size)
    ScaledObservationPolicy(Probe(), layout, smap).predict(obs)
    mapped = seen[0]
    assert mapped.dtype == np.float32
    for name in layout.names:
        sl = layout.slices[name]
        factor = {"yaw_rate": 3.0, "yaw_rate_ref": 3.0, "yaw_rate_history": 3.0, "speed": 1 / 3}
        np.testing.assert_allclose(mapped[:, sl], obs[:, sl] * factor.get(name, 1.0), rtol=1e-7)
    with pytest.raises(ValueError, match="treadmill"):
        ScaledObservationPolicy(Probe(), ObservationLayout(2, treadmill=True), smap)


@pytest.mark.parametrize("twin_name", ["pi_twin", "friction_twin"])
def test_with_linear_tires_the_twin_is_the_irs_car_in_normalized_variables(twins, twin_name):
    # The whole closed loop, DAC, rate limit and saturation included, is the
    # same in normalized time (a full front step: the front servo rate-limits).
    kwargs = {"driver": "step", "driver_options": {"amplitude": 1.0, "start": 0.2},
              "episode_length": 1.0}  # fmt: skip
    irs_env = make_native_vector_env("IRS/YawTracking-v1", 2, kwargs)
    config = irs_env.unwrapped.config
    twin_config, smap = twin_env_config(config, twins[twin_name])
    twin_env = make_native_vector_env("IRS/YawTracking-v1", 2, {"config": twin_config})
    (dac,) = resolve_policies(["dac"])
    policy = dac.make(irs_env)
    a = rollout(policy, irs_env, [0, 1])
    b = rollout(ScaledObservationPolicy(policy, irs_env.unwrapped.observation_layout, smap),
                twin_env, [0, 1])  # fmt: skip
    lam = smap.time_ratio
    np.testing.assert_allclose(b.signals["time"], lam * a.signals["time"], rtol=1e-12)
    scale = np.abs(a.signals["yaw_rate"]).max()
    np.testing.assert_allclose(lam * b.signals["yaw_rate"], a.signals["yaw_rate"],
                               rtol=0, atol=1e-5 * scale)  # fmt: skip
    np.testing.assert_allclose(lam * b.signals["yaw_rate_ref"], a.signals["yaw_rate_ref"],
                               rtol=0, atol=1e-12 * scale)  # fmt: skip
    np.testing.assert_allclose(b.signals["rear_cmd"], a.signals["rear_cmd"], atol=1e-5)
    np.testing.assert_array_equal(b.signals["front_cmd"], a.signals["front_cmd"])
    assert a.signals["rate_limited_front"].max() > 0
    np.testing.assert_array_equal(b.signals["rate_limited_front"], a.signals["rate_limited_front"])
