"""The batched yaw-tracking core shared by the single env and the vector env.

:class:`YawTrackingCore` runs ``n_envs`` episodes side by side. It composes
the simulators of :mod:`irs_gym.dynamics`, a :class:`~irs_gym.dynamics.Plant`
of the as-built cars and a :class:`~irs_gym.dynamics.reference.ReferenceModel`
of the nominal car, with the stages its configuration asks for, each with one
job (:mod:`irs_gym.envs.stages`):

- a **world** under the car (the treadmill: belt, position servo, pose on
  the belt, off-belt termination, speed profile);
- a **sensor** (the three-link arm: measured pose and yaw-rate estimate;
  without one the yaw rate is measured directly);
- a closed-loop **driver** (the treadmill's lateral-position driver; without
  one the driver's open-loop command is evaluated from the episode's stream);
- **rules** that end an episode (the sideslip limit).

One control period is :func:`irs_gym.envs.kernel.begin` (the commands),
:meth:`~irs_gym.dynamics.plant.Plant.advance` (the plant's period),
:meth:`~irs_gym.dynamics.reference.ReferenceModel.advance` (the reference's,
advanced the same way) and :func:`irs_gym.envs.kernel.finish` (the reward
and the info); the stages then run in that order, and
:func:`irs_gym.envs.kernel.observe` forms the observation, with stages or
without (``docs/architecture.md`` walks through one step). Last,
:func:`irs_gym.envs.kernel.bound` checks the observations against the
observation space (:func:`irs_gym.envs.bounds.observation_bounds`): an env
whose observation left it (a diverging car, or one driven far beyond the
bounds) terminates, with ``info["diverged"]``, and its observation is
clipped into the space. The single env is a core of
one env, the native vector env a core of N: the same code.

Randomness: counter-based (:mod:`irs_gym.envs.signals`). Each env has a
64-bit key and an episode number. The key is drawn once from the env's
generator (the single env's ``np_random``, the vector env's per-env
generators) at the first reset after that generator was set, that is after
``reset(seed=...)``, and the episode number starts at 0 there; every later
reset of the env adds 1. The episode's speed, as-built car, driver maneuver,
target path and sensor noise are then functions of ``(key, episode, step)``,
each from its own stream, so changing one option (e.g. adding noise) does not
change the others' draws for the same seed, and a vector env of N equals N
single envs to the bit. A reset draws nothing else and precomputes nothing:
the compiled period evaluates the step's signals.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from irs_gym.dynamics import random_stream
from irs_gym.dynamics.compiled import BindsKernels, bind
from irs_gym.dynamics.plant import Plant
from irs_gym.dynamics.random_stream import Streams
from irs_gym.dynamics.reference import ReferenceModel
from irs_gym.envs import kernel, signals
from irs_gym.envs.bounds import observation_bounds, yaw_rate_scale
from irs_gym.envs.config import YawTrackingConfig
from irs_gym.envs.info import InfoLayout, entry_major
from irs_gym.envs.lateral_driver import PATH_ROW
from irs_gym.envs.stages import ArmSensor, SideslipRule, Stages
from irs_gym.observation import SIGNALS, ObservationLayout
from irs_gym.validation import ParameterError, check_size

__all__ = [
    "DIVERGED_PENALTY",
    "YawTrackingCore",
    "build_stages",
]

MAX_ENVS = 65536
"""Most envs one core (a native vector env) simulates; more raise before allocating."""

DIVERGED_PENALTY = 10.0
"""Reward per control step left [-] on the step an episode diverges (``reward_diverged``):
as the sideslip rule's default ``sideslip_penalty``, ending an episode early never pays for
a policy whose tracking cost is below 10 per step."""

_KEY_BOUND = 2**63
"""Keys are drawn from ``[0, 2**63)``."""


def build_stages(config: YawTrackingConfig, n_envs: int) -> Stages:
    """Build the stages a configuration asks for.

    Parameters
    ----------
    config : YawTrackingConfig
        The env configuration.
    n_envs : int
        Batch size.

    Returns
    -------
    Stages
        World and driver with ``config.treadmill``, the arm sensor with
        ``config.sensor.arm``, the sideslip rule with ``config.sideslip_limit``.
    """
    stages = Stages()
    if config.treadmill is not None:
        # (imported here: the treadmill subpackage's env is built on this core)
        from irs_gym.envs.treadmill.stage import LateralDriver, TreadmillWorld

        stages.world = TreadmillWorld(config, n_envs)
        stages.driver = LateralDriver(config, n_envs, stages.world)
    if config.sensor.arm is not None:
        stages.sensor = ArmSensor(config, n_envs)
    if config.sideslip_limit is not None and math.isfinite(config.sideslip_limit):
        stages.rules = (SideslipRule(config.sideslip_limit, config.sideslip_penalty),)
    return stages


class YawTrackingCore(BindsKernels):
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
    stages : Stages
        The world, sensor, driver and rules the configuration asks for.
    rngs : list of numpy.random.Generator
        One generator per env, set by the env classes before :meth:`reset`
        (a generator not seen before gives the env a new key, drawn from it,
        and restarts its episode count).
    steps : ndarray of int, shape (n_envs,)
        Control steps taken in each episode.
    nominal_speed : ndarray, shape (n_envs,)
        Each episode's speed at t = 0 [m/s].
    streams : Streams
        The envs' random-stream keys and episode numbers, the driver's
        program and its per-env parameters (:mod:`irs_gym.envs.signals`).
    """

    def __init__(
        self,
        config: YawTrackingConfig,
        n_envs: int,
        max_episode_steps: int | None = None,
        keep_traces: int = 0,
    ) -> None:
        n = self.n_envs = check_size(n_envs, "num_envs", MAX_ENVS)
        self.config = config
        self.dt = config.control_period
        self.horizon = config.max_episode_steps
        self.max_steps = self.horizon if max_episode_steps is None else int(max_episode_steps)
        if self.max_steps < 1:
            raise ParameterError(f"max_episode_steps must be >= 1, got {max_episode_steps!r}")
        speed0 = config.speed_range[0]
        chain = config.chain
        self.plant = Plant(
            [config.plant_vehicle] * n,
            speed0,
            chain,
            config.substeps,
            max_delay=config.randomize.longest_delay(config.plant_vehicle),
        )
        self.reference = ReferenceModel(
            [config.vehicle] * n,
            speed0,
            config.reference,
            plant_step=chain.plant_step,
            substeps=config.substeps,
            delay=chain.delay,
        )
        self.stages: Stages = build_stages(config, n)
        self.layout = ObservationLayout(
            delay_history=self.reference.history,
            history=config.history,
            treadmill=self.stages.world is not None,
        )
        front = config.plant_vehicle.front_steer
        nominal_rear = config.vehicle.rear_steer
        assert front is not None and nominal_rear is not None  # noqa: PT018 (validated by config)
        self.rear_scale = nominal_rear.command_limit  # [V] per unit action
        self.front_limit = front.command_limit if chain.saturation else math.inf
        self.rngs: list[np.random.Generator | None] = [None] * n
        self.noise_std = config.sensor.yaw_rate_noise
        info = InfoLayout.build(self.stages.info_names, self.stages.info_bools)
        self.info_names, self.info_columns = info.names, info.columns
        self._pair_columns = info.pair_columns
        self._float_items, self._bool_items = info.float_items, info.bool_items
        self._single_items = info.single_items
        self._sensed = self.stages.sensor is not None
        self._open_loop = self.stages.driver is None
        self.stages.bind(self.info_columns)
        self._staged = self.stages.active
        self.streams = self._streams(n)
        self._keyed: list[np.random.Generator | None] = [None] * n
        rw = config.reward
        slices = self.layout.slices
        histories = tuple(
            (slices[name].start, slices[name].stop - slices[name].start)
            for name in ("rear_cmd_history", "front_cmd_history", "yaw_rate_history")
        )
        (r0, nr), (f0, nf), (y0, ny) = histories
        self.options = kernel.KernelOptions.build(
            rear_history=r0, n_rear=nr, front_history=f0, n_front=nf, yaw_history=y0, n_yaw=ny,
            rear_scale=self.rear_scale, noise_std=self.noise_std,
            w_track=-1.0 / rw.error_scale**2, w_effort=-rw.effort_weight,
            w_rate=-rw.rate_weight, dt=self.dt, front_limit=self.front_limit,
        )  # fmt: skip
        self.scalars = np.zeros((n, len(kernel.SCALARS)))
        self.steps = np.zeros(n, np.int64)
        self.obs = np.zeros((n, self.layout.size))
        self.info = entry_major(len(self.info_names), n)  # one row per entry
        self._info_shared = False  # info_batch handed out views of self.info (see _own_info)
        self.reward = np.zeros(n)
        self._commands = np.zeros((n, 2))
        self._fronts = np.zeros(n)
        self.arrays = self._env_arrays()
        self.nominal_speed = np.full(n, speed0)
        self._all = np.arange(n, dtype=np.int64)
        self._action = np.zeros(1)
        self._set_speeds(np.full(n, speed0), None)
        self.keep_traces = int(keep_traces)
        if self.keep_traces:
            # yaw_rate, yaw_rate_ref, front_cmd, rear_cmd; newest last.
            self.traces = np.full((n, 4, self.keep_traces), np.nan)
        self.observation_bounds = observation_bounds(
            config, self.layout, self.stages.observation_bounds(), self.front_limit, self.rear_scale
        )
        # The bounds as float64 (2, size), for the compiled check after each period
        # (kernel.bound), and the info row of its flag.
        self._limits = np.array(self.observation_bounds, np.float64)
        self._diverged = self.info_columns["diverged"]
        self._reward_diverged = self.info_columns["reward_diverged"]
        # The kernels, compiled once for this core's argument types (dynamics.compiled).
        # They take the plant's outputs and the reference's output array, not
        # the whole records: a call unboxes every array it is passed.
        plant, ref, opt = self.plant.outputs, self.reference.arrays.output, self.options
        self._plant_outputs, self._ref_output = plant, ref
        self._begin = bind(kernel.begin, np.zeros(n), self.arrays, plant, opt)
        self._finish = bind(kernel.finish, self.arrays, plant, ref, opt)
        self._observe_kernel = bind(
            kernel.observe, self._all, self.arrays, plant, ref, self.streams, opt, self._sensed,
            True, self._limits, True,
        )  # fmt: skip
        self._bound = bind(kernel.bound, self.obs, self._limits, self.info)
        self._fronts_kernel = None
        if self._open_loop:
            self._fronts_kernel = bind(
                signals.open_loop_fronts, self._all, self.steps, self.dt, self.streams,
                self.scalars, kernel.SCALARS.front_raw,
            )  # fmt: skip

    def _streams(self, n: int) -> Streams:
        # The driver's program (a stage's driver: none) and the world's path.
        if self.stages.driver is not None:
            program = signals.DriverProgram(np.array([signals.FIXED, signals.STEP, 0.0, 0.0]), 3)
        else:
            program = signals.driver_program(self.config.driver)
        self._table_driver = program.driver
        self._drawn = int(program.spec[0]) in (signals.DRAW_MULTISINE, signals.DRAW_RANDOM)
        # The order the open-loop driver evaluates the envs in after a period: grouped by
        # driver kind where the envs draw theirs (the kind's branch then mostly predicted;
        # each env's command is its own, so any order gives the same commands).
        self._mixed_kinds = int(program.spec[0]) == signals.DRAW_RANDOM and n > 1
        self._driver_order = np.arange(n, dtype=np.int64)
        params = np.zeros((n, program.width))
        if int(program.spec[0]) == signals.FIXED:
            params[:] = program.spec[1:]
        else:
            params[:, 0] = signals.TABLE
        table = np.zeros((1, 1))
        if program.driver is not None:
            steps = self.horizon + 2  # the episode, its reset and the autoreset step
            if program.driver.randomized:
                table = np.zeros((n, steps))
            else:
                table = signals.table_commands(program.driver, None, steps, self.dt)[None, :]
        world = self.stages.world
        path = world.path_program if world is not None else np.zeros(len(PATH_ROW))
        return Streams(
            keys=np.zeros(n, np.uint64),
            episodes=np.zeros(n, np.int64),
            spec=program.spec,
            params=params,
            cursor=np.zeros((n, program.cursor_columns)),
            path=path,
            table=table,
        )

    # ------------------------------------------------------------ properties
    @property
    def speed(self) -> NDArray[np.float64]:
        """Forward speed of the coming control period [m/s], shape (n_envs,) (a view)."""
        return self.scalars[:, kernel.SCALARS.speed]

    @property
    def scale(self) -> NDArray[np.float64]:
        """``yaw_rate_scale`` at the coming period's reference speed [rad/s] (a view)."""
        return self.scalars[:, kernel.SCALARS.scale]

    @property
    def front(self) -> NDArray[np.float64]:
        """Saturated front command of the coming period [V], shape (n_envs,) (a view)."""
        return self.scalars[:, kernel.SCALARS.front]

    @property
    def yaw_rate_measured(self) -> NDArray[np.float64]:
        """Current measured yaw rate [rad/s], shape (n_envs,) (a view)."""
        return self.obs[:, SIGNALS.yaw_rate]

    @property
    def period_start(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray]:
        """Lateral velocity [m/s], yaw angle [rad] and speed [m/s] at the last period's start."""
        s, col = self.scalars, kernel.SCALARS
        return s[:, col.v_start], s[:, col.psi_start], s[:, col.period_speed]

    # ------------------------------------------------------------ reset
    def reset(self, envs: Sequence[int] | NDArray[np.intp]) -> None:
        """Start a new episode in the listed envs.

        Parameters
        ----------
        envs : sequence of int
            Env indices, distinct; each must have its generator in ``rngs``.
        """
        envs = [int(i) for i in envs]
        if not envs:
            return
        self._own_info(fresh=False)
        cfg = self.config
        st = self.streams
        keys, episodes = st.keys, st.episodes
        for i in envs:
            rng = self.rngs[i]
            if rng is None:
                raise ParameterError(f"env {i} has no random generator; reset it with a seed")
            if rng is self._keyed[i]:
                episodes[i] += 1
            else:  # a new generator (a seeded reset): a new key, episode 0
                keys[i] = rng.integers(0, _KEY_BOUND)
                episodes[i] = 0
                self._keyed[i] = rng
        rows = np.array(envs, np.int64)
        mask = np.zeros(self.n_envs, bool)
        mask[rows] = True
        speeds = self.speed.copy()
        if isinstance(cfg.speed, tuple):
            u = np.empty((rows.size, 1))
            random_stream.uniforms(keys, episodes, rows, random_stream.STREAM_SPEED, 0, u)
            low, high = cfg.speed
            speeds[rows] = low + (high - low) * u[:, 0]
        else:
            speeds[rows] = cfg.speed
        if self.stages.world is not None:
            speeds[rows] = self.stages.world.start_speed(speeds[rows])
        if cfg.randomize.active:
            step = cfg.chain.plant_step
            vehicles = [
                cfg.randomize.sample(
                    cfg.plant_vehicle,
                    random_stream.UniformStream(keys, episodes, i),
                    step,
                    max_speed=cfg.speed_range[1],
                )
                for i in envs
            ]
            self.plant.set_vehicles(envs, vehicles)
        signals.start_episodes(rows, st)
        if self._drawn:
            signals.draw_drivers(rows, st)
        if self._mixed_kinds:  # (a stable radix sort of the small kind codes)
            self._driver_order = np.argsort(st.params[:, 0].astype(np.int8), kind="stable")
        if self._table_driver is not None and self._table_driver.randomized:
            for i in envs:
                seed = int(random_stream.bits(keys[i], episodes[i], random_stream.STREAM_TABLE, 0))
                st.table[i] = signals.table_commands(
                    self._table_driver, np.random.default_rng(seed), st.table.shape[1], self.dt
                )
        self.nominal_speed[rows] = speeds[rows]
        self.plant.reset(mask)
        self.reference.reset(mask)
        self.scalars[rows] = 0.0
        self.obs[rows] = 0.0
        self.info[:, rows] = 0.0
        self.steps[rows] = 0
        self._set_speeds(speeds, mask)
        if self.keep_traces:
            self.traces[rows] = np.nan
        self.stages.reset(self, mask)
        self._observe(rows, histories=False)
        info = self.info
        info[self.info_columns["yaw_rate_scale"], rows] = self.scale[rows]
        info[self.info_columns["speed"], rows] = self.speed[rows]

    def set_speeds(self, speeds: NDArray[np.float64]) -> None:
        """Set the forward speed of the coming period of every env [m/s] (a speed profile).

        Parameters
        ----------
        speeds : ndarray, shape (n_envs,)
            New speeds [m/s]; envs whose speed is unchanged keep their parameters.
        """
        if np.logical_or.reduce(speeds != self.speed):
            self._set_speeds(speeds, None)

    def _set_speeds(self, speeds: NDArray[np.float64], mask: NDArray[np.bool_] | None) -> None:
        # Speed of the coming period into the plant, the reference and the
        # scale: for the envs in mask (a reset), or for every env whose speed
        # changed (mask None).
        update = speeds != self.speed if mask is None else mask
        self.plant.set_speeds(speeds, update)
        self.reference.set_speeds(speeds, update)
        envs = np.flatnonzero(update)
        if envs.size:
            # yaw_rate_scale once per distinct speed (the envs of a batch share few).
            cfg = self.config
            new, which = np.unique(speeds[envs], return_inverse=True)
            scale = np.array([yaw_rate_scale(cfg.vehicle, u, cfg.reference) for u in new.tolist()])[
                which
            ]
            col = kernel.SCALARS
            self.scalars[envs, col.speed] = speeds[envs]
            self.scalars[envs, col.scale] = scale
            self.scalars[envs, col.inv_scale] = 1.0 / scale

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
            A stage's rule ended the episode, or its observation left the
            observation space (``info["diverged"]``; the observation clipped).
        truncated : ndarray of bool, shape (n_envs,)
        """
        terminated = self._period(
            np.ascontiguousarray(actions, dtype=np.float64).reshape(self.n_envs)
        )
        if terminated is None:
            terminated = np.zeros(self.n_envs, bool)
        return self.reward.copy(), terminated, self.steps >= self.max_steps

    def step_single(self, action: float) -> tuple[float, bool, bool]:
        """Advance the one env of a batch of one by one control period (:meth:`step`).

        Parameters
        ----------
        action : float
            Normalized rear command; must be finite (the env checks).

        Returns
        -------
        reward : float
        terminated : bool
        truncated : bool
        """
        self._action[0] = action
        terminated = self._period(self._action)
        done = terminated is not None and bool(terminated[0])
        return float(self.reward[0]), done, int(self.steps[0]) >= self.max_steps

    def _period(self, actions: NDArray[np.float64]) -> NDArray[np.bool_] | None:
        # One control period: commands, the plant's and the reference's
        # periods, reward and info; then the stages and the observation.
        # Returns the terminated flags (None: no stage can terminate and no
        # observation left the observation space).
        self._own_info(fresh=True)
        self._begin(actions, self.arrays, self._plant_outputs, self.options)
        self.plant.advance(self._commands)
        self.reference.advance(self._fronts)
        self._finish(self.arrays, self._plant_outputs, self._ref_output, self.options)
        terminated = None
        if self._staged:
            terminated = np.zeros(self.n_envs, bool)
            self.stages.after_period(self, terminated)
        if self._observe(self._all, histories=True):
            # (rare) an observation left the space: clipped into it, and its episode ends
            diverged = self.info[self._diverged] != 0.0
            terminated = diverged if terminated is None else terminated | diverged
            # Ending by divergence never pays: each step left of episode_length costs the penalty.
            penalty = -DIVERGED_PENALTY * (self.horizon - self.steps[diverged])
            self.reward[diverged] += penalty
            self.info[self._reward_diverged, diverged] = penalty
        if self.keep_traces:
            self._record_traces()
        return terminated

    def _env_arrays(self) -> kernel.EnvArrays:
        # The record of the core's arrays the kernels take (built again when
        # the info array is replaced).
        return kernel.EnvArrays(
            self.scalars, self.steps, self.obs, self.info, self.reward, self._commands,
            self._fronts,
        )  # fmt: skip

    def _own_info(self, fresh: bool) -> None:
        # After info_batch handed out views of the info array, the next write
        # goes to a new one, so the dicts a caller keeps never change. A period
        # writes every entry of every env (fresh: the new array starts unset;
        # tests/envs/test_info_handout.py checks it for every stage); a reset
        # writes only its envs' entries, so it starts from a copy.
        if not self._info_shared:
            return
        old = self.info
        self.info = entry_major(old.shape[0], self.n_envs, fill=False)
        if not fresh:
            self.info[:] = old
        self.arrays = self._env_arrays()
        self._info_shared = False

    def _observe(self, rows: NDArray[np.int64], histories: bool) -> int:
        # The one place the observation is made: the stages' measurement and
        # driver command, the compiled observation, the stages' entries; after
        # a period (histories) also the bounds check of every env (kernel.bound,
        # inside the observation's kernel when no stage writes entries after it).
        # Returns the number of envs whose observation left the space (0 at reset).
        staged = self._staged
        if staged:
            self.stages.sense_and_drive(self, rows, reset=not histories)
        if self._open_loop:
            self._fronts_kernel(
                self._driver_order if histories else rows, self.steps, self.dt, self.streams,
                self.scalars, kernel.SCALARS.front_raw,
            )  # fmt: skip
        flagged = self._observe_kernel(
            rows, self.arrays, self._plant_outputs, self._ref_output, self.streams,
            self.options, self._sensed, histories, self._limits, histories and not staged,
        )  # fmt: skip
        if staged:
            self.stages.write_observation(self, rows)
            if histories:
                flagged = self._bound(self.obs, self._limits, self.info)
        return flagged

    def _record_traces(self) -> None:
        tr = self.traces
        col = self.info_columns
        tr[:, :, :-1] = tr[:, :, 1:]
        for j, name in enumerate(("yaw_rate", "yaw_rate_ref", "front_cmd", "rear_cmd")):
            tr[:, j, -1] = self.info[col[name]]

    # ----------------------------------------------------------- output
    def observation(self) -> NDArray[np.float32]:
        """Return the observations, shape ``(n_envs, layout.size)``, float32 (a new array)."""
        return self.obs.astype(np.float32)

    def observation_single(self) -> NDArray[np.float32]:
        """Return the observation of env 0, shape ``(layout.size,)``, float32 (a new array)."""
        return self.obs[0].astype(np.float32)

    def info_batch(self) -> dict[str, NDArray]:
        """Return the info as per-env arrays, without masks.

        The float entries are views of the core's info array, which the core
        never writes again: its next period or reset writes a new one. So the
        arrays are the caller's, as copies would be, without the copy.
        """
        values = self.info
        self._info_shared = True
        rows = list(values)  # (row views)
        out: dict[str, NDArray] = {name: rows[j] for name, j in self._float_items}
        for name, j in self._bool_items:
            out[name] = rows[j] != 0.0
        c = self._pair_columns  # (front, rear) rows as (n_envs, 2) transposes, views if adjacent
        sat = values[c[0] : c[0] + 2] if c[1] == c[0] + 1 else values[[c[0], c[1]]]
        rate = values[c[2] : c[2] + 2] if c[3] == c[2] + 1 else values[[c[2], c[3]]]
        out["saturated"], out["rate_limited"] = sat.T != 0.0, rate.T
        return out

    def info_single(self, i: int = 0) -> dict[str, object]:
        """Return the info of env ``i``: Python scalars, 2-element arrays for the pairs."""
        values = self.info[:, i].tolist()
        out: dict[str, object] = {}
        for name, j, flag in self._single_items:  # (a loop: no comprehension frame per step)
            out[name] = values[j] != 0.0 if flag else values[j]
        c = self._pair_columns
        out["saturated"] = np.array([values[c[0]] != 0.0, values[c[1]] != 0.0])
        out["rate_limited"] = np.array([values[c[2]], values[c[3]]])
        return out
