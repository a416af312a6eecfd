"""One control period of the steer chain and chassis, compiled: the simulator's one implementation.

Every simulation of the IRS car, the public :class:`~irs_gym.dynamics.Plant`,
the single env and the native vector env, advances the car through
:func:`advance_linear` (the linear bicycle model) or
:func:`advance_tires` (saturating tires), a per-env loop over the period's
plant steps compiled by numba. Per plant step, in the order of the
testbed's signal path:

1. saturation: ``cmd = clip(cmd, -command_limit, command_limit)`` (once per
   period: the command is held over it);
2. delay: plant step ``j`` of the period receives the command issued
   ``src_j = ceil((D - j) / P)`` control steps ago (``D`` the delay in plant
   steps, ``P`` the plant steps per period; 0 once ``j >= D``), an exact
   sample shift;
3. linear servo + chassis: the exact zero-order-hold map of the joint
   continuous system over one plant step
   (:func:`~irs_gym.dynamics.chain.chain_matrices`, discretized by
   :func:`~irs_gym.dynamics.discretize.zoh`); with saturating tires one
   classical RK4 step of the nonlinear chassis
   (:func:`~irs_gym.dynamics.tires.chassis_derivative`) and the servos;
4. rate limit: each servo's rate is clipped to ``+-rate_limit`` and its angle
   change over the step to ``+-rate_limit * plant_step``
   (:func:`clamp_servo`).

In a plant step where the clamp engages, the chassis has integrated the
unclamped servo angle over that step (the clamp acts at the step's end); the
difference is second order in the plant step.

Why a compiled per-env loop
---------------------------
The loop is the model as written: no lifted map over the period, no
fallback where the rate limit engages, no BLAS. It costs the same per env for
one env and for 4096, it gives an env the same bits in any batch (each env's
arithmetic is its own, in a fixed order), and it needs no thread settings.
The joint map is block triangular (the servos do not see the chassis; ``v``
and ``r`` do not see ``psi`` and ``y``), and the loop multiplies only the
blocks that can be nonzero; :func:`chain_parameter_rows` checks that the
others are exactly zero.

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

import numba
import numpy as np
from numpy.typing import NDArray

from irs_gym.dynamics import tires
from irs_gym.dynamics.chain import ChainConfig, chain_matrices
from irs_gym.dynamics.discretize import zoh
from irs_gym.vehicles import Vehicle

__all__ = [
    "N_STATES",
    "TABLE_COLUMNS",
    "TIRE_LAW_CODES",
    "advance_linear",
    "advance_tires",
    "advance_tires_env",
    "chain_parameter_rows",
    "clamp_servo",
    "delay_source",
]

N_STATES = 8
"""Length of an env's chain state ``[v, r, psi, y, delta_f, delta_f', delta_r, delta_r']``."""

# Columns of a parameter row (see chain_parameter_rows).
PHI = 0  # 64: one plant step's state map, phi[a, b] at PHI + 8 a + b
GAMMA = 64  # 16: input map, gamma[a, c] at GAMMA + 2 a + c
RATE_LIMIT = 80  # 2: front, rear [rad/s] (inf: none)
COMMAND_LIMIT = 82  # 2: front, rear [V]
ACCEL_STATE = 84  # 8: a_y = ACCEL_STATE . x + ACCEL_INPUT . u
ACCEL_INPUT = 92  # 2
GAIN = 94  # 2: steer gains [rad/V]
CHASSIS = 96  # 9: tires.CHASSIS_PARAMETERS (m, Iz, a, b, Cf, Cr, F_max_f, F_max_r, U)
SERVO = 105  # 6: angle'' = k_angle angle + k_rate angle' + k_cmd cmd, front then rear
TABLE_COLUMNS = 111
"""Columns of a parameter row."""

