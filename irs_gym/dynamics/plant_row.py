"""The linear period's parameter row: its layout, and its builder from a car and a speed.

Each env's parameters are one row of a table (:data:`TABLE_COLUMNS`, blocks
:data:`PLANT_ROW`): the one-plant-step maps, the period maps and rate bounds
for the car's delay, the limits, the lateral-acceleration row, the steer
gains and the nonlinear chassis' parameters. Envs that share a car and a
speed share a row. :func:`chain_parameter_rows` builds rows, many at once;
:mod:`irs_gym.dynamics.period` runs them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from irs_gym.dynamics import tires
from irs_gym.dynamics.actuator import delay_steps
from irs_gym.dynamics.chain import ChainConfig, chain_matrices
from irs_gym.dynamics.compiled import jit
from irs_gym.dynamics.layout import PLANT_STATE, blocks, columns
from irs_gym.dynamics.zoh import zoh
from irs_gym.vehicles import Vehicle

__all__ = [
    "N_STATES",
    "PLANT_ROW",
    "RATE_BOUND_ROW",
    "TABLE_COLUMNS",
    "chain_parameter_rows",
    "delay_inputs",
    "delay_source",
    "delay_switch",
    "period_maps",
    "rate_bound_rows",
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


@jit(inline="always")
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


@jit()
def delay_inputs(delay: int, substeps: int) -> tuple[int, int, int]:
    """Return which stacked commands feed a period's plant steps, and from which step.

    Parameters
    ----------
    delay : int
        Delay ``D`` [plant steps].
    substeps : int
        Plant steps per period ``P``.

    Returns
    -------
    first, second, switch : int
        Plant steps ``0 .. switch - 1`` get the command of ``first`` periods
        ago, the others that of ``second`` (:func:`delay_source`); ``switch
        = P`` (and ``second = first``) when one command feeds the whole period.
    """
    first = delay_source(delay, substeps, 0)
    for j in range(1, substeps):
        if delay_source(delay, substeps, j) != first:
            return first, delay_source(delay, substeps, j), j
    return first, first, substeps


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
        The switch step of the linear period (see :func:`delay_source`);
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
    in the period (:func:`~irs_gym.dynamics.period.advance_linear` then takes the lifted map).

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
