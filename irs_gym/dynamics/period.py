"""One control period of the steer chain and chassis, compiled: the simulator's one implementation.

Every simulation of the IRS car, the public :class:`~irs_gym.dynamics.Plant`,
the single env and the native vector env, advances the car through
:func:`advance_linear` (the linear bicycle model) or
:func:`irs_gym.dynamics.tire_period.advance_tires` (saturating tires), loops
over the period's plant steps compiled by numba. Per plant step, in the
order of the testbed's signal path:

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

Why a compiled loop over the plant steps
----------------------------------------
The loop is the model as written: no lifted map over the period, no
fallback where the rate limit engages, no BLAS. It gives an env the same bits
in any batch (each env's arithmetic is its own, in a fixed order) and needs no
thread settings. The joint map is block triangular (the servos do not see the
chassis; ``v`` and ``r`` do not see ``psi`` and ``y``), and the loop
multiplies only the blocks that can be nonzero; :func:`chain_parameter_rows`
checks that the others are exactly zero.

One env's plant step is a chain of dependent multiply-adds: run alone it is
bound by their latency. :func:`advance_linear` therefore runs :data:`LANES`
envs side by side, one per SIMD lane (the loop over the lanes is the
innermost, over a workspace laid out lane by lane, which the compiler turns
into vector instructions); each lane does exactly the scalar arithmetic of
its env, in the same order, so a batch of N still equals N single runs to the
bit (``benchmarks/plant_throughput.py`` measures what the lanes gain).

State and parameters
--------------------
The state of an env is always 8 numbers, ``[v, r, psi, y, delta_f,
delta_f_rate, delta_r, delta_r_rate]``. With ideal steer (no servo
dynamics) the "servo" rows hold the steer angle of the last plant step,
``gain * cmd``, and a zero rate, so the chassis rows are the 4-state ZOH of
the chassis with the ideal steer and the steer angles read the same way.

Each env's parameters are one row of a table (:data:`TABLE_COLUMNS`): the
one-plant-step maps, the limits, the lateral-acceleration row, the steer
gains and the nonlinear chassis' parameters. Envs that share a car and a
speed share a row.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numba
import numpy as np
from numpy.typing import NDArray

from irs_gym.dynamics import tires
from irs_gym.dynamics.actuator import clamp_servo
from irs_gym.dynamics.chain import ChainConfig, chain_matrices
from irs_gym.dynamics.layout import COMMAND, PLANT_FLAGS, PLANT_READOUTS, PLANT_STATE, blocks
from irs_gym.dynamics.zoh import zoh
from irs_gym.vehicles import Vehicle

__all__ = [
    "LANES",
    "LANE_WORK",
    "N_STATES",
    "PLANT_ROW",
    "TABLE_COLUMNS",
    "WORK_SIZE",
    "PlantArrays",
    "advance_linear",
    "begin_periods",
    "chain_parameter_rows",
    "delay_source",
    "workspace",
]

N_STATES = len(PLANT_STATE)
"""Length of an env's chain state ``[v, r, psi, y, delta_f, delta_f', delta_r, delta_r']``."""

