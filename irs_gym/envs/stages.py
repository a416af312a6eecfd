"""The stages an env composes around its control period: world, sensor, driver, rules.

:class:`~irs_gym.envs.core.YawTrackingCore` runs the compiled period of the
plant and the reference model, then the stages its configuration asks for,
each with one job and one small interface (:class:`Stage`; a stage sees the
core only through :class:`CoreView`):

=========  =============================================  ===================================
role       stage                                          without it
=========  =============================================  ===================================
world      :class:`.TreadmillWorld` (belt, servo, pose,   no belt: the car's pose is its
           off-belt, speed profile)                       bicycle-model ``y`` and ``psi``
sensor     :class:`ArmSensor` (the three-link arm's       the yaw rate is measured
           measured pose, yaw rate from its heading)      directly
driver     :class:`.LateralDriver` (front command from    the open-loop driver's command,
           the pose)                                      evaluated in the compiled step
rules      :class:`SideslipRule` (spin-out termination)   no termination
=========  =============================================  ===================================

After the period: the world advances and may terminate episodes; the rules
check; then the sensor measures, the driver commands the coming period, the
core's compiled observation runs, and the stages write their observation and
info entries. The yaw-rate noise is the core's (added to whatever the sensor
measures), so every sensor gets it alike.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from irs_gym.dynamics import sensor_arm
from irs_gym.dynamics.compiled import BindsKernels
from irs_gym.dynamics.layout import PLANT_STATE
from irs_gym.dynamics.plant import Plant
from irs_gym.dynamics.random_stream import Streams
from irs_gym.envs import kernel
from irs_gym.envs.config import YawTrackingConfig
from irs_gym.envs.kernel import EnvArrays
from irs_gym.observation import ObservationLayout

__all__ = ["ArmSensor", "CoreView", "SideslipRule", "Stage", "Stages"]


# ------------------------------------------------------------ the interface
class CoreView(Protocol):
    """What a stage reads and writes of the core it runs in.

    :class:`~irs_gym.envs.core.YawTrackingCore` is one; stages depend on this
    interface, not on the core.

    Attributes
    ----------
    n_envs, max_steps : int
        Batch size; steps per episode (the truncation step).
    horizon : int
        Steps of ``episode_length``: the early-end penalties count the steps
        left of it (``steps_left``), whatever ``max_steps`` truncates.
    plant : Plant
        The simulated cars.
    layout : ObservationLayout
        The observation layout.
    streams : Streams
        The episodes' random streams and driver program.
    arrays : EnvArrays
        The record of the five arrays below, as the kernels take it.
    scalars, obs, info, reward, steps : ndarray
        The core's per-env floats (:data:`irs_gym.envs.kernel.SCALARS`),
        observations, info rows, rewards and step counts.
    """

    n_envs: int
    max_steps: int
    horizon: int
    plant: Plant
    layout: ObservationLayout
    streams: Streams
    arrays: EnvArrays
    scalars: NDArray[np.float64]
    obs: NDArray[np.float64]
    info: NDArray[np.float64]
    reward: NDArray[np.float64]
    steps: NDArray[np.int64]

    @property
    def speed(self) -> NDArray[np.float64]:
        """Forward speed of the coming period [m/s]."""

    @property
    def period_start(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray]:
        """Lateral velocity, yaw angle and speed at the last period's start."""

    def set_speeds(self, speeds: NDArray[np.float64]) -> None:
        """Set the forward speed of the coming period [m/s]."""


class Stage(BindsKernels):
    """What every stage has: its info entries, the columns they got, its reset.

    Attributes
    ----------
    info_floats, info_bools : tuple of str
        The info entries the stage writes (floats, then booleans).
    columns : dict of str to int
        Each entry's column in the core's info array (set by :meth:`bind`).
    """

    info_floats: tuple[str, ...] = ()
    info_bools: tuple[str, ...] = ()

    def bind(self, columns: dict[str, int]) -> None:
        """Remember the info columns of the stage's entries."""
        self.columns = {name: columns[name] for name in (*self.info_floats, *self.info_bools)}

    def reset(self, core: CoreView, mask: NDArray[np.bool_]) -> None:
        """Put the envs in ``mask`` at their episode start (default: nothing to do)."""


# ------------------------------------------------------------ the stages


