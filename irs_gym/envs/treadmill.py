"""``IRS/Treadmill-v0``: the yaw-tracking task on the treadmill, as a wrapper.

:class:`TreadmillWrapper` puts a yaw-tracking env on the IRS treadmill: the
belt and its position servo (:mod:`irs_gym.dynamics.treadmill`) run under
the car, the forward speed follows a :class:`SpeedProfile`, the driver is the
:class:`~irs_gym.envs.drivers.LateralPositionDriver` that steers the front
wheels to follow a target path across the belt, the observation gains the
car's pose on the belt and the driver's target, and the episode terminates
when a corner of the car leaves the belt.

The treadmill part of every step is :class:`TreadmillBatch`, batched like
the rest of the core, so the wrapper (a batch of one) and the native
:class:`TreadmillVectorEnv` (a batch of N) run the same code.
"""

from __future__ import annotations

import abc
import dataclasses
import functools
import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from numpy.typing import NDArray

from irs_gym.dynamics import treadmill as belt_model
from irs_gym.dynamics.bicycle import BicycleModel
from irs_gym.dynamics.treadmill import BeltParams, PositionServoParams
from irs_gym.envs.config import OPTIONS, YawTrackingConfig, _from_mapping
from irs_gym.envs.drivers import LateralPositionDriver, Path, make_driver
from irs_gym.envs.vector import YawTrackingVectorEnv
from irs_gym.envs.yaw_tracking import YawTrackingEnv, make_core_config
from irs_gym.validation import (
    ParameterError,
    check_no_unknown_keys,
    check_nonnegative,
    check_positive,
)
from irs_gym.vehicles import Vehicle

__all__ = [
    "TREADMILL_OPTIONS",
    "ConstantSpeed",
    "SpeedProfile",
    "SpeedRamp",
    "SpeedSteps",
    "TreadmillBatch",
    "TreadmillConfig",
    "TreadmillVectorEnv",
    "TreadmillWrapper",
    "make_treadmill_env",
    "treadmill_config",
]


# ------------------------------------------------------------ speed profiles


class SpeedProfile(abc.ABC):
    """Forward speed of the car as a function of time, rounded to ``resolution``.

    The plant's exact maps are computed and cached per speed, so the profile
    is rounded to ``resolution`` [m/s] (default 0.01): a ramp is a staircase
    of 1 cm/s steps, and a repeated episode reuses every map.
    """

    resolution: float

    @abc.abstractmethod
    def _raw(self, t: NDArray[np.float64]) -> NDArray[np.float64]: ...

    def at(self, t: NDArray[np.floating]) -> NDArray[np.float64]:
        """Speed at times ``t`` [m/s].

        Parameters
        ----------
        t : ndarray
            Times since the episode start [s].

        Returns
        -------
        ndarray
            Speeds [m/s], rounded to ``resolution``, the shape of ``t``.
        """
        raw = self._raw(np.asarray(t, dtype=float))
        return np.round(raw / self.resolution) * self.resolution

    @property
    def bounds(self) -> tuple[float, float]:
        """Lowest and highest speed of the profile [m/s]."""
        values = self._levels()
        res = self.resolution
        return (round(min(values) / res) * res, round(max(values) / res) * res)

    @abc.abstractmethod
    def _levels(self) -> tuple[float, ...]: ...


def _check_resolution(value: float) -> float:
    return check_positive(value, "speed profile resolution", "m/s")