PLANT_ROW = blocks(
    "PlantRow",
    (
        ("phi", 64),  # one plant step's state map, phi[a, b] at phi + 8 a + b
        ("gamma", 16),  # input map, gamma[a, c] at gamma + 2 a + c
        ("rate_limit", 2),  # front, rear [rad/s] (inf: none)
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
ACCEL_STATE, ACCEL_INPUT, GAIN = PLANT_ROW.accel_state, PLANT_ROW.accel_input, PLANT_ROW.gain
CHASSIS, SERVO = PLANT_ROW.chassis, PLANT_ROW.servo
TABLE_COLUMNS = PLANT_ROW.end
"""Columns of a parameter row."""

LANES = 8
"""Envs :func:`advance_linear` advances side by side (two AVX2 registers of float64)."""

_N_PARAMETERS = RATE_LIMIT + 2  # a lane copies the maps and the rate limits of its row
LANE_WORK = blocks(
    "LaneWork",
    (
        ("state", N_STATES),  # the lanes' states
        ("next_state", N_STATES),  # their states after the plant step
        ("parameters", _N_PARAMETERS),  # the row's columns 0 .. rate_limit + 1
        ("inputs", 5),  # commands up to the switch (front, rear), after it, the switch step
        ("hits", 2),  # plant steps rate-limited, front and rear
    ),
)
"""Rows of :func:`advance_linear`'s workspace, :data:`LANES` values each."""
_X, _XN, _P = LANE_WORK.state, LANE_WORK.next_state, LANE_WORK.parameters
_INPUTS, _HITS = LANE_WORK.inputs, LANE_WORK.hits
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
def advance_linear(
    plant: PlantArrays,
    commands: NDArray,
    substeps: int,
    plant_step: float,
    saturate: bool,
    rate_limit: bool,
    work: NDArray,
    lane_rows: NDArray,
) -> None:
    """Advance every env of the linear chain by one control period (see the module docs).

    The envs go :data:`LANES` at a time through the plant steps, side by side
    in ``work`` (the last group's idle lanes run from rest); each env's
    arithmetic is its own, in the same order in any group. A lane's
    parameters are copied only when its row changes.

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
        Plant steps per period.
    plant_step : float
        Plant step [s].
    saturate, rate_limit : bool
        Whether the chain saturates commands and rate-limits the servos
        (rate-limit only with servo dynamics).
    work : ndarray, shape (WORK_SIZE,)
        The lanes' workspace, kept between calls with ``lane_rows``.
    lane_rows : ndarray of int64, shape (2 LANES,)
        Which row of ``table`` each lane's parameters in ``work`` are (-1:
        none), then whether each lane is idle and at rest (1) or not (0): set
        all to -1 and 0 whenever ``table`` or ``rows`` change, or ``work``
        is new (the kernel keeps them up to date otherwise).
    """
    state, history, table, rows = plant.state, plant.history, plant.table, plant.rows
    delays, flags, readouts = plant.delays, plant.flags, plant.readouts
    begin_periods(history, commands, table, rows, saturate, flags)
    n = state.shape[0]
    last_delay = -1
    first = second = switch = 0
    for base in range(0, n, LANES):
        count = min(LANES, n - base)
        for lane in range(LANES):
            if lane >= count:
                # An idle lane runs from rest on any (finite) parameters: it stays
                # at zero, so it is zeroed only when an env used it last.
                if lane_rows[LANES + lane] == 0:
                    lane_rows[LANES + lane] = 1
                    for k in range(_HITS + 2):
                        if k < _P or k >= _INPUTS:
                            work[k * LANES + lane] = 0.0
                    work[(_INPUTS + 4) * LANES + lane] = substeps
                continue
            lane_rows[LANES + lane] = 0
            e = base + lane
            ri = rows[e]
            if ri != lane_rows[lane]:
                lane_rows[lane] = ri
                for c in range(_N_PARAMETERS):
                    work[(_P + c) * LANES + lane] = table[ri, c]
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
        _lanes_steps(work, substeps, plant_step, rate_limit)
        for lane in range(count):
            # The state, the rate-limited fractions, the last inputs and a_y.
            e = base + lane
            ri = rows[e]
            last = 2 if substeps - 1 >= work[(_INPUTS + 4) * LANES + lane] else 0
            u0 = work[(_INPUTS + last) * LANES + lane]
            u1 = work[(_INPUTS + last + 1) * LANES + lane]
            accel = table[ri, ACCEL_INPUT] * u0 + table[ri, ACCEL_INPUT + 1] * u1
            for k in range(N_STATES):
                x = work[(_X + k) * LANES + lane]
                state[e, k] = x
                accel += table[ri, ACCEL_STATE + k] * x
            flags[e, PLANT_FLAGS.front_rate_limited] = work[_HITS * LANES + lane] / substeps
            flags[e, PLANT_FLAGS.rear_rate_limited] = work[(_HITS + 1) * LANES + lane] / substeps
            readouts[e, PLANT_READOUTS.lateral_acceleration] = accel
            readouts[e, PLANT_READOUTS.front_input] = u0
            readouts[e, PLANT_READOUTS.rear_input] = u1


# ------------------------------------------------------------- parameters


def chain_parameter_rows(
    pairs: Sequence[tuple[Vehicle, float]], config: ChainConfig
) -> NDArray[np.float64]:
    """Parameter rows of many (vehicle, speed) pairs, the one-step maps computed together.

    Parameters
    ----------
    pairs : sequence of (Vehicle, float)
        Vehicles (with a front steer) and forward speeds [m/s].
    config : ChainConfig
        Chain configuration (plant step, servo dynamics).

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
    out.flags.writeable = False
    return out


_PHI_ZERO = np.ones((N_STATES, N_STATES), bool)
_PHI_ZERO[:2, :2] = _PHI_ZERO[:4, 4:] = False  # v, r rows: v, r and the servos
_PHI_ZERO[2, :3] = _PHI_ZERO[3, :4] = False  # psi: v, r, psi; y: the chassis
_PHI_ZERO[4:6, 4:6] = _PHI_ZERO[6:8, 6:8] = False  # each servo its own block
_GAMMA_ZERO = np.zeros((N_STATES, 2), bool)
_GAMMA_ZERO[4:6, 1] = _GAMMA_ZERO[6:8, 0] = True  # each servo its own command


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
