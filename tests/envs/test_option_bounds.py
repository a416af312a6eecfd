"""Every size and numeric option has a documented finite bound; numpy scalars are numbers."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import irs_gym  # noqa: F401  (registers the envs)
from irs_gym.envs import config as cfg
from irs_gym.envs import drivers
from irs_gym.envs.core import MAX_ENVS
from irs_gym.validation import ParameterError, check_size, is_integer, is_real

ENV = "IRS/YawTracking-v1"


def _refused(match: str, **options: object) -> str:
    with pytest.raises(ParameterError, match=match) as err:
        gym.make(ENV, **options)
    message = str(err.value)
    assert "\n" not in message
    return message


# ------------------------------------------------------------------ sizes


def test_a_huge_num_envs_is_refused_naming_the_bound_before_allocating() -> None:
    for mode in ("vector_entry_point", None):
        kwargs = {} if mode is None else {"vectorization_mode": mode}
        with pytest.raises(ParameterError, match=f"num_envs .*{MAX_ENVS}"):
            gym.make_vec(ENV, num_envs=10**12, **kwargs)


@pytest.mark.parametrize(
    ("driver", "options", "bound"),
    [
        ("multisine", {"n_sines": 10**9}, str(drivers.MAX_SINES)),
        ("random", {"hold": (1e-9, 2.0)}, "0.05"),
        ("random", {"sweep": (1e-300, 2.0)}, "0.001"),
        ("chirp", {"duration": 5e-324}, "0.001"),
    ],
)
def test_driver_sizes_have_a_bound_named_in_the_error(driver, options, bound) -> None:
    with pytest.raises(ParameterError, match=bound) as err:
        gym.make(ENV, driver=driver, driver_options=options)
    assert "\n" not in str(err.value)


@pytest.mark.parametrize(
    "make",
    [
        lambda: drivers.RandomLanePath(interval=(1e-9, 1.0)),
        lambda: drivers.LaneChangePath(interval=1e-9),
    ],
)
def test_lane_paths_bound_their_number_of_changes(make) -> None:
    with pytest.raises(ParameterError, match=r"interval.*0\.05"):
        make()


def test_fixed_drivers_bound_their_number_of_sines_and_switches() -> None:
    n = drivers.MAX_SINES + 1
    with pytest.raises(ParameterError, match=f"at most {drivers.MAX_SINES}"):
        drivers.SumOfSinesDriver((0.1,) * n, (1.0,) * n, (0.0,) * n)
    n = drivers.MAX_SWITCHES + 1
    with pytest.raises(ParameterError, match=f"at most {drivers.MAX_SWITCHES}"):
        drivers.StepSequenceDriver(tuple(float(i) for i in range(n)), (0.0,) * n)


def test_the_largest_sizes_are_accepted() -> None:
    drivers.MultisineDriver(n_sines=drivers.MAX_SINES)
    assert check_size(MAX_ENVS, "num_envs", MAX_ENVS) == MAX_ENVS


# ---------------------------------------------------------------- numbers


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"reward": {"error_scale": 1e-300}}, "error_scale"),
        ({"reward": {"error_scale": 1e-160}}, "error_scale"),
        ({"reward": {"error_scale": 1e300}}, "error_scale"),
        ({"reward": {"rate_weight": 1e308}}, "rate_weight"),
        ({"reward": {"effort_weight": 1e308}}, "effort_weight"),
        ({"reference": {"speed": 1e200}}, "reference speed"),
        ({"yaw_rate_noise": 1e308}, "yaw_rate_noise"),
        ({"sensor_arm": True, "yaw_rate_filter": 1e308}, "yaw_rate_filter"),
        ({"friction_coefficient": 1e308}, "friction_coefficient"),
        ({"sideslip_penalty": 1e308}, "sideslip_penalty"),
        ({"sensor_arm": 10**30}, "sensor_arm"),
        ({"randomize": {"mass": (0.5, 1e300)}}, "mass"),
        ({"randomize": {"mass": (1e-300, 1.0)}}, "mass"),
        ({"driver": "sine", "driver_options": {"amplitude": 11.0}}, "amplitude"),
        ({"driver": "sine", "driver_options": {"frequency": 1e300}}, "frequency"),
        ({"driver": "step", "driver_options": {"start": 1e300}}, "start"),
        ({"driver": "random", "driver_options": {"amplitude": (0.1, 1e300)}}, "amplitude"),
    ],
)
def test_numeric_options_have_a_finite_range(options, match) -> None:
    message = _refused(match, **options)
    assert "must be in [" in message or "must be in (" in message  # the range, named


def test_the_bounds_themselves_are_accepted_and_give_finite_rewards() -> None:
    env = gym.make(
        ENV,
        reward={
            "error_scale": cfg.MIN_ERROR_SCALE,
            "rate_weight": cfg.MAX_REWARD_WEIGHT,
            "effort_weight": cfg.MAX_REWARD_WEIGHT,
        },
        yaw_rate_noise=cfg.MAX_YAW_RATE_NOISE,
        reference={"speed": cfg.MAX_SPEED},
        sideslip_limit=1.0,
        sideslip_penalty=cfg.MAX_PENALTY,
    )
    env.reset(seed=0)
    for k in range(50):
        obs, reward, *_ = env.step(np.array([(-1.0) ** k], np.float32))
        assert np.isfinite(obs).all()
        assert np.isfinite(reward)


def test_the_treadmill_bounds_its_penalty_and_speed_profile() -> None:
    with pytest.raises(ParameterError, match="off_belt_penalty"):
        gym.make("IRS/Treadmill-v1", off_belt_penalty=1e308)
    with pytest.raises(ParameterError, match="speed_profile"):
        gym.make("IRS/Treadmill-v1", speed_profile=1e200)


# ---------------------------------------------------------- numpy scalars


def test_numpy_real_scalars_are_accepted_where_python_numbers_are() -> None:
    env = gym.make(
        ENV,
        speed=np.float32(3.0),
        history=np.int64(4),
        yaw_rate_noise=np.float64(0.01),
        control_period=np.float64(0.01),  # (np.float32(0.01) is not 10 plant steps)
        episode_length=np.int64(2),
        friction_coefficient=np.float32(1.0),
        randomize=np.float32(0.1),
        reward={"error_scale": np.float32(0.05), "rate_weight": np.int32(0)},
        driver="multisine",
        driver_options={"n_sines": np.int64(3), "amplitude": np.float32(0.5)},
        sensor_arm=np.int64(4096),
    )
    config = env.unwrapped.config
    assert config.speed == 3.0
    assert config.history == 4
    assert type(config.history) is int
    assert config.driver.n_sines == 3
    env.reset(seed=0)
    env.step(np.zeros(1, np.float32))
    vec = gym.make_vec(ENV, num_envs=np.int64(2), vectorization_mode="vector_entry_point")
    assert vec.num_envs == 2


@pytest.mark.parametrize(
    "options",
    [
        {"speed": True},
        {"speed": np.True_},
        {"history": True},
        {"history": np.bool_(True)},
        {"randomize": True},
        {"yaw_rate_noise": np.True_},
        {"driver": "multisine", "driver_options": {"n_sines": True}},
        {"history": np.float64(4.0)},
        {"speed": np.complex128(3.0)},
    ],
)
def test_bools_and_non_real_numbers_stay_refused(options) -> None:
    with pytest.raises(ParameterError):
        gym.make(ENV, **options)


def test_is_real_and_is_integer() -> None:
    assert is_real(np.float32(3.0))
    assert is_real(np.int64(4))
    assert is_real(3)
    assert not is_real(True)
    assert not is_real(np.True_)
    assert not is_real(1j)
    assert not is_real("3")
    assert is_integer(np.int64(4))
    assert not is_integer(np.float64(4.0))
    assert not is_integer(np.bool_(True))


def test_the_plant_steps_per_control_period_are_bounded() -> None:
    with pytest.raises(ParameterError, match="plant_step"):
        gym.make(ENV, chain={"plant_step": 1e-300})
    with pytest.raises(ParameterError, match=f"at most {cfg.MAX_SUBSTEPS} plant steps"):
        gym.make(ENV, chain={"plant_step": 1e-5}, control_period=0.5)