TIRE_LAW_CODES: dict[str, int] = {"linear": 0, "brush": 1, "pacejka": 2}
"""The kernel's code of each tire law (``ChainConfig.tire_model``)."""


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
def clamp_servo(
    angle_before: float, angle_after: float, rate_after: float, rate_limit: float, plant_step: float
) -> tuple[float, float, bool]:
    """Apply a servo's gearing rate limit to one plant step.

    The rate state is clipped to ``+-rate_limit`` and the angle change over
    the step to ``+-rate_limit * plant_step``, so that neither the rate state
    nor the finite-difference rate exceeds the limit.

    Parameters
    ----------
    angle_before : float
        Steer angle at the start of the step [rad].
    angle_after, rate_after : float
        Angle [rad] and rate [rad/s] at the end of the step, unclamped.
    rate_limit : float
        Rate limit [rad/s] (``inf``: none).
    plant_step : float
        Step [s].

    Returns
    -------
    angle, rate : float
        The clamped end-of-step angle and rate (the unclamped values where the
        limit does not act: recomputing them would perturb their rounding).
    engaged : bool
        Whether the limit changed anything.
    """
    rate = min(max(rate_after, -rate_limit), rate_limit)
    max_change = rate_limit * plant_step
    change = angle_after - angle_before
    clipped = min(max(change, -max_change), max_change)
    angle = angle_after if clipped == change else angle_before + clipped
    return angle, rate, (rate != rate_after) or (clipped != change)


@numba.njit(cache=True, inline="always")
def _begin_period(
    e: int,
    history: NDArray,
    front: float,
    rear: float,
    table: NDArray,
    ri: int,
    saturate: bool,
    flags: NDArray,
) -> None:
    # Saturation of the period's commands, then the delay line moves on: the
    # saturated commands enter slot 0.
    if saturate:
        lf, lr = table[ri, COMMAND_LIMIT], table[ri, COMMAND_LIMIT + 1]
        sf = min(max(front, -lf), lf)
        sr = min(max(rear, -lr), lr)
    else:
        sf, sr = front, rear
    flags[e, 0] = 1.0 if sf != front else 0.0
    flags[e, 1] = 1.0 if sr != rear else 0.0
    for i in range(history.shape[1] - 1, 0, -1):
        history[e, i, 0] = history[e, i - 1, 0]
        history[e, i, 1] = history[e, i - 1, 1]
    history[e, 0, 0] = sf
    history[e, 0, 1] = sr


@numba.njit(cache=True, inline="always")
def _linear_step(
    table: NDArray, ri: int, x: tuple, u0: float, u1: float
) -> tuple[float, float, float, float, float, float, float, float]:
    # One plant step's exact map on the blocks that can be nonzero (servo rows
    # see only their own servo and command; v and r do not see psi and y; psi
    # does not see y): x = (v, r, psi, y, df, dfr, dr, drr).
    v, r, psi, y, df, dfr, dr, drr = x
    t, p, g = table, PHI, GAMMA
    s0 = t[ri, p + 4] * df + t[ri, p + 5] * dfr + t[ri, p + 6] * dr + t[ri, p + 7] * drr
    s1 = t[ri, p + 12] * df + t[ri, p + 13] * dfr + t[ri, p + 14] * dr + t[ri, p + 15] * drr
    s2 = t[ri, p + 20] * df + t[ri, p + 21] * dfr + t[ri, p + 22] * dr + t[ri, p + 23] * drr
    s3 = t[ri, p + 28] * df + t[ri, p + 29] * dfr + t[ri, p + 30] * dr + t[ri, p + 31] * drr
    nv = t[ri, p] * v + t[ri, p + 1] * r + s0 + t[ri, g] * u0 + t[ri, g + 1] * u1
    nr = t[ri, p + 8] * v + t[ri, p + 9] * r + s1 + t[ri, g + 2] * u0 + t[ri, g + 3] * u1
    npsi = t[ri, p + 16] * v + t[ri, p + 17] * r + t[ri, p + 18] * psi
    npsi = npsi + s2 + t[ri, g + 4] * u0 + t[ri, g + 5] * u1
    ny = t[ri, p + 24] * v + t[ri, p + 25] * r + t[ri, p + 26] * psi + t[ri, p + 27] * y
    ny = ny + s3 + t[ri, g + 6] * u0 + t[ri, g + 7] * u1
    return (
        nv,
        nr,
        npsi,
        ny,
        t[ri, p + 36] * df + t[ri, p + 37] * dfr + t[ri, g + 8] * u0,
        t[ri, p + 44] * df + t[ri, p + 45] * dfr + t[ri, g + 10] * u0,
        t[ri, p + 54] * dr + t[ri, p + 55] * drr + t[ri, g + 13] * u1,
        t[ri, p + 62] * dr + t[ri, p + 63] * drr + t[ri, g + 15] * u1,
    )


