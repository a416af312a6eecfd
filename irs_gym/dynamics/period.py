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
rounding, :data:`BOUND_MARGIN`), the limit cannot act and the env's period
is the lifted map. Every other env's period runs its plant steps as listed
above. Both give the model's result; they differ by rounding only (the
lifted map sums the same terms in another order, ~1e-14 of the state). The
choice is the env's own: an env gets the same bits in any batch.

The arithmetic is laid out for the machine: the joint map is block
triangular (the servos do not see the chassis; ``v`` and ``r`` do not see
``psi`` and ``y``) and both paths multiply only the blocks that can be
nonzero (:func:`chain_parameter_rows` checks that the others are exactly
zero); :data:`LANES` envs run side by side, one per SIMD lane (the loop over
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

import math
from collections.abc import Sequence
from typing import NamedTuple

import numba
import numpy as np
from numpy.typing import NDArray

from irs_gym.dynamics import tires
from irs_gym.dynamics.actuator import clamp_servo, delay_steps
from irs_gym.dynamics.chain import ChainConfig, chain_matrices
from irs_gym.dynamics.layout import (
    COMMAND,
    PLANT_FLAGS,
    PLANT_READOUTS,
    PLANT_STATE,
    blocks,
    columns,
)
from irs_gym.dynamics.zoh import zoh
from irs_gym.vehicles import Vehicle

__all__ = [
    "LANES",
    "LANE_WORK",
    "N_STATES",
    "PLANT_ROW",
    "TABLE_COLUMNS",
    "WORK_SIZE",
    "Lanes",
    "PlantArrays",
    "advance_linear",
    "begin_periods",
    "chain_parameter_rows",
    "delay_source",
    "delay_switch",
    "lane_rows",
    "period_maps",
    "rate_bound_rows",
    "workspace",
]

N_STATES = len(PLANT_STATE)
"""Length of an env's chain state ``[v, r, psi, y, delta_f, delta_f', delta_r, delta_r']``."""

PLANT_ROW = blocks(
    "PlantRow",
    (
        # The plant-step loop's block (a lane copies it for the envs that step):
        ("phi", 64),  # one plant step's state map, phi[a, b] at phi + 8 a + b
        ("gamma", 16),  # input map, gamma[a, c] at gamma + 2 a + c
        ("rate_limit", 2),  # front, rear [rad/s] (inf: none)
        # The lifted period's block (a lane copies it for every env):
        ("period_chassis", 32),  # rows 0-3 of phi^P (v, r, psi, y), 8 columns each
        ("period_servo", 8),  # rows 4-7 of phi^P: each its own servo's angle, rate columns
        ("period_first", 16),  # the period's map of the first commands, as gamma
        ("period_second", 16),  # and of the second (from the switch step on)
        ("rate_bound", 16),  # per servo (front, rear): RATE_BOUND_ROW
        ("period_rate_limit", 2),  # rate_limit again (the block is copied whole)
        ("period_delay", 1),  # the delay [plant steps] the period maps are for
        # The rest:
        ("command_limit", 2),  # front, rear [V]
        ("accel_state", 8),  # a_y = accel_state . x + accel_input . u
        ("accel_input", 2),
        ("gain", 2),  # steer gains [rad/V]
        ("chassis", 9),  # tires.CHASSIS_PARAMETERS (m, Iz, a, b, Cf, Cr, F_max_f, F_max_r, U)
        ("servo", 6),  # angle'' = k_angle angle + k_rate angle' + k_cmd cmd, front then rear
    ),
)
"""The blocks of a plant parameter row (see :func:`chain_parameter_rows`)."""
PHI, GAMMA, RATE_LIMIT, COMMAND_LIMIT = (
    PLANT_ROW.phi,
    PLANT_ROW.gamma,
    PLANT_ROW.rate_limit,
    PLANT_ROW.command_limit,
)
PERIOD_DELAY = PLANT_ROW.period_delay
ACCEL_STATE, ACCEL_INPUT, GAIN = PLANT_ROW.accel_state, PLANT_ROW.accel_input, PLANT_ROW.gain
CHASSIS, SERVO = PLANT_ROW.chassis, PLANT_ROW.servo
TABLE_COLUMNS = PLANT_ROW.end
"""Columns of a parameter row."""

RATE_BOUND_ROW = columns(
    "RateBound",
    (
        "steady_angle",  # w = (I - phi_s)^-1 gamma_s: the servo at rest per unit command
        "steady_rate",
        "rate_angle",  # max over the period's plant steps of |rate_j| per |e_angle|,
        "rate_rate",  # per |e_rate| and per |du| (see rate_bound_rows)
        "rate_du",
        "change_angle",  # max of |angle_j - angle_j-1| per |e_angle|, |e_rate|, |du|
        "change_rate",
        "change_du",
    ),
)
"""One servo's columns of the ``rate_bound`` block (front servo first, then rear)."""

BOUND_MARGIN = 1e-6
"""Relative margin of the rate-limit bound: a period takes the lifted map only if its
bound is below ``(1 - BOUND_MARGIN)`` times each limit, far above rounding."""

LANES = 8
"""Envs :func:`advance_linear` advances side by side (two AVX2 registers of float64)."""

_STEPPED = (PHI, RATE_LIMIT + 2)  # the table columns a stepping lane copies
_LIFTING = (PLANT_ROW.period_chassis, PERIOD_DELAY + 1)  # and a lifting lane
LANE_WORK = blocks(
    "LaneWork",
    (
        ("state", N_STATES),  # the lanes' states
        ("next_state", N_STATES),  # their states after the plant step (or the period)
        ("parameters", _STEPPED[1] - _STEPPED[0]),  # the row's plant-step block
        ("period", _LIFTING[1] - _LIFTING[0]),  # the row's lifted-period block
        ("inputs", 5),  # commands up to the switch (front, rear), after it, the switch step
        ("hits", 2),  # plant steps rate-limited, front and rear
        ("lifted", 1),  # 1.0 where the lane's period may take the lifted map (then: took it)
    ),
)
"""Rows of :func:`advance_linear`'s workspace, :data:`LANES` values each."""
_X, _XN, _P = LANE_WORK.state, LANE_WORK.next_state, LANE_WORK.parameters
_INPUTS, _HITS, _LIFTED = LANE_WORK.inputs, LANE_WORK.hits, LANE_WORK.lifted
# The lifted block's rows in the workspace (each: the table column's offset in the block).
_CHASSIS_MAP = LANE_WORK.period
_SERVO_MAP = _CHASSIS_MAP + PLANT_ROW.period_servo - PLANT_ROW.period_chassis
_FIRST = _CHASSIS_MAP + PLANT_ROW.period_first - PLANT_ROW.period_chassis
_SECOND = _CHASSIS_MAP + PLANT_ROW.period_second - PLANT_ROW.period_chassis
_BOUND = _CHASSIS_MAP + PLANT_ROW.rate_bound - PLANT_ROW.period_chassis
_LIMIT = _CHASSIS_MAP + PLANT_ROW.period_rate_limit - PLANT_ROW.period_chassis
WORK_SIZE = LANE_WORK.end * LANES
"""Length of :func:`advance_linear`'s float workspace."""

_ALIGN = 64
"""Byte alignment of the workspace: a cache line, so no SIMD load of a lane row straddles two."""


def workspace() -> NDArray[np.float64]:
    """Return a zeroed workspace for :func:`advance_linear`, 64-byte aligned.

    Each row of the workspace is :data:`LANES` float64 (64 bytes), read with
    one SIMD load per row and plant step; a row that straddles two cache lines
    costs two (numpy aligns a small array to 16 bytes only), which makes the
    period up to a quarter slower.

    Returns
    -------
    ndarray, shape (WORK_SIZE,)
        Zeros, a view of a slightly larger array, its data 64-byte aligned.
    """
    itemsize = np.dtype(np.float64).itemsize
    buffer = np.zeros(WORK_SIZE + _ALIGN // itemsize)
    start = (-buffer.ctypes.data % _ALIGN) // itemsize
    return buffer[start : start + WORK_SIZE]


def lane_rows() -> NDArray[np.int64]:
    """Return a new lane record for :func:`advance_linear`: no rows held, no lane at rest.

    Returns
    -------
    ndarray of int64, shape (3 LANES,)
        -1 (each lane's lifted-period row), 0 (its idle flag), -1 (its
        plant-step row).
    """
    return np.r_[np.full(LANES, -1), np.zeros(LANES), np.full(LANES, -1)].astype(np.int64)


class Lanes(NamedTuple):
    """The workspace of :func:`advance_linear` (one record, kept between calls).

    Attributes
    ----------
    work : ndarray, shape (WORK_SIZE,)
        The lanes' workspace (:func:`workspace`).
    rows : ndarray of int64, shape (3 LANES,)
        Which parameter rows the lanes hold (:func:`lane_rows`): set it to
        :func:`lane_rows` again whenever the table or the envs' rows change.
    lifting, stepping : ndarray of int64, shape (n_envs,)
        The envs that try the lifted map, and those that run their plant steps.
    """

    work: NDArray[np.float64]
    rows: NDArray[np.int64]
    lifting: NDArray[np.int64]
    stepping: NDArray[np.int64]

    @classmethod
    def new(cls, n_envs: int) -> Lanes:
        """Return a fresh workspace for ``n_envs`` envs.

        Parameters
        ----------
        n_envs : int
            Number of envs.

        Returns
        -------
        Lanes
        """
        order = np.zeros(n_envs, np.int64)
        return cls(workspace(), lane_rows(), order, order.copy())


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


# ------------------------------------------------------------------ pieces


@numba.njit(cache=True, inline="always")
def delay_source(delay: int, substeps: int, j: int) -> int:
    """Which stacked command feeds plant step ``j``: ``ceil((D - j) / P)``, 0 once ``j >= D``.

    Parameters
    ----------
    delay : int
        Delay ``D`` [plant steps].
    substeps : int
        Plant steps per control period ``P``.
    j : int
        Plant step of the period, ``0 .. P - 1``.

    Returns
    -------
    int
        0 for the current command, ``i`` for the one of ``i`` periods ago.
    """
    if j >= delay:
        return 0
    return (delay - j + substeps - 1) // substeps


@numba.njit(cache=True, inline="always")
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


@numba.njit(cache=True)
def _lanes_steps(work: NDArray, substeps: int, plant_step: float, rate_limit: bool) -> None:
    # The period's plant steps of the LANES envs in work (one call per group:
    # a call updates the reference count of ``work`` atomically, so not one
    # per plant step), each the exact map on the blocks
    # that can be nonzero (servo rows see only their own servo and command;
    # v and r do not see psi and y; psi does not see y), then the rate clamp.
    # Each output row sums its chassis terms, then its servo terms (summed
    # apart), then its inputs, in this order. The loop over the lanes is the
    # innermost (the compiler runs it in SIMD registers); the loops inside it
    # have constant bounds and are unrolled.
    for step in range(substeps):
        j = float(step)
        for lane in range(LANES):
            second = j >= work[(_INPUTS + 4) * LANES + lane]
            first0, first1 = work[_INPUTS * LANES + lane], work[(_INPUTS + 1) * LANES + lane]
            second0, second1 = (
                work[(_INPUTS + 2) * LANES + lane],
                work[(_INPUTS + 3) * LANES + lane],
            )
            u0 = second0 if second else first0
            u1 = second1 if second else first1
            for i in range(4):
                acc = work[(_P + 8 * i) * LANES + lane] * work[_X * LANES + lane]
                for k in range(1, 2 if i < 2 else i + 1):
                    acc = (
                        acc + work[(_P + 8 * i + k) * LANES + lane] * work[(_X + k) * LANES + lane]
                    )
                servos = work[(_P + 8 * i + 4) * LANES + lane] * work[(_X + 4) * LANES + lane]
                for k in range(5, 8):
                    servos = servos + (
                        work[(_P + 8 * i + k) * LANES + lane] * work[(_X + k) * LANES + lane]
                    )
                acc = acc + servos
                acc = acc + work[(_P + GAMMA + 2 * i) * LANES + lane] * u0
                acc = acc + work[(_P + GAMMA + 2 * i + 1) * LANES + lane] * u1
                work[(_XN + i) * LANES + lane] = acc
            for i in range(4, 8):
                a = 4 if i < 6 else 6  # the servo's angle row; its rate row is a + 1
                c = 0 if i < 6 else 1  # its command
                acc = work[(_P + 8 * i + a) * LANES + lane] * work[(_X + a) * LANES + lane] + (
                    work[(_P + 8 * i + a + 1) * LANES + lane] * work[(_X + a + 1) * LANES + lane]
                )
                u = u0 if c == 0 else u1
                work[(_XN + i) * LANES + lane] = (
                    acc + work[(_P + GAMMA + 2 * i + c) * LANES + lane] * u
                )
            if rate_limit:
                for servo in range(2):
                    a = 4 + 2 * servo
                    angle, rate, hit = clamp_servo(
                        work[(_X + a) * LANES + lane],
                        work[(_XN + a) * LANES + lane],
                        work[(_XN + a + 1) * LANES + lane],
                        work[(_P + RATE_LIMIT + servo) * LANES + lane],
                        plant_step,
                    )
                    work[(_XN + a) * LANES + lane] = angle
                    work[(_XN + a + 1) * LANES + lane] = rate
                    work[(_HITS + servo) * LANES + lane] += 1.0 if hit else 0.0
            for k in range(N_STATES):
                work[(_X + k) * LANES + lane] = work[(_XN + k) * LANES + lane]


@numba.njit(cache=True)
def _lanes_period(work: NDArray, plant_step: float, rate_limit: bool) -> None:
    # The lifted period of the LANES envs in work whose ``lifted`` row is 1.0:
    # where the rate bounds (rate_bound_rows) show the limit cannot act, the
    # period's exact map x_P = Phi^P x_0 + G_1 u_1 + G_2 u_2 over the blocks that
    # can be nonzero (as _lanes_steps); elsewhere ``lifted`` becomes 0.0 and the
    # state is left (advance_linear runs those envs' plant steps instead).
    # Each output row sums its chassis terms, then its servo terms, then its
    # first inputs, then its second, in this order.
    keep = 1.0 - BOUND_MARGIN
    width = len(RATE_BOUND_ROW)
    for lane in range(LANES):
        u10, u11 = work[_INPUTS * LANES + lane], work[(_INPUTS + 1) * LANES + lane]
        u20, u21 = work[(_INPUTS + 2) * LANES + lane], work[(_INPUTS + 3) * LANES + lane]
        ok = work[_LIFTED * LANES + lane] != 0.0
        if rate_limit:
            for servo in range(2):
                a = 4 + 2 * servo
                b = _BOUND + width * servo
                u1 = u10 if servo == 0 else u11
                du = abs((u20 if servo == 0 else u21) - u1)
                steady_rate = work[(b + RATE_BOUND_ROW.steady_rate) * LANES + lane] * u1
                e_angle = abs(
                    work[(_X + a) * LANES + lane]
                    - work[(b + RATE_BOUND_ROW.steady_angle) * LANES + lane] * u1
                )
                e_rate = abs(work[(_X + a + 1) * LANES + lane] - steady_rate)
                rate = (
                    abs(steady_rate)
                    + work[(b + RATE_BOUND_ROW.rate_angle) * LANES + lane] * e_angle
                    + work[(b + RATE_BOUND_ROW.rate_rate) * LANES + lane] * e_rate
                    + work[(b + RATE_BOUND_ROW.rate_du) * LANES + lane] * du
                )
                change = (
                    work[(b + RATE_BOUND_ROW.change_angle) * LANES + lane] * e_angle
                    + work[(b + RATE_BOUND_ROW.change_rate) * LANES + lane] * e_rate
                    + work[(b + RATE_BOUND_ROW.change_du) * LANES + lane] * du
                )
                limit = work[(_LIMIT + servo) * LANES + lane]
                ok = ok & (rate <= keep * limit) & (change <= keep * limit * plant_step)
        for i in range(N_STATES):
            if i < 4:  # chassis: v, r (and psi, y) see the chassis, then every servo
                row = _CHASSIS_MAP + 8 * i
                acc = work[row * LANES + lane] * work[_X * LANES + lane]
                for k in range(1, 2 if i < 2 else i + 1):
                    acc = acc + work[(row + k) * LANES + lane] * work[(_X + k) * LANES + lane]
                servos = work[(row + 4) * LANES + lane] * work[(_X + 4) * LANES + lane]
                for k in range(5, 8):
                    servos = servos + (
                        work[(row + k) * LANES + lane] * work[(_X + k) * LANES + lane]
                    )
                acc = acc + servos
            else:  # a servo sees only itself
                a = 4 if i < 6 else 6
                row = _SERVO_MAP + 2 * (i - 4)
                acc = work[row * LANES + lane] * work[(_X + a) * LANES + lane] + (
                    work[(row + 1) * LANES + lane] * work[(_X + a + 1) * LANES + lane]
                )
            for c in range(2):
                if i < 4 or c == (0 if i < 6 else 1):
                    acc = acc + work[(_FIRST + 2 * i + c) * LANES + lane] * (u10 if c == 0 else u11)
            for c in range(2):
                if i < 4 or c == (0 if i < 6 else 1):
                    acc = acc + work[(_SECOND + 2 * i + c) * LANES + lane] * (
                        u20 if c == 0 else u21
                    )
            work[(_XN + i) * LANES + lane] = acc
        work[_LIFTED * LANES + lane] = 1.0 if ok else 0.0
        for k in range(N_STATES):
            x = work[(_X + k) * LANES + lane]
            work[(_X + k) * LANES + lane] = work[(_XN + k) * LANES + lane] if ok else x


@numba.njit(cache=True)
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

    The envs go :data:`LANES` at a time through the period, side by side in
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
    for stepped in range(2):  # 0: the lifted map where it can be; 1: the plant steps
        count = n_lifting if stepped == 0 else n_pending
        last_delay = -1
        first = second = switch = 0
        for base in range(0, count, LANES):
            group = min(LANES, count - base)
            for lane in range(LANES):
                if lane >= group:
                    # An idle lane runs from rest on any (finite) parameters: it stays
                    # at zero, so it is zeroed only when an env used it last.
                    if lane_rows[LANES + lane] == 0:
                        lane_rows[LANES + lane] = 1
                        for k in range(_LIFTED + 1):
                            if k < _P or k >= _INPUTS:
                                work[k * LANES + lane] = 0.0
                        work[(_INPUTS + 4) * LANES + lane] = substeps
                    continue
                lane_rows[LANES + lane] = 0
                e = lifting[base + lane] if stepped == 0 else pending[base + lane]
                ri = rows[e]
                # (each block's lanes remember their row: 0 .. LANES the lifted block's,
                # 2 LANES .. 3 LANES the plant-step block's)
                cache = lane if stepped == 0 else 2 * LANES + lane
                if ri != lane_rows[cache]:
                    lane_rows[cache] = ri
                    if stepped == 0:
                        for c in range(_LIFTING[1] - _LIFTING[0]):
                            work[(LANE_WORK.period + c) * LANES + lane] = table[ri, _LIFTING[0] + c]
                    else:
                        for c in range(_STEPPED[1] - _STEPPED[0]):
                            work[(_P + c) * LANES + lane] = table[ri, _STEPPED[0] + c]
                for k in range(N_STATES):
                    work[(_X + k) * LANES + lane] = state[e, k]
                if delays[e] != last_delay:
                    # The commands a period's plant steps see: those of delay_source(0)
                    # up to plant step `switch`, then those of delay_source(switch).
                    last_delay = delays[e]
                    first = second = delay_source(last_delay, substeps, 0)
                    switch = substeps
                    for j in range(1, substeps):
                        if delay_source(last_delay, substeps, j) != first:
                            second, switch = delay_source(last_delay, substeps, j), j
                            break
                for c in range(2):
                    work[(_INPUTS + c) * LANES + lane] = history[e, first, c]
                    work[(_INPUTS + 2 + c) * LANES + lane] = history[e, second, c]
                work[(_INPUTS + 4) * LANES + lane] = switch
                work[_HITS * LANES + lane] = work[(_HITS + 1) * LANES + lane] = 0.0
                # (the lifted maps are for the row's delay)
                lifted = stepped == 0 and table[ri, PERIOD_DELAY] == last_delay
                work[_LIFTED * LANES + lane] = 1.0 if lifted else 0.0
            if stepped == 0:
                _lanes_period(work, plant_step, rate_limit)
            else:
                _lanes_steps(work, substeps, plant_step, rate_limit)
            for lane in range(group):
                # The state, the rate-limited fractions, the last inputs and a_y.
                e = lifting[base + lane] if stepped == 0 else pending[base + lane]
                if stepped == 0 and work[_LIFTED * LANES + lane] == 0.0:
                    pending[n_pending] = e
                    n_pending += 1
                    continue
                ri = rows[e]
                last = 2 if substeps - 1 >= work[(_INPUTS + 4) * LANES + lane] else 0
                u0 = work[(_INPUTS + last) * LANES + lane]
                u1 = work[(_INPUTS + last + 1) * LANES + lane]
                accel = table[ri, ACCEL_INPUT] * u0 + table[ri, ACCEL_INPUT + 1] * u1
                for k in range(N_STATES):
                    x = work[(_X + k) * LANES + lane]
                    state[e, k] = x
                    accel += table[ri, ACCEL_STATE + k] * x
                front_hits, rear_hits = work[_HITS * LANES + lane], work[(_HITS + 1) * LANES + lane]
                flags[e, PLANT_FLAGS.front_rate_limited] = front_hits / substeps
                flags[e, PLANT_FLAGS.rear_rate_limited] = rear_hits / substeps
                readouts[e, PLANT_READOUTS.lateral_acceleration] = accel
                readouts[e, PLANT_READOUTS.front_input] = u0
                readouts[e, PLANT_READOUTS.rear_input] = u1
    return n_pending


# ------------------------------------------------------------- parameters


def chain_parameter_rows(
    pairs: Sequence[tuple[Vehicle, float]], config: ChainConfig, substeps: int = 10
) -> NDArray[np.float64]:
    """Parameter rows of many (vehicle, speed) pairs, the one-step maps computed together.

    Parameters
    ----------
    pairs : sequence of (Vehicle, float)
        Vehicles (with a front steer) and forward speeds [m/s].
    config : ChainConfig
        Chain configuration (plant step, servo dynamics, delay).
    substeps : int, optional
        Plant steps per control period (the period maps and the rate bounds).

    Returns
    -------
    ndarray, shape (len(pairs), TABLE_COLUMNS)
        One row per pair (see the module docs); read-only.

    Raises
    ------
    RuntimeError
        If a one-step map has a nonzero entry where the chain's structure has
        a zero (the kernel skips those entries).
    """
    m = len(pairs)
    servo = config.actuator_dynamics
    ns = N_STATES if servo else 4
    A = np.zeros((m, ns, ns))
    B = np.zeros((m, ns, 2))
    out = np.zeros((m, TABLE_COLUMNS))
    for i, (vehicle, speed) in enumerate(pairs):
        A[i], B[i] = chain_matrices(vehicle, speed, config)
        front, rear = vehicle.front_steer, vehicle.rear_steer
        assert front is not None  # chain_matrices required it
        gain = (front.gain, rear.gain if rear is not None else 0.0)
        out[i, GAIN : GAIN + 2] = gain
        out[i, RATE_LIMIT] = front.rate_limit
        out[i, RATE_LIMIT + 1] = rear.rate_limit if rear is not None else math.inf
        out[i, COMMAND_LIMIT] = front.command_limit
        out[i, COMMAND_LIMIT + 1] = (rear if rear is not None else front).command_limit
        out[i, CHASSIS : CHASSIS + 9] = tires.chassis_parameter_row(vehicle, speed)
        if servo:
            out[i, SERVO : SERVO + 3] = (A[i, 5, 4], A[i, 5, 5], B[i, 5, 0])
            out[i, SERVO + 3 : SERVO + 6] = (A[i, 7, 6], A[i, 7, 7], B[i, 7, 1])
        # a_y = v' + U r from the continuous rows of v.
        out[i, ACCEL_STATE : ACCEL_STATE + ns] = A[i, 0]
        out[i, ACCEL_STATE + 1] += speed
        out[i, ACCEL_INPUT : ACCEL_INPUT + 2] = B[i, 0]
    phi, gamma = zoh(A, B, config.plant_step)
    full_phi = np.zeros((m, N_STATES, N_STATES))
    full_gamma = np.zeros((m, N_STATES, 2))
    full_phi[:, :ns, :ns] = phi
    full_gamma[:, :ns] = gamma
    if not servo:
        # Ideal steer: the "servo" angles hold gain * cmd of the last plant step.
        full_gamma[:, 4, 0] = out[:, GAIN]
        full_gamma[:, 6, 1] = out[:, GAIN + 1]
    _check_structure(full_phi, full_gamma)
    out[:, PHI : PHI + 64] = full_phi.reshape(m, 64)
    out[:, GAMMA : GAMMA + 16] = full_gamma.reshape(m, 16)
    delays = [delay_steps(v.delay, config.plant_step) if config.delay else 0 for v, _ in pairs]
    switches = np.array([delay_switch(d, substeps) for d in delays])
    period_phi, first, second = period_maps(full_phi, full_gamma, substeps, switches)
    row = PLANT_ROW

    def put(start: int, values: NDArray[np.float64]) -> None:
        out[:, start : start + values[0].size] = values.reshape(m, -1)

    put(row.period_chassis, period_phi[:, :4])  # v, r, psi, y: every column
    put(row.period_servo, np.stack([period_phi[:, i, a : a + 2] for i, a in _SERVO_ROWS], 1))
    put(row.period_first, first)
    put(row.period_second, second)
    put(row.period_rate_limit, out[:, RATE_LIMIT : RATE_LIMIT + 2].copy())
    out[:, PERIOD_DELAY] = delays
    if servo:
        put(row.rate_bound, rate_bound_rows(full_phi, full_gamma, substeps, switches))
    out.flags.writeable = False
    return out


def delay_switch(delay: int, substeps: int) -> int:
    """Return the first plant step of a period fed by a newer command than step 0.

    Parameters
    ----------
    delay : int
        Delay [plant steps].
    substeps : int
        Plant steps per period.

    Returns
    -------
    int
        The switch step of :func:`advance_linear` (see :func:`delay_source`);
        ``substeps`` when one command feeds the whole period.
    """
    first = delay_source.py_func(delay, substeps, 0)
    for j in range(1, substeps):
        if delay_source.py_func(delay, substeps, j) != first:
            return j
    return substeps


def period_maps(
    phi: NDArray[np.float64],
    gamma: NDArray[np.float64],
    substeps: int,
    switch: int | NDArray[np.int64],
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Lift one plant step's map to the period: ``x_P = Phi^P x_0 + G_1 u_1 + G_2 u_2``.

    ``u_1`` feeds plant steps ``0 .. switch - 1`` and ``u_2`` the rest, as the
    delay line does (:func:`delay_switch`). The maps keep the one-step map's
    block structure (checked as :func:`chain_parameter_rows` checks the
    one-step map's).

    Parameters
    ----------
    phi : ndarray, shape (..., 8, 8)
        One plant step's state maps.
    gamma : ndarray, shape (..., 8, 2)
        Their input maps.
    substeps : int
        Plant steps per period ``P``.
    switch : int or ndarray of int, shape (...)
        The plant step from which ``u_2`` feeds the chain (``P``: never).

    Returns
    -------
    period_phi : ndarray, shape (..., 8, 8)
    first, second : ndarray, shape (..., 8, 2)
        ``G_1`` and ``G_2``.
    """
    batch = phi.shape[:-2]
    before = (np.arange(substeps) < np.asarray(switch)[..., None]).astype(float)  # (..., P)
    x_map = np.broadcast_to(np.eye(N_STATES), phi.shape).copy()
    first = np.zeros((*batch, N_STATES, 2))
    second = np.zeros((*batch, N_STATES, 2))
    for j in range(substeps):
        x_map, first, second = phi @ x_map, phi @ first, phi @ second
        first += gamma * before[..., j, None, None]
        second += gamma * (1.0 - before[..., j, None, None])
    flat = x_map.reshape(-1, N_STATES, N_STATES)
    _check_structure(flat, first.reshape(-1, N_STATES, 2))
    _check_structure(flat, second.reshape(-1, N_STATES, 2))
    return x_map, first, second


def rate_bound_rows(
    phi: NDArray[np.float64],
    gamma: NDArray[np.float64],
    substeps: int,
    switch: int | NDArray[np.int64],
) -> NDArray[np.float64]:
    """Bounds on each servo's rate and angle change over a period, before any rate limit.

    Without the rate limit, a servo ``z = (angle, rate)`` follows
    ``z_j+1 = phi_s z_j + gamma_s u_j`` with ``u_j = u_1`` before the switch
    and ``u_2`` from it. With ``w = (I - phi_s)^-1 gamma_s`` (the rest state per
    unit command), ``e = z_0 - w u_1`` and ``du = u_2 - u_1``, every plant step's
    rate and angle change are linear in ``(e, du)``, so::

        |rate_j| <= |w_rate u_1| + rate_angle |e_angle| + rate_rate |e_rate| + rate_du |du|
        |angle_j - angle_j-1| <= change_angle |e_angle| + change_rate |e_rate| + change_du |du|

    with each coefficient the largest magnitude over the period's plant
    steps. When both bounds are within the limits, the rate limit cannot act
    in the period (:func:`advance_linear` then takes the lifted map).

    Parameters
    ----------
    phi : ndarray, shape (..., 8, 8)
        One plant step's state maps (each servo its own 2 x 2 block).
    gamma : ndarray, shape (..., 8, 2)
        Their input maps.
    substeps : int
        Plant steps per period.
    switch : int or ndarray of int, shape (...)
        As in :func:`period_maps`.

    Returns
    -------
    ndarray, shape (..., 2, len(RATE_BOUND_ROW))
        The front servo's columns (:data:`RATE_BOUND_ROW`), then the rear's.
    """
    batch = phi.shape[:-2]
    switch = np.asarray(switch)
    out = np.zeros((*batch, 2, len(RATE_BOUND_ROW)))
    r = RATE_BOUND_ROW
    for servo in range(2):
        a = PLANT_STATE.front_angle + 2 * servo
        block = phi[..., a : a + 2, a : a + 2]
        step_input = gamma[..., a : a + 2, servo]
        steady = np.linalg.solve(np.eye(2) - block, step_input[..., None])[..., 0]
        power = np.broadcast_to(np.eye(2), block.shape).copy()
        forced = np.zeros((*batch, 2))  # the du part of e_j
        rates = np.zeros((*batch, 3))
        changes = np.zeros((*batch, 3))
        for j in range(1, substeps + 1):
            before, forced_before = power, forced
            power = block @ power
            fed = (j - 1 >= switch)[..., None]  # plant step j - 1 is fed u_2
            forced = (block @ forced[..., None])[..., 0] + step_input * fed
            rate = np.stack([power[..., 1, 0], power[..., 1, 1], forced[..., 1]], -1)
            change = np.stack(
                [
                    power[..., 0, 0] - before[..., 0, 0],
                    power[..., 0, 1] - before[..., 0, 1],
                    forced[..., 0] - forced_before[..., 0],
                ],
                -1,
            )
            rates = np.maximum(rates, np.abs(rate))
            changes = np.maximum(changes, np.abs(change))
        out[..., servo, [r.steady_angle, r.steady_rate]] = steady
        out[..., servo, [r.rate_angle, r.rate_rate, r.rate_du]] = rates
        out[..., servo, [r.change_angle, r.change_rate, r.change_du]] = changes
    return out


_PHI_ZERO = np.ones((N_STATES, N_STATES), bool)
_PHI_ZERO[:2, :2] = _PHI_ZERO[:4, 4:] = False  # v, r rows: v, r and the servos
_PHI_ZERO[2, :3] = _PHI_ZERO[3, :4] = False  # psi: v, r, psi; y: the chassis
_PHI_ZERO[4:6, 4:6] = _PHI_ZERO[6:8, 6:8] = False  # each servo its own block
_GAMMA_ZERO = np.zeros((N_STATES, 2), bool)
_GAMMA_ZERO[4:6, 1] = _GAMMA_ZERO[6:8, 0] = True  # each servo its own command


_SERVO_ROWS = ((4, 4), (5, 4), (6, 6), (7, 6))
"""Each servo row of the state map and the first column of its servo's block."""

_STRUCTURE_TOLERANCE = 1e-12
"""Entries outside the block structure up to this fraction of the map's largest are rounding."""


def _check_structure(phi: NDArray[np.float64], gamma: NDArray[np.float64]) -> None:
    # The kernel's linear step skips the entries that the chain's structure
    # makes zero. The matrix exponential leaves rounding there (1e-16 of the
    # map's scale): entries up to _STRUCTURE_TOLERANCE times the largest entry
    # of the env's map [phi, gamma] are set to zero in place, so the structure
    # holds exactly; a larger one raises.
    scale = np.maximum(np.abs(phi).max(axis=(1, 2)), np.abs(gamma).max(axis=(1, 2)))
    tol = (_STRUCTURE_TOLERANCE * scale)[:, None]
    if np.any(np.abs(phi[:, _PHI_ZERO]) > tol) or np.any(np.abs(gamma[:, _GAMMA_ZERO]) > tol):
        raise RuntimeError(
            "a one-plant-step map has a nonzero entry outside the chain's block structure"
        )
    phi[:, _PHI_ZERO] = 0.0
    gamma[:, _GAMMA_ZERO] = 0.0
