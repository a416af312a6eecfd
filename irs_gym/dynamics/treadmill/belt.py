r"""Treadmill: belt speed, its position servo, and the car's pose on the belt.

The IRS holds the scaled car still in inertial space while the belt runs under
it. This module simulates, batched over a leading env axis (a single env is a
batch of one):

* the **belt**: a DC drive behind an industrial speed controller that can only
  *accelerate* the belt (its torque acts one way and is bounded); friction
  alone decelerates it; it never runs backwards;
* the **position servo**: the separate loop that sets the belt's speed command
  from the car's longitudinal position, measured in inertial space (PI on the
  position error, feedforward of the car's own speed, anti-windup);
* the **car's pose on the belt** and the footprint check: the four body
  corners and a flag when any corner leaves the belt.

Frames and signs
----------------
The belt frame is inertial, with its origin at the centre of the belt
rectangle: ``x`` along the belt, positive in the direction the car drives
(the belt surface moves towards ``-x``); ``y`` across it, positive to the
car's left; heading ``psi`` positive counter-clockwise (to the left), zero
when the car faces ``+x``. The belt is the rectangle ``|x| <= length / 2``,
``|y| <= width / 2``. The car's lateral position and heading on the belt are
the bicycle model's ``y`` and ``psi`` (the belt moves only along ``x``). So
``y`` follows the linear model's small-angle kinematics, ``y' = v + U psi``,
while ``x`` below keeps the exact trigonometry; with the saturating tires the
chassis integrates the exact ``y' = U sin(psi) + v cos(psi)``. At the
headings of a lane change (up to about 17 deg) the two kinds of ``y`` differ
by about 1 % of the excursion.

Model
-----
The car drives at ``U`` relative to the belt surface, so its inertial
longitudinal velocity is

.. math:: \dot x = U \cos\psi - v \sin\psi - v_b,

with ``v`` the bicycle model's lateral velocity and ``v_b >= 0`` the belt
speed. The belt obeys

.. math:: \dot v_b = a_m - f(v_b), \qquad f(v_b) = c + v_b / \tau_f,

a Coulomb term ``c`` and a viscous decay of time constant ``tau_f`` (friction
acts only while the belt moves; at rest it holds the belt up to ``c``). The
speed controller turns the speed command ``v_ref`` into a drive acceleration:
friction feedforward for the commanded speed plus a proportional correction,
bounded to what the one-way drive can give::

    a_m = clip(f(v_ref) + (k_s - 1 / tau_f) (v_ref - v_b), 0, a_max)   (v_ref > 0)
    a_m = 0                                                         (v_ref = 0)

so that while the drive is within its range the belt follows its command as
a first-order lag of bandwidth ``k_s``, ``dv_b/dt = k_s (v_ref - v_b)``; when
the command asks the belt to slow faster than friction can, the drive is off
and the belt coasts (``dv_b/dt = -f(v_b)``); a zero command switches the drive
off and friction stops the belt in finite time. The position servo (in the
separate computer) sets

.. math:: v_{ref} = \mathrm{clip}\big(U_{ff} + k_p e + k_i \textstyle\int e\,dt,
          \; 0, \; v_{top}\big), \qquad e = x - x_{set},

(a car ahead of its set point asks for a faster belt) and stops integrating
while the command or the drive is saturated in the direction the error pushes
(conditional-integration anti-windup). ``U_ff`` is the car's speed when
``feedforward`` is on, else 0 (then the integrator carries the whole speed).

Integration
-----------
Per plant step ``dt`` (1 ms by default) the servo is evaluated once and the
drive acceleration held (zero-order hold); the belt's linear friction ODE is
then solved exactly over the step, ``v_b(t) = v_0 + tau_f a (1 - e^{-t /
tau_f})`` with the net acceleration ``a`` at the step's start, including the
exact stopping time when friction brings the belt to rest inside the step.
The car's position integrates the exact belt travel. The car's inputs (``U``,
``psi``, ``v``) are held over a call to :func:`step`, which may advance
several plant steps (one control period).

Because ``k_s dt <= 1`` (checked) the belt never passes its speed command in a
step, so it never exceeds ``top_speed``, and the exact stop keeps it at
``>= 0``.

Default parameters (assumptions)
--------------------------------
The paper gives the belt's size and top speed (4 ft x 8 ft, 15 mi/h) and the
drive's one-way nature, and refers to another report for the treadmill
dynamics, which is not available. The drive and friction numbers are
therefore representative assumptions: a speed-loop bandwidth of 25 rad/s
(40 ms time constant), a drive limit of 5 m/s^2 of belt acceleration (net
about 2.5 m/s^2 left at top speed), a friction decay of 3 s plus 0.3 m/s^2
Coulomb deceleration (coasting deceleration 0.97 m/s^2 at 2 m/s, 1.6 m/s^2
at 4 m/s). The position servo defaults (``k_p = 10 1/s``, ``k_i = 25
1/s^2``, feedforward on) place the position loop's poles, with an ideal speed
loop, at a critically damped pair of 5 rad/s (phase margin 54 deg at
9.6 rad/s with the 40 ms speed lag; closed-loop poles -3.6 and -10.7 +-
7.6j rad/s).

Behaviour with the defaults (car speed ramps from 2 to 4 m/s and back; the
ramps are run in ``tests/dynamics/test_treadmill.py``): while the car speeds
up at what the drive can follow, or slows at up to what friction alone can
follow, the servo holds it within centimetres of its set point; slowing
faster than friction can slow the belt, the car drifts about half a metre
towards the back of the belt before the servo brings it back. An
instantaneous speed change is not physical for a car and moves it by most of
a metre (4 -> 2 m/s: off the belt): feed the servo a car speed that changes
at a car's acceleration.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, fields

import numpy as np
from numpy.typing import ArrayLike, NDArray

from irs_gym.dynamics.compiled import jit
from irs_gym.dynamics.treadmill.params import BeltParams, PositionServoParams
from irs_gym.validation import (
    ParameterError,
    check_positive_int,
)

__all__ = [
    "BeltParams",
    "PositionServoParams",
    "TreadmillState",
    "advance_belt",
    "advance_belts",
    "belt_constants_of",
    "car_pose",
    "friction_deceleration",
    "initial_state",
    "step",
]


@dataclass(frozen=True)
class TreadmillState:
    """State of ``n_envs`` treadmills; every field has shape ``(n_envs,)``.

    Functions of this module return a new state and never modify one.

    Parameters
    ----------
    position : ndarray
        Car's longitudinal (``x``) position in the belt frame [m].
    belt_speed : ndarray
        Belt surface speed towards ``-x``, ``>= 0`` [m/s].
    integral : ndarray
        Position servo's integrated error ``int e dt`` [m s].
    speed_command : ndarray
        Speed command ``v_ref`` of the last plant step [m/s].
    drive_acceleration : ndarray
        Drive acceleration ``a_m`` of the last plant step, in ``[0, a_max]``
        [m/s^2].
    """

    position: NDArray[np.float64]
    belt_speed: NDArray[np.float64]
    integral: NDArray[np.float64]
    speed_command: NDArray[np.float64]
    drive_acceleration: NDArray[np.float64]

    def __post_init__(self) -> None:
        shape = None
        for f in fields(self):
            value = np.asarray(getattr(self, f.name), dtype=float)
            if value.ndim != 1:
                raise ParameterError(
                    f"TreadmillState.{f.name} must have shape (n_envs,), got {value.shape}"
                )
            if shape is not None and value.shape != shape:
                raise ParameterError(
                    f"TreadmillState.{f.name} has shape {value.shape}, the other fields {shape}"
                )
            shape = value.shape
            object.__setattr__(self, f.name, value)

    @property
    def n_envs(self) -> int:
        """Number of envs in the batch."""
        return int(self.position.shape[0])

    def where(self, mask: ArrayLike, other: TreadmillState) -> TreadmillState:
        """Return a state with ``other``'s rows where ``mask`` is true (partial resets).

        Parameters
        ----------
        mask : array_like of bool, shape (n_envs,)
            Rows to take from ``other``.
        other : TreadmillState
            State of the same batch size.

        Returns
        -------
        TreadmillState
            The merged state.
        """
        m = np.broadcast_to(np.asarray(mask, dtype=bool), (self.n_envs,))
        return TreadmillState(
            **{
                f.name: np.where(m, getattr(other, f.name), getattr(self, f.name))
                for f in fields(self)
            }
        )


def _batch(value: ArrayLike, n: int, name: str, unit: str) -> NDArray[np.float64]:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (n,):
        try:
            arr = np.broadcast_to(arr, (n,))
        except ValueError:
            raise ParameterError(
                f"{name} must be a scalar or shape ({n},), got {arr.shape}"
            ) from None
    if not np.isfinite(arr).all():
        raise ParameterError(f"{name} must be finite [{unit}], got {arr}")
    return arr


def friction_deceleration(belt: BeltParams, belt_speed: ArrayLike) -> NDArray[np.float64]:
    """Friction deceleration ``f(v_b) = c + v_b / tau_f`` of the belt [m/s^2].

    At rest this is the breakaway threshold the drive must exceed.

    Parameters
    ----------
    belt : BeltParams
        Belt parameters.
    belt_speed : array_like
        Belt speed(s) ``>= 0`` [m/s].

    Returns
    -------
    ndarray
        Deceleration [m/s^2], the shape of ``belt_speed``.
    """
    v = np.asarray(belt_speed, dtype=float)
    return belt.coulomb_deceleration + v / belt.friction_time_constant


def initial_state(
    belt: BeltParams,
    servo: PositionServoParams,
    car_speed: ArrayLike,
    position: ArrayLike | None = None,
    n_envs: int | None = None,
) -> TreadmillState:
    """Equilibrium state: the belt runs at the car's speed, the car at its set point.

    Parameters
    ----------
    belt : BeltParams
        Belt parameters.
    servo : PositionServoParams
        Servo gains (sets the integrator so the command equals the car speed
        when ``feedforward`` is off).
    car_speed : float or array_like, shape (n_envs,)
        Car's forward speed relative to the belt, in ``[0, top_speed]`` [m/s].
    position : float or array_like, shape (n_envs,), optional
        Car's initial ``x`` [m]; default ``servo.setpoint``.
    n_envs : int, optional
        Batch size; default the length of ``car_speed`` (1 for a scalar).

    Returns
    -------
    TreadmillState
        The initial state.
    """
    speed_arr = np.atleast_1d(np.asarray(car_speed, dtype=float))
    n = check_positive_int(n_envs, "n_envs") if n_envs is not None else speed_arr.shape[0]
    speed = _batch(speed_arr, n, "car_speed", "m/s")
    if np.any((speed < 0) | (speed > belt.top_speed)):
        raise ParameterError(
            f"car_speed must be in [0, {belt.top_speed:g}] [m/s] (the belt's range), got {speed}"
        )
    x = _batch(servo.setpoint if position is None else position, n, "position", "m")
    if servo.feedforward or servo.integral_gain == 0.0:
        integral = np.zeros(n)
    else:
        integral = speed / servo.integral_gain
    speed = speed.copy()
    return TreadmillState(
        position=x.copy(),
        belt_speed=speed,
        integral=integral,
        speed_command=speed.copy(),
        drive_acceleration=np.where(speed > 0, friction_deceleration(belt, speed), 0.0),
    )


def step(
    belt: BeltParams,
    servo: PositionServoParams,
    state: TreadmillState,
    car_speed: ArrayLike,
    heading: ArrayLike = 0.0,
    lateral_velocity: ArrayLike = 0.0,
    *,
    n_steps: int = 1,
    feedforward_speed: ArrayLike | None = None,
    position_measurement: ArrayLike | None = None,
) -> TreadmillState:
    """Advance every treadmill by ``n_steps`` plant steps.

    The car's inputs are held over the call (one control period).

    Parameters
    ----------
    belt : BeltParams
        Belt parameters.
    servo : PositionServoParams
        Position servo gains.
    state : TreadmillState
        State at the start of the call.
    car_speed : float or array_like, shape (n_envs,)
        Car's forward speed ``U`` relative to the belt surface [m/s].
    heading : float or array_like, shape (n_envs,), optional
        Car's heading ``psi`` on the belt [rad]. Default 0.
    lateral_velocity : float or array_like, shape (n_envs,), optional
        Car's body-frame lateral velocity ``v`` [m/s]. Default 0.
    n_steps : int, optional
        Plant steps to advance (e.g. 10 for a 10 ms control period).
    feedforward_speed : float or array_like, shape (n_envs,), optional
        Speed the servo feeds forward [m/s] (an estimate of ``U``); default
        ``car_speed``. Ignored when ``servo.feedforward`` is off.
    position_measurement : float or array_like, shape (n_envs,), optional
        Position the servo reads instead of the true one [m] (e.g. the
        sensor arm's measured ``x``), held over the call. Default: the true
        position at every plant step.

    Returns
    -------
    TreadmillState
        State after ``n_steps`` plant steps.

    Notes
    -----
    Per plant step: ``e = x - x_set``; ``v_ref = clip(U_ff + k_p e + k_i I,
    0, v_top)``; the drive acceleration ``a_m`` of the module docstring and
    the net acceleration ``a = a_m - f(v_b)``; the integrator ``I += e dt``
    unless ``v_ref`` or ``a_m`` sits at its upper bound with ``e > 0`` or at
    its lower bound with ``e < 0``. Then, exactly for the held ``a_m``, ``v_b
    <- v_b + tau_f (1 - e^{-dt/tau_f}) a`` (stopping at 0) and ``x <- x + (U
    cos psi - v sin psi) dt - (belt travel)``.

    Each env's result does not depend on the others in the batch (one
    compiled loop per env, :func:`advance_belt`).
    """
    n = state.n_envs
    steps = check_positive_int(n_steps, "n_steps")
    u = _batch(car_speed, n, "car_speed", "m/s")
    psi = _batch(heading, n, "heading", "rad")
    lat = _batch(lateral_velocity, n, "lateral_velocity", "m/s")
    if not servo.feedforward:
        ff = np.zeros(n)
    elif feedforward_speed is None:
        ff = u
    else:
        ff = _batch(feedforward_speed, n, "feedforward_speed", "m/s")
    measured = (
        np.full(n, np.nan)
        if position_measurement is None
        else _batch(position_measurement, n, "position_measurement", "m")
    )
    out = np.empty((5, n))
    travel = (u * np.cos(psi) - lat * np.sin(psi)) * belt.plant_step
    advance_belts(
        state.position, state.belt_speed, state.integral, ff, travel, measured, steps,
        belt_constants_of(belt, servo), out,
    )  # fmt: skip
    return TreadmillState(*out)


@jit()
def advance_belts(
    position: NDArray,
    belt_speed: NDArray,
    integral: NDArray,
    ff: NDArray,
    travel: NDArray,
    measured: NDArray,
    steps: int,
    constants: NDArray,
    out: NDArray,
) -> None:
    """:func:`advance_belt` for every env (compiled).

    Parameters
    ----------
    position, belt_speed, integral, ff, travel, measured : ndarray, shape (n_envs,)
        The arguments of :func:`advance_belt` per env.
    steps : int
        Plant steps.
    constants : ndarray
        :func:`belt_constants_of`.
    out : ndarray, shape (5, n_envs)
        Out: ``x, v_b, I, v_ref, a_m`` per env.
    """
    for i in range(position.shape[0]):
        x, v, acc, v_ref, drive = advance_belt(
            position[i], belt_speed[i], integral[i], ff[i], travel[i], measured[i], steps,
            constants,
        )  # fmt: skip
        out[0, i], out[1, i], out[2, i], out[3, i], out[4, i] = x, v, acc, v_ref, drive


@functools.lru_cache(maxsize=64)
def belt_constants_of(belt: BeltParams, servo: PositionServoParams) -> NDArray[np.float64]:
    """Return the constants :func:`advance_belt` takes, from the belt and servo parameters.

    Parameters
    ----------
    belt : BeltParams
        Belt parameters.
    servo : PositionServoParams
        Servo gains.

    Returns
    -------
    ndarray, shape (11,)
        ``dt, tau_f, tau_f (1 - e^{-dt/tau_f}), tau_f (dt - that), k_s - 1/tau_f, k_p, k_i,
        x_set, v_top, a_max, c`` (read-only).
    """
    tau, dt = belt.friction_time_constant, belt.plant_step
    gain = -tau * math.expm1(-dt / tau)  # speed change per unit net acceleration [s]
    travel_gain = tau * (dt + tau * math.expm1(-dt / tau))  # belt travel per unit [s^2]
    out = np.array(
        [
            dt, tau, gain, travel_gain, belt.speed_loop_bandwidth - 1.0 / tau,
            servo.proportional_gain, servo.integral_gain, servo.setpoint, belt.top_speed,
            belt.drive_acceleration_limit, belt.coulomb_deceleration,
        ]
    )  # fmt: skip
    out.flags.writeable = False
    return out


@jit()
def advance_belt(
    x: float,
    v: float,
    integral: float,
    ff: float,
    travel_in: float,
    measured: float,
    steps: int,
    constants: NDArray,
) -> tuple[float, float, float, float, float]:
    """One treadmill over ``steps`` plant steps (compiled; see :func:`step`'s notes).

    Parameters
    ----------
    x, v, integral : float
        Car position [m], belt speed [m/s], servo integral [m s].
    ff : float
        Speed fed forward [m/s] (0 without feedforward).
    travel_in : float
        The car's travel along ``x`` per plant step, ``(U cos psi - v sin psi) dt`` [m].
    measured : float
        Position the servo reads, held over the call [m]; NaN: the true one.
    steps : int
        Plant steps.
    constants : ndarray
        :func:`belt_constants_of`.

    Returns
    -------
    tuple of 5 float
        ``x, v_b, I, v_ref, a_m`` after the steps (the fields of
        :class:`TreadmillState`; ``v_ref`` and ``a_m`` of the last plant step).
    """
    dt, tau, gain, travel_gain, drive_gain, kp, ki, x_set, top, a_max, coulomb = (
        constants[0], constants[1], constants[2], constants[3], constants[4], constants[5],
        constants[6], constants[7], constants[8], constants[9], constants[10],
    )  # fmt: skip
    use_measured = not math.isnan(measured)
    v_ref = drive = 0.0
    for _ in range(steps):
        e = (measured if use_measured else x) - x_set
        raw = ff + kp * e + ki * integral
        v_ref = min(max(raw, 0.0), top)
        friction = coulomb + v / tau
        # Friction feedforward for the commanded speed (none for a zero
        # command: the drive switches off) plus the proportional correction.
        friction_ff = coulomb + v_ref / tau if v_ref > 0.0 else 0.0
        wanted = friction_ff + drive_gain * (v_ref - v)
        drive = min(max(wanted, 0.0), a_max)
        a = drive - friction
        # Anti-windup: no integration while saturated in the direction e pushes.
        frozen = ((raw > top or wanted > a_max) and e > 0.0) or (
            (raw < 0.0 or wanted < 0.0) and e < 0.0
        )
        if not frozen:
            integral = integral + e * dt
        v_new = v + gain * a
        travel = v * dt + travel_gain * a
        if v_new < 0.0:
            # Friction brings the belt to rest at t_s inside the step; it stays there.
            t_stop = -tau * math.log1p(v / (tau * a))
            travel = (v + tau * a) * t_stop + tau * v
            v_new = 0.0
        v = v_new
        x = x + travel_in - travel
    return x, v, integral, v_ref, drive


def car_pose(
    state: TreadmillState, lateral_position: ArrayLike, heading: ArrayLike
) -> NDArray[np.float64]:
    """Return the car's pose on the belt, ``[x, y, psi]`` per env.

    Parameters
    ----------
    state : TreadmillState
        Treadmill state (gives ``x``).
    lateral_position : float or array_like, shape (n_envs,)
        Bicycle model's lateral position ``y`` [m] from the belt centreline.
    heading : float or array_like, shape (n_envs,)
        Bicycle model's yaw angle ``psi`` [rad].

    Returns
    -------
    ndarray, shape (n_envs, 3)
        ``x`` [m], ``y`` [m], ``psi`` [rad].
    """
    n = state.n_envs
    return np.stack(
        [
            state.position,
            _batch(lateral_position, n, "lateral_position", "m"),
            _batch(heading, n, "heading", "rad"),
        ],
        axis=1,
    )
