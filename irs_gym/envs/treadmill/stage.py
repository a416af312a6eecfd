"""The treadmill's stages: the belt world under the car and the lateral-position driver.

:class:`TreadmillWorld` advances the belt and its position servo
(:func:`irs_gym.dynamics.treadmill.belt.advance_belt`) over each period with the
car's speed, heading and lateral velocity of the period's start, places the
car on the belt, ends the episode when a footprint corner leaves it
(:func:`irs_gym.dynamics.treadmill.footprint.footprint_margin`) and sets the speed of
the coming period from the speed profile. :class:`LateralDriver` steers the
front wheels to follow the episode's target path from the (measured) pose.
Both are stages of :class:`~irs_gym.envs.core.YawTrackingCore`
(:mod:`irs_gym.envs.stages`). Their work per step is compiled: the world's
period (belt, pose, footprint margin, off-belt end and penalty) is one call,
the driver's command (:func:`irs_gym.envs.lateral_driver.lateral_command`,
the driver's one law, on the path of :func:`irs_gym.envs.lateral_driver.lane_paths`)
another, and the world's observation and info entries a third; they take
the world's arrays as one record, :class:`BeltArrays`.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from irs_gym.dynamics.compiled import bind, jit
from irs_gym.dynamics.layout import PLANT_STATE, columns
from irs_gym.dynamics.random_stream import Streams
from irs_gym.dynamics.treadmill import belt as belt_model
from irs_gym.dynamics.treadmill.footprint import footprint_margin
from irs_gym.envs.config import YawTrackingConfig
from irs_gym.envs.drivers import LateralPositionDriver
from irs_gym.envs.kernel import SCALARS, EnvArrays
from irs_gym.envs.lateral_driver import lane_paths, lateral_command, path_program
from irs_gym.envs.speed_profiles import speed_table
from irs_gym.envs.stages import CoreView, Stage
from irs_gym.envs.treadmill.config import lateral_accel_gain
from irs_gym.validation import ParameterError

__all__ = ["BELT", "FOOTPRINT", "POSE", "BeltArrays", "LateralDriver", "TreadmillWorld"]


BELT = columns(
    "BeltRows",
    ("position", "belt_speed", "integral", "speed_command", "drive_acceleration"),
)
"""Rows of ``TreadmillWorld.belt`` (the fields of
:class:`~irs_gym.dynamics.treadmill.belt.TreadmillState`)."""

POSE = columns("PoseColumns", ("x", "y", "heading"))
"""Columns of a pose on the belt [m, m, rad]."""

FOOTPRINT = columns(
    "Footprint", ("half_length", "half_width", "belt_half_length", "belt_half_width")
)
"""Entries of ``TreadmillWorld.footprint`` [m]."""


class BeltArrays(NamedTuple):
    """The treadmill world's per-env arrays and constants (a record the kernels take).

    Attributes
    ----------
    belt : ndarray, shape (len(BELT), n_envs)
        The belts' state (:data:`BELT`).
    pose, servo_pose : ndarray, shape (n_envs, 3)
        The car's true pose and the pose the servo reads (:data:`POSE`).
    margin : ndarray, shape (n_envs,)
        Footprint margin [m].
    off : ndarray of bool, shape (n_envs,)
        Where a corner left the belt in the last period.
    target : ndarray, shape (n_envs,)
        The driver's target lateral position [m].
    constants : ndarray
        The belt model's constants (:func:`~irs_gym.dynamics.treadmill.belt.belt_constants_of`).
    footprint : ndarray, shape (4,)
        :data:`FOOTPRINT`.
    """

    belt: NDArray[np.float64]
    pose: NDArray[np.float64]
    servo_pose: NDArray[np.float64]
    margin: NDArray[np.float64]
    off: NDArray[np.bool_]
    target: NDArray[np.float64]
    constants: NDArray[np.float64]
    footprint: NDArray[np.float64]


@jit()
def _advance_world(
    env: EnvArrays,
    plant_state: NDArray,
    world: BeltArrays,
    terminated: NDArray,
    options: tuple[bool, bool, float, int, int, float, int],
) -> None:
    # Every env's belt over the period (from the car's speed, heading and
    # lateral velocity at the period's start), its true pose, its footprint
    # margin, the off-belt end and its penalty. options: measure_position,
    # feedforward, plant_step, substeps, horizon, off_belt_penalty, penalty_row.
    measure_position, feedforward, plant_step, substeps, horizon, off_penalty, row = options
    f = world.footprint
    half_l, half_w = f[FOOTPRINT.half_length], f[FOOTPRINT.half_width]
    belt_l, belt_w = f[FOOTPRINT.belt_half_length], f[FOOTPRINT.belt_half_width]
    belt, pose, s = world.belt, world.pose, env.scalars
    for i in range(belt.shape[1]):
        v0, psi0 = s[i, SCALARS.v_start], s[i, SCALARS.psi_start]
        speed = s[i, SCALARS.period_speed]
        travel = (speed * math.cos(psi0) - v0 * math.sin(psi0)) * plant_step
        ff = speed if feedforward else 0.0
        measured = world.servo_pose[i, POSE.x] if measure_position else math.nan
        x, v, acc, v_ref, drive = belt_model.advance_belt(
            belt[BELT.position, i], belt[BELT.belt_speed, i], belt[BELT.integral, i], ff,
            travel, measured, substeps, world.constants,
        )  # fmt: skip
        belt[BELT.position, i], belt[BELT.belt_speed, i], belt[BELT.integral, i] = x, v, acc
        belt[BELT.speed_command, i], belt[BELT.drive_acceleration, i] = v_ref, drive
        y, psi = plant_state[i, PLANT_STATE.lateral_position], plant_state[i, PLANT_STATE.yaw_angle]
        pose[i, POSE.x], pose[i, POSE.y], pose[i, POSE.heading] = x, y, psi
        m = footprint_margin(x, y, psi, half_l, half_w, belt_l, belt_w)
        world.margin[i] = m
        left = max(horizon - env.steps[i], 0)
        penalty = 0.0
        if m < 0.0:
            world.off[i] = terminated[i] = True
            penalty = -off_penalty * left
        else:
            world.off[i] = False
        env.info[row, i] = penalty
        env.reward[i] = env.reward[i] + penalty


@jit()
def _observe_world(
    rows: NDArray,
    seen: NDArray,
    world: BeltArrays,
    env: EnvArrays,
    columns: tuple[int, int],
    info_rows: NDArray,
) -> None:
    # The listed envs' belt_pose (the pose seen: measured or true) and
    # lateral_target, and the world's info entries (in _observe_world's order).
    pose_column, target_column = columns
    obs, info = env.obs, env.info
    for j in range(rows.shape[0]):
        i = rows[j]
        for k in range(3):
            obs[i, pose_column + k] = seen[i, k]
            world.servo_pose[i, k] = seen[i, k]
        obs[i, target_column] = world.target[i]
        info[info_rows[0], i] = world.belt[BELT.belt_speed, i]
        info[info_rows[1], i] = world.pose[i, POSE.x]
        info[info_rows[2], i] = world.pose[i, POSE.y]
        info[info_rows[3], i] = world.pose[i, POSE.heading]
        info[info_rows[4], i] = world.target[i]
        info[info_rows[5], i] = world.margin[i]
        info[info_rows[6], i] = 1.0 if world.off[i] else 0.0


class DriverArrays(NamedTuple):
    """The lateral driver's per-env arrays (a record its kernel takes).

    Attributes
    ----------
    gain : ndarray, shape (n_envs,)
        Accel gain of each env's speed (:func:`lateral_accel_gain`).
    gain_speed : ndarray, shape (n_envs,)
        The speed each gain is for [m/s] (NaN: none yet).
    paths : ndarray, shape (n_envs, 3)
        Target, rate and acceleration of each env's path [m, m/s, m/s^2].
    """

    gain: NDArray[np.float64]
    gain_speed: NDArray[np.float64]
    paths: NDArray[np.float64]


@jit()
def _drive(
    rows: NDArray,
    env: EnvArrays,
    streams: Streams,
    dt: float,
    seen: NDArray,
    driver: DriverArrays,
    natural_frequency: float,
    damping: float,
    target: NDArray,
) -> int:
    # The listed envs' target and front command before saturation; returns
    # how many envs' accel gain is not yet the one of their speed (those are
    # left: recompute their gains and call again).
    gain, gain_speed, paths = driver.gain, driver.gain_speed, driver.paths
    lane_paths(rows, env.steps, dt, streams, paths)
    stale = 0
    for j in range(rows.shape[0]):
        i = rows[j]
        speed = env.scalars[i, SCALARS.speed]
        if gain_speed[i] != speed:
            stale += 1
            continue
        y_t, rate, accel = paths[i, 0], paths[i, 1], paths[i, 2]
        target[i] = y_t
        env.scalars[i, SCALARS.front_raw] = lateral_command(
            y_t, rate, accel, seen[i, POSE.y], seen[i, POSE.heading], speed, gain[i],
            natural_frequency, damping,
        )  # fmt: skip
    return stale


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
        :class:`~irs_gym.dynamics.treadmill.belt.TreadmillState`).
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

    def __init__(self, config: YawTrackingConfig, n_envs: int) -> None:
        treadmill = config.treadmill
        assert treadmill is not None
        assert isinstance(config.driver, LateralPositionDriver)
        self.config = treadmill
        self.path = config.driver.path
        self.path_program = path_program(self.path)
        half_width = treadmill.belt.half_width
        if self.path.max_offset > half_width:
            raise ParameterError(
                f"the target path reaches {self.path.max_offset:g} m, beyond the belt's half "
                f"width {half_width:g} m"
            )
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
        self.belt = np.zeros((len(BELT), n_envs))
        self.pose = np.zeros((n_envs, 3))
        self.servo_pose = np.zeros((n_envs, 3))  # the pose the servo reads (measured)
        self.margin = np.zeros(n_envs)
        self.off = np.zeros(n_envs, bool)
        self.target = np.zeros(n_envs)
        self.arrays = BeltArrays(
            self.belt, self.pose, self.servo_pose, self.margin, self.off, self.target,
            self.constants, self.footprint,
        )  # fmt: skip
        self._info_rows: NDArray[np.int64] | None = None
        self._advance: Any = None  # the compiled kernels, bound at first use
        self._observe: Any = None
        self._obs_columns = (0, 0)
        self._speeds = speed_table(treadmill.speed_profile, self.dt, self.horizon)

    @property
    def state(self) -> belt_model.TreadmillState:
        """The belts' state as :class:`~irs_gym.dynamics.treadmill.belt.TreadmillState` (a copy)."""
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
    def start_speed(self, speeds: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return the episodes' speeds at t = 0 [m/s]: the speed profile's, else ``speeds``."""
        profile = self.config.speed_profile
        if profile is None:
            return speeds
        return np.full(speeds.shape, float(profile.at(np.zeros(1))[0]))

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
        cfg = self.config
        options = (
            self.measure_position, cfg.servo.feedforward, cfg.belt.plant_step, self.substeps,
            self.horizon, cfg.off_belt_penalty, self.columns["reward_off_belt"],
        )  # fmt: skip
        args = (core.arrays, core.plant.arrays.state, self.arrays, terminated, options)
        if self._advance is None:
            self._advance = bind(_advance_world, *args)
        self._advance(*args)
        if cfg.speed_profile is not None:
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
        if self._info_rows is None:
            slices = core.layout.slices
            self._obs_columns = (slices["belt_pose"].start, slices["lateral_target"].start)
            names = ("belt_speed", "belt_x", "belt_y", "belt_heading", "lateral_target")
            names += ("edge_margin", "off_belt")
            self._info_rows = np.array([self.columns[name] for name in names], np.int64)
        args = (rows, pose, self.arrays, core.arrays, self._obs_columns, self._info_rows)
        if self._observe is None:
            self._observe = bind(_observe_world, *args)
        self._observe(*args)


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
        self.arrays = DriverArrays(
            gain=np.zeros(n_envs), gain_speed=np.full(n_envs, np.nan), paths=np.zeros((n_envs, 3))
        )
        self._drive: Any = None  # the compiled kernel, bound at first use

    def command(self, core: CoreView, rows: NDArray[np.int64], pose: NDArray[np.float64]) -> None:
        """Write the coming period's front command (before saturation) of the listed envs."""
        drv = self.driver
        args = (
            rows, core.arrays, core.streams, self.world.dt, pose, self.arrays,
            drv.natural_frequency, drv.damping, self.world.target,
        )  # fmt: skip
        if self._drive is None:
            self._drive = bind(_drive, *args)
        if self._drive(*args):
            self._update_gains(core, rows)
            self._drive(*args)

    def _update_gains(self, core: CoreView, rows: NDArray[np.int64]) -> None:
        # The accel gain of each listed env's speed (once per distinct speed: the
        # envs of a profile share theirs).
        speed = core.speed[rows]
        changed = speed != self.arrays.gain_speed[rows]
        values, which = np.unique(speed[changed], return_inverse=True)
        gains = np.array([lateral_accel_gain(self.vehicle, u) for u in values.tolist()])
        envs = rows[changed]
        self.arrays.gain[envs] = gains[which]
        self.arrays.gain_speed[envs] = speed[changed]
