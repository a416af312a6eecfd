"""The env options: the keywords of ``gymnasium.make(id, **options)``, parsed into a config.

:func:`build_config` turns the keyword options (:data:`OPTIONS`) into a
:class:`~irs_gym.envs.config.YawTrackingConfig`, checking every option: an
unknown option or a bad value raises :class:`~irs_gym.validation.ParameterError`
(a ``ValueError``) that names it and says what is allowed. Names of the
catalogue become vehicles, chain presets chains, and the driver's name and
options a driver.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from irs_gym.catalogue import get_vehicle
from irs_gym.dynamics.chain import ChainConfig
from irs_gym.dynamics.reference import ReferenceConfig
from irs_gym.dynamics.sensor_arm import SensorArmParams
from irs_gym.envs.config import (
    MAX_ENCODER_COUNTS,
    MAX_FRICTION,
    RewardConfig,
    SensorConfig,
    YawTrackingConfig,
)
from irs_gym.envs.drivers import Driver, make_driver
from irs_gym.envs.randomization import Randomization
from irs_gym.validation import (
    ParameterError,
    check_in_range,
    dataclass_from,
    is_integer,
    is_real,
)
from irs_gym.vehicles import Vehicle

__all__ = ["OPTIONS", "build_config"]


def _vehicle(value: Any, name: str) -> Vehicle:
    if isinstance(value, Vehicle):
        return value
    if isinstance(value, str):
        return get_vehicle(value)
    raise ParameterError(f"{name} must be a catalogue name or a Vehicle, got {value!r}")


_CHAINS = {"full": ChainConfig, "linear": ChainConfig.linear, "ideal": ChainConfig.ideal}


def _chain(
    value: Any, rate_limit: Any, saturation: Any, tire_model: Any, tire_shape: Any
) -> ChainConfig:
    if isinstance(value, str):
        if value not in _CHAINS:
            raise ParameterError(f"chain must be one of {sorted(_CHAINS)}, got {value!r}")
        chain = _CHAINS[value]()
    else:
        chain = dataclass_from(ChainConfig, value, "chain")
    changes: dict[str, Any] = {}
    for name, flag in (("rate_limit", rate_limit), ("saturation", saturation)):
        if flag is not None:
            if not isinstance(flag, bool):
                raise ParameterError(f"{name} must be a bool or None, got {flag!r}")
            changes[name] = flag
    # ChainConfig validates the tire options (names the allowed laws and range).
    if tire_model is not None:
        changes["tire_model"] = tire_model
    if tire_shape is not None:
        changes["tire_shape"] = tire_shape
    return dataclasses.replace(chain, **changes) if changes else chain


def _with_friction(vehicle: Vehicle, friction_coefficient: float | None) -> Vehicle:
    # The friction override: mu of the car's chassis (validated by Chassis).
    if friction_coefficient is None:
        return vehicle
    if not is_real(friction_coefficient):
        raise ParameterError(
            f"friction_coefficient must be a number in (0, {MAX_FRICTION:g}] [-] or None, "
            f"got {friction_coefficient!r}"
        )
    mu = check_in_range(
        friction_coefficient, "friction_coefficient", 0.0, MAX_FRICTION, "-", low_inclusive=False
    )
    chassis = dataclasses.replace(vehicle.chassis, friction_coefficient=mu)
    return vehicle.replace(chassis=chassis)


def _reference(value: Any, chain: ChainConfig) -> ReferenceConfig:
    # By default the reference keeps the front actuator exactly when the chain
    # simulates it (the ideal-steer env scores against the ideal-steer model).
    if value is None:
        return ReferenceConfig(actuator=chain.actuator_dynamics)
    if isinstance(value, dict):
        return dataclass_from(
            ReferenceConfig, {"actuator": chain.actuator_dynamics, **value}, "reference"
        )
    return dataclass_from(ReferenceConfig, value, "reference")


def _arm(value: Any) -> SensorArmParams | None:
    if value is None or value is False or value is np.False_:
        return None
    if value is True or value is np.True_:
        return SensorArmParams()
    if isinstance(value, SensorArmParams):
        return value
    if is_integer(value):
        if not 1 <= value <= MAX_ENCODER_COUNTS:
            raise ParameterError(
                f"sensor_arm encoder counts must be in [1, {MAX_ENCODER_COUNTS}] [counts/rev], "
                f"got {value!r}"
            )
        return SensorArmParams(counts_per_revolution=int(value))
    raise ParameterError(
        "sensor_arm must be False, True, encoder counts per revolution (int) or "
        f"SensorArmParams; got {value!r}"
    )


OPTIONS: tuple[str, ...] = (
    "vehicle",
    "plant_vehicle",
    "speed",
    "driver",
    "driver_options",
    "reference",
    "randomize",
    "yaw_rate_noise",
    "sensor_arm",
    "yaw_rate_filter",
    "control_period",
    "episode_length",
    "history",
    "chain",
    "rate_limit",
    "saturation",
    "tire_model",
    "tire_shape",
    "friction_coefficient",
    "reward",
    "sideslip_limit",
    "sideslip_penalty",
    "privileged",
)
"""The keyword options :func:`build_config` accepts (besides ``render_mode``)."""


def build_config(
    *,
    vehicle: str | Vehicle = "irs2",
    plant_vehicle: str | Vehicle | None = None,
    speed: float | tuple[float, float] | None = None,
    driver: str | Driver = "random",
    driver_options: dict[str, Any] | None = None,
    reference: ReferenceConfig | dict[str, Any] | None = None,
    randomize: float | str | dict[str, Any] | Randomization | None = None,
    yaw_rate_noise: float = 0.0,
    sensor_arm: bool | int | SensorArmParams | None = False,
    yaw_rate_filter: float = 0.0,
    control_period: float = 0.01,
    episode_length: float = 10.0,
    history: int = 0,
    chain: ChainConfig | dict[str, Any] | str | None = "full",
    rate_limit: bool | None = None,
    saturation: bool | None = None,
    tire_model: str | None = None,
    tire_shape: float | None = None,
    friction_coefficient: float | None = None,
    reward: RewardConfig | dict[str, Any] | None = None,
    sideslip_limit: float | None = None,
    sideslip_penalty: float = 10.0,
    privileged: bool = False,
) -> YawTrackingConfig:
    """Build and validate a :class:`~irs_gym.envs.config.YawTrackingConfig` from the env options.

    Parameters
    ----------
    vehicle : str or Vehicle, optional
        Nominal car (catalogue name or parameters); needs a rear steer.
        Default ``"irs2"``.
    plant_vehicle : str or Vehicle, optional
        As-built car actually simulated; default ``vehicle``.
    speed : float or (float, float), optional
        Forward speed [m/s] or a range drawn per episode; default the
        vehicle's design speed.
    driver : str or Driver, optional
        Front-steer driver: a name of :data:`~irs_gym.envs.drivers.DRIVERS`
        or a driver object. Default ``"random"``.
    driver_options : dict, optional
        Options of a named driver.
    reference : ReferenceConfig or dict, optional
        Reference-model settings (``damping``, ``dc_gain_scale``, ``speed``
        to freeze it, ``actuator``).
    randomize : float, str or dict, optional
        Domain randomization of the as-built car (see
        :class:`~irs_gym.envs.randomization.Randomization`).
    yaw_rate_noise : float, optional
        Yaw-rate noise standard deviation [rad/s].
    sensor_arm : bool, int or SensorArmParams, optional
        Measure the yaw rate with the quantized sensor arm (an int sets the
        encoder counts per revolution).
    yaw_rate_filter : float, optional
        Low-pass time constant of the arm's yaw-rate estimate [s].
    control_period : float, optional
        Control period [s], a whole number of plant steps. Default 0.01.
    episode_length : float, optional
        Episode duration [s]. Default 10.
    history : int, optional
        Observation history length. Default 0.
    chain : ChainConfig, dict or str, optional
        Steer chain: ``"full"`` (default), ``"linear"`` (no rate limit, no
        saturation), ``"ideal"`` (instantaneous steer, no delay), a
        :class:`~irs_gym.dynamics.ChainConfig` or a dict of its fields.
    rate_limit, saturation : bool, optional
        Override the chain's rate limit / saturation.
    tire_model : {"linear", "brush", "pacejka"}, optional
        Override the chain's tire law (``ChainConfig.tire_model``, default
        ``"linear"``): ``"brush"`` or ``"pacejka"`` simulate saturating tires
        (lateral force limited to ``mu`` times the axle load) with the same
        slope at zero slip, so at small slip the env equals the linear one
        (see :mod:`irs_gym.dynamics.tires`).
    tire_shape : float, optional
        Override the Pacejka shape factor S in [1, 2) (``"pacejka"`` only;
        default 1.3).
    friction_coefficient : float, optional
        Tire-road friction coefficient mu [-] of the nominal and the as-built
        car, replacing their chassis' value (catalogue cars: 1.0 or more);
        only the saturating tire laws use it.
    reward : RewardConfig or dict, optional
        Reward weights.
    sideslip_limit : float, optional
        Terminate the episode when the body sideslip ``|atan2(v, U)|``
        exceeds it [rad], in (0, pi/2]; default ``None`` (never).
    sideslip_penalty : float, optional
        ``reward_spin = -sideslip_penalty * steps_left`` on spinning out.
        Default 10.
    privileged : bool, optional
        Observe a ``Dict`` with the episode's true car and speed beside the
        usual observation (:mod:`irs_gym.envs.privileged`). Default False.

    Returns
    -------
    YawTrackingConfig
        The validated configuration.
    """
    nominal = _with_friction(_vehicle(vehicle, "vehicle"), friction_coefficient)
    nominal.require_actuators(rear=True)
    as_built = (
        nominal
        if plant_vehicle is None
        else _with_friction(_vehicle(plant_vehicle, "plant_vehicle"), friction_coefficient)
    )
    chain_config = _chain(chain, rate_limit, saturation, tire_model, tire_shape)
    return YawTrackingConfig(
        vehicle=nominal,
        plant_vehicle=as_built,
        speed=nominal.design_speed if speed is None else speed,
        driver=make_driver(driver, driver_options),
        reference=_reference(reference, chain_config),
        chain=chain_config,
        control_period=control_period,
        episode_length=episode_length,
        history=history,
        sensor=SensorConfig(
            yaw_rate_noise=yaw_rate_noise, arm=_arm(sensor_arm), yaw_rate_filter=yaw_rate_filter
        ),
        reward=RewardConfig() if reward is None else dataclass_from(RewardConfig, reward, "reward"),
        randomize=Randomization.parse(randomize),
        sideslip_limit=sideslip_limit,
        sideslip_penalty=sideslip_penalty,
        privileged=privileged,
    )