@dataclass(frozen=True)
class ConstantSpeed(SpeedProfile):
    """A constant speed.

    Parameters
    ----------
    value : float
        Speed [m/s].
    resolution : float, optional
        Rounding [m/s]. Default 0.01.
    """

    value: float
    resolution: float = 0.01

    def __post_init__(self) -> None:
        object.__setattr__(self, "value", check_positive(self.value, "speed profile value", "m/s"))
        object.__setattr__(self, "resolution", _check_resolution(self.resolution))

    def _raw(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.full_like(t, self.value)

    def _levels(self) -> tuple[float, ...]:
        return (self.value,)


@dataclass(frozen=True)
class SpeedSteps(SpeedProfile):
    """Speed steps: ``speeds[i]`` from ``times[i]`` on (``speeds[0]`` before).

    Parameters
    ----------
    times : sequence of float, optional
        Step times [s], increasing. Default (0, 3, 6).
    speeds : sequence of float, optional
        Speeds [m/s]. Default (3.0, 3.5, 2.5).
    resolution : float, optional
        Rounding [m/s]. Default 0.01.
    """

    times: tuple[float, ...] = (0.0, 3.0, 6.0)
    speeds: tuple[float, ...] = (3.0, 3.5, 2.5)
    resolution: float = 0.01

    def __post_init__(self) -> None:
        times = tuple(check_nonnegative(t, "speed steps times", "s") for t in self.times)
        speeds = tuple(check_positive(u, "speed steps speeds", "m/s") for u in self.speeds)
        if len(times) != len(speeds) or not times:
            raise ParameterError(
                f"speed steps times and speeds must have one equal length >= 1, got "
                f"{len(times)} and {len(speeds)}"
            )
        if any(b <= a for a, b in itertools.pairwise(times)):
            raise ParameterError(f"speed steps times must increase, got {times}")
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "speeds", speeds)
        object.__setattr__(self, "resolution", _check_resolution(self.resolution))

    def _raw(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        idx = np.searchsorted(np.asarray(self.times), t, side="right") - 1
        return np.asarray(self.speeds)[np.clip(idx, 0, None)]

    def _levels(self) -> tuple[float, ...]:
        return self.speeds


@dataclass(frozen=True)
class SpeedRamp(SpeedProfile):
    """A linear ramp from ``start_speed`` to ``end_speed``.

    Parameters
    ----------
    start_speed, end_speed : float, optional
        Speeds before and after the ramp [m/s]. Default 2.5 and 3.5.
    start_time : float, optional
        Ramp start [s]. Default 2.
    duration : float, optional
        Ramp duration [s]. Default 6.
    resolution : float, optional
        Rounding [m/s]. Default 0.01.
    """

    start_speed: float = 2.5
    end_speed: float = 3.5
    start_time: float = 2.0
    duration: float = 6.0
    resolution: float = 0.01

    def __post_init__(self) -> None:
        for name in ("start_speed", "end_speed", "duration"):
            unit = "s" if name == "duration" else "m/s"
            object.__setattr__(
                self, name, check_positive(getattr(self, name), f"speed ramp {name}", unit)
            )
        object.__setattr__(
            self, "start_time", check_nonnegative(self.start_time, "speed ramp start_time", "s")
        )
        object.__setattr__(self, "resolution", _check_resolution(self.resolution))

    def _raw(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        s = np.clip((t - self.start_time) / self.duration, 0.0, 1.0)
        return self.start_speed + (self.end_speed - self.start_speed) * s

    def _levels(self) -> tuple[float, ...]:
        return (self.start_speed, self.end_speed)


_PROFILES: dict[str, Any] = {
    "steps": SpeedSteps,
    "ramp": SpeedRamp,
}


def _speed_profile(value: Any) -> SpeedProfile | None:
    if value is None or isinstance(value, SpeedProfile):
        return value
    if isinstance(value, int | float) and not isinstance(value, bool):
        return ConstantSpeed(value)
    if isinstance(value, str) and value in _PROFILES:
        return _PROFILES[value]()
    raise ParameterError(
        "speed_profile must be None (the env's speed, constant), a speed [m/s], "
        f"one of {sorted(_PROFILES)} or a SpeedProfile; got {value!r}"
    )


# -------------------------------------------------------------------- config


@dataclass(frozen=True)
class TreadmillConfig:
    """Treadmill settings of an env.

    Parameters
    ----------
    speed_profile : SpeedProfile or None, optional
        Forward speed over the episode; ``None`` (default) keeps the env's
        per-episode speed constant.
    belt : BeltParams, optional
        Belt and drive parameters.
    servo : PositionServoParams, optional
        The belt's position servo.
    off_belt_penalty : float, optional
        Reward when the car leaves the belt, per step left in the episode
        (``reward_off_belt = -off_belt_penalty * steps_left``). Default 10:
        leaving never pays for a policy whose tracking cost is below 10 per
        step.
    """

    speed_profile: SpeedProfile | None = None
    belt: BeltParams = field(default_factory=BeltParams)
    servo: PositionServoParams = field(default_factory=PositionServoParams)
    off_belt_penalty: float = 10.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "speed_profile", _speed_profile(self.speed_profile))
        if not isinstance(self.belt, BeltParams):
            raise ParameterError(f"belt must be BeltParams, got {self.belt!r}")
        if not isinstance(self.servo, PositionServoParams):
            raise ParameterError(f"servo must be PositionServoParams, got {self.servo!r}")
        object.__setattr__(
            self,
            "off_belt_penalty",
            check_nonnegative(self.off_belt_penalty, "off_belt_penalty", "-"),
        )


TREADMILL_OPTIONS: tuple[str, ...] = ("speed_profile", "belt", "servo", "off_belt_penalty")
"""Options :class:`TreadmillWrapper` and ``IRS/Treadmill-v0`` add to the yaw-tracking ones."""


def treadmill_config(
    config: YawTrackingConfig,
    *,
    driver: str | LateralPositionDriver = "lateral",
    driver_options: dict[str, Any] | None = None,
    speed_profile: SpeedProfile | float | str | None = None,
    belt: BeltParams | dict[str, Any] | None = None,
    servo: PositionServoParams | dict[str, Any] | None = None,
    off_belt_penalty: float = 10.0,
) -> YawTrackingConfig:
    """Return ``config`` put on the treadmill.

    Parameters
    ----------
    config : YawTrackingConfig
        A yaw-tracking configuration without treadmill.
    driver : str or LateralPositionDriver, optional
        ``"lateral"`` (default) or a :class:`LateralPositionDriver`.
    driver_options : dict, optional
        Options of the ``"lateral"`` driver: ``path`` (``"random"``,
        ``"lane_change"`` or a :class:`~irs_gym.envs.drivers.Path`),
        ``natural_frequency``, ``damping``.
    speed_profile : SpeedProfile, float or str, optional
        ``None``: the env's speed; a number: constant; ``"steps"``,
        ``"ramp"``: the default :class:`SpeedSteps` / :class:`SpeedRamp`.
    belt : BeltParams or dict, optional
        Belt parameters.
    servo : PositionServoParams or dict, optional
        Position servo gains.
    off_belt_penalty : float, optional
        See :class:`TreadmillConfig`.

    Returns
    -------
    YawTrackingConfig
        The treadmill configuration.
    """
    if config.treadmill is not None:
        raise ParameterError("this env is already on the treadmill")
    lateral = make_driver(driver, driver_options)
    if not isinstance(lateral, LateralPositionDriver):
        raise ParameterError(
            f"the treadmill's driver must be 'lateral' or a LateralPositionDriver, got {driver!r}"
        )
    tcfg = TreadmillConfig(
        speed_profile=speed_profile,
        belt=_params(BeltParams, belt, "belt"),
        servo=_params(PositionServoParams, servo, "servo"),
        off_belt_penalty=off_belt_penalty,
    )
    new = dataclasses.replace(config, driver=lateral, treadmill=tcfg)
    high = new.speed_range[1]
    top = tcfg.belt.top_speed
    if high > top:
        raise ParameterError(
            f"speed must stay within the belt's top speed {top:g} m/s, got a range up to {high:g}"
        )
    return new


def _params(cls: type, value: Any, name: str) -> Any:
    return cls() if value is None else _from_mapping(cls, value, name)


@functools.lru_cache(maxsize=4096)
def _lateral_accel_gain(vehicle: Vehicle, speed: float) -> float:
    # Nominal steady lateral acceleration per front volt, U r_ss / cmd [m/s^2/V].
    front = vehicle.front_steer
    assert front is not None  # validated by the config
    return speed * BicycleModel(vehicle, speed).steady_state_yaw_gain("front") * front.gain


# --------------------------------------------------------------- batch part


class TreadmillBatch:
    """The treadmill part of :class:`~irs_gym.envs.core.YawTrackingCore`, batched.

    Holds the belt state, the car's pose on the belt, the target paths and
    the lateral driver of ``n_envs`` envs. The core calls it at reset, after
    each plant step, and to build the observation and info.

    Parameters
    ----------
    treadmill : TreadmillConfig
        Treadmill settings.
    config : YawTrackingConfig
        The env configuration (driver, vehicles, control period).
    n_envs : int
        Batch size.
    """

    def __init__(self, treadmill: TreadmillConfig, config: YawTrackingConfig, n_envs: int) -> None:
        self.config = treadmill
        driver = config.driver
        assert isinstance(driver, LateralPositionDriver)
        self.driver = driver
        self.vehicle = config.vehicle
        self.body = config.plant_vehicle.body
        self.dt = config.control_period
        self.substeps = config.substeps
        self.horizon = config.max_episode_steps
        self.measure_position = config.sensor.arm is not None
        n = n_envs
        self.n_envs = n
        low = config.speed_range[0]
        self.state = belt_model.initial_state(treadmill.belt, treadmill.servo, np.full(n, low))
        self.nominal_speed = np.full(n, low)
        self.pose = np.zeros((n, 3))  # true pose [x, y, psi]
        self.measured = np.zeros((n, 3))  # pose the driver and servo see
        self.target = np.zeros(n)
        self.off = np.zeros(n, bool)
        self.margin = np.zeros(n)
        self._gain = np.full(n, _lateral_accel_gain(self.vehicle, low))
        self._gain_speed = np.full(n, low)
        self.any_off = False  # whether some env of the last step left the belt
        self._feedforward = treadmill.servo.feedforward
        self._footprint = belt_model._footprint_constants(treadmill.belt, self.body)
        self._period_map = belt_model._linear_period_map(
            treadmill.belt, treadmill.servo, self.substeps, self.measure_position
        )
        self._speed_table = _speed_table(treadmill.speed_profile, self.dt, self.horizon)

    def bounds(self) -> dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]]:
        """Observation bounds of the treadmill entries: the belt plus a car length."""
        belt = self.config.belt
        reach = math.hypot(self.body.length, self.body.width)
        return {
            "belt_pose": (
                np.array([-belt.half_length - reach, -belt.half_width - reach, -2 * math.pi]),
                np.array([belt.half_length + reach, belt.half_width + reach, 2 * math.pi]),
            ),
            "lateral_target": (np.array([-belt.half_width]), np.array([belt.half_width])),
        }

    # ------------------------------------------------------------- reset
    def reset_env(
        self, i: int, nominal_speed: float, rng: np.random.Generator
    ) -> tuple[Callable[[NDArray[np.float64]], NDArray[np.float64]], float]:
        """Draw env ``i``'s target path.

        Returns
        -------
        channels : callable
            Times [s] -> ``(len, 3)`` target position [m], rate [m/s], acceleration [m/s^2].
        speed : float
            The env's speed at t = 0 [m/s].
        """
        path = self.driver.path.episode(rng)
        if path.max_offset > self.config.belt.half_width:
            raise ParameterError(
                f"the target path reaches {path.max_offset:g} m, beyond the belt's half width "
                f"{self.config.belt.half_width:g} m"
            )
        profile = self.config.speed_profile
        speed = float(profile.at(np.zeros(1))[0]) if profile is not None else nominal_speed
        self.nominal_speed[i] = speed
        return _path_channels(path), speed

    def reset_state(self, mask: NDArray[np.bool_], speeds: NDArray[np.float64]) -> None:
        """Put the envs in ``mask`` at the set point on a belt running at their speed."""
        fresh = belt_model.initial_state(self.config.belt, self.config.servo, speeds)
        self.state = self.state.where(mask, fresh)
        self.pose[mask] = 0.0
        self.pose[mask, 0] = self.state.position[mask]
        self.off[mask] = False
        self.margin[mask] = belt_model.edge_margin(
            self.config.belt, belt_model.body_corners(self.body, self.pose[mask])
        )

    # -------------------------------------------------------------- step
    def speed_at(self, steps: NDArray[np.int64]) -> NDArray[np.float64]:
        """Forward speed of the coming period per env [m/s]."""
        profile = self.config.speed_profile
        if profile is None:
            return self.nominal_speed
        if self._speed_table is not None:
            try:
                return self._speed_table.take(steps)
            except IndexError:
                pass  # (past the table: a longer run than the episode)
        return profile.at(steps * self.dt)

    def step(
        self,
        state_before: NDArray[np.float64],
        speed: NDArray[np.float64],
        state_after: NDArray[np.float64],
    ) -> NDArray[np.bool_]:
        """Advance the belts over the period just simulated; return the off-belt flags.

        The car's speed, heading and lateral velocity at the period's start
        are held over it; the servo reads the measured position.
        """
        cfg = self.config
        # belt_model.step without its argument checks (the core's arrays).
        heading, lateral_velocity = state_before[:, 2], state_before[:, 0]
        car_travel = (
            speed * np.cos(heading) - lateral_velocity * np.sin(heading)
        ) * cfg.belt.plant_step
        state = self.state
        self.state = belt_model.TreadmillState._unchecked(
            *belt_model._advance(
                cfg.belt,
                self._period_map,
                cfg.servo,
                self.substeps,
                state.position,
                state.belt_speed,
                state.integral,
                speed if self._feedforward else np.zeros(self.n_envs),
                car_travel,
                self.measured[:, 0] if self.measure_position else None,
            )
        )
        self.pose = self.true_pose(state_after)
        self.margin = belt_model._pose_margin(self._footprint, self.pose)
        self.off = self.margin < 0.0
        self.any_off = bool(_any(self.off))
        return self.off.copy()

    def penalty(self, off: NDArray[np.bool_], steps: NDArray[np.int64]) -> NDArray[np.float64]:
        """``reward_off_belt``: ``-off_belt_penalty * steps left`` where off the belt, else 0."""
        left = np.maximum(self.horizon - steps, 0)
        return np.where(off, -self.config.off_belt_penalty * left, 0.0)

    def true_pose(self, plant_state: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return the car's true pose ``[x, y, psi]`` on the belt, shape (n_envs, 3)."""
        # (belt_model.car_pose without its checks.)
        pose = np.empty((self.n_envs, 3))
        pose[:, 0] = self.state.position
        pose[:, 1] = plant_state[:, 3]
        pose[:, 2] = plant_state[:, 2]
        return pose

    def driver_command(
        self, plan: NDArray[np.float64], pose: NDArray[np.float64], speed: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Return the lateral driver's front command [V] from the measured pose."""
        changed = speed != self._gain_speed
        if _any(changed):
            # (Once per distinct speed: the envs of a profile share theirs.)
            envs = np.flatnonzero(changed)
            values, which = np.unique(speed[envs], return_inverse=True)
            gains = [_lateral_accel_gain(self.vehicle, value) for value in values.tolist()]
            self._gain[envs] = np.array(gains)[which]
            self._gain_speed = speed.copy()
        self.measured = pose
        self.target = plan[:, 0]
        return self.driver.command(
            plan[:, 0], plan[:, 1], plan[:, 2], pose[:, 1], pose[:, 2], speed, self._gain
        )

    def observe(
        self,
        obs: NDArray[np.float64],
        slices: dict[str, slice],
        signals: NDArray[np.float64],
        pose: NDArray[np.float64],
        rows: Any,
    ) -> None:
        """Write ``belt_pose`` (measured) and ``lateral_target`` into the observation rows."""
        obs[rows, slices["belt_pose"]] = pose[rows]
        obs[rows, slices["lateral_target"].start] = signals[rows, 0]

    def write_info(self, values: NDArray[np.float64], col: dict[str, int], rows: Any) -> None:
        """Write the treadmill info entries (true pose, belt speed, target)."""
        values[rows, col["belt_speed"]] = self.state.belt_speed[rows]
        values[rows, col["belt_x"]] = self.pose[rows, 0]
        values[rows, col["belt_y"]] = self.pose[rows, 1]
        values[rows, col["belt_heading"]] = self.pose[rows, 2]
        values[rows, col["lateral_target"]] = self.target[rows]
        values[rows, col["edge_margin"]] = self.margin[rows]
        values[rows, col["off_belt"]] = self.off[rows]


_any = np.logical_or.reduce


def _speed_table(
    profile: SpeedProfile | None, dt: float, horizon: int
) -> NDArray[np.float64] | None:
    # The built-in profiles' speeds at control steps 0 .. horizon + 1 (an
    # episode and the vector env's autoreset step), from the same
    # element-wise operations as profile.at; None for other profiles.
    if type(profile) not in (ConstantSpeed, SpeedSteps, SpeedRamp):
        return None
    assert profile is not None
    table = profile.at(np.arange(horizon + 2) * dt)
    table.setflags(write=False)
    return table


def _path_channels(path: Path) -> Callable[[NDArray[np.float64]], NDArray[np.float64]]:
    def channels(t: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.stack(path.position(t), axis=1)

    return channels


# ------------------------------------------------------------------- envs


def _split(options: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    # Treadmill options (and the driver, which must be lateral) vs yaw options.
    treadmill = {k: options.pop(k) for k in TREADMILL_OPTIONS if k in options}
    for k in ("driver", "driver_options"):
        if k in options:
            treadmill[k] = options.pop(k)
    return treadmill, options


class TreadmillWrapper(gym.Wrapper, gym.utils.RecordConstructorArgs):
    r"""Put a yaw-tracking env on the IRS treadmill (``IRS/Treadmill-v0``).

    ## Description

    The car of :class:`~irs_gym.envs.YawTrackingEnv` now runs on the 2.44 m
    x 1.22 m belt. Underneath the wrapped env's step the belt and its
    position servo (:mod:`irs_gym.dynamics.treadmill`) hold the car at its
    longitudinal set point; the forward speed follows ``speed_profile`` and
    is set into the plant every step (the reference model follows the
    current speed unless ``reference`` freezes it); the driver is the
    :class:`~irs_gym.envs.drivers.LateralPositionDriver`, which steers the
    front wheels to follow a target path across the belt (lane changes). The
    agent still commands the rear steer.

    The wrapper reconfigures the env it wraps (it needs the driver and the
    plant speed inside that env's step): wrap a fresh env.

    ## Action space

    As the wrapped env: ``Box(-1, 1, (1,), float32)``, the normalized rear
    command.

    ## Observation space

    The wrapped env's entries, then (``ObservationLayout(treadmill=True)``):

    | index | name | meaning | unit | range |
    |---|---|---|---|---|
    | size-4 .. size-2 | ``belt_pose`` | measured x, y on the belt, heading | m, m, rad | note |
    | size-1 | ``lateral_target`` | driver's target lateral position | m | +- half width |

    (note: x and y within the belt plus a car diagonal, heading +-2 pi.)

    ``front_cmd`` is now the lateral driver's command and ``speed`` the
    profile's speed of the coming period. With ``sensor_arm`` the pose
    is the arm's quantized measurement (the driver and the belt servo use it
    too), otherwise the true pose.

    ## Reward

    The wrapped env's reward plus ``reward_off_belt = -off_belt_penalty *
    (steps left in the episode)`` on the step the car leaves the belt
    (default penalty 10 per step left, so leaving never pays).

    ## Episode end

    Termination when any corner of the car's footprint leaves the belt.
    Truncation as the wrapped env (``episode_length``).

    ## Info

    The wrapped env's entries plus ``belt_speed`` [m/s], ``belt_x``,
    ``belt_y`` [m], ``belt_heading`` [rad] (true pose), ``lateral_target``
    [m], ``edge_margin`` [m] (distance of the worst corner to the nearest
    edge, negative once off), ``off_belt`` (bool), ``reward_off_belt``.

    ## Options

    | option | default | meaning |
    |---|---|---|
    | ``speed_profile`` | ``None`` | ``None`` (the env's ``speed``, constant), a speed [m/s], |
    | | | ``"steps"``, ``"ramp"`` or a ``SpeedProfile`` (``ConstantSpeed``, |
    | | | ``SpeedSteps``, ``SpeedRamp``) |
    | ``driver`` | ``"lateral"`` | ``"lateral"`` or a ``LateralPositionDriver`` |
    | ``driver_options`` | ``{}`` | ``path`` (``"random"``, ``"lane_change"`` or a ``Path``), |
    | | | ``natural_frequency`` [rad/s], ``damping`` |
    | ``belt`` | ``BeltParams()`` | belt size, top speed, drive, friction (or a dict) |
    | ``servo`` | ``PositionServoParams()`` | belt position servo gains (or a dict) |
    | ``off_belt_penalty`` | 10 | penalty per step left when the car leaves the belt |

    ``IRS/Treadmill-v0`` takes these and every option of
    ``IRS/YawTracking-v0`` (whose ``driver`` it replaces). Speeds must stay
    within the belt's 6.7 m/s top speed.

    ## Rendering

    ``"rgb_array"``: a ``(480, 640, 3)`` uint8 frame of the belt from above
    with the car, its front and rear wheels at their steer angles, the
    sensor arm and the target path; ``"human"``: the same in a window.

    ## Version history

    * v0: initial release.

    Parameters
    ----------
    env : gymnasium.Env
        A yaw-tracking env (``env.unwrapped`` a :class:`~irs_gym.envs.YawTrackingEnv`)
        not yet on the treadmill.
    **options
        The treadmill options above.
    """

    def __init__(self, env: gym.Env, **options: Any) -> None:
        gym.utils.RecordConstructorArgs.__init__(self, **options)
        base = env.unwrapped
        if not isinstance(base, YawTrackingEnv):
            raise ParameterError(
                f"TreadmillWrapper needs a yaw-tracking env (YawTrackingEnv), got {base!r}"
            )
        check_no_unknown_keys(
            options, (*TREADMILL_OPTIONS, "driver", "driver_options"), "TreadmillWrapper option"
        )
        base._configure(treadmill_config(base.config, **options))
        gym.Wrapper.__init__(self, env)


def make_treadmill_env(render_mode: str | None = None, **options: Any) -> TreadmillWrapper:
    """Entry point of ``IRS/Treadmill-v0``: a yaw-tracking env in a :class:`TreadmillWrapper`.

    Parameters
    ----------
    render_mode : {None, "rgb_array", "human"}, optional
        Render mode.
    **options
        Yaw-tracking options and treadmill options (see
        :class:`TreadmillWrapper`).

    Returns
    -------
    TreadmillWrapper
        The env.
    """
    options = dict(options)
    if "config" in options:
        raise ParameterError("IRS/Treadmill-v0 takes options, not config=")
    treadmill, yaw = _split(options)
    check_no_unknown_keys(
        yaw,
        [k for k in OPTIONS if k not in ("driver", "driver_options")],
        "IRS/Treadmill-v0 option (besides the treadmill options "
        f"{[*TREADMILL_OPTIONS, 'driver', 'driver_options']})",
    )
    return TreadmillWrapper(YawTrackingEnv(render_mode=render_mode, **yaw), **treadmill)


make_treadmill_env.metadata = YawTrackingEnv.metadata  # type: ignore[attr-defined]


class TreadmillVectorEnv(YawTrackingVectorEnv):
    """Native vector env of ``IRS/Treadmill-v0`` (see :class:`TreadmillWrapper`).

    Parameters
    ----------
    num_envs : int, optional
        Number of envs. Default 1.
    max_episode_steps : int, optional
        See :class:`~irs_gym.envs.vector.YawTrackingVectorEnv`.
    render_mode : {None, "rgb_array"}, optional
        Render mode.
    autoreset_mode : AutoresetMode or str, optional
        See :class:`~irs_gym.envs.vector.YawTrackingVectorEnv`.
    **options
        The options of ``IRS/Treadmill-v0``.
    """

    ENV_NAME: ClassVar[str] = "IRS/Treadmill-v0"

    def __init__(
        self,
        num_envs: int = 1,
        max_episode_steps: int | None = None,
        render_mode: str | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        **options: Any,
    ) -> None:
        options = dict(options)
        if "config" in options:
            raise ParameterError("IRS/Treadmill-v0 takes options, not config=")
        treadmill, yaw = _split(options)
        base = make_core_config(None, yaw, YawTrackingEnv.DEFAULTS, self.ENV_NAME)
        config = treadmill_config(base, **treadmill)
        super().__init__(
            num_envs, max_episode_steps, render_mode, config=config, autoreset_mode=autoreset_mode
        )
