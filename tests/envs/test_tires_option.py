"""The env's tire options: saturating tires and the friction coefficient.

``tire_model``, ``tire_shape`` and ``friction_coefficient`` reach the plant
through :class:`~irs_gym.dynamics.ChainConfig` and the chassis. The checks of
issue 6: at small slip the nonlinear-tire env equals the linear one; at large
slip the lateral force saturates at mu times the normal load.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import irs_gym
from irs_gym.dynamics import ChainConfig, Plant
from irs_gym.dynamics.tires import axle_forces, chassis_parameter_row
from irs_gym.envs.vector import YawTrackingVectorEnv
from irs_gym.vehicles import GRAVITY


def _episode(n_steps: int, rear: np.ndarray | None = None, **options):
    # Info rows of one episode with the given rear actions (default 0).
    env = gym.make("IRS/YawTracking-v1", **options)
    _, info = env.reset(seed=1)
    rows = []
    for k in range(n_steps):
        action = np.zeros(1) if rear is None else rear[k : k + 1]
        _, _, _, _, info = env.step(action)
        rows.append(info)
    config = env.unwrapped.config
    env.close()
    return rows, config


def _column(rows, name):
    return np.array([r[name] for r in rows])


# ------------------------------------------------------------------ options
def test_tire_options_reach_the_chain_and_the_chassis():
    env = gym.make(
        "IRS/YawTracking-v1",
        tire_model="pacejka",
        tire_shape=1.6,
        friction_coefficient=0.4,
        chain="linear",
    )
    config = env.unwrapped.config
    assert config.chain.tire_model == "pacejka"
    assert config.chain.tire_shape == 1.6
    assert not config.chain.rate_limit  # the rest of the "linear" chain is kept
    assert config.vehicle.chassis.friction_coefficient == 0.4
    assert config.plant_vehicle.chassis.friction_coefficient == 0.4
    # Nothing else of the car changed.
    irs2 = irs_gym.get_vehicle("irs2")
    assert config.plant_vehicle.chassis.mass == irs2.chassis.mass
    assert config.plant_vehicle.rear_steer == irs2.rear_steer
    assert env.unwrapped.core.plant.config.tire_model == "pacejka"


def test_defaults_keep_the_linear_tire_and_the_catalogue_friction():
    config = gym.make("IRS/YawTracking-v1").unwrapped.config
    assert config.chain.tire_model == "linear"
    assert config.plant_vehicle.chassis.friction_coefficient == 1.0


def test_friction_override_applies_to_a_separate_as_built_car():
    config = gym.make(
        "IRS/YawTracking-v1", plant_vehicle="irs3", friction_coefficient=0.7
    ).unwrapped.config
    assert config.plant_vehicle.name == "irs3"
    assert config.plant_vehicle.chassis.friction_coefficient == 0.7


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"tire_model": "fiala"}, "tire_model"),
        ({"tire_model": "pacejka", "tire_shape": 2.0}, "tire_shape"),
        ({"friction_coefficient": 0.0}, "friction_coefficient"),
        ({"friction_coefficient": "high"}, "friction_coefficient"),
        ({"friction_coefficient": True}, "friction_coefficient"),
    ],
)
def test_bad_tire_options_raise_naming_the_option(options, match):
    with pytest.raises(ValueError, match=match):
        gym.make("IRS/YawTracking-v1", **options)


# --------------------------------------------------------------- behaviour
@pytest.mark.parametrize(("model", "rtol"), [("brush", 1e-4), ("pacejka", 1e-6)])
def test_nonlinear_tire_env_equals_the_linear_env_at_small_slip(model, rtol):
    rng = np.random.default_rng(0)
    rear = 1e-4 * rng.uniform(-1, 1, 300)
    small = {"driver": "random", "driver_options": {"amplitude": (1e-4, 1e-4)}}
    lin, _ = _episode(300, rear, **small)
    nl, _ = _episode(300, rear, **small, tire_model=model)
    for name in ("yaw_rate", "lateral_velocity", "yaw_rate_ref", "tracking_error"):
        a, b = _column(lin, name), _column(nl, name)
        assert np.abs(a).max() > 0
        assert np.abs(b - a).max() <= rtol * np.abs(a).max(), name
    # The same commands, hence the same reference model.
    np.testing.assert_array_equal(_column(nl, "front_cmd"), _column(lin, "front_cmd"))


def test_nonlinear_tire_env_equals_the_nonlinear_plant_run_alone():
    rng = np.random.default_rng(2)
    rear = rng.uniform(-1, 1, 200)
    # A full front step: the front servo reaches its rate limit; the front tires slide.
    step = {"driver": "step", "driver_options": {"amplitude": 1.0, "start": 0.2}}
    rows, config = _episode(200, rear, **step, tire_model="brush", friction_coefficient=0.3)
    plant = Plant(config.plant_vehicle, 3.0, config.chain, config.substeps)
    yaw, accel, rate_limited = [], [], []
    for r in rows:
        flags = plant.step([[r["front_cmd"], r["rear_cmd"]]])
        yaw.append(plant.yaw_rate[0])
        accel.append(plant.lateral_acceleration[0])
        rate_limited.append(flags.rate_limited[0])
    np.testing.assert_allclose(_column(rows, "yaw_rate"), yaw, rtol=0, atol=1e-12)
    np.testing.assert_allclose(_column(rows, "lateral_acceleration"), accel, rtol=0, atol=1e-10)
    np.testing.assert_array_equal(_column(rows, "rate_limited"), rate_limited)
    assert np.max(rate_limited) > 0  # the manoeuvre reaches the rate limit
    # The reward's tracking term is the true yaw rate's error.
    e = (_column(rows, "yaw_rate") - _column(rows, "yaw_rate_ref")) / _column(
        rows, "yaw_rate_scale"
    )
    np.testing.assert_allclose(_column(rows, "tracking_error"), e, atol=1e-12)


def test_lateral_force_saturates_at_mu_times_the_normal_load():
    mu = 0.2
    step = {"driver": "step", "driver_options": {"amplitude": 1.0, "start": 0.0}}
    rows, config = _episode(150, **step, tire_model="brush", friction_coefficient=mu)
    chassis = config.plant_vehicle.chassis
    # a_y = (F_f cos delta_f + F_r cos delta_r) / m <= mu (F_zf + F_zr) / m = mu g.
    accel = np.abs(_column(rows, "lateral_acceleration"))
    assert accel.max() <= mu * GRAVITY * (1 + 1e-9)
    assert accel.max() > 0.9 * mu * GRAVITY
    # The front axle slides: its force is exactly mu times its normal load.
    state = np.column_stack([_column(rows, "lateral_velocity"), _column(rows, "yaw_rate")])
    steer = np.column_stack([_column(rows, "front_angle"), _column(rows, "rear_angle")])
    params = np.tile(chassis_parameter_row(config.plant_vehicle, 3.0), (len(rows), 1))
    forces = np.abs(axle_forces(state, steer, params, "brush"))
    limit_front = mu * chassis.normal_load_front
    limit_rear = mu * chassis.normal_load_rear
    assert forces[:, 0].max() == pytest.approx(limit_front, rel=1e-12)
    assert forces[:, 1].max() <= limit_rear * (1 + 1e-12)
    assert limit_front + limit_rear == pytest.approx(mu * chassis.mass * GRAVITY)
    # The linear env's lateral acceleration goes far past the friction limit.
    lin, _ = _episode(150, **step, friction_coefficient=mu)
    assert np.abs(_column(lin, "lateral_acceleration")).max() > 2 * mu * GRAVITY


def test_pacejka_env_yaw_rate_stays_below_the_linear_one_at_large_steer():
    step = {"driver": "step", "driver_options": {"amplitude": 0.8, "start": 0.0}}
    lin, _ = _episode(200, **step)
    nl, _ = _episode(200, **step, tire_model="pacejka", friction_coefficient=0.3)
    r_lin, r_nl = _column(lin, "yaw_rate")[-1], _column(nl, "yaw_rate")[-1]
    # Steady turn: the force limit caps a_y = U r at mu g.
    assert 0 < r_nl < r_lin
    assert r_nl <= 0.3 * GRAVITY / 3.0 * (1 + 1e-6)


def test_nonlinear_tire_vector_env_equals_single_envs():
    options = {"tire_model": "brush", "friction_coefficient": 0.4, "episode_length": 0.5}
    venv = YawTrackingVectorEnv(num_envs=3, **options)
    obs, _ = venv.reset(seed=7)
    actions = np.random.default_rng(3).uniform(-1, 1, (50, 3, 1))
    batch = [obs]
    for a in actions:
        obs, *_ = venv.step(a)
        batch.append(obs)
    venv.close()
    for i in range(3):
        env = gym.make("IRS/YawTracking-v1", **options)
        single = [env.reset(seed=7 + i)[0]]
        for a in actions:
            single.append(env.step(a[i])[0])
        env.close()
        np.testing.assert_allclose(np.array(batch)[:, i], np.array(single), rtol=0, atol=1e-6)
        assert not math.isclose(float(np.abs(np.array(single)).max()), 0.0)


def test_tire_options_work_with_an_explicit_chain_config():
    chain = ChainConfig(rate_limit=False)
    config = gym.make("IRS/YawTracking-v1", chain=chain, tire_model="brush").unwrapped.config
    assert config.chain == ChainConfig(rate_limit=False, tire_model="brush")
