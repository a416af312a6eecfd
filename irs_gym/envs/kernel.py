"""The compiled steps of the yaw-tracking envs, around the plant's period.

A control period of :class:`~irs_gym.envs.core.YawTrackingCore` is three
compiled calls: :func:`begin` turns the actions into the period's commands,
the plant runs the period (:meth:`irs_gym.dynamics.Plant.advance`), and
:func:`finish` runs the reference model
(:func:`irs_gym.dynamics.reference.advance_env`) and writes the reward terms
and the info of the period. :func:`observe` then forms the next observation:
the measured yaw rate (the true one, or a sensor stage's estimate, plus the
episode's noise), the coming period's front command (the open-loop driver's
signal, or a driver stage's command, saturated at the front limit), the
scaled error and the histories; envs without stages observe inside
:func:`finish`.

Columns of the per-env float array ``env`` are the constants below; the
``layout`` array gives the observation's history offsets and the
``options`` arrays the scalars (:class:`KernelOptions` builds them).

Each kernel's per-env work is written out in its own loop: a compiled helper
called per env with array arguments (inlined by numba or not) leaves
reference-count updates of those arrays in the loop, atomic calls that cost
more than the env's arithmetic (at 1024 envs ``observe`` took 80 us with
its per-env helper, 18 us without).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import NDArray

from irs_gym.dynamics import reference
from irs_gym.envs.signals import STREAM_NOISE, Streams, front_at, normal

__all__ = [
    "ENV_COLUMNS",
    "INFO_BASE",
    "KernelOptions",
    "begin",
    "finish",
    "observe",
]

# Per-env float columns.
U_PREV = 0  # the last clipped action [-]
CLIPPED = 1  # clipped actions this episode
SCALE = 2  # yaw_rate_scale of the coming period [rad/s]
INV_SCALE = 3  # its inverse
SPEED = 4  # forward speed of the coming period [m/s]
FRONT = 5  # saturated front command of the coming period [V]
FRONT_SATURATED = 6  # 1.0 where that command was saturated
MEASURED_BASE = 7  # a sensor stage's yaw-rate estimate before noise [rad/s]
FRONT_RAW = 8  # a driver stage's front command before saturation [V]
REF_YAW = 9  # reference yaw rate at the period's end [rad/s]
PERIOD_SCALE = 10  # yaw_rate_scale of the period just simulated [rad/s]
PERIOD_SPEED = 11  # forward speed of the period just simulated [m/s]
V_START = 12  # lateral velocity at the period's start [m/s]
PSI_START = 13  # yaw angle at the period's start [rad]
ACTION = 14  # the period's clipped action [-]
ACTION_CLIPPED = 15  # 1.0 where the action was clipped
ENV_COLUMNS = 16
"""Columns of the per-env float array."""

INFO_BASE: tuple[str, ...] = (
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
    "action_clipped",
    "front_saturated",
    "rear_saturated",
    "front_rate_limited",
    "rear_rate_limited",
)
"""The info columns every env writes, in order (stages append theirs)."""

(
    _TIME, _V, _R, _PSI, _Y, _FRONT_ANGLE, _REAR_ANGLE, _ACCEL, _MEASURED, _REF, _SCALE,
    _ERROR, _FRONT_CMD, _REAR_CMD, _SPEED, _FRACTION, _R_TRACK, _R_EFFORT, _R_RATE, _CLIPPED,
    _SAT_F, _SAT_R, _RL_F, _RL_R,
) = range(len(INFO_BASE))  # fmt: skip

# options_i: plant steps per period, reference delay, observation offsets.
(
    _SUBSTEPS, _REF_DELAY, _REAR_HIST, _N_REAR, _FRONT_HIST, _N_FRONT, _YAW_HIST, _N_YAW,
    _N_OPTIONS_I,
) = range(9)  # fmt: skip
# options_f.
_REAR_SCALE, _NOISE_STD, _W_TRACK, _W_EFFORT, _W_RATE, _DT, _FRONT_LIMIT, _N_OPTIONS_F = range(8)


@dataclass(frozen=True)
class KernelOptions:
    """The scalar settings of the kernels (:func:`begin`, :func:`finish`, :func:`observe`).

    Attributes
    ----------
    ints : ndarray of int64
        Plant options, the reference delay, the observation's history offsets.
    floats : ndarray of float64
        Plant step, tire shape, rear scale, noise, reward weights, period,
        front limit.
    """

    ints: NDArray[np.int64]
    floats: NDArray[np.float64]

    @classmethod
    def build(
        cls,
        substeps: int,
        reference_delay: int,
        histories: tuple[tuple[int, int], tuple[int, int], tuple[int, int]],
        rear_scale: float,
        noise_std: float,
        weights: tuple[float, float, float],
        control_period: float,
        front_limit: float,
    ) -> KernelOptions:
        """Pack the settings.

        Parameters
        ----------
        substeps : int
            Plant steps per period.
        reference_delay : int
            The reference model's delay [plant steps].
        histories : tuple of 3 (start, length)
            Offsets of ``rear_cmd_history``, ``front_cmd_history`` and
            ``yaw_rate_history`` in the observation.
        rear_scale : float
            Rear command per unit action [V].
        noise_std : float
            Yaw-rate noise standard deviation [rad/s].
        weights : tuple of 3 float
            Negated reward weights of ``e^2``, ``u^2`` and ``du^2``.
        control_period : float
            [s].
        front_limit : float
            Front command limit of a driver stage's command [V] (``inf``: none).

        Returns
        -------
        KernelOptions
        """
        ints = np.zeros(_N_OPTIONS_I, np.int64)
        (r0, nr), (f0, nf), (y0, ny) = histories
        ints[:] = (substeps, reference_delay, r0, nr, f0, nf, y0, ny)
        floats = np.zeros(_N_OPTIONS_F)
        floats[[_REAR_SCALE, _NOISE_STD, _DT, _FRONT_LIMIT]] = (
            rear_scale, noise_std, control_period, front_limit,
        )  # fmt: skip
        floats[[_W_TRACK, _W_EFFORT, _W_RATE]] = weights
        ints.flags.writeable = floats.flags.writeable = False
        return cls(ints=ints, floats=floats)


@numba.njit(cache=True)
def begin(actions: NDArray, env: NDArray, commands: NDArray, p_state: NDArray, of: NDArray) -> None:
    """Turn every env's action into the period's commands (front from the last observation).

    Parameters
    ----------
    actions : ndarray, shape (n_envs,)
        Normalized rear commands, finite; clipped to [-1, 1].
    env : ndarray, shape (n_envs, ENV_COLUMNS)
        Per-env floats: ``ACTION``, ``ACTION_CLIPPED``, ``V_START`` and
        ``PSI_START`` are written.
    commands : ndarray, shape (n_envs, 2)
        Out: front and rear commands [V].
    p_state : ndarray, shape (n_envs, 8)
        The plant's state at the period's start.
    of : ndarray
        :class:`KernelOptions` ``floats``.
    """
    for e in range(actions.shape[0]):
        action = actions[e]
        u = min(max(action, -1.0), 1.0)
        env[e, ACTION] = u
        env[e, ACTION_CLIPPED] = 1.0 if u != action else 0.0
        env[e, V_START] = p_state[e, 0]
        env[e, PSI_START] = p_state[e, 2]
        commands[e, 0] = env[e, FRONT]
        commands[e, 1] = u * of[_REAR_SCALE]


@numba.njit(cache=True)
def finish(
    envs: NDArray,
    env: NDArray,
    steps: NDArray,
    obs: NDArray,
    info: NDArray,
    reward: NDArray,
    p_state: NDArray,
    p_history: NDArray,
    p_flags: NDArray,
    p_readouts: NDArray,
    r_state: NDArray,
    r_history: NDArray,
    r_table: NDArray,
    r_rows: NDArray,
    streams: Streams,
    oi: NDArray,
    of: NDArray,
    observe_now: bool,
) -> None:
    """Finish every env's period after the plant's; with ``observe_now`` also observe.

    Per env: the reference model's period
    (:func:`irs_gym.dynamics.reference.advance_env`), the reward terms, the
    step count and the info entries of :data:`INFO_BASE`.

    Parameters
    ----------
    envs : ndarray of int64, shape (n_envs,)
        ``0 .. n_envs - 1``: the envs :func:`observe` forms the observation of.
    env : ndarray, shape (n_envs, ENV_COLUMNS)
        Per-env floats (module constants).
    steps : ndarray of int64, shape (n_envs,)
        Control steps taken; incremented.
    obs, info, reward : ndarray
        Observations (n_envs, size), info entries (>= len(INFO_BASE), n_envs),
        rewards (n_envs,); written.
    p_state, p_history, p_flags, p_readouts : ndarray
        The plant's arrays after its period (:class:`irs_gym.dynamics.plant.PlantArrays`).
    r_state, r_history, r_table, r_rows : ndarray
        The reference model's arrays (:class:`irs_gym.dynamics.reference.ReferenceArrays`).
    streams : Streams
        The episodes' random streams and driver (:mod:`irs_gym.envs.signals`).
    oi, of : ndarray
        :class:`KernelOptions` ``ints`` and ``floats``.
    observe_now : bool
        Form the next observation too, with :func:`observe` (no stage runs in between).
    """
    w_track, w_effort, w_rate, dt = of[_W_TRACK], of[_W_EFFORT], of[_W_RATE], of[_DT]
    for e in range(env.shape[0]):
        r_ref = reference.advance_env(e, r_state, r_history, env[e, FRONT], r_table, r_rows[e])
        env[e, REF_YAW] = r_ref
        u = env[e, ACTION]
        error = (p_state[e, 1] - r_ref) * env[e, INV_SCALE]
        du = u - env[e, U_PREV]
        track = error * error * w_track
        effort = u * u * w_effort
        rate = du * du * w_rate
        reward[e] = track + effort + rate
        k = steps[e] + 1
        steps[e] = k
        clipped = env[e, ACTION_CLIPPED]
        count = env[e, CLIPPED] + clipped
        env[e, CLIPPED] = count
        env[e, U_PREV] = u
        env[e, PERIOD_SCALE] = env[e, SCALE]
        env[e, PERIOD_SPEED] = env[e, SPEED]
        info[_TIME, e] = k * dt
        info[_V, e], info[_R, e] = p_state[e, 0], p_state[e, 1]
        info[_PSI, e], info[_Y, e] = p_state[e, 2], p_state[e, 3]
        info[_FRONT_ANGLE, e], info[_REAR_ANGLE, e] = p_state[e, 4], p_state[e, 6]
        info[_ACCEL, e] = p_readouts[e, 0]
        info[_REF, e] = r_ref
        info[_SCALE, e] = env[e, SCALE]
        info[_ERROR, e] = error
        info[_FRONT_CMD, e] = p_history[e, 0, 0]
        info[_REAR_CMD, e] = p_history[e, 0, 1]
        info[_SPEED, e] = env[e, SPEED]
        info[_FRACTION, e] = count / k
        info[_R_TRACK, e], info[_R_EFFORT, e], info[_R_RATE, e] = track, effort, rate
        info[_CLIPPED, e] = clipped
        info[_SAT_F, e] = env[e, FRONT_SATURATED]
        info[_SAT_R, e] = p_flags[e, 1]
        info[_RL_F, e], info[_RL_R, e] = p_flags[e, 2], p_flags[e, 3]
    if observe_now:
        no_stage = not observe_now  # (a bool variable: the one compiled observe serves both)
        observe(
            envs, env, steps, obs, info, p_state, p_history, streams, oi, of, no_stage,
            no_stage, observe_now,
        )  # fmt: skip


@numba.njit(cache=True)
def observe(
    envs: NDArray,
    env: NDArray,
    steps: NDArray,
    obs: NDArray,
    info: NDArray,
    p_state: NDArray,
    p_history: NDArray,
    streams: Streams,
    oi: NDArray,
    of: NDArray,
    sensor_stage: bool,
    driver_stage: bool,
    histories: bool,
) -> None:
    """Form the observation of the listed envs (after a period, or at reset).

    Parameters
    ----------
    envs : ndarray of int64
        Env indices.
    env, steps, obs, info, p_state, p_history, streams, oi, of
        As in :func:`finish`.
    sensor_stage : bool
        The measured yaw rate before noise is ``env[:, MEASURED_BASE]`` (a
        sensor stage wrote it), not the true yaw rate.
    driver_stage : bool
        The coming front command is ``env[:, FRONT_RAW]`` (a driver stage
        wrote it), not the open-loop driver's command (either is saturated here).
    histories : bool
        Move the observation histories on (False at reset, where they are zero).
    """
    noise_std, limit, dt = of[_NOISE_STD], of[_FRONT_LIMIT], of[_DT]
    keys, episodes = streams.keys, streams.episodes
    for i in range(envs.shape[0]):
        e = envs[i]
        k = steps[e]
        measured = env[e, MEASURED_BASE] if sensor_stage else p_state[e, 1]
        if noise_std > 0.0:
            measured = measured + noise_std * normal(keys[e], episodes[e], STREAM_NOISE, k)
        raw = env[e, FRONT_RAW] if driver_stage else front_at(streams, e, k, k * dt)
        front = min(max(raw, -limit), limit)
        env[e, FRONT_SATURATED] = 1.0 if front != raw else 0.0
        if histories:
            # rear command, front command, yaw rate: each moves one step on, newest first.
            for h in range(3):
                start, length = oi[_REAR_HIST + 2 * h], oi[_N_REAR + 2 * h]
                if length > 0:
                    newest = obs[e, 0] if h == 2 else p_history[e, 0, 1 - h]
                    for q in range(start + length - 1, start, -1):
                        obs[e, q] = obs[e, q - 1]
                    obs[e, start] = newest
        r_ref = env[e, REF_YAW]
        obs[e, 0] = measured
        obs[e, 1] = r_ref
        obs[e, 2] = (r_ref - measured) * env[e, INV_SCALE]
        obs[e, 3] = front
        obs[e, 4] = env[e, SPEED]
        env[e, FRONT] = front
        info[_MEASURED, e] = measured