class ArmSensor(Stage):
    """The sensor arm: the pose it reports and the yaw rate differenced from its heading.

    Without a world the car is taken at the belt centre: only its heading
    matters for the yaw-rate estimate.

    Parameters
    ----------
    config : YawTrackingConfig
        The env configuration (``sensor.arm``, ``sensor.yaw_rate_filter``).
    n_envs : int
        Batch size.

    Attributes
    ----------
    measured_pose : ndarray, shape (n_envs, 3)
        The arm's measurement of the last observation's pose [m, m, rad].
    """

    def __init__(self, config: YawTrackingConfig, n_envs: int) -> None:
        arm = config.sensor.arm
        assert arm is not None
        self.arm = arm
        self.filter = sensor_arm.YawRateFilterParams(
            sample_time=config.control_period, time_constant=config.sensor.yaw_rate_filter
        )
        self.estimate = sensor_arm.yaw_rate_initial_state(np.zeros(n_envs))
        self.measured_pose = np.zeros((n_envs, 3))

    def measure(
        self,
        core: CoreView,
        rows: NDArray[np.int64],
        pose: NDArray[np.float64] | None,
        reset: bool,
    ) -> None:
        """Measure the pose and the yaw rate (before noise, into the core's env array).

        Parameters
        ----------
        core : CoreView
            The core.
        rows : ndarray of int64
            The envs to measure (all after a period; the reset envs at reset).
        pose : ndarray, shape (n_envs, 3) or None
            The world's true pose, or None (no world).
        reset : bool
            The envs in ``rows`` start an episode: their estimators restart at
            the measured heading with a zero rate.
        """
        state = core.plant.arrays.state
        if pose is None:
            pose = np.zeros((core.n_envs, 3))
            pose[:, 2] = state[:, PLANT_STATE.yaw_angle]
        measured = sensor_arm.measured_pose(self.arm, pose)
        heading = measured[:, 2]
        if not reset:
            self.estimate = sensor_arm.yaw_rate_step(self.filter, self.estimate, heading)
        else:
            mask = np.zeros(core.n_envs, bool)
            mask[rows] = True
            old = self.estimate
            self.estimate = sensor_arm.YawRateState(
                heading=np.where(mask, heading, old.heading), rate=np.where(mask, 0.0, old.rate)
            )
        self.measured_pose[rows] = measured[rows]
        core.scalars[rows, kernel.SCALARS.measured_base] = self.estimate.rate[rows]


class SideslipRule(Stage):
    """Terminate where the body sideslip ``|atan2(v, U)|`` passes the limit.

    The step the car spins out earns ``reward_spin = -sideslip_penalty *
    steps_left``.

    Parameters
    ----------
    limit : float
        Sideslip limit [rad].
    penalty : float
        Penalty per control step left [-].
    """

    info_floats = ("sideslip", "reward_spin")
    info_bools = ("spun",)

    def __init__(self, limit: float, penalty: float) -> None:
        self.limit = limit
        self.penalty = penalty

    def after_period(self, core: CoreView, terminated: NDArray[np.bool_]) -> None:
        """Check every env; add the penalty to the reward; mark spun-out envs terminated."""
        _, _, speed = core.period_start
        sideslip = np.arctan2(core.plant.arrays.state[:, PLANT_STATE.lateral_velocity], speed)
        spun = np.abs(sideslip) > self.limit
        left = np.maximum(core.horizon - core.steps, 0)
        penalty = np.where(spun, -self.penalty * left, 0.0)
        col = self.columns
        core.info[col["sideslip"]] = sideslip
        core.info[col["reward_spin"]] = penalty
        core.info[col["spun"]] = spun
        core.reward += penalty
        terminated |= spun


@dataclass
class Stages:
    """The stages of one core, by role (``None``: the role's default, see the module docs).

    Attributes
    ----------
    world : TreadmillWorld or None
        The world (:class:`~irs_gym.envs.treadmill.stage.TreadmillWorld`).
    sensor : ArmSensor or None
    driver : LateralDriver or None
        The closed-loop driver (:class:`~irs_gym.envs.treadmill.stage.LateralDriver`).
    rules : tuple of SideslipRule
    """

    world: Any = None
    sensor: ArmSensor | None = None
    driver: Any = None
    rules: tuple[SideslipRule, ...] = ()

    @property
    def all(self) -> tuple[Stage, ...]:
        """The stages present, in the order they run."""
        present = (self.world, self.sensor, self.driver, *self.rules)
        return tuple(s for s in present if s is not None)

    @property
    def active(self) -> bool:
        """Whether any stage runs between the period and the observation."""
        return bool(self.all)

    @property
    def info_names(self) -> tuple[str, ...]:
        """The stages' info entries: every float entry, then every boolean one."""
        floats = tuple(name for s in self.all for name in s.info_floats)
        return floats + self.info_bools

    @property
    def info_bools(self) -> tuple[str, ...]:
        """The stages' boolean info entries."""
        return tuple(name for s in self.all for name in s.info_bools)

    def bind(self, columns: dict[str, int]) -> None:
        """Give every stage its info columns."""
        for stage in self.all:
            stage.bind(columns)

    def observation_bounds(self) -> dict[str, tuple[NDArray, NDArray]]:
        """Bounds of the observation entries the stages add (the world's)."""
        return self.world.observation_bounds() if self.world is not None else {}

    def reset(self, core: CoreView, mask: NDArray[np.bool_]) -> None:
        """Put every stage's envs in ``mask`` at their episode start."""
        for stage in self.all:
            stage.reset(core, mask)

    def after_period(self, core: CoreView, terminated: NDArray[np.bool_]) -> None:
        """Advance the world and check the rules after the compiled period."""
        if self.world is not None:
            self.world.after_period(core, terminated)
        for rule in self.rules:
            rule.after_period(core, terminated)

    def sense_and_drive(self, core: CoreView, rows: NDArray[np.int64], reset: bool) -> None:
        """Measure (sensor) and command the coming period (driver) for the listed envs.

        ``reset``: the envs in ``rows`` start an episode.
        """
        pose = self.world.pose if self.world is not None else None
        if self.sensor is not None:
            self.sensor.measure(core, rows, pose, reset)
            pose = self.sensor.measured_pose
        if self.driver is not None:
            assert pose is not None
            self.driver.command(core, rows, pose)

    def write_observation(self, core: CoreView, rows: NDArray[np.int64]) -> None:
        """Write the world's observation and info entries of the listed envs."""
        if self.world is not None:
            pose = self.sensor.measured_pose if self.sensor is not None else self.world.pose
            self.world.write_observation(core, rows, pose)
