"""Typed, validated configuration of the IRS envs.

:class:`YawTrackingConfig` holds everything an env is built from; it is what
``env.unwrapped.config`` returns and what the scripted baselines read (the
nominal vehicle, the speed, the control period). Its fields are validated
when it is made: a bad value raises
:class:`~irs_gym.validation.ParameterError` (a ``ValueError``) that names it
and says what is allowed. :func:`irs_gym.envs.options.build_config` makes one
from the keyword options of ``gymnasium.make(id, **options)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from irs_gym.dynamics.chain import ChainConfig
from irs_gym.dynamics.reference import ReferenceConfig
from irs_gym.dynamics.sensor_arm import SensorArmParams
from irs_gym.envs.drivers import Driver, LateralPositionDriver
from irs_gym.envs.privileged import check_factor_bounds
from irs_gym.envs.randomization import Randomization
from irs_gym.validation import (
    ParameterError,
    check_in_range,
    is_integer,
    is_real,
)
from irs_gym.vehicles import Vehicle

if TYPE_CHECKING:
    from irs_gym.envs.treadmill.config import TreadmillConfig

__all__ = [
    "MAX_CONTROL_PERIOD",
    "MAX_ENCODER_COUNTS",
    "MAX_EPISODE_LENGTH",
    "MAX_ERROR_SCALE",
    "MAX_FRICTION",
    "MAX_HISTORY",
    "MAX_PENALTY",
    "MAX_REWARD_WEIGHT",
    "MAX_SPEED",
    "MAX_SUBSTEPS",
    "MAX_YAW_RATE_FILTER",
    "MAX_YAW_RATE_NOISE",
    "MIN_ERROR_SCALE",
    "MIN_PLANT_STEP",
    "Randomization",
    "RewardConfig",
    "SensorConfig",
    "YawTrackingConfig",
]

_STEP_TOLERANCE = 1e-9
"""Relative slack [-] when checking that a time is a whole number of steps."""

MAX_EPISODE_LENGTH = 86400.0
"""Longest ``episode_length`` [s] (a day of simulated time; memory does not grow with it)."""

MAX_HISTORY = 1000
"""Longest observation ``history`` [control steps]."""

MAX_SPEED = 100.0
"""Highest forward ``speed`` [m/s] (a car's model must also be stable there)."""

MAX_CONTROL_PERIOD = 1.0
"""Longest ``control_period`` [s]."""

MIN_PLANT_STEP = 1e-6
"""Shortest ``chain`` plant step [s] (bounds the delay buffers)."""

MAX_SUBSTEPS = 10_000
"""Most plant steps per control period."""

MIN_ERROR_SCALE = 1e-6
"""Smallest reward ``error_scale`` [-] (the squared scaled error stays far below overflow)."""

MAX_ERROR_SCALE = 1e6
"""Largest reward ``error_scale`` [-]."""

MAX_REWARD_WEIGHT = 1e6
"""Largest reward ``effort_weight`` and ``rate_weight`` [-]."""

MAX_PENALTY = 1e6
"""Largest ``sideslip_penalty`` (and the treadmill's ``off_belt_penalty``) [-] per step left."""

MAX_YAW_RATE_NOISE = 1.0
"""Largest ``yaw_rate_noise`` standard deviation [rad/s] (50 sigma inside the yaw-rate bound)."""

MAX_YAW_RATE_FILTER = 10.0
"""Longest ``yaw_rate_filter`` time constant [s]."""

MAX_FRICTION = 10.0
"""Largest ``friction_coefficient`` [-]."""

MAX_ENCODER_COUNTS = 2**31
"""Largest ``sensor_arm`` encoder resolution given as an int [counts/rev]."""


def _whole_steps(value: float, step: float, name: str, step_name: str) -> int:
    ratio = value / step
    steps = round(ratio)
    if steps < 1 or not math.isclose(ratio, steps, rel_tol=_STEP_TOLERANCE, abs_tol=1e-9):
        near = steps >= 1 and math.isclose(ratio, steps, rel_tol=1e-6)
        hint = " (float32's rounding of a whole number? pass a Python float)" if near else ""
        raise ParameterError(
            f"{name} must be a whole number (>= 1) of {step_name}s ({step:g} s), got "
            f"{value!r} s{hint}"
        )
    return int(steps)


def _one_speed(value: Any, name: str) -> float:
    return check_in_range(value, name, 0.0, MAX_SPEED, "m/s", low_inclusive=False)


def _speed(value: Any) -> float | tuple[float, float]:
    if is_real(value):
        return _one_speed(value, "speed")
    try:
        low, high = value
    except (TypeError, ValueError):
        raise ParameterError(
            f"speed must be a number in (0, {MAX_SPEED:g}] or a (low, high) range [m/s], "
            f"got {value!r}"
        ) from None
    low, high = _one_speed(low, "speed[0]"), _one_speed(high, "speed[1]")
    if low > high:
        raise ParameterError(f"speed range must have low <= high [m/s], got {value!r}")
    return (low, high)


@dataclass(frozen=True)
class RewardConfig:
    """Weights of the tracking reward (see the env docs for the formula).

    Parameters
    ----------
    error_scale : float, optional
        Scaled tracking error that costs 1 per step [-], in [1e-6, 1e6]
        (:data:`MIN_ERROR_SCALE`, :data:`MAX_ERROR_SCALE`). Default 0.05 (5 %
        of ``yaw_rate_scale``).
    effort_weight : float, optional
        Weight ``w_u`` of the squared normalized rear command, in [0, 1e6]
        (:data:`MAX_REWARD_WEIGHT`). Default 0.01.
    rate_weight : float, optional
        Weight ``w_du`` of the squared change of the normalized rear command
        per step, in [0, 1e6]. Default 0.1.
    """

    error_scale: float = 0.05
    effort_weight: float = 0.01
    rate_weight: float = 0.1

    def __post_init__(self) -> None:
        object.__setattr__(
            self,
            "error_scale",
            check_in_range(
                self.error_scale, "reward error_scale", MIN_ERROR_SCALE, MAX_ERROR_SCALE, "-"
            ),
        )
        for name in ("effort_weight", "rate_weight"):
            value = check_in_range(getattr(self, name), f"reward {name}", 0.0, MAX_REWARD_WEIGHT)
            object.__setattr__(self, name, value)


@dataclass(frozen=True)
class SensorConfig:
    """How the yaw rate in the observation is measured.

    Parameters
    ----------
    yaw_rate_noise : float, optional
        Standard deviation of white Gaussian noise on the measured yaw rate
        [rad/s], in [0, 1] (:data:`MAX_YAW_RATE_NOISE`), drawn from the env's
        ``np_random``. Default 0.
    arm : SensorArmParams or None, optional
        ``None`` (default): the yaw rate is measured directly (an ideal rate
        gyro, plus the noise). A :class:`SensorArmParams`: the yaw rate is the
        sensor arm's estimate from its quantized encoders (heading
        differenced over the control period, see
        :mod:`irs_gym.dynamics.sensor_arm`), plus the noise.
    yaw_rate_filter : float, optional
        Time constant of the arm estimate's first-order low-pass [s], in [0,
        10] (:data:`MAX_YAW_RATE_FILTER`); 0 for none (default). Only with
        ``arm``.
    """

    yaw_rate_noise: float = 0.0
    arm: SensorArmParams | None = None
    yaw_rate_filter: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(
            self,
            "yaw_rate_noise",
            check_in_range(self.yaw_rate_noise, "yaw_rate_noise", 0.0, MAX_YAW_RATE_NOISE, "rad/s"),
        )
        if self.arm is not None and not isinstance(self.arm, SensorArmParams):
            raise ParameterError(f"sensor arm must be SensorArmParams or None, got {self.arm!r}")
        object.__setattr__(
            self,
            "yaw_rate_filter",
            check_in_range(self.yaw_rate_filter, "yaw_rate_filter", 0.0, MAX_YAW_RATE_FILTER, "s"),
        )
        if self.yaw_rate_filter > 0 and self.arm is None:
            raise ParameterError(
                "yaw_rate_filter filters the sensor arm's yaw-rate estimate; "
                "set sensor_arm=True (or encoder counts) to use it"
            )


@dataclass(frozen=True)
class YawTrackingConfig:
    """Everything an IRS env is built from (``env.unwrapped.config``).

    Parameters
    ----------
    vehicle : Vehicle
        The nominal car: reference model, ``yaw_rate_scale``, scripted
        baselines. Needs a rear steer.
    plant_vehicle : Vehicle
        The as-built car that is simulated (before randomization).
    speed : float or (float, float)
        Forward speed [m/s], or a range drawn uniformly per episode.
    driver : Driver
        Front-steer driver.
    reference : ReferenceConfig
        Reference-model settings (``speed`` freezes it; in (0, 100] [m/s],
        :data:`MAX_SPEED`, like the env's speed).
    chain : ChainConfig
        Which parts of the steer chain are simulated.
    control_period : float
        Time between agent actions [s], in (0, 1], a whole number (at most
        :data:`MAX_SUBSTEPS`) of plant steps; the chain's plant step is in
        [1e-6, 1] s (:data:`MIN_PLANT_STEP`).
    episode_length : float
        Episode duration [s], a whole number of control periods.
    history : int
        Observation history length ``h``.
    sensor : SensorConfig
        Yaw-rate measurement.
    reward : RewardConfig
        Reward weights.
    randomize : Randomization
        Domain randomization of the as-built car.
    treadmill : TreadmillConfig or None
        Treadmill settings (set by :func:`~irs_gym.envs.treadmill.env.treadmill_config`).
    sideslip_limit : float or None
        Body sideslip angle ``|atan2(v, U)|`` [rad] past which the car counts
        as spun out and the episode terminates; ``None`` (default): never.
        In (0, pi/2]. Meant for the saturating tire laws, where the constant-
        speed bicycle model can slide to sideslips it no longer describes.
    sideslip_penalty : float
        Reward on the step the car spins out, per control step left in the
        episode, negated (``reward_spin = -sideslip_penalty * steps_left``),
        in [0, 1e6] (:data:`MAX_PENALTY`). Default 10 [-]: spinning out never
        pays for a policy whose tracking cost is below 10 per step (a
        tracking error below sqrt(10) * ``error_scale``, 16 % of
        ``yaw_rate_scale`` by default).
    privileged : bool
        Observe a ``Dict`` of the usual observation and the episode's true car
        and speed as factors of the nominal (:mod:`irs_gym.envs.privileged`).
        Default False.
    """

    vehicle: Vehicle
    plant_vehicle: Vehicle
    speed: float | tuple[float, float]
    driver: Driver
    reference: ReferenceConfig
    chain: ChainConfig
    control_period: float = 0.01
    episode_length: float = 10.0
    history: int = 0
    sensor: SensorConfig = SensorConfig()
    reward: RewardConfig = RewardConfig()
    randomize: Randomization = field(default_factory=Randomization)
    treadmill: TreadmillConfig | None = None
    sideslip_limit: float | None = None
    sideslip_penalty: float = 10.0
    privileged: bool = False

    def __post_init__(self) -> None:
        for name in ("vehicle", "plant_vehicle"):
            value = getattr(self, name)
            if not isinstance(value, Vehicle):
                raise ParameterError(f"{name} must be a Vehicle, got {value!r}")
            value.require_actuators(rear=True)
        if not isinstance(self.driver, Driver):
            raise ParameterError(f"driver must be a Driver, got {self.driver!r}")
        if isinstance(self.driver, LateralPositionDriver) and self.treadmill is None:
            raise ParameterError(
                "the lateral-position driver steers on the treadmill: use IRS/Treadmill-v1 "
                "(irs_gym.envs.TreadmillEnv)"
            )
        if self.treadmill is not None and not isinstance(self.driver, LateralPositionDriver):
            raise ParameterError(
                "the treadmill env needs a LateralPositionDriver (driver='lateral'), "
                f"got {self.driver!r}"
            )
        for name, cls in (
            ("reference", ReferenceConfig),
            ("chain", ChainConfig),
            ("sensor", SensorConfig),
            ("reward", RewardConfig),
            ("randomize", Randomization),
        ):
            if not isinstance(getattr(self, name), cls):
                raise ParameterError(
                    f"{name} must be a {cls.__name__}, got {getattr(self, name)!r}"
                )
        object.__setattr__(self, "speed", _speed(self.speed))
        if self.treadmill is not None and self.treadmill.speed_profile is not None:
            low, high = self.treadmill.speed_profile.bounds
            _one_speed(low, "speed_profile lowest speed")
            _one_speed(high, "speed_profile highest speed")
        object.__setattr__(
            self,
            "control_period",
            check_in_range(
                self.control_period, "control_period", 0.0, MAX_CONTROL_PERIOD, "s",
                low_inclusive=False,
            ),
        )  # fmt: skip
        check_in_range(
            self.chain.plant_step, "chain plant_step", MIN_PLANT_STEP, MAX_CONTROL_PERIOD, "s"
        )
        substeps = _whole_steps(
            self.control_period, self.chain.plant_step, "control_period", "plant step"
        )
        if substeps > MAX_SUBSTEPS:
            raise ParameterError(
                f"control_period must be at most {MAX_SUBSTEPS} plant steps, got {substeps} "
                f"({self.control_period:g} s / {self.chain.plant_step:g} s)"
            )
        object.__setattr__(
            self,
            "episode_length",
            check_in_range(
                self.episode_length, "episode_length", 0.0, MAX_EPISODE_LENGTH, "s",
                low_inclusive=False,
            ),
        )  # fmt: skip
        _whole_steps(self.episode_length, self.control_period, "episode_length", "control period")
        if not is_integer(self.history) or not 0 <= self.history <= MAX_HISTORY:
            raise ParameterError(
                f"history must be an int in [0, {MAX_HISTORY}] [control steps], "
                f"got {self.history!r}"
            )
        object.__setattr__(self, "history", int(self.history))
        if self.reference.speed is not None:
            check_in_range(
                self.reference.speed, "reference speed", 0.0, MAX_SPEED, "m/s", low_inclusive=False
            )
        if self.sideslip_limit is not None:
            object.__setattr__(
                self,
                "sideslip_limit",
                check_in_range(
                    self.sideslip_limit,
                    "sideslip_limit",
                    0.0,
                    math.pi / 2,
                    "rad",
                    low_inclusive=False,
                ),
            )
        object.__setattr__(
            self,
            "sideslip_penalty",
            check_in_range(self.sideslip_penalty, "sideslip_penalty", 0.0, MAX_PENALTY, "-"),
        )
        if not isinstance(self.privileged, bool):
            raise ParameterError(f"privileged must be a bool, got {self.privileged!r}")
        if self.privileged:
            check_factor_bounds(
                self.vehicle, self.plant_vehicle, self.randomize, self.speed_range[1]
            )

    @property
    def substeps(self) -> int:
        """Plant steps per control period."""
        return _whole_steps(self.control_period, self.chain.plant_step, "control_period", "step")

    @property
    def max_episode_steps(self) -> int:
        """Control steps per episode, ``episode_length / control_period``."""
        return _whole_steps(self.episode_length, self.control_period, "episode_length", "period")

    @property
    def speed_range(self) -> tuple[float, float]:
        """Lowest and highest forward speed an episode can have [m/s]."""
        if self.treadmill is not None and self.treadmill.speed_profile is not None:
            return self.treadmill.speed_profile.bounds
        if isinstance(self.speed, tuple):
            return self.speed
        return (self.speed, self.speed)
