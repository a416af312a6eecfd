"""The treadmill's stages: the belt world under the car and the lateral-position driver.

:class:`TreadmillWorld` advances the belt and its position servo
(:func:`irs_gym.dynamics.treadmill.advance_belt`) over each period with the
car's speed, heading and lateral velocity of the period's start, places the
car on the belt, ends the episode when a footprint corner leaves it
(:func:`irs_gym.dynamics.footprint.footprint_margin`) and sets the speed of
the coming period from the speed profile. :class:`LateralDriver` steers the
front wheels to follow the episode's target path from the (measured) pose.
Both are stages of :class:`~irs_gym.envs.core.YawTrackingCore`
(:mod:`irs_gym.envs.stages`).
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

from irs_gym.dynamics import treadmill as belt_model
from irs_gym.dynamics.footprint import footprint_margin
from irs_gym.envs import kernel
from irs_gym.envs.config import YawTrackingConfig
from irs_gym.envs.drivers import LateralPositionDriver
from irs_gym.envs.signals import SignalSource
from irs_gym.envs.speed_profiles import speed_table
from irs_gym.envs.stage import CoreView, Stage
from irs_gym.envs.treadmill_config import lateral_accel_gain
from irs_gym.validation import ParameterError

__all__ = ["LateralDriver", "TreadmillWorld"]


@numba.njit(cache=True)
def _advance_world(
    belt: NDArray,
    v0: NDArray,
    psi0: NDArray,
    speed: NDArray,
    plant_state: NDArray,
    servo_x: NDArray,
    feedforward: bool,
    plant_step: float,
    substeps: int,
    constants: NDArray,
    footprint: NDArray,
    pose: NDArray,
    margin: NDArray,
) -> None:
    # Every env's belt over the period, its true pose and its footprint margin.
    for i in range(belt.shape[1]):
        travel = (speed[i] * math.cos(psi0[i]) - v0[i] * math.sin(psi0[i])) * plant_step
        ff = speed[i] if feedforward else 0.0
        x, v, acc, v_ref, drive = belt_model.advance_belt(
            belt[0, i], belt[1, i], belt[2, i], ff, travel, servo_x[i], substeps, constants
        )
        belt[0, i], belt[1, i], belt[2, i], belt[3, i], belt[4, i] = x, v, acc, v_ref, drive
        pose[i, 0], pose[i, 1], pose[i, 2] = x, plant_state[i, 3], plant_state[i, 2]
        margin[i] = footprint_margin(
            x, pose[i, 1], pose[i, 2], footprint[0], footprint[1], footprint[2], footprint[3]
        )


class TreadmillWorld(Stage):
    """The belt under the car: its state, the car's pose on it, the off-belt check.

    Parameters
    ----------
    config : YawTrackingConfig
        A treadmill configuration (``config.treadmill`` set).
    n_envs : int
        Batch size.

    Attributes
    ----------
    belt : ndarray, shape (5, n_envs)
        Car position [m], belt speed [m/s], servo integral [m s], speed
        command [m/s], drive acceleration [m/s^2] (the fields of
        :class:`~irs_gym.dynamics.treadmill.TreadmillState`).
    pose : ndarray, shape (n_envs, 3)
        The car's true pose on the belt ``[x, y, psi]`` [m, m, rad].
    margin : ndarray, shape (n_envs,)
        Distance of the worst footprint corner to the nearest edge [m].
    off : ndarray of bool, shape (n_envs,)
        Where a corner left the belt in the last period.
    target : ndarray, shape (n_envs,)
        The driver's target lateral position of the last observation [m].
    """

    info_floats = (
        "belt_speed",
        "belt_x",
        "belt_y",
        "belt_heading",
        "lateral_target",
        "edge_margin",
        "reward_off_belt",
    )
    info_bools = ("off_belt",)
    signal_channels = 3  # target position [m], rate [m/s], acceleration [m/s^2]

    def __init__(self, config: YawTrackingConfig, n_envs: int) -> None:
        treadmill = config.treadmill
        assert treadmill is not None
        assert isinstance(config.driver, LateralPositionDriver)
        self.config = treadmill
        self.path = config.driver.path
        body = config.plant_vehicle.body
        belt = treadmill.belt
        self.footprint = np.array(
            [0.5 * body.length, 0.5 * body.width, belt.half_length, belt.half_width]
        )
        self.reach = math.hypot(body.length, body.width)
        self.dt = config.control_period
        self.substeps = config.substeps
        self.horizon = config.max_episode_steps
        self.measure_position = config.sensor.arm is not None
        self.constants = belt_model.belt_constants_of(belt, treadmill.servo)
        self.belt = np.zeros((5, n_envs))
        self.pose = np.zeros((n_envs, 3))
        self.servo_pose = np.zeros((n_envs, 3))  # the pose the servo reads (measured)
        self.margin = np.zeros(n_envs)
        self.off = np.zeros(n_envs, bool)
        self.target = np.zeros(n_envs)
        self.episode_speed = np.zeros(n_envs)
        self.signal_offset = 3
        self._no_measurement = np.full(n_envs, np.nan)
        self._speeds = speed_table(treadmill.speed_profile, self.dt, self.horizon)

    @property
    def state(self) -> belt_model.TreadmillState:
        """The belts' state as :class:`~irs_gym.dynamics.treadmill.TreadmillState` (a copy)."""
        return belt_model.TreadmillState(*self.belt.copy())

    def observation_bounds(self) -> dict[str, tuple[NDArray, NDArray]]:
        """Observation bounds of the treadmill entries: the belt plus a car diagonal."""
        belt = self.config.belt
        reach = self.reach
        return {
            "belt_pose": (
                np.array([-belt.half_length - reach, -belt.half_width - reach, -2 * math.pi]),
                np.array([belt.half_length + reach, belt.half_width + reach, 2 * math.pi]),
            ),
            "lateral_target": (np.array([-belt.half_width]), np.array([belt.half_width])),
        }

    # ------------------------------------------------------------- reset
    def episode_source(
        self,
        i: int,
        speed: float,
        driver_rng: np.random.Generator,
        noise: np.random.Generator | None,
        channels: int,
    ) -> tuple[SignalSource, float]:
        """Draw env ``i``'s target path; return its signal source and speed at t = 0.

        Parameters
        ----------
        i : int
            Env index.
        speed : float
            The episode's drawn speed [m/s] (used without a speed profile).
        driver_rng : numpy.random.Generator
            Draws the path.
        noise : numpy.random.Generator or None
            The episode's sensor noise.
        channels : int
            Signal channels of the core.

        Returns
        -------
        source : callable
            The episode's signals (the path at the world's channels, the noise).
        speed : float
            Speed at t = 0 [m/s].
        """
        path = self.path.episode(driver_rng)
        half_width = self.config.belt.half_width
        if path.max_offset > half_width:
            raise ParameterError(
                f"the target path reaches {path.max_offset:g} m, beyond the belt's half width "
                f"{half_width:g} m"
            )
        profile = self.config.speed_profile
        if profile is not None:
            speed = float(profile.at(np.zeros(1))[0])
        self.episode_speed[i] = speed
        first, dt = self.signal_offset, self.dt

        def source(start: int, count: int) -> NDArray[np.float64]:
            out = np.zeros((count, channels))
            out[:, first : first + 3] = np.stack(
                path.position(np.arange(start, start + count) * dt), 1
            )
            if noise is not None:
                out[:, kernel.SIGNAL_NOISE] = noise.standard_normal(count)
            return out

        return source, speed

    def reset(self, core: CoreView, mask: NDArray[np.bool_]) -> None:
        """Put the envs in ``mask`` at the set point on a belt running at their speed."""
        fresh = belt_model.initial_state(self.config.belt, self.config.servo, core.speed[mask])
        for row, field in enumerate(
            (fresh.position, fresh.belt_speed, fresh.integral, fresh.speed_command,
             fresh.drive_acceleration)
        ):  # fmt: skip
            self.belt[row, mask] = field
        self.pose[mask] = 0.0
        self.pose[mask, 0] = fresh.position
        self.off[mask] = False
        f = self.footprint
        self.margin[mask] = [
            footprint_margin(x, 0.0, 0.0, f[0], f[1], f[2], f[3]) for x in fresh.position.tolist()
        ]

    # -------------------------------------------------------------- step
    def after_period(self, core: CoreView, terminated: NDArray[np.bool_]) -> None:
        """Advance the belts; place the cars; end off-belt episodes; set the coming speeds."""
        v0, psi0, speed = core.period_start
        servo = self.config.servo
        _advance_world(
            self.belt, v0, psi0, speed, core.plant.arrays.state,
            self.servo_pose[:, 0] if self.measure_position else self._no_measurement,
            servo.feedforward, self.config.belt.plant_step, self.substeps, self.constants,
            self.footprint, self.pose, self.margin,
        )  # fmt: skip
        np.less(self.margin, 0.0, out=self.off)
        terminated |= self.off
        left = np.maximum(self.horizon - core.steps, 0)
        penalty = np.where(self.off, -self.config.off_belt_penalty * left, 0.0)
        core.info[self.columns["reward_off_belt"]] = penalty
        core.reward += penalty
        if self.config.speed_profile is not None:
            core.set_speeds(self.speed_at(core.steps))

    def speed_at(self, steps: NDArray[np.int64]) -> NDArray[np.float64]:
        """Return the speed profile's speed of each env's coming period [m/s]."""
        profile = self.config.speed_profile
        assert profile is not None
        if self._speeds is not None and steps.max() < self._speeds.shape[0]:
            return self._speeds.take(steps)
        return profile.at(steps * self.dt)

    def write_observation(
        self, core: CoreView, rows: NDArray[np.int64], pose: NDArray[np.float64]
    ) -> None:
        """Write ``belt_pose`` (``pose``: the measured one) and ``lateral_target``, and the info."""
        slices = core.layout.slices
        core.obs[rows, slices["belt_pose"]] = pose[rows]
        core.obs[rows, slices["lateral_target"].start] = self.target[rows]
        self.servo_pose[rows] = pose[rows]
        info, col = core.info, self.columns
        info[col["belt_speed"], rows] = self.belt[1, rows]
        info[col["belt_x"], rows] = self.pose[rows, 0]
        info[col["belt_y"], rows] = self.pose[rows, 1]
        info[col["belt_heading"], rows] = self.pose[rows, 2]
        info[col["lateral_target"], rows] = self.target[rows]
        info[col["edge_margin"], rows] = self.margin[rows]
        info[col["off_belt"], rows] = self.off[rows]


