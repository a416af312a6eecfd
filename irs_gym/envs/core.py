"""The batched yaw-tracking core shared by the single env and the vector env.

:class:`YawTrackingCore` runs ``n_envs`` episodes side by side on the
simulation core of :mod:`irs_gym.dynamics`: the :class:`~irs_gym.dynamics.Plant`
(chassis, servos, rate limits, saturation, delay), the
:class:`~irs_gym.dynamics.reference.ReferenceModel` (built from the nominal
vehicle), the driver, the sensor model and, on the treadmill, the belt. The
single env (:class:`~irs_gym.envs.YawTrackingEnv`) is a core of one env; the
native vector env is a core of N. Every per-step computation is written once,
here, on arrays with a leading env axis.

Randomness: each env has its own :class:`numpy.random.Generator` (the single
env's ``np_random``; the vector env's per-env generators). At every reset an
env draws four child seeds from it, in a fixed order, for its speed, its
as-built car, its driver and its sensor noise, so changing one option (e.g.
adding noise) does not change the others' draws for the same seed.
Per-episode signals (driver commands, target paths, speed profiles, noise)
are computed at reset in blocks of control steps and read by index.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from irs_gym.dynamics import sensor_arm
from irs_gym.dynamics.batched import RowMaps
from irs_gym.dynamics.bicycle import BicycleModel
from irs_gym.dynamics.plant import Plant
from irs_gym.dynamics.reference import ReferenceConfig, ReferenceModel
from irs_gym.envs.config import YawTrackingConfig
from irs_gym.envs.drivers import OpenLoopDriver
from irs_gym.observation import ObservationLayout
from irs_gym.validation import ParameterError
from irs_gym.vehicles import Vehicle

__all__ = ["INFO_FIELDS", "YAW_RATE_BOUND", "YawTrackingCore", "yaw_rate_scale"]

YAW_RATE_BOUND = 50.0
"""Observation-space bound on yaw rates [rad/s] (far beyond what the cars reach)."""

_SEED_BOUND = 2**62
"""Child seeds are drawn from ``[0, 2**62)``."""

_BOUND_MARGIN = 1e-12
"""Margin of the single-env rate-limit bound test over the rounding of its sums."""


@functools.lru_cache(maxsize=4096)
def yaw_rate_scale(vehicle: Vehicle, speed: float, reference: ReferenceConfig) -> float:
    """Return the reference DC gain times the front command limit [rad/s].

    ``|dc_gain_scale * U / (L + K_us U^2) * front gain| * command_limit`` at
    the reference speed (``reference.speed`` when frozen, else ``speed``):
    the steady reference yaw rate of a full front command.

    Parameters
    ----------
    vehicle : Vehicle
        Nominal vehicle.
    speed : float
        Current forward speed [m/s].
    reference : ReferenceConfig
        Reference settings.

    Returns
    -------
    float
        The scale [rad/s].
    """
    front = vehicle.front_steer
    if front is None:
        raise ParameterError(f"vehicle {vehicle.name!r} has no front steer actuator")
    at = reference.speed if reference.speed is not None else speed
    gain = BicycleModel(vehicle, at).steady_state_yaw_gain("front")
    return abs(reference.dc_gain_scale * gain * front.gain) * front.command_limit


# ------------------------------------------------------------------ info

# Info entries, in the order of their columns in the info buffer: scalars
# first, then booleans, then 2-vectors (front, rear). Groups that are written
# together (state, steer angles, commands, reward terms) are adjacent.
_FLOAT_INFO = (
    "time",
    "lateral_velocity",
    "yaw_rate",
    "yaw_angle",
    "lateral_position",
    "front_angle",
    "rear_angle",
    "lateral_acceleration",
    "yaw_rate_measured",
    "yaw_rate_ref",
    "yaw_rate_scale",
    "tracking_error",
    "front_cmd",
    "rear_cmd",
    "speed",
    "action_clipped_fraction",
    "reward_tracking",
    "reward_effort",
    "reward_rate",
)
_TREADMILL_FLOAT_INFO = (
    "belt_speed",
    "belt_x",
    "belt_y",
    "belt_heading",
    "lateral_target",
    "edge_margin",
    "reward_off_belt",
)
_BOOL_INFO = ("action_clipped",)
_TREADMILL_BOOL_INFO = ("off_belt",)
_SIDESLIP_FLOAT_INFO = ("sideslip", "reward_spin")
_SIDESLIP_BOOL_INFO = ("spun",)
_PAIR_INFO = ("saturated", "rate_limited")

INFO_FIELDS: dict[str, tuple[str, ...]] = {
    "base": (*_FLOAT_INFO, *_BOOL_INFO, *_PAIR_INFO),
    "treadmill": (*_TREADMILL_FLOAT_INFO, *_TREADMILL_BOOL_INFO),
    "sideslip": (*_SIDESLIP_FLOAT_INFO, *_SIDESLIP_BOOL_INFO),
}
"""Names of the ``info`` entries (the ``"treadmill"`` ones only on the treadmill, the
``"sideslip"`` ones only with a ``sideslip_limit``)."""


class _Signals:
    """Per-env blocks of the episode's precomputed signals, read by step index.

    Each env has one source ``source(start, count) -> (count, channels)``
    giving its signals (driver command or target path, noise) at control
    steps ``start .. start + count - 1``; a block is recomputed only when an
    env runs past it (an episode longer than the block).
    """

    def __init__(self, n_envs: int, block: int, channels: int) -> None:
        self.block = block
        self.values = np.zeros((n_envs, block, channels))
        self._flat = self.values.reshape(n_envs * block, channels)  # (a view)
        self._first = np.arange(n_envs) * block  # each env's first row in _flat
        self.start = np.zeros(n_envs, np.int64)
        self._sources: list[Callable[[int, int], NDArray[np.float64]] | None] = [None] * n_envs
        self._bound = 0  # upper bound of steps - start over the envs

    def reset(self, i: int, source: Callable[[int, int], NDArray[np.float64]]) -> None:
        self._sources[i] = source
        self.start[i] = 0
        self.values[i] = source(0, self.block)

    def take(self, steps: NDArray[np.int64], advanced: bool) -> NDArray[np.float64]:
        # Values at each env's step; ``advanced``: every env moved one step on.
        self._bound += advanced
        if self._bound >= self.block:
            col = steps - self.start
            for i in np.flatnonzero(col >= self.block):
                source = self._sources[i]
                assert source is not None
                self.start[i] = steps[i]
                self.values[i] = source(int(steps[i]), self.block)
            self._bound = int((steps - self.start).max())
        # (np.take of whole rows: cheaper than indexing two axes.)
        return np.take(self._flat, self._first + (steps - self.start), axis=0)

    def take_one(self, steps: NDArray[np.int64]) -> list[float]:
        # take(steps, advanced=True) of a batch of one, as a list of floats.
        self._bound += 1
        if self._bound >= self.block:
            return self.take(steps, advanced=False)[0].tolist()
        return self.values[0, steps[0] - self.start[0]].tolist()


def _episode_source(
    driver: Callable[[NDArray[np.float64]], NDArray[np.float64]],
    dt: float,
    noise: np.random.Generator | None,
    at: int,
) -> Callable[[int, int], NDArray[np.float64]]:
    # Driver channels (a function of time) and, optionally, unit noise in
    # column `at`: noise blocks continue the generator (blocks are requested
    # in order).
    def source(start: int, count: int) -> NDArray[np.float64]:
        channels = driver(np.arange(start, start + count) * dt)
        if noise is not None:
            unit = noise.standard_normal((count, 1))
            channels = np.concatenate([channels[:, :at], unit, channels[:, at:]], axis=1)
        return channels

    return source


def _command_channels(
    driver: OpenLoopDriver, limit: float, noise: bool
) -> Callable[[NDArray[np.float64]], NDArray]:
    # An open-loop driver's channels: the saturated command [V], a zero
    # column in place of the noise when there is none, and whether the
    # command was saturated (1.0) or not (0.0).
    def channels(t: NDArray[np.float64]) -> NDArray[np.float64]:
        raw = driver.command(t)
        saturated = np.minimum(np.maximum(raw, -limit), limit)
        columns = [saturated, np.zeros_like(raw)] if not noise else [saturated]
        return np.stack([*columns, (saturated != raw).astype(float)], axis=1)

    return channels


class _JointColumns:
    """Columns of an env's row in the core's joint map (see :class:`YawTrackingCore`).

    In (``k`` columns): the plant's row, the reference's row, then the core's
    inputs: the clipped action ``u``, the previous one, the saturated front
    command of the coming period, the unit noise of the coming measurement,
    the constant 1, the current measured yaw rate, and the observation
    histories the plant's delay line does not hold. Out: the next row (same
    columns), the plant's readouts (a_y, last input, servo checks), the
    reference yaw rate, the observation (its layout), the info floats and
    booleans (INFO_FIELDS order), zero padding to whole tiles of 8.
    """

    def __init__(self, plant: Plant, reference: ReferenceModel, layout: ObservationLayout,
                 history: int, treadmill: bool, sideslip: bool) -> None:  # fmt: skip
        pl = plant._layout
        self.ns = pl.ns
        self.kp = pl.k
        self.r0 = pl.k  # reference row
        self.kr = reference._k
        c = self.r0 + self.kr
        self.u, self.u_prev, self.front_next, self.noise, self.one, self.measured = range(c, c + 6)
        c += 6
        self.rear_from_plant = history <= plant.history
        n_rear = layout.lengths["rear_cmd_history"]
        self.rear_hist = c if not self.rear_from_plant else -1
        c += 0 if self.rear_from_plant else n_rear
        self.front_hist = c
        c += history
        self.yaw_hist = c
        c += history
        self.k = c
        self.plant_extra = self.k  # the plant's readouts, shifted by k - kp
        self.n_plant_extra = pl.check + pl.n_checks - pl.k  # a_y, last input, checks
        self.ref_yaw = self.k + self.n_plant_extra
        self.obs = self.ref_yaw + 1
        self.obs_size = layout.size
        self.info = self.obs + layout.size
        floats = _FLOAT_INFO + (_TREADMILL_FLOAT_INFO if treadmill else ())
        floats += _SIDESLIP_FLOAT_INFO if sideslip else ()
        bools = _BOOL_INFO + (_TREADMILL_BOOL_INFO if treadmill else ())
        bools += _SIDESLIP_BOOL_INFO if sideslip else ()
        self.info_names = floats + bools
        self.n_float, self.n_bool = len(floats), len(bools)
        self.col = {name: self.info + i for i, name in enumerate(self.info_names)}
        self.r = 8 * math.ceil((self.info + len(self.info_names)) / 8)


class YawTrackingCore:
    """Batched simulation, observation and reward of ``n_envs`` yaw-tracking episodes.

    Parameters
    ----------
    config : YawTrackingConfig
        Env configuration.
    n_envs : int
        Batch size.
    max_episode_steps : int, optional
        Truncate episodes after this many steps; default (and at most)
        ``config.max_episode_steps``.
    keep_traces : int, optional
        Keep the last ``keep_traces`` steps of yaw rates and commands per env
        for rendering (0: none, the default, no cost per step).

    Attributes
    ----------
    layout : ObservationLayout
        The observation layout.
    plant : Plant
        The simulated as-built cars.
    reference : ReferenceModel
        The reference model (nominal car).
    rngs : list of numpy.random.Generator
        One generator per env, set by the env classes before :meth:`reset`.
    steps : ndarray of int, shape (n_envs,)
        Control steps taken in each episode.
    speed : ndarray, shape (n_envs,)
        Forward speed of the coming control period [m/s].
    nominal_speed : ndarray, shape (n_envs,)
        Each episode's speed at t = 0 [m/s].
    scale : ndarray, shape (n_envs,)
        ``yaw_rate_scale`` at the coming period's reference speed [rad/s].

    Notes
    -----
    Speed: every linear quantity of a control period, the plant's and the
    reference's states and delay lines, the servo checks, the observation,
    the info and the reward terms before squaring, is one row of one joint
    matrix product per env (:class:`~irs_gym.dynamics.batched.RowMaps`,
    bit-identical for any batch). The plant's and the reference's columns of
    the joint map are their own maps, so the env's yaw rates equal a
    :class:`~irs_gym.dynamics.Plant` and a
    :class:`~irs_gym.dynamics.reference.ReferenceModel` run alone. What is
    not linear is applied to the product's row: clipping and saturation of
    the commands, the rate limit (:class:`~irs_gym.dynamics.Plant`'s exact
    fallback, then the entries that depend on the state are recomputed), the
    squares of the reward, and on the treadmill or with the sensor arm the
    belt, the lateral driver and the measured yaw rate.
    """

    def __init__(
        self,
        config: YawTrackingConfig,
        n_envs: int,
        max_episode_steps: int | None = None,
        keep_traces: int = 0,
    ) -> None:
        if isinstance(n_envs, bool) or not isinstance(n_envs, int | np.integer) or n_envs < 1:
            raise ParameterError(f"num_envs must be an int >= 1, got {n_envs!r}")
        n = self.n_envs = int(n_envs)
        self.config = config
        self.dt = config.control_period
        self.horizon = config.max_episode_steps
        self.max_steps = self.horizon if max_episode_steps is None else int(max_episode_steps)
        if self.max_steps < 1:
            raise ParameterError(f"max_episode_steps must be >= 1, got {max_episode_steps!r}")
        speed0 = config.speed_range[0]
        self.plant = Plant([config.plant_vehicle] * n, speed0, config.chain, config.substeps)
        self.reference = ReferenceModel(
            [config.vehicle] * n,
            speed0,
            config.reference,
            plant_step=config.chain.plant_step,
            substeps=config.substeps,
            delay=config.chain.delay,
        )
        treadmill = config.treadmill
        self.layout = ObservationLayout(
            delay_history=self.plant.history,
            history=config.history,
            treadmill=treadmill is not None,
        )
        if self.layout.names[:5] != (
            "yaw_rate", "yaw_rate_ref", "tracking_error", "front_cmd", "speed"
        ):  # fmt: skip
            raise AssertionError("ObservationLayout's leading entries changed")  # pragma: no cover
        front = config.plant_vehicle.front_steer
        rear = config.plant_vehicle.rear_steer
        nominal_rear = config.vehicle.rear_steer
        assert front is not None and rear is not None and nominal_rear is not None  # noqa: PT018
        self.rear_scale = nominal_rear.command_limit  # [V] per unit action
        saturate = config.chain.saturation
        self.front_limit = front.command_limit if saturate else math.inf
        self.rear_limit = rear.command_limit if saturate else math.inf
        self._clip_rear = self.rear_limit < self.rear_scale
        self.rngs: list[np.random.Generator | None] = [None] * n
        # Sensor model.
        self.noise_std = config.sensor.yaw_rate_noise
        self._arm = config.sensor.arm
        if self._arm is not None:
            self._arm_filter = sensor_arm.YawRateFilterParams(
                sample_time=self.dt, time_constant=config.sensor.yaw_rate_filter
            )
            self._arm_state = sensor_arm.yaw_rate_initial_state(np.zeros(n))
        self.treadmill = None
        if treadmill is not None:
            from irs_gym.envs.treadmill import TreadmillBatch

            self.treadmill = TreadmillBatch(treadmill, config, n)
        # Signals: on the treadmill the target path (position, rate,
        # acceleration) then the noise; otherwise the saturated front command,
        # the noise (or zeros) and the saturation flag (see _command_channels).
        if treadmill is not None:
            n_channels, noise_at = 3 + (self.noise_std > 0), 3
        else:
            n_channels, noise_at = 3, 1
        self._noise_at = noise_at
        self._noise_channel = noise_at if self.noise_std > 0 else None
        # The block covers an episode plus the vector env's autoreset step.
        self.signals = _Signals(n, self.horizon + 2, n_channels)
        # Reward weights of (e^2, u^2, du^2), negated.
        rw = config.reward
        self._weights = -np.array([1.0 / rw.error_scale**2, rw.effort_weight, rw.rate_weight])
        # Per-env state of the episodes.
        self.steps = np.zeros(n, np.int64)
        self.nominal_speed = np.full(n, speed0)
        self.speed = np.full(n, speed0)
        self.scale = np.full(n, yaw_rate_scale(config.vehicle, speed0, config.reference))
        self.inv_scale = 1.0 / self.scale
        self.clipped_count = np.zeros(n)
        # The joint map (see the class notes and _JointColumns).
        self._sideslip_limit = config.sideslip_limit
        self._cols = cols = _JointColumns(
            self.plant,
            self.reference,
            self.layout,
            config.history,
            treadmill is not None,
            self._sideslip_limit is not None,
        )
        self._col = {name: c - cols.info for name, c in cols.col.items()}  # within the info
        self._joint = RowMaps(n, cols.k, cols.r)
        self._joint_maps: dict[tuple, tuple[NDArray[np.float64], ...]] = {}
        self._fix_maps: list[NDArray[np.float64] | None] = [None] * n
        self._state_columns = self._dependent_columns()
        out = np.zeros((self._joint.rows, cols.r))
        out[:, cols.one] = 1.0
        self._plant_accel = self.plant._layout.accel + cols.k - cols.kp
        self._set_out(out)
        self._refresh_maps(list(range(n)))
        self._saturated = np.zeros((n, 2), bool)
        self._saturated_next = np.zeros((n, 2), bool)  # column 0 set with the coming front
        self._rate_limited = np.zeros((n, 2))
        self.keep_traces = int(keep_traces)
        if self.keep_traces:
            # yaw_rate, yaw_rate_ref, front_cmd, rear_cmd; newest last.
            self.traces = np.full((n, 4, self.keep_traces), np.nan)
        self.observation_bounds = self._bounds()
        # The single-env step (step_single): which configurations, and the
        # columns and constants it reads.
        self._scalar_step = (
            n == 1
            and not self.plant._nonlinear
            and self.treadmill is None
            and self._arm is None
            and self._sideslip_limit is None
            and not self.keep_traces
        )
        self._no_rate_limit = np.zeros((n, 2))  # (never written but with zeros)
        lay = self.plant._layout
        self._check_single = bool(lay.n_checks)
        check0 = lay.check + cols.k - cols.kp
        self._check_cols = slice(check0, check0 + lay.n_checks)
        self._reward_col = cols.col["reward_tracking"]
        self._fraction_col = cols.col["action_clipped_fraction"]
        self._time_col = cols.col["time"]
        self._clipped_col = cols.col["action_clipped"]
        self._weight_list = self._weights.tolist()

    # ------------------------------------------------------- joint map
    def _set_out(self, out: NDArray[np.float64]) -> None:
        # The plant and the reference read their rows from the joint rows.
        self._out = out
        plant, reference = self.plant, self.reference
        plant._set_out(out)
        reference._set_out(out)
        if reference._base != self._cols.r0 or plant._accel_col != self._plant_accel:
            # (First use, or stepped on their own meanwhile.)
            plant._use_extra_columns(self._cols.k - self._cols.kp)
            reference._use_columns(self._cols.r0, self._cols.ref_yaw)

    @property
    def obs(self) -> NDArray[np.float64]:
        """Current observations in float64, shape (n_envs, layout.size) (a view)."""
        c = self._cols
        return self._out[: self.n_envs, c.obs : c.obs + c.obs_size]

    @property
    def front(self) -> NDArray[np.float64]:
        """Saturated front command of the coming period [V], shape (n_envs,) (a view)."""
        return self._out[: self.n_envs, self._cols.obs + 3]

    @property
    def yaw_rate_measured(self) -> NDArray[np.float64]:
        """Current measured yaw rate [rad/s], shape (n_envs,) (a view)."""
        return self._out[: self.n_envs, self._cols.obs]

    def _dependent_columns(self) -> NDArray[np.intp]:
        # Output columns that depend on the plant state at the period's end
        # (besides the state itself): recomputed when the rate limit engaged.
        c = self._cols
        info = [c.col[name] for name in ("lateral_velocity", "yaw_rate", "yaw_angle",
                                         "lateral_position", "yaw_rate_measured",
                                         "tracking_error", "reward_tracking")]  # fmt: skip
        if self.config.chain.actuator_dynamics:
            info += [c.col["front_angle"], c.col["rear_angle"]]
        return np.array([c.measured, c.obs, c.obs + 2, *info])

    def _refresh_maps(self, envs: list[int]) -> None:
        # Joint maps of the listed envs from their plant and reference maps.
        for i in envs:
            wp = self.plant._rows._maps[i]
            wr = self.reference._rows._maps[i]
            assert wp is not None
            assert wr is not None
            gain = (float(self.plant._gain[i, 0]), float(self.plant._gain[i, 1]))
            key = (id(wp), id(wr), float(self.speed[i]), float(self.scale[i]), gain)
            entry = self._joint_maps.get(key)
            if entry is None:
                if len(self._joint_maps) > 4096:
                    self._joint_maps.clear()
                maps = self._build_joint(wp, wr, float(self.speed[i]), float(self.scale[i]), gain)
                maps[0].flags.writeable = False
                # (The maps are kept with the key's arrays, so their ids stay theirs.)
                entry = self._joint_maps[key] = (*maps, wp, wr)
            maps = entry[:2]
            self._joint.set(i, maps[0])
            self._fix_maps[i] = maps[1]

    def _build_joint(
        self,
        wp: NDArray[np.float64],
        wr: NDArray[np.float64],
        speed: float,
        scale: float,
        gain: tuple[float, float],
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        # Returns the joint map W (k, r) and the map F (ns + k, r) of the
        # state-dependent outputs from [x at the period's end, input row].
        c, lay, pl = self._cols, self.layout, self.plant._layout
        ns, kp, k, r = c.ns, c.kp, c.k, c.r
        inv = 1.0 / scale
        F = np.zeros((ns + k, r))  # rows: x' (ns), then the input row
        row = ns  # offset of the input rows in F
        # The plant: next row and readouts; the front slot takes the coming front.
        F[row : row + kp, :kp] = wp[:, :kp]
        extra = c.n_plant_extra
        F[row : row + kp, c.plant_extra : c.plant_extra + extra] = wp[:, kp : kp + extra]
        F[row + c.front_next, ns] = 1.0
        # The reference: next row, r_ref; its slot takes the coming front.
        kr = c.kr
        F[row + c.r0 : row + c.r0 + kr, c.r0 : c.r0 + kr] = wr[:, :kr]
        F[row + c.r0 : row + c.r0 + kr, c.ref_yaw] = wr[:, kr]
        F[row + c.front_next, c.r0 + 4] = 1.0
        ref = F[:, c.ref_yaw]
        # The core's inputs of the next period.
        F[row + c.u, c.u_prev] = 1.0
        F[row + c.one, c.one] = 1.0
        F[1, c.measured] = 1.0  # measured yaw rate r' + noise (see below)
        F[row + c.noise, c.measured] = self.noise_std
        applied_front, applied_rear = row + ns, row + ns + 1  # the commands just applied
        spans = [(c.front_hist, applied_front), (c.yaw_hist, row + c.measured)]
        if not c.rear_from_plant:
            spans.append((c.rear_hist, applied_rear))
        lengths = {c.front_hist: self.config.history, c.yaw_hist: self.config.history}
        lengths[c.rear_hist] = lay.lengths["rear_cmd_history"]
        for start, newest in spans:
            if lengths[start]:
                F[newest, start] = 1.0
                for i in range(1, lengths[start]):
                    F[row + start + i - 1, start + i] = 1.0
        # The observation of the coming period.
        o = c.obs
        F[:, o] = F[:, c.measured]
        F[:, o + 1] = ref
        F[:, o + 2] = (F[:, o + 1] - F[:, o]) * inv
        F[row + c.front_next, o + 3] = 1.0
        F[row + c.one, o + 4] = speed
        sl = lay.slices
        rear = sl["rear_cmd_history"]
        if c.rear_from_plant:
            for i in range(rear.stop - rear.start):  # the rear commands of the delay line
                F[:, o + rear.start + i] = F[:, ns + 2 + 2 * i + 1]
        else:
            F[:, o + rear.start : o + rear.stop] = F[
                :, c.rear_hist : c.rear_hist + rear.stop - rear.start
            ]
        for name, start in (("front_cmd_history", c.front_hist), ("yaw_rate_history", c.yaw_hist)):
            span = sl[name]
            F[:, o + span.start : o + span.stop] = F[:, start : start + span.stop - span.start]
        # The info of the period just simulated.
        col = c.col
        for name, j in (
            ("lateral_velocity", 0),
            ("yaw_rate", 1),
            ("yaw_angle", 2),
            ("lateral_position", 3),
        ):
            F[j, col[name]] = 1.0
        if self.config.chain.actuator_dynamics:
            F[4, col["front_angle"]] = 1.0
            F[6, col["rear_angle"]] = 1.0
        else:
            last = c.plant_extra + (pl.last_input - pl.k)
            F[:, col["front_angle"]] = F[:, last] * gain[0]
            F[:, col["rear_angle"]] = F[:, last + 1] * gain[1]
        F[:, col["lateral_acceleration"]] = F[:, c.plant_extra + (pl.accel - pl.k)]
        F[:, col["yaw_rate_measured"]] = F[:, o]
        F[:, col["yaw_rate_ref"]] = ref
        F[row + c.one, col["yaw_rate_scale"]] = scale
        e = np.zeros(ns + k)
        e[1] = 1.0
        e = (e - ref) * inv
        F[:, col["tracking_error"]] = e
        F[:, col["reward_tracking"]] = e  # squared and weighted after the product
        F[applied_front, col["front_cmd"]] = 1.0
        F[applied_rear, col["rear_cmd"]] = 1.0
        F[row + c.one, col["speed"]] = speed
        F[row + c.u, col["reward_effort"]] = 1.0
        F[row + c.u, col["reward_rate"]] = 1.0
        F[row + c.u_prev, col["reward_rate"]] = -1.0
        # W = [x'(z), z] F with x'(z) the plant's own state map.
        # W = x'(z) F[x'] + F[z], x'(z) = z W_x the plant's own state map
        # (columns that only copy the state or the input stay exact).
        state_map = np.zeros((k, ns))
        state_map[:kp] = wp[:, :ns]
        W = np.matmul(state_map, F[:ns]) + F[ns:]
        return W, F

    # ----------------------------------------------------------- bounds
    def _bounds(self) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
        cfg = self.config
        low_speed, high_speed = cfg.speed_range
        scales = [yaw_rate_scale(cfg.vehicle, u, cfg.reference) for u in (low_speed, high_speed)]
        # The DC yaw gain U / (L + K U^2) is unimodal in U: its minimum on a
        # range is at an end.
        error_bound = 2.0 * YAW_RATE_BOUND / min(scales)
        front_limit = cfg.plant_vehicle.front_steer.command_limit  # type: ignore[union-attr]
        front_bound = self.front_limit if math.isfinite(self.front_limit) else 10.0 * front_limit
        rear_bound = min(self.rear_scale, self.rear_limit)
        bounds = {
            "yaw_rate": YAW_RATE_BOUND,
            "yaw_rate_ref": YAW_RATE_BOUND,
            "tracking_error": error_bound,
            "front_cmd": front_bound,
            "rear_cmd_history": rear_bound,
            "front_cmd_history": front_bound,
            "yaw_rate_history": YAW_RATE_BOUND,
        }
        high = np.zeros(self.layout.size)
        low = np.zeros(self.layout.size)
        for name, sl in self.layout.slices.items():
            if name == "speed":
                # [0, highest speed]: a fixed speed must not give an empty range.
                low[sl], high[sl] = 0.0, high_speed
            elif name in bounds:
                low[sl], high[sl] = -bounds[name], bounds[name]
        if self.treadmill is not None:
            for name, (lo, hi) in self.treadmill.bounds().items():
                low[self.layout.slices[name]], high[self.layout.slices[name]] = lo, hi
        return low.astype(np.float32), high.astype(np.float32)

    # ------------------------------------------------------------ reset
    def reset(self, envs: Sequence[int] | NDArray[np.intp]) -> None:
        """Start a new episode in the listed envs.

        Parameters
        ----------
        envs : sequence of int
            Env indices; each must have its generator in :attr:`rngs`.
        """
        envs = [int(i) for i in envs]
        if not envs:
            return
        cfg = self.config
        mask = np.zeros(self.n_envs, bool)
        mask[envs] = True
        speeds = self.speed.copy()
        vehicles: dict[int, Vehicle] = {}
        for i in envs:
            rng = self.rngs[i]
            if rng is None:
                raise ParameterError(f"env {i} has no random generator; reset it with a seed")
            seeds = rng.integers(0, _SEED_BOUND, size=4).tolist()
            if isinstance(cfg.speed, tuple):
                speeds[i] = np.random.default_rng(seeds[0]).uniform(*cfg.speed)
            else:
                speeds[i] = cfg.speed
            if cfg.randomize.active:
                vehicles[i] = cfg.randomize.sample(
                    cfg.plant_vehicle, np.random.default_rng(seeds[1])
                )
            driver_rng = np.random.default_rng(seeds[2])
            if self.treadmill is not None:
                channels, speeds[i] = self.treadmill.reset_env(i, float(speeds[i]), driver_rng)
            else:
                driver = cfg.driver.episode(driver_rng)
                assert isinstance(driver, OpenLoopDriver)
                channels = _command_channels(driver, self.front_limit, self.noise_std > 0)
            noise = np.random.default_rng(seeds[3]) if self.noise_std > 0 else None
            self.signals.reset(i, _episode_source(channels, self.dt, noise, self._noise_at))
        if len(envs) == self.n_envs:
            self.signals._bound = 0
        self.nominal_speed[mask] = speeds[mask]
        if vehicles:
            self.plant.set_vehicles(list(vehicles), list(vehicles.values()))
        self._set_speeds(speeds, mask)
        c = self._cols
        self.plant.reset(mask)
        self.reference.reset(mask)
        rows = self._out[: self.n_envs]
        rows[mask, c.u : c.k] = 0.0
        rows[mask, c.obs :] = 0.0
        rows[mask, c.one] = 1.0
        self.steps[mask] = 0
        self.clipped_count[mask] = 0.0
        self._saturated[mask] = False
        self._rate_limited[mask] = 0.0
        if self.treadmill is not None:
            self.treadmill.reset_state(mask, self.speed)
        self._observe_reset(mask)
        if self.keep_traces:
            self.traces[mask] = np.nan

    def _observe_reset(self, mask: NDArray[np.bool_]) -> None:
        # Measurement, front command, observation and info at t = 0 of the
        # envs in mask (their plant and reference rows are at rest).
        c, col, n = self._cols, self._cols.col, self.n_envs
        rows = self._out[:n]
        signals = self.signals.take(self.steps, advanced=False)
        measured, pose = self._measure(signals, mask)
        if self.treadmill is None:
            front, front_saturated = signals[:, 0], signals[:, 2] != 0.0
        else:
            front_raw = self.treadmill.driver_command(signals, pose, self.speed)
            front = np.minimum(np.maximum(front_raw, -self.front_limit), self.front_limit)
            front_saturated = front != front_raw
        r_ref = self.reference.yaw_rate
        o = c.obs
        rows[mask, c.ns] = front[mask]  # the plant's and the reference's command slots
        rows[mask, c.r0 + 4] = front[mask]
        rows[mask, c.measured] = measured[mask]
        self._saturated_next[mask, 0] = front_saturated[mask]
        self._saturated_next[mask, 1] = False
        rows[mask, o] = measured[mask]
        rows[mask, o + 1] = r_ref[mask]
        rows[mask, o + 2] = ((r_ref - measured) * self.inv_scale)[mask]
        rows[mask, o + 3] = front[mask]
        rows[mask, o + 4] = self.speed[mask]
        rows[mask, col["yaw_rate_measured"]] = measured[mask]
        rows[mask, col["yaw_rate_ref"]] = r_ref[mask]
        rows[mask, col["yaw_rate_scale"]] = self.scale[mask]
        rows[mask, col["speed"]] = self.speed[mask]
        if self.treadmill is not None:
            assert pose is not None
            self.treadmill.observe(self.obs, self.layout.slices, signals, pose, mask)
            self.treadmill.write_info(rows[:, c.info :], self._col, mask)

    def _measure(
        self, signals: NDArray[np.float64], mask: NDArray[np.bool_] | None
    ) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
        # Measured yaw rate of the coming period (sensor arm, noise) and, on
        # the treadmill, the pose the driver and the belt servo see.
        state = self.plant.state
        treadmill = self.treadmill
        pose = treadmill.true_pose(state) if treadmill is not None else None
        if self._arm is not None:
            if pose is None:
                # Without the belt the car is taken at the belt centre: only
                # its heading matters for the yaw-rate estimate.
                arm_pose = np.zeros((self.n_envs, 3))
                arm_pose[:, 2] = state[:, 2]
            else:
                arm_pose = pose
            arm_pose = sensor_arm.measured_pose(self._arm, arm_pose)
            measured = self._arm_rate(arm_pose[:, 2], mask)
            if pose is not None:
                pose = arm_pose  # the driver and the belt servo see the measurement
        else:
            measured = state[:, 1]
        if self._noise_channel is not None:
            measured = measured + self.noise_std * signals[:, self._noise_channel]
        return measured, pose

    def _set_speeds(self, speeds: NDArray[np.float64], mask: NDArray[np.bool_] | None) -> None:
        # Speed of the coming period into the plant, the reference, the scale
        # and the joint maps: for the envs in mask (a reset), or for every env
        # whose speed changed (mask None).
        if mask is None:
            update = speeds != self.speed
            self.speed = speeds.copy()
        else:
            update = mask
            self.speed[mask] = speeds[mask]
        self.plant.set_speeds(self.speed, mask)
        self.reference.set_speeds(self.speed, mask)
        cfg = self.config
        envs = np.flatnonzero(update).tolist()
        for i in envs:
            self.scale[i] = yaw_rate_scale(cfg.vehicle, float(self.speed[i]), cfg.reference)
        self.inv_scale = 1.0 / self.scale
        self._refresh_maps(envs)

    # ------------------------------------------------------------- step
    def step(self, actions: NDArray[np.float64]) -> tuple[NDArray, NDArray, NDArray]:
        """Advance every env by one control period.

        Parameters
        ----------
        actions : ndarray, shape (n_envs,)
            Normalized rear commands; must be finite (the env classes check);
            clipped to ``[-1, 1]``.

        Returns
        -------
        reward : ndarray, shape (n_envs,)
        terminated : ndarray of bool, shape (n_envs,)
        truncated : ndarray of bool, shape (n_envs,)
        """
        c, col, n, out = self._cols, self._cols.col, self.n_envs, self._out
        # The action and the commands of this period into the input row.
        # (np.minimum/np.maximum: np.clip's Python wrapper costs more than the math.)
        u = out[:n, c.u]
        np.maximum(actions, -1.0, out=u)
        np.minimum(u, 1.0, out=u)
        clipped = u != actions
        rear = out[:n, c.ns + 1]
        np.multiply(u, self.rear_scale, out=rear)
        # (Two flag buffers take turns: the info hands out copies.)
        saturated, self._saturated_next = self._saturated_next, self._saturated
        if self._clip_rear:
            np.greater(np.abs(rear), self.rear_limit, out=saturated[:, 1])
            np.maximum(rear, -self.rear_limit, out=rear)
            np.minimum(rear, self.rear_limit, out=rear)
        state_before, speed = self.plant.state, self.speed
        self.steps += 1
        signals = self.signals.take(self.steps, advanced=True)
        if self.treadmill is None:
            # The coming period's saturated front command and noise (the
            # treadmill's front command comes after the product).
            out[:n, c.front_next : c.noise + 1] = signals[:, :2]
            np.not_equal(signals[:, 2], 0.0, out=self._saturated_next[:, 0])
        elif self._noise_channel is not None:
            out[:n, c.noise] = signals[:, self._noise_channel]
        # The period: one joint product, then the rate limit where it engages.
        new = self._joint.apply(out[:, : c.k])
        if self.plant._nonlinear:
            # Saturating tires: the plant's nonlinear period replaces the
            # linear state, and every state-dependent output follows it.
            state, rate_limited = self.plant._nonlinear_period(out[:, : c.kp])
            new[:n, : c.ns] = state
            self._fix_state_columns(np.arange(n), out, new)
        else:
            rate_limited, clamped = self.plant._rate_checks(out[:, : c.kp], new)
            if clamped is not None:
                self._fix_state_columns(clamped, out, new)
        self._set_out(new)
        self._saturated, self._rate_limited = saturated, rate_limited
        rows = new[:n]
        if self.plant._nonlinear:
            rows[:, col["lateral_acceleration"]] = self.plant.lateral_acceleration
        # Reward: -(e / error_scale)^2 - w_u u^2 - w_du (u - u_prev)^2 from its
        # terms before squaring (info columns reward_tracking .. reward_rate).
        # (Column by column: one strided loop each, not one per row.)
        t = self._reward_col
        terms = [rows[:, t], rows[:, t + 1], rows[:, t + 2]]
        for term, weight in zip(terms, self._weight_list, strict=True):
            np.multiply(term, term, out=term)
            np.multiply(term, weight, out=term)
        reward = terms[0] + terms[1]
        reward += terms[2]
        self.clipped_count += clipped
        np.divide(self.clipped_count, self.steps, out=rows[:, col["action_clipped_fraction"]])
        np.multiply(self.steps, self.dt, out=rows[:, col["time"]])
        rows[:, col["action_clipped"]] = clipped
        if self.treadmill is not None or self._arm is not None:
            terminated = self._step_sensors_and_belt(state_before, speed, signals, reward)
        else:
            terminated = np.zeros(n, bool)
        if self._sideslip_limit is not None:
            terminated |= self._spin_out(rows, speed, reward)
        if self.keep_traces:
            tr = self.traces
            tr[:, :, :-1] = tr[:, :, 1:]
            tr[:, 0, -1] = rows[:, col["yaw_rate"]]
            tr[:, 1, -1] = rows[:, col["yaw_rate_ref"]]
            tr[:, 2, -1] = rows[:, col["front_cmd"]]
            tr[:, 3, -1] = rows[:, col["rear_cmd"]]
        return reward, terminated, self.steps >= self.max_steps

    def step_single(self, action: float) -> tuple[float, bool, bool]:
        """Advance the one env of a batch of one by one control period.

        The same period as :meth:`step`, to the bit, with Python scalars for
        the entries of the one row (a batch of one pays for every numpy call,
        not for the arithmetic). Configurations with nonlinear parts after
        the product (treadmill, sensor arm, saturating tires) or with traces
        take :meth:`step`.

        Parameters
        ----------
        action : float
            Normalized rear command; must be finite (the env checks);
            clipped to ``[-1, 1]``.

        Returns
        -------
        reward : float
        terminated : bool
        truncated : bool
        """
        if not self._scalar_step:
            reward, terminated, truncated = self.step(np.array([action]))
            return float(reward[0]), bool(terminated[0]), bool(truncated[0])
        c, out = self._cols, self._out
        z = out[0]
        u = action
        if u < -1.0:
            u = -1.0
        elif u > 1.0:
            u = 1.0
        clipped = u != action
        z[c.u] = u
        rear = u * self.rear_scale
        saturated, self._saturated_next = self._saturated_next, self._saturated
        if self._clip_rear:
            limit = self.rear_limit
            saturated[0, 1] = abs(rear) > limit
            if rear < -limit:
                rear = -limit
            elif rear > limit:
                rear = limit
        z[c.ns + 1] = rear
        step = int(self.steps[0]) + 1
        self.steps[0] = step
        front, noise, front_saturated = self.signals.take_one(self.steps)
        z[c.front_next] = front
        z[c.noise] = noise
        self._saturated_next[0, 0] = front_saturated != 0.0
        new = self._joint.apply(out[:, : c.k])
        plant, reference = self.plant, self.reference
        rate_limited = self._no_rate_limit
        if self._check_single:
            # The plant's bound tests on the one row (see Plant._rate_checks);
            # only where they may engage does the plant's own test run, so
            # skipping is decided with a margin for the order of the sums.
            checks = new[0, self._check_cols].tolist()
            if max(map(abs, checks)) > plant._quick_threshold:
                half = len(checks) // 2
                front_bound, rear_bound = plant._threshold[0].tolist()
                if (
                    sum(map(abs, checks[:half])) > front_bound - _BOUND_MARGIN
                    or sum(map(abs, checks[half:])) > rear_bound - _BOUND_MARGIN
                ):
                    rate_limited, clamped = plant._rate_checks(out[:, : c.kp], new)
                    if clamped is not None:
                        self._fix_state_columns(clamped, out, new)
        # (_set_out, inline.)
        self._out = plant._out = reference._out = new
        if reference._base != c.r0 or plant._accel_col != self._plant_accel:
            self._set_out(new)  # pragma: no cover (the plant was stepped on its own)
        self._saturated, self._rate_limited = saturated, rate_limited
        row = new[0]
        # The reward as in step: squared terms, weighted, summed left to right.
        t = self._reward_col
        e, du_u, du = row[t : t + 3].tolist()
        w0, w1, w2 = self._weight_list
        e = e * e * w0
        du_u = du_u * du_u * w1
        du = du * du * w2
        row[t : t + 3] = (e, du_u, du)
        count = float(self.clipped_count[0]) + clipped
        self.clipped_count[0] = count
        row[self._fraction_col] = count / step
        row[self._time_col] = step * self.dt
        row[self._clipped_col] = clipped
        return e + du_u + du, False, bool(step >= self.max_steps)

    def _fix_state_columns(
        self, idx: NDArray[np.intp], inputs: NDArray[np.float64], new: NDArray[np.float64]
    ) -> None:
        # After the rate limit changed the state of the envs in idx, the
        # outputs that depend on it from [x', input row] (per-env products).
        c = self._cols
        x = new[idx, : c.ns]
        row = np.concatenate([x, inputs[idx, : c.k]], axis=1)
        shared = self._joint.shared
        if shared is not None:
            F = self._fix_maps[0]
        else:
            F = np.stack([self._fix_maps[i] for i in idx.tolist()])  # type: ignore[misc]
        values = np.matmul(row[:, None, :], F)[:, 0]
        dependent = self._state_columns
        new[idx[:, None], dependent] = values[:, dependent]
        new[idx, c.col["lateral_acceleration"]] = new[idx, self.plant._accel_col]

    def _step_sensors_and_belt(
        self,
        state_before: NDArray[np.float64],
        speed: NDArray[np.float64],
        signals: NDArray[np.float64],
        reward: NDArray[np.float64],
    ) -> NDArray[np.bool_]:
        # The nonlinear parts after the product: the belt (treadmill), the
        # speed profile, the sensor arm and the lateral driver, which set the
        # coming period's measurement, front command and observation.
        c, col, n = self._cols, self._cols.col, self.n_envs
        rows = self._out[:n]
        treadmill = self.treadmill
        if treadmill is not None:
            terminated = treadmill.step(state_before, speed, self.plant.state)
            if treadmill.any_off:
                penalty = treadmill.penalty(terminated, self.steps)
                rows[:, col["reward_off_belt"]] = penalty
                reward += penalty
            else:
                # (No env is off: the penalty is 0.0, and adding it turns a -0.0
                # reward into +0.0 as the full sum does.)
                rows[:, col["reward_off_belt"]] = 0.0
                reward += 0.0
            speeds = treadmill.speed_at(self.steps)
            if np.logical_or.reduce(speeds != self.speed):
                self._set_speeds(speeds, None)
        else:
            terminated = np.zeros(n, bool)
        measured, pose = self._measure(signals, None)
        o = c.obs
        rows[:, c.measured] = measured
        rows[:, o] = measured
        rows[:, col["yaw_rate_measured"]] = measured
        if treadmill is not None:
            assert pose is not None
            front_raw = treadmill.driver_command(signals, pose, self.speed)
            front = np.minimum(np.maximum(front_raw, -self.front_limit), self.front_limit)
            rows[:, c.ns] = front  # the plant's and the reference's command slots
            rows[:, c.r0 + 4] = front
            rows[:, o + 3] = front
            np.not_equal(front, front_raw, out=self._saturated_next[:, 0])
            rows[:, o + 4] = self.speed
        rows[:, o + 2] = (rows[:, o + 1] - measured) * self.inv_scale
        if treadmill is not None:
            treadmill.observe(self.obs, self.layout.slices, signals, pose, slice(None))
            treadmill.write_info(rows[:, c.info :], self._col, slice(None))
        return terminated

    def _spin_out(
        self, rows: NDArray[np.float64], speed: NDArray[np.float64], reward: NDArray[np.float64]
    ) -> NDArray[np.bool_]:
        # The sideslip check: info sideslip, spun and reward_spin; the penalty
        # is added to the reward in place. Returns where the car spun out.
        col = self._cols.col
        sideslip = np.arctan2(rows[:, col["lateral_velocity"]], speed)
        spun = np.abs(sideslip) > self._sideslip_limit
        left = np.maximum(self.max_steps - self.steps, 0)
        penalty = np.where(spun, -self.config.sideslip_penalty * left, 0.0)
        rows[:, col["sideslip"]] = sideslip
        rows[:, col["reward_spin"]] = penalty
        rows[:, col["spun"]] = spun
        reward += penalty
        return spun

    def _arm_rate(self, heading: NDArray[np.float64], mask: NDArray[np.bool_] | None) -> NDArray:
        # Yaw-rate estimate from the arm's measured heading.
        if mask is None:
            self._arm_state = sensor_arm.yaw_rate_step(self._arm_filter, self._arm_state, heading)
        else:
            old = self._arm_state
            self._arm_state = sensor_arm.YawRateState(
                heading=np.where(mask, heading, old.heading), rate=np.where(mask, 0.0, old.rate)
            )
        return self._arm_state.rate

    # ----------------------------------------------------------- output
    def observation(self) -> NDArray[np.float32]:
        """Return the observations, shape ``(n_envs, layout.size)``, float32 (a new array)."""
        return self.obs.astype(np.float32)

    def observation_single(self) -> NDArray[np.float32]:
        """Return the observation of env 0, shape ``(layout.size,)``, float32 (a new array)."""
        c = self._cols
        return self._out[0, c.obs : c.obs + c.obs_size].astype(np.float32)

    def info_batch(self) -> dict[str, NDArray]:
        """Return the info as per-env arrays (new arrays), without masks."""
        c = self._cols
        values = self._out[: self.n_envs, c.info : c.info + c.n_float + c.n_bool].T.copy()
        out: dict[str, NDArray] = {}
        for i, name in enumerate(c.info_names[: c.n_float]):
            out[name] = values[i]
        for i, name in enumerate(c.info_names[c.n_float :], c.n_float):
            out[name] = values[i] != 0.0
        out["saturated"] = self._saturated.copy()
        out["rate_limited"] = self._rate_limited.copy()
        return out

    def info_single(self, i: int = 0) -> dict[str, object]:
        """Return the info of env ``i``: Python scalars, 2-element arrays for the pairs."""
        c = self._cols
        row = self._out[i, c.info : c.info + c.n_float + c.n_bool].tolist()
        out: dict[str, object] = dict(zip(c.info_names, row, strict=True))
        for j in range(c.n_float, c.n_float + c.n_bool):
            out[c.info_names[j]] = row[j] != 0.0
        out["saturated"] = self._saturated[i].copy()
        out["rate_limited"] = self._rate_limited[i].copy()
        return out