@numba.njit(cache=True, inline="always")
def _clamp_step(
    before: tuple, x: tuple, rf: float, rr: float, dt: float
) -> tuple[tuple[float, float, float, float, float, float, float, float], bool, bool]:
    # The rate clamp of both servos on one plant step's result.
    df, dfr, hit_f = clamp_servo(before[4], x[4], x[5], rf, dt)
    dr, drr, hit_r = clamp_servo(before[6], x[6], x[7], rr, dt)
    return (x[0], x[1], x[2], x[3], df, dfr, dr, drr), hit_f, hit_r


@numba.njit(cache=True, inline="always")
def _load(state: NDArray, e: int) -> tuple[float, float, float, float, float, float, float, float]:
    return (
        state[e, 0], state[e, 1], state[e, 2], state[e, 3],
        state[e, 4], state[e, 5], state[e, 6], state[e, 7],
    )  # fmt: skip


@numba.njit(cache=True, inline="always")
def _end_period(
    e: int,
    x: tuple,
    hits_f: int,
    hits_r: int,
    u0: float,
    u1: float,
    state: NDArray,
    table: NDArray,
    ri: int,
    substeps: int,
    flags: NDArray,
    readouts: NDArray,
) -> None:
    # Store the state, the rate-limited fractions, the last inputs and a_y.
    accel = table[ri, ACCEL_INPUT] * u0 + table[ri, ACCEL_INPUT + 1] * u1
    for i in range(N_STATES):
        state[e, i] = x[i]
        accel += table[ri, ACCEL_STATE + i] * x[i]
    flags[e, 2] = hits_f / substeps
    flags[e, 3] = hits_r / substeps
    readouts[e, 0] = accel
    readouts[e, 1] = u0
    readouts[e, 2] = u1


@numba.njit(cache=True)
def _derivative(
    x: NDArray,
    u0: float,
    u1: float,
    row: NDArray,
    servo: bool,
    law: int,
    shape: float,
    out: NDArray,
) -> None:
    # d/dt of the 8-state chain with the nonlinear chassis: the chassis of
    # tires.chassis_rates at the servo angles (or gain * cmd with ideal steer),
    # and the servos' linear rows.
    if servo:
        steer_f, steer_r = x[4], x[6]
    else:
        steer_f, steer_r = row[GAIN] * u0, row[GAIN + 1] * u1
    c = CHASSIS
    dv, dr, dpsi, dy = tires.chassis_rates(
        x[0], x[1], x[2], steer_f, steer_r,
        row[c], row[c + 1], row[c + 2], row[c + 3], row[c + 4], row[c + 5],
        row[c + 6], row[c + 7], row[c + 8], law, shape,
    )  # fmt: skip
    out[0], out[1], out[2], out[3] = dv, dr, dpsi, dy
    if servo:
        s = SERVO
        out[4] = x[5]
        out[5] = row[s] * x[4] + row[s + 1] * x[5] + row[s + 2] * u0
        out[6] = x[7]
        out[7] = row[s + 3] * x[6] + row[s + 4] * x[7] + row[s + 5] * u1
    else:
        out[4] = out[5] = out[6] = out[7] = 0.0


