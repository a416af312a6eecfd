"""One control period of the chain with saturating tires, compiled (classical RK4 per plant step).

The same period as :func:`irs_gym.dynamics.period.advance_linear` (saturation
and delay line by :func:`~irs_gym.dynamics.period.begin_periods`, the
commands of each plant step by :func:`~irs_gym.dynamics.period.delay_source`,
the rate limit by :func:`~irs_gym.dynamics.actuator.clamp_servo`) with the
nonlinear chassis of :func:`irs_gym.dynamics.tires.chassis_rates` integrated
by one classical RK4 step per plant step, one env at a time. The parameter
rows are :func:`~irs_gym.dynamics.plant_row.chain_parameter_rows`'.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from irs_gym.dynamics import tires
from irs_gym.dynamics.actuator import clamp_servo
from irs_gym.dynamics.compiled import jit
from irs_gym.dynamics.layout import PLANT_FLAGS, PLANT_READOUTS
from irs_gym.dynamics.layout import PLANT_STATE as _S
from irs_gym.dynamics.period import (
    CHASSIS,
    GAIN,
    N_STATES,
    RATE_LIMIT,
    SERVO,
    PlantArrays,
    begin_periods,
    delay_source,
)

__all__ = ["advance_tires"]


@jit()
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
        steer_f, steer_r = x[_S.front_angle], x[_S.rear_angle]
    else:
        steer_f, steer_r = row[GAIN] * u0, row[GAIN + 1] * u1
    dv, dr, dpsi, dy = tires.chassis_rates(
        x[_S.lateral_velocity], x[_S.yaw_rate], x[_S.yaw_angle], steer_f, steer_r, row,
        CHASSIS, law, shape,
    )  # fmt: skip
    out[_S.lateral_velocity], out[_S.yaw_rate] = dv, dr
    out[_S.yaw_angle], out[_S.lateral_position] = dpsi, dy
    fa, fr, ra, rr = _S.front_angle, _S.front_rate, _S.rear_angle, _S.rear_rate
    if servo:
        s = SERVO
        out[fa] = x[fr]
        out[fr] = row[s] * x[fa] + row[s + 1] * x[fr] + row[s + 2] * u0
        out[ra] = x[rr]
        out[rr] = row[s + 3] * x[ra] + row[s + 4] * x[rr] + row[s + 5] * u1
    else:
        out[fa] = out[fr] = out[ra] = out[rr] = 0.0


@jit()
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
        x[_S.front_angle], x[_S.front_rate] = row[GAIN] * u0, 0.0
        x[_S.rear_angle], x[_S.rear_rate] = row[GAIN + 1] * u1, 0.0


@jit(runtime=True)  # (it allocates its RK4 workspace)
def advance_tires(
    plant: PlantArrays,
    commands: NDArray,
    substeps: int,
    plant_step: float,
    saturate: bool,
    rate_limit: bool,
    servo: bool,
    law: int,
    shape: float,
) -> None:
    """Advance every env of the saturating-tire chain by one control period.

    Parameters
    ----------
    plant, commands, substeps, plant_step
        As in :func:`irs_gym.dynamics.period.advance_linear`.
    saturate, rate_limit : bool
        Whether the chain saturates commands and rate-limits the servos.
    servo : bool
        Whether the chain has servo dynamics (else ideal steer, ``gain * cmd``).
    law : int
        Tire law (:data:`irs_gym.dynamics.tires.TIRE_LAW`: ``brush`` or ``pacejka``).
    shape : float
        Pacejka shape factor.
    """
    state, history, table, rows = plant.state, plant.history, plant.table, plant.rows
    delays, flags, readouts = plant.delays, plant.flags, plant.readouts
    begin_periods(history, commands, table, rows, saturate, flags)
    work = np.empty((5, N_STATES))
    for e in range(state.shape[0]):
        ri, delay = rows[e], delays[e]
        x = state[e]
        row = table[ri]
        rf, rr = row[RATE_LIMIT], row[RATE_LIMIT + 1]
        hits_f = hits_r = 0
        u0 = u1 = 0.0
        for j in range(substeps):
            src = delay_source(delay, substeps, j)
            u0, u1 = history[e, src, 0], history[e, src, 1]
            fa, fr, ra, rra = _S.front_angle, _S.front_rate, _S.rear_angle, _S.rear_rate
            angle_f, angle_r = x[fa], x[ra]
            _rk4_step(x, u0, u1, plant_step, row, servo, law, shape, work)
            if rate_limit and servo:
                x[fa], x[fr], hit = clamp_servo(angle_f, x[fa], x[fr], rf, plant_step)
                hits_f += hit
                x[ra], x[rra], hit = clamp_servo(angle_r, x[ra], x[rra], rr, plant_step)
                hits_r += hit
        flags[e, PLANT_FLAGS.front_rate_limited] = hits_f / substeps
        flags[e, PLANT_FLAGS.rear_rate_limited] = hits_r / substeps
        readouts[e, PLANT_READOUTS.front_input] = u0
        readouts[e, PLANT_READOUTS.rear_input] = u1
        readouts[e, PLANT_READOUTS.lateral_acceleration] = tires.lateral_acceleration_scalar(
            x[_S.lateral_velocity], x[_S.yaw_rate], x[_S.front_angle], x[_S.rear_angle], row,
            CHASSIS, law, shape,
        )  # fmt: skip
