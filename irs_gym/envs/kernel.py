"""The compiled steps of the yaw-tracking envs, around the plant's and the reference's periods.

A control period of :class:`~irs_gym.envs.core.YawTrackingCore` is four
compiled calls: :func:`begin` turns the actions into the period's commands,
the plant runs its period (:meth:`irs_gym.dynamics.Plant.advance`), the
reference model its own (:meth:`irs_gym.dynamics.reference.ReferenceModel.advance`),
and :func:`finish` writes the reward terms and the info of the period. After
the stages (if any), :func:`observe` forms the next observation: the
measured yaw rate (the true one, or a sensor stage's estimate, plus the
episode's noise), the coming period's front command (the open-loop driver's,
evaluated from the episode's stream, or a driver stage's, saturated at the
front limit), the scaled error and the histories. Once the stages have
written their entries too, :func:`bound` flags (``diverged``) and clips
into the observation space every observation that left it.

Records, not positional arrays: the kernels take the env's arrays as one
:class:`EnvArrays`, the plant's as its
:class:`~irs_gym.dynamics.period.PlantOutputs` (what the envs read of it),
the reference's yaw rates as its ``output`` array, the random streams as
:class:`~irs_gym.dynamics.random_stream.Streams` and the settings as
:class:`KernelOptions`. Their columns have names: :data:`SCALARS` (the
per-env floats), :data:`INFO` (the info entries every env writes),
:data:`OPTION_INTS` and :data:`OPTION_FLOATS`, and the plant's layouts of
:mod:`irs_gym.dynamics.layout`.

Each kernel's per-env work is one loop over the envs. The kernels compile
without numba's runtime (:func:`irs_gym.dynamics.compiled.jit`), so no array
is reference-counted in those loops.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from irs_gym.dynamics.compiled import jit
from irs_gym.dynamics.layout import (
    COMMAND,
    PLANT_FLAGS,
    PLANT_READOUTS,
    PLANT_STATE,
    columns,
    names,
)
from irs_gym.dynamics.period import PlantOutputs
from irs_gym.dynamics.random_stream import STREAM_NOISE, Streams, normal
from irs_gym.observation import SIGNALS

__all__ = [
    "INFO",
    "OPTION_FLOATS",
    "OPTION_INTS",
    "SCALARS",
    "EnvArrays",
    "KernelOptions",
    "begin",
    "bound",
    "finish",
    "observe",
]

SCALARS = columns(
    "EnvScalars",
    (
        "u_prev",  # the last clipped action [-]
        "clipped",  # clipped actions this episode
        "scale",  # yaw_rate_scale of the coming period [rad/s]
        "inv_scale",  # its inverse
        "speed",  # forward speed of the coming period [m/s]
        "front",  # saturated front command of the coming period [V]
        "front_saturated",  # 1.0 where that command was saturated
        "measured_base",  # a sensor stage's yaw-rate estimate before noise [rad/s]
        "front_raw",  # the driver's coming front command before saturation [V]
        "period_scale",  # yaw_rate_scale of the period just simulated [rad/s]
        "period_speed",  # forward speed of the period just simulated [m/s]
        "v_start",  # lateral velocity at the period's start [m/s]
        "psi_start",  # yaw angle at the period's start [rad]
        "action",  # the period's clipped action [-]
        "action_clipped",  # 1.0 where the action was clipped
    ),
)
"""Columns of the per-env float array ``EnvArrays.scalars``."""

INFO = columns(
    "InfoColumns",
    (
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
        "reward_diverged",  # the diverged step's penalty (core: DIVERGED_PENALTY), else 0
        "action_clipped",
        "front_saturated",
        "rear_saturated",
        "front_rate_limited",
        "rear_rate_limited",
        "diverged",  # 1.0 where the observation left the observation space (:func:`bound`)
    ),
)
"""The info rows every env writes, in order (the stages' follow)."""

INFO_BOOLS: tuple[str, ...] = ("action_clipped", "diverged", "front_saturated", "rear_saturated")
"""The :data:`INFO` entries that are flags."""

OPTION_INTS = columns(
    "OptionInts",
    (
        "rear_history",  # first observation column of rear_cmd_history
        "n_rear",  # its length
        "front_history",
        "n_front",
        "yaw_history",
        "n_yaw",
    ),
)
"""Columns of ``KernelOptions.ints`` (the three histories: start, length each)."""

OPTION_FLOATS = columns(
    "OptionFloats",
    (
        "rear_scale",  # rear command per unit action [V]
        "noise_std",  # yaw-rate noise standard deviation [rad/s]
        "w_track",  # the negated reward weights of e^2, u^2, du^2
        "w_effort",
        "w_rate",
        "dt",  # control period [s]
        "front_limit",  # front command limit of a driver stage's command [V]
    ),
)
"""Columns of ``KernelOptions.floats``."""


class EnvArrays(NamedTuple):
    """The env core's per-env arrays (a record the kernels take).

    Attributes
    ----------
    scalars : ndarray, shape (n_envs, len(SCALARS))
        Per-env floats (:data:`SCALARS`).
    steps : ndarray of int64, shape (n_envs,)
        Control steps taken.
    obs : ndarray, shape (n_envs, size)
        Observations.
    info : ndarray, shape (entries, n_envs)
        Info entries, one row each (:data:`INFO` first, then the stages').
    reward : ndarray, shape (n_envs,)
        The last period's rewards.
    commands : ndarray, shape (n_envs, 2)
        The period's front and rear commands [V].
    fronts : ndarray, shape (n_envs,)
        The period's front commands again, contiguous (the reference model's input) [V].
    """

    scalars: NDArray[np.float64]
    steps: NDArray[np.int64]
    obs: NDArray[np.float64]
    info: NDArray[np.float64]
    reward: NDArray[np.float64]
    commands: NDArray[np.float64]
    fronts: NDArray[np.float64]


class KernelOptions(NamedTuple):
    """The scalar settings of the kernels (a record; :meth:`KernelOptions.build` packs them).

    Attributes
    ----------
    ints : ndarray of int64
        :data:`OPTION_INTS`.
    floats : ndarray of float64
        :data:`OPTION_FLOATS`.
    """

    ints: NDArray[np.int64]
    floats: NDArray[np.float64]

    @classmethod
    def build(cls, **values: float) -> KernelOptions:
        """Pack the settings, each named as its column of the two option layouts.

        Parameters
        ----------
        **values : float
            Every column's value (histories: observation columns; see the
            layouts' comments for units).

        Returns
        -------
        KernelOptions
        """
        missing = set(names(OPTION_INTS) + names(OPTION_FLOATS)) ^ set(values)
        if missing:
            raise TypeError(f"KernelOptions.build needs exactly the columns; got {sorted(missing)}")
        ints = np.array([values[name] for name in names(OPTION_INTS)], np.int64)
        floats = np.array([values[name] for name in names(OPTION_FLOATS)], float)
        ints.flags.writeable = floats.flags.writeable = False
        return cls(ints=ints, floats=floats)


@jit()
def begin(actions: NDArray, env: EnvArrays, plant: PlantOutputs, options: KernelOptions) -> None:
    """Turn every env's action into the period's commands (front from the last observation).

    Parameters
    ----------
    actions : ndarray, shape (n_envs,)
        Normalized rear commands, finite; clipped to [-1, 1].
    env : EnvArrays
        ``action``, ``action_clipped``, ``v_start`` and ``psi_start`` of
        ``scalars``, the ``commands`` and the ``fronts`` are written.
    plant : PlantOutputs
        The plant at the period's start.
    options : KernelOptions
        The settings.
    """
    s, commands, fronts, state = env.scalars, env.commands, env.fronts, plant.state
    rear_scale = options.floats[OPTION_FLOATS.rear_scale]
    for e in range(actions.shape[0]):
        action = actions[e]
        u = min(max(action, -1.0), 1.0)
        s[e, SCALARS.action] = u
        s[e, SCALARS.action_clipped] = 1.0 if u != action else 0.0
        s[e, SCALARS.v_start] = state[e, PLANT_STATE.lateral_velocity]
        s[e, SCALARS.psi_start] = state[e, PLANT_STATE.yaw_angle]
        front = s[e, SCALARS.front]
        commands[e, COMMAND.front] = fronts[e] = front
        commands[e, COMMAND.rear] = u * rear_scale


@jit()
def finish(
    env: EnvArrays, plant: PlantOutputs, ref_output: NDArray, options: KernelOptions
) -> None:
    """Write every env's reward terms, step count and :data:`INFO` after the periods.

    Parameters
    ----------
    env : EnvArrays
        The env's arrays; ``reward``, ``steps``, ``info`` and ``scalars`` written.
    plant : PlantOutputs
        The plant after its period.
    ref_output : ndarray, shape (n_envs,)
        The reference yaw rates after the reference's period
        (``ReferenceArrays.output``) [rad/s].
    options : KernelOptions
        The settings.
    """
    of = options.floats
    w_track, w_effort = of[OPTION_FLOATS.w_track], of[OPTION_FLOATS.w_effort]
    w_rate, dt = of[OPTION_FLOATS.w_rate], of[OPTION_FLOATS.dt]
    s, info, steps, reward = env.scalars, env.info, env.steps, env.reward
    state, flags, readouts, history = plant.state, plant.flags, plant.readouts, plant.history
    for e in range(s.shape[0]):
        r_ref = ref_output[e]
        u = s[e, SCALARS.action]
        error = (state[e, PLANT_STATE.yaw_rate] - r_ref) * s[e, SCALARS.inv_scale]
        du = u - s[e, SCALARS.u_prev]
        track = error * error * w_track
        effort = u * u * w_effort
        rate = du * du * w_rate
        reward[e] = track + effort + rate
        k = steps[e] + 1
        steps[e] = k
        clipped = s[e, SCALARS.action_clipped]
        count = s[e, SCALARS.clipped] + clipped
        s[e, SCALARS.clipped] = count
        s[e, SCALARS.u_prev] = u
        s[e, SCALARS.period_scale] = s[e, SCALARS.scale]
        s[e, SCALARS.period_speed] = s[e, SCALARS.speed]
        info[INFO.time, e] = k * dt
        info[INFO.lateral_velocity, e] = state[e, PLANT_STATE.lateral_velocity]
        info[INFO.yaw_rate, e] = state[e, PLANT_STATE.yaw_rate]
        info[INFO.yaw_angle, e] = state[e, PLANT_STATE.yaw_angle]
        info[INFO.lateral_position, e] = state[e, PLANT_STATE.lateral_position]
        info[INFO.front_angle, e] = state[e, PLANT_STATE.front_angle]
        info[INFO.rear_angle, e] = state[e, PLANT_STATE.rear_angle]
        info[INFO.lateral_acceleration, e] = readouts[e, PLANT_READOUTS.lateral_acceleration]
        info[INFO.yaw_rate_ref, e] = r_ref
        info[INFO.yaw_rate_scale, e] = s[e, SCALARS.scale]
        info[INFO.tracking_error, e] = error
        info[INFO.front_cmd, e] = history[e, 0, COMMAND.front]  # (slot 0: this period's)
        info[INFO.rear_cmd, e] = history[e, 0, COMMAND.rear]
        info[INFO.speed, e] = s[e, SCALARS.speed]
        info[INFO.action_clipped_fraction, e] = count / k
        info[INFO.reward_tracking, e] = track
        info[INFO.reward_effort, e] = effort
        info[INFO.reward_rate, e] = rate
        info[INFO.reward_diverged, e] = 0.0
        info[INFO.action_clipped, e] = clipped
        info[INFO.front_saturated, e] = s[e, SCALARS.front_saturated]
        info[INFO.rear_saturated, e] = flags[e, PLANT_FLAGS.rear_saturated]
        info[INFO.front_rate_limited, e] = flags[e, PLANT_FLAGS.front_rate_limited]
        info[INFO.rear_rate_limited, e] = flags[e, PLANT_FLAGS.rear_rate_limited]


@jit()
def observe(
    rows: NDArray,
    env: EnvArrays,
    plant: PlantOutputs,
    ref_output: NDArray,
    streams: Streams,
    options: KernelOptions,
    sensor_stage: bool,
    histories: bool,
    bounds: NDArray,
    check: bool,
) -> int:
    """Form the observation of the listed envs (after a period, or at reset): the one place.

    Parameters
    ----------
    rows : ndarray of int64
        Env indices.
    env : EnvArrays
        The env's arrays (``obs``, ``scalars`` and the ``yaw_rate_measured``
        info written).
    plant : PlantOutputs
        The plant (true yaw rate, the last commands).
    ref_output : ndarray, shape (n_envs,)
        The reference yaw rates (``ReferenceArrays.output``) [rad/s].
    streams : Streams
        The episodes' streams (the sensor noise).
    options : KernelOptions
        The settings.
    sensor_stage : bool
        A sensor stage wrote the measured yaw rate before noise into
        ``measured_base`` (else the true yaw rate is measured). The coming
        front command is ``front_raw`` (the open-loop driver's,
        :func:`irs_gym.envs.signals.open_loop_fronts`, or a driver stage's),
        saturated here.
    histories : bool
        Move the observation histories on (False at reset, where they are zero).
    bounds : ndarray, shape (2, size)
        The observation space's ``low`` and ``high`` (:func:`bound`).
    check : bool
        Then :func:`bound` every env's observation (all envs, not only
        ``rows``; after a period when no stage writes observation entries).

    Returns
    -------
    int
        With ``check``, the number of envs whose observation left the
        bounds (flagged and clipped); else 0.
    """
    oi, of = options.ints, options.floats
    noise_std, limit = of[OPTION_FLOATS.noise_std], of[OPTION_FLOATS.front_limit]
    s, obs, steps = env.scalars, env.obs, env.steps
    keys, episodes = streams.keys, streams.episodes
    for i in range(rows.shape[0]):
        e = rows[i]
        k = steps[e]
        if sensor_stage:
            measured = s[e, SCALARS.measured_base]
        else:
            measured = plant.state[e, PLANT_STATE.yaw_rate]
        if noise_std > 0.0:
            measured = measured + noise_std * normal(keys[e], episodes[e], STREAM_NOISE, k)
        raw = s[e, SCALARS.front_raw]
        front = min(max(raw, -limit), limit)
        s[e, SCALARS.front_saturated] = 1.0 if front != raw else 0.0
        if histories:
            # rear command, front command, yaw rate: each moves one step on, newest first.
            for h in range(3):
                start = oi[OPTION_INTS.rear_history + 2 * h]
                length = oi[OPTION_INTS.n_rear + 2 * h]
                if length > 0:
                    if h == 2:
                        newest = obs[e, SIGNALS.yaw_rate]
                    else:
                        newest = plant.history[e, 0, COMMAND.rear if h == 0 else COMMAND.front]
                    for q in range(start + length - 1, start, -1):
                        obs[e, q] = obs[e, q - 1]
                    obs[e, start] = newest
        r_ref = ref_output[e]
        obs[e, SIGNALS.yaw_rate] = measured
        obs[e, SIGNALS.yaw_rate_ref] = r_ref
        obs[e, SIGNALS.tracking_error] = (r_ref - measured) * s[e, SCALARS.inv_scale]
        obs[e, SIGNALS.front_cmd] = front
        obs[e, SIGNALS.speed] = s[e, SCALARS.speed]
        s[e, SCALARS.front] = front
        env.info[INFO.yaw_rate_measured, e] = measured
    if check:
        return bound(obs, bounds, env.info)
    return 0


@jit()
def bound(obs: NDArray, bounds: NDArray, info: NDArray) -> int:
    """Flag and clip every observation outside ``[low, high]`` (the observation space).

    An env whose observation has an entry below ``low``, above ``high`` or
    NaN gets ``info[INFO.diverged] = 1`` (the others 0), and those entries
    are clipped: to ``low`` or ``high``, a NaN to 0 clipped into the
    bounds. Each entry is compared as the env returns it, cast to float32
    (as ``Box.contains`` does), so exactly the observations outside the
    space are flagged, and the float32 cast of every observation after the
    call is inside it.

    Parameters
    ----------
    obs : ndarray, shape (n_envs, size)
        The observations (clipped in place).
    bounds : ndarray, shape (2, size)
        The observation space's ``low`` and ``high`` (float32 values, as
        float64).
    info : ndarray, shape (entries, n_envs)
        The info rows (the ``diverged`` row is written).

    Returns
    -------
    int
        Number of envs flagged (0: nothing was clipped).
    """
    low, high = bounds[0], bounds[1]
    flagged = 0
    for e in range(obs.shape[0]):
        out = False
        for j in range(obs.shape[1]):
            x = np.float32(obs[e, j])  # (beyond float32's range: +-inf)
            if not (low[j] <= x <= high[j]):  # (NaN too)
                out = True
                if x > high[j]:
                    obs[e, j] = high[j]
                elif x < low[j]:
                    obs[e, j] = low[j]
                else:
                    obs[e, j] = min(max(0.0, low[j]), high[j])
        info[INFO.diverged, e] = 1.0 if out else 0.0
        flagged += out
    return flagged
