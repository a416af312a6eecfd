"""One control period of the steer chain and chassis, compiled: the simulator's one implementation.

Every simulation of the IRS car, the public :class:`~irs_gym.dynamics.Plant`,
the single env and the native vector env, advances the car through
:func:`advance_linear` (the linear bicycle model) or
:func:`irs_gym.dynamics.tire_period.advance_tires` (saturating tires), compiled
by numba. The model, per plant step, in the order of the testbed's signal path:

1. saturation: ``cmd = clip(cmd, -command_limit, command_limit)`` (once per
   period: the command is held over it);
2. delay: plant step ``j`` of the period receives the command issued
   ``src_j = ceil((D - j) / P)`` control steps ago (``D`` the delay in plant
   steps, ``P`` the plant steps per period; 0 once ``j >= D``), an exact
   sample shift;
3. linear servo + chassis: the exact zero-order-hold map of the joint
   continuous system over one plant step
   (:func:`~irs_gym.dynamics.chain.chain_matrices`, discretized by
   :func:`~irs_gym.dynamics.zoh.zoh`); with saturating tires one
   classical RK4 step of the nonlinear chassis
   (:func:`~irs_gym.dynamics.tires.chassis_derivative`) and the servos;
4. rate limit: each servo's rate is clipped to ``+-rate_limit`` and its angle
   change over the step to ``+-rate_limit * plant_step``
   (:func:`~irs_gym.dynamics.actuator.clamp_servo`).

In a plant step where the clamp engages, the chassis has integrated the
unclamped servo angle over that step (the clamp acts at the step's end); the
difference is second order in the plant step.

Lifted where the rate limit cannot act
--------------------------------------
Over a period the delay feeds at most two commands, ``u_1`` up to a switch
step and ``u_2`` after it, so without the rate limit the period is one exact
linear map, ``x_P = Phi^P x_0 + G_1 u_1 + G_2 u_2`` (:func:`period_maps`).
Each servo's rate and angle change over the period are linear in its
distance from rest and in ``u_2 - u_1``, and :func:`rate_bound_rows` bounds
them; when both bounds are within the limits (with a margin far above
rounding, :data:`~irs_gym.dynamics.lanes.BOUND_MARGIN`), the limit cannot act and the env's period
is the lifted map. Every other env's period runs its plant steps as listed
above. Both give the model's result; they differ by rounding only (the
lifted map sums the same terms in another order, ~1e-14 of the state). The
choice is the env's own: an env gets the same bits in any batch.

The arithmetic is laid out for the machine: the joint map is block
triangular (the servos do not see the chassis; ``v`` and ``r`` do not see
``psi`` and ``y``) and both paths multiply only the blocks that can be
nonzero (:func:`chain_parameter_rows` checks that the others are exactly
zero); :data:`~irs_gym.dynamics.lanes.LANES` envs run side by side, one per SIMD lane (the loop over
the lanes is the innermost, over a workspace laid out lane by lane), each
lane doing exactly its env's scalar arithmetic in the same order
(``benchmarks/plant_throughput.py`` measures what the lanes and the lifted
map gain). No BLAS, no threads, no thread settings.

State and parameters
--------------------
The state of an env is always 8 numbers, ``[v, r, psi, y, delta_f,
delta_f_rate, delta_r, delta_r_rate]``. With ideal steer (no servo
dynamics) the "servo" rows hold the steer angle of the last plant step,
``gain * cmd``, and a zero rate, so the chassis rows are the 4-state ZOH of
the chassis with the ideal steer and the steer angles read the same way.

Each env's parameters are one row of a table (:data:`TABLE_COLUMNS`): the
one-plant-step maps, the period maps and rate bounds for the car's delay,
the limits, the lateral-acceleration row, the steer gains and the nonlinear
chassis' parameters. Envs that share a car and a speed share a row.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from irs_gym.dynamics.actuator import clamp_servo
from irs_gym.dynamics.compiled import jit
from irs_gym.dynamics.lanes import (
    LANE_WORK,
    LANES,
    LIFTED_COLUMNS,
    STEPPED_COLUMNS,
    WORK_SIZE,
    Lanes,
    lane_rows,
    lanes_period,
    lanes_steps,
    workspace,
)
from irs_gym.dynamics.layout import COMMAND, PLANT_FLAGS, PLANT_READOUTS
from irs_gym.dynamics.plant_row import (
    ACCEL_INPUT,
    ACCEL_STATE,
    CHASSIS,
    COMMAND_LIMIT,
    GAIN,
    GAMMA,
    N_STATES,
    PERIOD_DELAY,
    PHI,
    PLANT_ROW,
    RATE_BOUND_ROW,
    RATE_LIMIT,
    SERVO,
    TABLE_COLUMNS,
    chain_parameter_rows,
    delay_inputs,
    delay_source,
    delay_switch,
    period_maps,
    rate_bound_rows,
)

__all__ = [
    "CHASSIS",
    "COMMAND_LIMIT",
    "GAIN",
    "GAMMA",
    "LANES",
    "LANE_WORK",
    "N_STATES",
    "PHI",
    "PLANT_ROW",
    "RATE_BOUND_ROW",
    "RATE_LIMIT",
    "SERVO",
    "TABLE_COLUMNS",
    "WORK_SIZE",
    "Lanes",
    "PlantArrays",
    "PlantOutputs",
    "advance_linear",
    "begin_periods",
    "chain_parameter_rows",
    "clamp_servo",
    "delay_inputs",
    "delay_source",
    "delay_switch",
    "lane_rows",
    "lifted_periods",
    "period_maps",
    "rate_bound_rows",
    "stepped_periods",
    "workspace",
]

_X, _P, _INPUTS = LANE_WORK.state, LANE_WORK.parameters, LANE_WORK.inputs
_HITS, _LIFTED, _PERIOD = LANE_WORK.hits, LANE_WORK.lifted, LANE_WORK.period


class PlantArrays(NamedTuple):
    """The plant's storage, as the compiled periods take it (one record, updated in place).

    The envs read the state, delay line, flags and readouts in their own
    compiled step after :meth:`~irs_gym.dynamics.plant.Plant.advance`.
    ``table`` is replaced when it grows, so read
    ``Plant.arrays`` again after ``set_speeds``
    or ``set_vehicles``.

    Attributes
    ----------
    state : ndarray, shape (n_envs, 8)
        Chain states (columns :data:`~irs_gym.dynamics.layout.PLANT_STATE`).
    history : ndarray, shape (n_envs, history + 1, 2)
        Saturated commands, newest first [V].
    table : ndarray, shape (m, TABLE_COLUMNS)
        Parameter rows (blocks :data:`PLANT_ROW`).
    rows : ndarray of int64, shape (n_envs,)
        Each env's row of ``table``.
    delays : ndarray of int64, shape (n_envs,)
        Each env's delay [plant steps].
    flags : ndarray, shape (n_envs, 4)
        The last period's flags (:data:`~irs_gym.dynamics.layout.PLANT_FLAGS`).
    readouts : ndarray, shape (n_envs, 3)
        The last period's readouts (:data:`~irs_gym.dynamics.layout.PLANT_READOUTS`).
    """

    state: NDArray[np.float64]
    history: NDArray[np.float64]
    table: NDArray[np.float64]
    rows: NDArray[np.int64]
    delays: NDArray[np.int64]
    flags: NDArray[np.float64]
    readouts: NDArray[np.float64]


class PlantOutputs(NamedTuple):
    """What the envs' kernels read of the plant: four of :class:`PlantArrays`' arrays (the same).

    A compiled function called from Python unboxes every array of its
    records at every call, so the envs' kernels take this record, without
    the parameter table, its rows and the delays.

    Attributes
    ----------
    state, history, flags, readouts : ndarray
        As in :class:`PlantArrays`.
    """

    state: NDArray[np.float64]
    history: NDArray[np.float64]
    flags: NDArray[np.float64]
    readouts: NDArray[np.float64]


@jit(inline="always")
def begin_periods(
    history: NDArray,
    commands: NDArray,
    table: NDArray,
    rows: NDArray,
    saturate: bool,
    flags: NDArray,
) -> None:
    """Saturate every env's commands and move its delay line on (the period's first stage).

    Parameters
    ----------
    history : ndarray, shape (n_envs, H + 1, 2)
        Saturated commands, newest first [V]; shifted by one, the period's
        saturated commands written into slot 0.
    commands : ndarray, shape (n_envs, 2)
        The period's front and rear commands before saturation [V].
    table : ndarray, shape (m, TABLE_COLUMNS)
        Parameter rows (the command limits).
    rows : ndarray of int64, shape (n_envs,)
        Each env's row of ``table``.
    saturate : bool
        Whether the chain saturates commands.
    flags : ndarray, shape (n_envs, 4)
        Out: columns 0 and 1, front/rear saturated (1.0 or 0.0).
    """
    n_hist = history.shape[1]
    for e in range(history.shape[0]):
        front, rear = commands[e, COMMAND.front], commands[e, COMMAND.rear]
        if saturate:
            ri = rows[e]
            lf, lr = table[ri, COMMAND_LIMIT], table[ri, COMMAND_LIMIT + 1]
            sf = min(max(front, -lf), lf)
            sr = min(max(rear, -lr), lr)
        else:
            sf, sr = front, rear
        flags[e, PLANT_FLAGS.front_saturated] = 1.0 if sf != front else 0.0
        flags[e, PLANT_FLAGS.rear_saturated] = 1.0 if sr != rear else 0.0
        for i in range(n_hist - 1, 0, -1):
            history[e, i, 0] = history[e, i - 1, 0]
            history[e, i, 1] = history[e, i - 1, 1]
        history[e, 0, COMMAND.front] = sf
        history[e, 0, COMMAND.rear] = sr


@jit(inline="always")
def _idle_lane(work: NDArray, lane_rows: NDArray, lane: int, substeps: int) -> None:
    # An idle lane runs from rest on any (finite) parameters: it stays at zero,
    # so it is zeroed only when an env used it last.
    if lane_rows[LANES + lane] == 0:
        lane_rows[LANES + lane] = 1
        for k in range(_LIFTED + 1):
            if k < _P or k >= _INPUTS:
                work[k * LANES + lane] = 0.0
        work[(_INPUTS + 4) * LANES + lane] = substeps


@jit(inline="always")
def _load_lane(
    work: NDArray,
    lane: int,
    state: NDArray,
    history: NDArray,
    e: int,
    first: int,
    second: int,
    switch: int,
) -> None:
    # Env e's state and its period's inputs (delay_inputs) into the lane; its hit counts zeroed.
    for k in range(N_STATES):
        work[(_X + k) * LANES + lane] = state[e, k]
    for c in range(2):
        work[(_INPUTS + c) * LANES + lane] = history[e, first, c]
        work[(_INPUTS + 2 + c) * LANES + lane] = history[e, second, c]
    work[(_INPUTS + 4) * LANES + lane] = switch
    work[_HITS * LANES + lane] = work[(_HITS + 1) * LANES + lane] = 0.0


@jit(inline="always")
def _unload_lane(
    work: NDArray,
    lane: int,
    substeps: int,
    state: NDArray,
    e: int,
    table: NDArray,
    ri: int,
    readouts: NDArray,
) -> None:
    # The lane's state back into env e's; its last inputs and a_y into the readouts.
    last = 2 if substeps - 1 >= work[(_INPUTS + 4) * LANES + lane] else 0
    u0 = work[(_INPUTS + last) * LANES + lane]
    u1 = work[(_INPUTS + last + 1) * LANES + lane]
    accel = table[ri, ACCEL_INPUT] * u0 + table[ri, ACCEL_INPUT + 1] * u1
    for k in range(N_STATES):
        x = work[(_X + k) * LANES + lane]
        state[e, k] = x
        accel += table[ri, ACCEL_STATE + k] * x
    readouts[e, PLANT_READOUTS.lateral_acceleration] = accel
    readouts[e, PLANT_READOUTS.front_input] = u0
    readouts[e, PLANT_READOUTS.rear_input] = u1


@jit()
def lifted_periods(
    plant: PlantArrays,
    commands: NDArray,
    substeps: int,
    plant_step: float,
    saturate: bool,
    rate_limit: bool,
    lanes: Lanes,
) -> int:
    """Start every env's period; take it lifted where the rate limit cannot act.

    The first half of :func:`advance_linear`: every env's saturation and
    delay line, then the lifted map of every env whose rate limit cannot act
    in the period (nor acted in its last one). The others are listed in
    ``lanes.stepping``, their state left at the period's start, for
    :func:`stepped_periods`.

    Parameters
    ----------
    plant, commands, substeps, plant_step, saturate, rate_limit, lanes
        As in :func:`advance_linear`.

    Returns
    -------
    int
        How many envs ``lanes.stepping`` lists (their periods not run yet).
    """
    state, history, table, rows = plant.state, plant.history, plant.table, plant.rows
    delays, flags, readouts = plant.delays, plant.flags, plant.readouts
    work, lane_rows, lifting, pending = lanes.work, lanes.rows, lanes.lifting, lanes.stepping
    begin_periods(history, commands, table, rows, saturate, flags)
    n_lifting = n_pending = 0
    for e in range(state.shape[0]):
        limited = flags[e, PLANT_FLAGS.front_rate_limited] + flags[e, PLANT_FLAGS.rear_rate_limited]
        if limited > 0.0:  # (the last period's)
            pending[n_pending] = e
            n_pending += 1
        else:
            lifting[n_lifting] = e
            n_lifting += 1
    last_delay = -1
    first = second = switch = 0
    for base in range(0, n_lifting, LANES):
        group = min(LANES, n_lifting - base)
        for lane in range(LANES):
            if lane >= group:
                _idle_lane(work, lane_rows, lane, substeps)
                continue
            lane_rows[LANES + lane] = 0
            e = lifting[base + lane]
            ri = rows[e]
            if ri != lane_rows[lane]:  # (lanes 0 .. LANES: the row of the lifted block)
                lane_rows[lane] = ri
                for c in range(LIFTED_COLUMNS[1] - LIFTED_COLUMNS[0]):
                    work[(_PERIOD + c) * LANES + lane] = table[ri, LIFTED_COLUMNS[0] + c]
            if delays[e] != last_delay:
                last_delay = delays[e]
                first, second, switch = delay_inputs(last_delay, substeps)
            _load_lane(work, lane, state, history, e, first, second, switch)
            # (the lifted maps are for the row's delay)
            work[_LIFTED * LANES + lane] = 1.0 if table[ri, PERIOD_DELAY] == last_delay else 0.0
        lanes_period(work, plant_step, rate_limit)
        for lane in range(group):
            e = lifting[base + lane]
            if work[_LIFTED * LANES + lane] == 0.0:
                pending[n_pending] = e
                n_pending += 1
                continue
            # The state, the last inputs and a_y (rate-limited fractions: none).
            _unload_lane(work, lane, substeps, state, e, table, rows[e], readouts)
            flags[e, PLANT_FLAGS.front_rate_limited] = 0.0
            flags[e, PLANT_FLAGS.rear_rate_limited] = 0.0
    return n_pending


@jit()
def stepped_periods(
    plant: PlantArrays, substeps: int, plant_step: float, rate_limit: bool, lanes: Lanes, count: int
) -> None:
    """Run the plant steps of the periods :func:`lifted_periods` left (the second half).

    The same group loop as :func:`lifted_periods`', over the listed envs,
    with the plant-step block of each row and
    :func:`~irs_gym.dynamics.lanes.lanes_steps`; a lane is loaded, idled and
    unloaded by the same inlined helpers.

    Parameters
    ----------
    plant, substeps, plant_step, rate_limit, lanes
        As in :func:`advance_linear`.
    count : int
        How many envs ``lanes.stepping`` lists (:func:`lifted_periods`' result).
    """
    state, history, table, rows = plant.state, plant.history, plant.table, plant.rows
    delays, flags, readouts = plant.delays, plant.flags, plant.readouts
    work, lane_rows, pending = lanes.work, lanes.rows, lanes.stepping
    last_delay = -1
    first = second = switch = 0
    for base in range(0, count, LANES):
        group = min(LANES, count - base)
        for lane in range(LANES):
            if lane >= group:
                _idle_lane(work, lane_rows, lane, substeps)
                continue
            lane_rows[LANES + lane] = 0
            e = pending[base + lane]
            ri = rows[e]
            if ri != lane_rows[2 * LANES + lane]:  # (the row of the plant-step block)
                lane_rows[2 * LANES + lane] = ri
                for c in range(STEPPED_COLUMNS[1] - STEPPED_COLUMNS[0]):
                    work[(_P + c) * LANES + lane] = table[ri, STEPPED_COLUMNS[0] + c]
            if delays[e] != last_delay:
                last_delay = delays[e]
                first, second, switch = delay_inputs(last_delay, substeps)
            _load_lane(work, lane, state, history, e, first, second, switch)
        lanes_steps(work, substeps, plant_step, rate_limit)
        for lane in range(group):
            # The state, the rate-limited fractions, the last inputs and a_y.
            e = pending[base + lane]
            _unload_lane(work, lane, substeps, state, e, table, rows[e], readouts)
            front_hits, rear_hits = work[_HITS * LANES + lane], work[(_HITS + 1) * LANES + lane]
            flags[e, PLANT_FLAGS.front_rate_limited] = front_hits / substeps
            flags[e, PLANT_FLAGS.rear_rate_limited] = rear_hits / substeps


@jit()
def advance_linear(
    plant: PlantArrays,
    commands: NDArray,
    substeps: int,
    plant_step: float,
    saturate: bool,
    rate_limit: bool,
    lanes: Lanes,
) -> int:
    """Advance every env of the linear chain by one control period (see the module docs).

    The envs go :data:`~irs_gym.dynamics.lanes.LANES` at a time through the period, side by side in
    ``lanes.work`` (the last group's idle lanes run from rest); each env's
    arithmetic is its own, in the same order in any group. An env whose rate
    limit cannot act in the period (its rate bounds, :func:`rate_bound_rows`)
    takes the period's lifted map (:func:`period_maps`); the others run the
    period's plant steps, and so does, without trying the lifted map, an env
    whose rate limit acted in its last period (a limit that acts tends to act
    again). A lane's parameters are copied only when its row changes.

    Parameters
    ----------
    plant : PlantArrays
        The plant's arrays: ``state`` advanced in place, ``history`` shifted
        by one and the period's saturated commands written into slot 0 [V],
        ``flags`` and ``readouts`` written (:data:`~irs_gym.dynamics.layout.PLANT_FLAGS`,
        :data:`~irs_gym.dynamics.layout.PLANT_READOUTS`); ``table``, ``rows`` and ``delays`` read
        (each env's ``ceil(delay / substeps) <= H``).
    commands : ndarray, shape (n_envs, 2)
        Front and rear commands [V], before saturation.
    substeps : int
        Plant steps per period (the table's rows are for this many).
    plant_step : float
        Plant step [s].
    saturate, rate_limit : bool
        Whether the chain saturates commands and rate-limits the servos
        (rate-limit only with servo dynamics).
    lanes : Lanes
        The workspace, kept between calls (see :class:`Lanes`).

    Returns
    -------
    int
        How many envs ran their plant steps (the others took the lifted map).

    Notes
    -----
    Its two halves are compiled functions of their own, :func:`lifted_periods`
    and :func:`stepped_periods`: :meth:`~irs_gym.dynamics.plant.Plant.advance`
    calls the second only when an env needs it, so an env whose rate limit
    never acts never compiles the plant-step loop.
    """
    count = lifted_periods(plant, commands, substeps, plant_step, saturate, rate_limit, lanes)
    if count:
        stepped_periods(plant, substeps, plant_step, rate_limit, lanes, count)
    return count