@numba.njit(cache=True)
def _rk4_step(
    x: NDArray,
    u0: float,
    u1: float,
    dt: float,
    row: NDArray,
    servo: bool,
    law: int,
    shape: float,
    work: NDArray,
) -> None:
    # One classical RK4 step of the nonlinear chain, the command held; x in place.
    k1, k2, k3, k4, y = work[0], work[1], work[2], work[3], work[4]
    _derivative(x, u0, u1, row, servo, law, shape, k1)
    for i in range(N_STATES):
        y[i] = x[i] + (0.5 * dt) * k1[i]
    _derivative(y, u0, u1, row, servo, law, shape, k2)
    for i in range(N_STATES):
        y[i] = x[i] + (0.5 * dt) * k2[i]
    _derivative(y, u0, u1, row, servo, law, shape, k3)
    for i in range(N_STATES):
        y[i] = x[i] + dt * k3[i]
    _derivative(y, u0, u1, row, servo, law, shape, k4)
    for i in range(N_STATES):
        x[i] = x[i] + (dt / 6.0) * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i])
    if not servo:
        x[4], x[5], x[6], x[7] = row[GAIN] * u0, 0.0, row[GAIN + 1] * u1, 0.0


@numba.njit(cache=True)
def advance_tires_env(
    e: int,
    state: NDArray,
    history: NDArray,
    front: float,
    rear: float,
    table: NDArray,
    ri: int,
    delay: int,
    substeps: int,
    plant_step: float,
    saturate: bool,
    rate_limit: bool,
    servo: bool,
    law: int,
    shape: float,
    flags: NDArray,
    readouts: NDArray,
    work: NDArray,
) -> None:
    """Advance env ``e`` of the saturating-tire chain by one control period (RK4 per plant step).

    Parameters
    ----------
    e : int
        Env index.
    state, history : ndarray
        As in :func:`advance_linear`.
    front, rear : float
        The period's commands before saturation [V].
    table : ndarray
        Parameter rows.
    ri : int
        The env's row of ``table``.
    delay : int
        The env's delay [plant steps].
    substeps, plant_step, saturate, rate_limit
        As in :func:`advance_linear`.
    servo : bool
        Whether the chain has servo dynamics (else ideal steer, ``gain * cmd``).
    law : int
        Tire law (:data:`TIRE_LAW_CODES`, 1 or 2).
    shape : float
        Pacejka shape factor.
    flags, readouts
        As in :func:`advance_linear`.
    work : ndarray, shape (5, 8)
        Scratch space.
    """
    _begin_period(e, history, front, rear, table, ri, saturate, flags)
    x = state[e]
    row = table[ri]
    rf, rr = row[RATE_LIMIT], row[RATE_LIMIT + 1]
    hits_f = hits_r = 0
    u0 = u1 = 0.0
    for j in range(substeps):
        src = delay_source(delay, substeps, j)
        u0, u1 = history[e, src, 0], history[e, src, 1]
        angle_f, angle_r = x[4], x[6]
        _rk4_step(x, u0, u1, plant_step, row, servo, law, shape, work)
        if rate_limit and servo:
            x[4], x[5], hit = clamp_servo(angle_f, x[4], x[5], rf, plant_step)
            hits_f += hit
            x[6], x[7], hit = clamp_servo(angle_r, x[6], x[7], rr, plant_step)
            hits_r += hit
    flags[e, 2] = hits_f / substeps
    flags[e, 3] = hits_r / substeps
    readouts[e, 1] = u0
    readouts[e, 2] = u1
    c = CHASSIS
    readouts[e, 0] = tires.lateral_acceleration_scalar(
        x[0], x[1], x[4], x[6],
        row[c], row[c + 2], row[c + 3], row[c + 4], row[c + 5],
        row[c + 6], row[c + 7], row[c + 8], law, shape,
    )  # fmt: skip


