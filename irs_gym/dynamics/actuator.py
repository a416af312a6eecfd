"""Steer actuator chain: second-order servo, rate limit, saturation, delay.

The chain from a command voltage to a steer angle on the testbed is::

    cmd [V] -> saturation +-command_limit -> delay (15 ms) -> servo -> angle [rad]

where the servo is ``gain * wn^2 / (s^2 + 2 zeta wn s + wn^2)`` whose angular
rate is limited by its gearing. This module holds the linear pieces (state
space, transfer function, Pade factor) and the per-plant-step nonlinearities.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from irs_gym.dynamics.compiled import jit
from irs_gym.validation import check_nonnegative, check_positive_int
from irs_gym.vehicles import SteerActuator

if TYPE_CHECKING:
    import control

__all__ = [
    "clamp_rate",
    "clamp_servo",
    "delay_steps",
    "pade_delay",
    "servo_matrices",
    "servo_transfer_function",
]


def servo_matrices(actuator: SteerActuator) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Return the servo's continuous state space ``(A, B)``.

    States ``[angle, angle_rate]`` [rad, rad/s]; input the command [V]::

        angle'' = wn^2 (gain * cmd - angle) - 2 zeta wn angle'

    Parameters
    ----------
    actuator : SteerActuator
        Servo parameters.

    Returns
    -------
    A : ndarray, shape (2, 2)
    B : ndarray, shape (2, 1)
    """
    wn, zeta = actuator.natural_frequency, actuator.damping
    A = np.array([[0.0, 1.0], [-wn * wn, -2.0 * zeta * wn]])
    B = np.array([[0.0], [wn * wn * actuator.gain]])
    return A, B


def servo_transfer_function(actuator: SteerActuator) -> control.TransferFunction:
    """Return the servo's command -> angle transfer function [rad/V].

    Parameters
    ----------
    actuator : SteerActuator
        Servo parameters.

    Returns
    -------
    control.TransferFunction
        ``gain wn^2 / (s^2 + 2 zeta wn s + wn^2)``.
    """
    import control  # (lazy: python-control imports matplotlib)

    wn, zeta = actuator.natural_frequency, actuator.damping
    return control.tf([actuator.gain * wn * wn], [1.0, 2.0 * zeta * wn, wn * wn])


def pade_delay(delay: float, order: int = 1) -> control.TransferFunction:
    """Return the Pade approximation of ``exp(-s delay)``.

    Parameters
    ----------
    delay : float
        Delay [s], >= 0. Zero gives the unit transfer function.
    order : int, optional
        Pade order (numerator and denominator degree), >= 1.

    Returns
    -------
    control.TransferFunction
        All-pass approximation whose numerator holds the non-minimum-phase
        zeros.
    """
    import control  # (lazy: python-control imports matplotlib)

    delay = check_nonnegative(delay, "delay", "s")
    order = check_positive_int(order, "pade_order")
    if delay == 0.0:
        return control.tf([1.0], [1.0])
    num, den = control.pade(delay, order)
    return control.tf(num, den)


def delay_steps(delay: float, plant_step: float) -> int:
    """Return the delay as an integer number of plant steps.

    Parameters
    ----------
    delay : float
        Delay [s].
    plant_step : float
        Plant simulation step [s].

    Returns
    -------
    int
        ``round(delay / plant_step)``.

    Raises
    ------
    ValueError
        If the delay is not an integer multiple of the plant step (to 1e-9).
    """
    ratio = delay / plant_step
    steps = round(ratio)
    if not math.isclose(ratio, steps, rel_tol=0.0, abs_tol=1e-9):
        raise ValueError(
            f"delay ({delay} s) must be an integer multiple of plant_step ({plant_step} s)"
        )
    return int(steps)


@jit(inline="always")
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


def clamp_rate(
    angle_before: NDArray[np.float64],
    angle_after: NDArray[np.float64],
    rate_after: NDArray[np.float64],
    rate_limit: NDArray[np.float64],
    plant_step: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_]]:
    """Apply the gearing's rate limit to one plant step of many servos (:func:`clamp_servo` each).

    The servo's rate state is clipped to ``+-rate_limit`` and the angle change
    over the step to ``+-rate_limit * plant_step``, so that neither the rate
    state nor the finite-difference rate ever exceeds the limit.

    Parameters
    ----------
    angle_before : ndarray
        Steer angle at the start of the step [rad].
    angle_after, rate_after : ndarray
        Angle [rad] and rate [rad/s] at the end of the step from the linear servo.
    rate_limit : ndarray
        Rate limit [rad/s] (``inf`` for none), broadcastable.
    plant_step : float
        Step length [s].

    Returns
    -------
    angle, rate : ndarray
        Clamped end-of-step angle and rate.
    engaged : ndarray of bool
        Where the limit changed anything.
    """
    before, after, rate, limit = np.broadcast_arrays(
        *(
            np.asarray(x, dtype=np.float64)
            for x in (angle_before, angle_after, rate_after, rate_limit)
        )
    )
    angle = np.empty(before.shape)
    clamped = np.empty(before.shape)
    engaged = np.empty(before.shape, dtype=np.bool_)
    _clamp_each(
        before.ravel(), after.ravel(), rate.ravel(), limit.ravel(), float(plant_step),
        angle.reshape(-1), clamped.reshape(-1), engaged.reshape(-1),
    )  # fmt: skip
    return angle, clamped, engaged


@jit()
def _clamp_each(before, after, rate, limit, plant_step, angle, clamped, engaged):
    # clamp_servo element by element (the compiled period's own clamp).
    for i in range(before.size):
        angle[i], clamped[i], engaged[i] = clamp_servo(
            before[i], after[i], rate[i], limit[i], plant_step
        )