class LateralDriver(Stage):
    """The treadmill driver: the front command that follows the target path from the pose.

    Parameters
    ----------
    config : YawTrackingConfig
        A treadmill configuration.
    n_envs : int
        Batch size.
    world : TreadmillWorld
        The world whose path signals and target it reads and writes.
    """

    def __init__(self, config: YawTrackingConfig, n_envs: int, world: TreadmillWorld) -> None:
        assert isinstance(config.driver, LateralPositionDriver)
        self.driver = config.driver
        self.vehicle = config.vehicle
        self.world = world
        self._gain = np.zeros(n_envs)
        self._gain_speed = np.full(n_envs, np.nan)

    def command(self, core: CoreView, rows: NDArray[np.int64], pose: NDArray[np.float64]) -> None:
        """Write the coming period's front command (before saturation) of the listed envs."""
        speed = core.speed[rows]
        changed = speed != self._gain_speed[rows]
        if changed.any():
            # (Once per distinct speed: the envs of a profile share theirs.)
            values, which = np.unique(speed[changed], return_inverse=True)
            gains = np.array([lateral_accel_gain(self.vehicle, u) for u in values.tolist()])
            envs = rows[changed]
            self._gain[envs] = gains[which]
            self._gain_speed[envs] = speed[changed]
        signals = core.signals
        first = self.world.signal_offset
        plan = signals.values[core.steps[rows] - signals.start[rows], rows, first : first + 3]
        self.world.target[rows] = plan[:, 0]
        core.env[rows, kernel.FRONT_RAW] = self.driver.command(
            plan[:, 0], plan[:, 1], plan[:, 2], pose[rows, 1], pose[rows, 2], speed,
            self._gain[rows],
        )  # fmt: skip