@numba.njit(cache=True)
def advance_linear(
    state: NDArray,
    history: NDArray,
    commands: NDArray,
    table: NDArray,
    rows: NDArray,
    delays: NDArray,
    substeps: int,
    plant_step: float,
    saturate: bool,
    rate_limit: bool,
    flags: NDArray,
    readouts: NDArray,
) -> None:
    """Advance every env of the linear chain by one control period (see the module docs).

    Each env's state lives in local variables over the period.

    Parameters
    ----------
    state : ndarray, shape (n_envs, 8)
        Chain states, advanced in place.
    history : ndarray, shape (n_envs, H + 1, 2)
        Saturated commands, newest first; shifted by one and the period's
        commands written into slot 0 [V].
    commands : ndarray, shape (n_envs, 2)
        Front and rear commands [V], before saturation.
    table : ndarray, shape (m, TABLE_COLUMNS)
        Parameter rows.
    rows : ndarray of int64, shape (n_envs,)
        Each env's row of ``table``.
    delays : ndarray of int64, shape (n_envs,)
        Each env's delay [plant steps]; ``ceil(delay / substeps) <= H``.
    substeps : int
        Plant steps per period.
    plant_step : float
        Plant step [s].
    saturate, rate_limit : bool
        Whether the chain saturates commands and rate-limits the servos
        (rate-limit only with servo dynamics).
    flags : ndarray, shape (n_envs, 4)
        Out: front/rear saturated (1.0 or 0.0), front/rear fraction of plant
        steps rate-limited.
    readouts : ndarray, shape (n_envs, 3)
        Out: lateral acceleration at the period's end [m/s^2], the commands
        of its last plant step (front, rear) [V].
    """
    for e in range(state.shape[0]):
        ri = rows[e]
        _begin_period(e, history, commands[e, 0], commands[e, 1], table, ri, saturate, flags)
        x = _load(state, e)
        rf, rr = table[ri, RATE_LIMIT], table[ri, RATE_LIMIT + 1]
        hits_f = hits_r = 0
        u0 = u1 = 0.0
        for j in range(substeps):
            src = delay_source(delays[e], substeps, j)
            u0, u1 = history[e, src, 0], history[e, src, 1]
            new = _linear_step(table, ri, x, u0, u1)
            if rate_limit:
                new, hit_f, hit_r = _clamp_step(x, new, rf, rr, plant_step)
                hits_f += hit_f
                hits_r += hit_r
            x = new
        _end_period(e, x, hits_f, hits_r, u0, u1, state, table, ri, substeps, flags, readouts)


@numba.njit(cache=True)
def advance_tires(
    state: NDArray,
    history: NDArray,
    commands: NDArray,
    table: NDArray,
    rows: NDArray,
    delays: NDArray,
    substeps: int,
    plant_step: float,
    saturate: bool,
    rate_limit: bool,
    servo: bool,
    law: int,
    shape: float,
    flags: NDArray,
    readouts: NDArray,
) -> None:
    """Advance every env of the saturating-tire chain by one period (:func:`advance_tires_env`).

    Parameters are as in :func:`advance_linear`, and ``servo``, ``law`` and
    ``shape`` as in :func:`advance_tires_env`.
    """
    work = np.empty((5, N_STATES))
    for e in range(state.shape[0]):
        advance_tires_env(
            e, state, history, commands[e, 0], commands[e, 1], table, rows[e], delays[e],
            substeps, plant_step, saturate, rate_limit, servo, law, shape, flags, readouts, work,
        )  # fmt: skip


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


def _check_structure(phi: NDArray[np.float64], gamma: NDArray[np.float64]) -> None:
    # The kernel's linear step skips the entries that the chain's structure
    # makes zero; they must be exactly zero in the computed maps.
    if np.any(phi[:, _PHI_ZERO] != 0.0) or np.any(gamma[:, _GAMMA_ZERO] != 0.0):
        raise RuntimeError(
            "a one-plant-step map has a nonzero entry outside the chain's block structure"
        )
