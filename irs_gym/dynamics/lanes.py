"""The linear period's lanes: a group of envs side by side, one per SIMD lane.

:func:`irs_gym.dynamics.period.advance_linear` loads a group of envs into a
workspace laid out lane by lane (:data:`LANE_WORK`, :data:`LANES` values per
row) and runs one of two kernels on it: :func:`lanes_steps`, the period's
plant steps, or :func:`lanes_period`, the lifted period where the rate limit
cannot act. The loop over the lanes is the innermost, so the compiler runs it
in SIMD registers; each lane does exactly its env's scalar arithmetic, in the
same order in any group.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from irs_gym.dynamics.actuator import clamp_servo
from irs_gym.dynamics.compiled import jit
from irs_gym.dynamics.layout import blocks
from irs_gym.dynamics.plant_row import (
    GAMMA,
    N_STATES,
    PERIOD_DELAY,
    PHI,
    PLANT_ROW,
    RATE_BOUND_ROW,
    RATE_LIMIT,
)

__all__ = [
    "BOUND_MARGIN",
    "LANES",
    "LANE_WORK",
    "LIFTED_COLUMNS",
    "STEPPED_COLUMNS",
    "WORK_SIZE",
    "Lanes",
    "lane_rows",
    "lanes_period",
    "lanes_steps",
    "workspace",
]

BOUND_MARGIN = 1e-6
"""Relative margin of the rate-limit bound: a period takes the lifted map only if its
bound is below ``(1 - BOUND_MARGIN)`` times each limit, far above rounding."""

LANES = 8
"""Envs the linear period advances side by side (a 512-bit register of float64)."""

STEPPED_COLUMNS = (PHI, RATE_LIMIT + 2)
"""The table columns (start, stop) a lane copies for an env that runs its plant steps."""
LIFTED_COLUMNS = (PLANT_ROW.period_chassis, PERIOD_DELAY + 1)
"""And for an env that tries the lifted period."""
LANE_WORK = blocks(
    "LaneWork",
    (
        ("state", N_STATES),  # the lanes' states
        ("next_state", N_STATES),  # their states after the plant step (or the period)
        ("parameters", STEPPED_COLUMNS[1] - STEPPED_COLUMNS[0]),  # the row's plant-step block
        ("period", LIFTED_COLUMNS[1] - LIFTED_COLUMNS[0]),  # the row's lifted-period block
        ("inputs", 5),  # commands up to the switch (front, rear), after it, the switch step
        ("hits", 2),  # plant steps rate-limited, front and rear
        ("lifted", 1),  # 1.0 where the lane's period may take the lifted map (then: took it)
    ),
)
"""Rows of the linear period's workspace, :data:`LANES` values each."""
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
"""Length of :func:`~irs_gym.dynamics.period.advance_linear`'s float workspace."""

_ALIGN = 64
"""Byte alignment of the workspace: a cache line, so no SIMD load of a lane row straddles two."""


def workspace() -> NDArray[np.float64]:
    """Return a zeroed workspace for the linear period, 64-byte aligned.

    Each row of the workspace is :data:`LANES` float64 (64 bytes), read with
    one SIMD load per row and plant step; a row that straddles two cache lines
    costs two (numpy aligns a small array to 16 bytes only), which makes the
    period slower (``benchmarks/plant_throughput.py`` measures the period).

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
    """Return a new lane record for the linear period: no rows held, no lane at rest.

    Returns
    -------
    ndarray of int64, shape (3 LANES,)
        -1 (each lane's lifted-period row), 0 (its idle flag), -1 (its
        plant-step row).
    """
    return np.r_[np.full(LANES, -1), np.zeros(LANES), np.full(LANES, -1)].astype(np.int64)


class Lanes(NamedTuple):
    """The linear period's workspace (one record, kept between calls).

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


@jit()
def lanes_steps(work: NDArray, substeps: int, plant_step: float, rate_limit: bool) -> None:
    """Run the period's plant steps of the :data:`LANES` envs in ``work``.

    Each plant step is the exact one-step map on the blocks that can be
    nonzero (servo rows see only their own servo and command; ``v`` and ``r``
    do not see ``psi`` and ``y``; ``psi`` does not see ``y``), then the rate
    clamp. Each output row sums its chassis terms, then its servo terms
    (summed apart), then its inputs, in this order. One call per group and
    period, not one per plant step.

    Parameters
    ----------
    work : ndarray, shape (WORK_SIZE,)
        The group's workspace (rows :data:`LANE_WORK`), advanced in place.
    substeps : int
        Plant steps per period.
    plant_step : float
        Plant step [s].
    rate_limit : bool
        Whether the servos are rate-limited.
    """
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


@jit()
def lanes_period(work: NDArray, plant_step: float, rate_limit: bool) -> None:
    """Take the lifted period of the envs in ``work`` whose rate limit cannot act.

    For each lane whose ``lifted`` row is 1.0 and whose rate bounds
    (:func:`~irs_gym.dynamics.plant_row.rate_bound_rows`) are within the
    limits, the period's exact map ``x_P = Phi^P x_0 + G_1 u_1 + G_2 u_2``
    over the blocks that can be nonzero; the others get ``lifted = 0.0`` and
    keep their state (they run their plant steps next). Each output row sums
    its chassis terms, then its servo terms, then its first inputs, then its
    second, in this order.

    Parameters
    ----------
    work : ndarray, shape (WORK_SIZE,)
        The group's workspace (rows :data:`LANE_WORK`), advanced in place.
    plant_step : float
        Plant step [s] (the angle change the rate limit allows per step).
    rate_limit : bool
        Whether the servos are rate-limited.
    """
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
