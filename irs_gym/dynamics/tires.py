"""Saturating tire models and the nonlinear single-track chassis they drive.

Tire laws (per axle; both tires of an axle share its static load, no load
transfer) map a slip angle alpha [rad] to a lateral force [N] with a slope
``C`` at zero slip (the linear model's cornering stiffness) and a largest
magnitude ``F_max = mu F_z`` (friction coefficient times normal load):

``"linear"``
    ``F = C alpha``: no limit; the linear bicycle model.
``"brush"``
    Fiala's brush model with ``z = tan(alpha)`` and ``z_sl = 3 F_max / C``:
    ``F = C z - C^2 / (3 F_max) z |z| + C^3 / (27 F_max^2) z^3`` for ``|z| <
    z_sl``, ``F_max sign(alpha)`` beyond (full sliding).
``"pacejka"``
    Pacejka's magic formula ``F = D sin(S atan(B alpha - E (B alpha -
    atan(B alpha))))`` with peak ``D = F_max``, shape ``S`` (default 1.3, the
    usual lateral value) and stiffness factor ``B = C / (S D)``; it peaks at
    ``F_max`` and falls to ``D sin(S pi / 2)`` at large slip.

The nonlinear chassis keeps the bicycle model's constant forward speed U (the
treadmill holds it) and its states ``[v, r, psi, y]``, with exact kinematics::

    alpha_f = delta_f - atan((v + a r) / U),  alpha_r = delta_r - atan((v - b r) / U)
    m (v' + U r) = F_f cos(delta_f) + F_r cos(delta_r)
    Iz r'        = a F_f cos(delta_f) - b F_r cos(delta_r)
    psi'         = r
    y'           = U sin(psi) + v cos(psi)

For small angles this is the linear model of :mod:`irs_gym.dynamics.bicycle`.
The compiled control period (:mod:`irs_gym.dynamics.period`) integrates it,
with the steer servos, by one classical fourth-order Runge-Kutta step per
plant step when ``ChainConfig.tire_model`` is not ``"linear"``, calling the
scalar functions of this module (:func:`chassis_rates`); the array functions
here loop the same scalar functions over their rows.

Every quantity of this model is a Pi group of the chassis (:mod:`irs_gym.analysis.similitude`)
or ``F_max / (m U^2 / L)`` (the friction group), so it keeps dynamic similitude
when those match.
"""

from __future__ import annotations

import math
from typing import Literal

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

from irs_gym.dynamics.compiled import jit
from irs_gym.dynamics.layout import columns
from irs_gym.validation import ParameterError, check_choice, check_in_range
from irs_gym.vehicles import GRAVITY, Chassis, Vehicle, chassis_of

__all__ = [
    "CHASSIS_COLUMN",
    "CHASSIS_PARAMETERS",
    "DEFAULT_SHAPE",
    "TIRE_LAW",
    "TIRE_MODELS",
    "TireModel",
    "axle_forces",
    "brush_force",
    "chassis_derivative",
    "chassis_parameter_row",
    "chassis_rates",
    "lateral_acceleration",
    "lateral_force",
    "linear_force",
    "pacejka_force",
    "saturation_slip",
    "slip_angles",
]

TireModel = Literal["linear", "brush", "pacejka"]
TIRE_MODELS: tuple[str, ...] = ("linear", "brush", "pacejka")
TIRE_LAW = columns("TireLaw", TIRE_MODELS)
"""The compiled kernels' code of each tire law (``TIRE_LAW.brush`` is 1): the one table."""
"""The tire laws :func:`lateral_force` knows (codes 0, 1, 2 in the compiled functions)."""

_HALF_PI = 0.5 * math.pi

DEFAULT_SHAPE = 1.3
"""Pacejka shape factor S of a lateral tire force [-]."""

CHASSIS_PARAMETERS: tuple[str, ...] = (
    "mass",
    "yaw_inertia",
    "cg_to_front",
    "cg_to_rear",
    "stiffness_front",
    "stiffness_rear",
    "peak_front",
    "peak_rear",
    "speed",
)
"""Columns of :func:`chassis_parameter_row` [kg, kg m^2, m, m, N/rad, N/rad, N, N, m/s]."""

CHASSIS_COLUMN = columns("ChassisColumn", CHASSIS_PARAMETERS)
"""Index of each :data:`CHASSIS_PARAMETERS` column in a chassis parameter row."""


# --------------------------------------------------------------------------
# Tire laws: scalar, compiled; the array functions below apply them elementwise
# --------------------------------------------------------------------------


@jit()
def _brush_scalar(alpha: float, stiffness: float, peak: float) -> float:
    # With r = tan(alpha) / z_sl clipped to [-1, 1]:
    # C z - C^2/(3 F) z|z| + C^3/(27 F^2) z^3 = 3 F r (1 - |r| + r^2 / 3), = F at |r| = 1.
    # Past |alpha| = pi/2 (a spinning car) tan changes sign: the slip is clipped
    # there first, so the tire slides with the sign of alpha.
    z = math.tan(min(max(alpha, -_HALF_PI), _HALF_PI))
    r = min(max(stiffness / (3.0 * peak) * z, -1.0), 1.0)
    return 3.0 * peak * r * (1.0 - abs(r) + r * r / 3.0)


@jit()
def _pacejka_scalar(alpha: float, stiffness: float, peak: float, shape: float, e: float) -> float:
    bx = stiffness / (shape * peak) * alpha
    if e != 0.0:
        bx = bx - e * (bx - math.atan(bx))
    return peak * math.sin(shape * math.atan(bx))


@jit()
def _force_scalar(alpha: float, stiffness: float, peak: float, law: int, shape: float) -> float:
    if law == TIRE_LAW.linear:
        return stiffness * alpha
    if law == TIRE_LAW.brush:
        return _brush_scalar(alpha, stiffness, peak)
    return _pacejka_scalar(alpha, stiffness, peak, shape, 0.0)


@numba.vectorize(cache=True)
def _brush_ufunc(alpha: float, stiffness: float, peak: float) -> float:
    return _brush_scalar(alpha, stiffness, peak)


@numba.vectorize(cache=True)
def _pacejka_ufunc(alpha: float, stiffness: float, peak: float, shape: float, e: float) -> float:
    return _pacejka_scalar(alpha, stiffness, peak, shape, e)


def _floats(value: ArrayLike) -> NDArray[np.float64]:
    return np.asarray(value, dtype=np.float64)


def linear_force(slip: ArrayLike, stiffness: ArrayLike) -> NDArray[np.float64]:
    """Linear tire, ``F = C alpha`` [N].

    Parameters
    ----------
    slip : array_like
        Slip angle alpha [rad].
    stiffness : array_like
        Cornering stiffness C [N/rad], broadcastable.

    Returns
    -------
    ndarray
        Lateral force [N].
    """
    return _floats(stiffness) * _floats(slip)


def brush_force(
    slip: ArrayLike, stiffness: ArrayLike, peak_force: ArrayLike
) -> NDArray[np.float64]:
    """Fiala brush tire: parabolic pressure, slides beyond ``tan(alpha) = 3 F_max / C`` [N].

    Parameters
    ----------
    slip : array_like
        Slip angle alpha [rad]; beyond ``|alpha| = pi/2`` the tire is in full
        sliding.
    stiffness : array_like
        Cornering stiffness C [N/rad], > 0, broadcastable.
    peak_force : array_like
        Force limit ``F_max = mu F_z`` [N], > 0, broadcastable.

    Returns
    -------
    ndarray
        Lateral force [N]; slope ``C`` at zero slip, ``F_max sign(alpha)`` in
        full sliding.
    """
    return np.asarray(_brush_ufunc(_floats(slip), _floats(stiffness), _floats(peak_force)))


def pacejka_force(
    slip: ArrayLike,
    stiffness: ArrayLike,
    peak_force: ArrayLike,
    shape: float = DEFAULT_SHAPE,
    curvature: float = 0.0,
) -> NDArray[np.float64]:
    """Pacejka magic formula with ``D = F_max`` and ``B = C / (S D)`` [N].

    Parameters
    ----------
    slip : array_like
        Slip angle alpha [rad].
    stiffness : array_like
        Cornering stiffness C [N/rad], > 0, broadcastable.
    peak_force : array_like
        Peak force ``F_max = mu F_z`` [N], > 0, broadcastable.
    shape : float, optional
        Shape factor S, in [1, 2). Default 1.3.
    curvature : float, optional
        Curvature factor E, <= 1. Default 0.

    Returns
    -------
    ndarray
        Lateral force [N]; slope ``C`` at zero slip, largest magnitude ``F_max``.
    """
    s = check_in_range(shape, "shape", 1.0, 2.0, "-", high_inclusive=False)
    e = check_in_range(curvature, "curvature", -10.0, 1.0, "-")
    return np.asarray(_pacejka_ufunc(_floats(slip), _floats(stiffness), _floats(peak_force), s, e))


def lateral_force(
    slip: ArrayLike,
    stiffness: ArrayLike,
    peak_force: ArrayLike,
    model: TireModel = "brush",
    shape: float = DEFAULT_SHAPE,
) -> NDArray[np.float64]:
    """Lateral force of a tire (or an axle) by the chosen law [N].

    Parameters
    ----------
    slip : array_like
        Slip angle [rad].
    stiffness : array_like
        Cornering stiffness at zero slip [N/rad].
    peak_force : array_like
        Force limit ``mu F_z`` [N] (unused by ``"linear"``).
    model : {"linear", "brush", "pacejka"}, optional
        The law (see the module docstring). Default ``"brush"``.
    shape : float, optional
        Pacejka shape factor (``"pacejka"`` only).

    Returns
    -------
    ndarray
        Lateral force [N].
    """
    check_choice(model, "model", TIRE_MODELS)
    if model == "linear":
        return linear_force(slip, stiffness)
    if model == "brush":
        return brush_force(slip, stiffness, peak_force)
    return pacejka_force(slip, stiffness, peak_force, shape)


def saturation_slip(
    stiffness: float, peak_force: float, model: TireModel = "brush", shape: float = DEFAULT_SHAPE
) -> float:
    """Slip angle at which the force first reaches its limit ``F_max`` [rad].

    Parameters
    ----------
    stiffness : float
        Cornering stiffness C [N/rad].
    peak_force : float
        ``F_max`` [N].
    model : {"linear", "brush", "pacejka"}, optional
        The law; ``"linear"`` never saturates (``inf``).
    shape : float, optional
        Pacejka shape factor.

    Returns
    -------
    float
        ``atan(3 F_max / C)`` (brush), ``tan(pi / (2 S)) S F_max / C``
        (Pacejka, E = 0), ``inf`` (linear; also Pacejka with S = 1).
    """
    check_choice(model, "model", TIRE_MODELS)
    if model == "linear":
        return math.inf
    if model == "brush":
        return math.atan(3.0 * peak_force / stiffness)
    s = check_in_range(shape, "shape", 1.0, 2.0, "-", high_inclusive=False)
    if s == 1.0:
        return math.inf
    return math.tan(math.pi / (2.0 * s)) * s * peak_force / stiffness


# --------------------------------------------------------------------------
# Nonlinear single-track chassis
# --------------------------------------------------------------------------


def chassis_parameter_row(
    vehicle: Vehicle | Chassis, speed: float, gravity: float = GRAVITY
) -> NDArray[np.float64]:
    """Per-env parameter row of the nonlinear chassis, columns :data:`CHASSIS_PARAMETERS`.

    The axle force limits are ``mu m g b / L`` (front) and ``mu m g a / L``
    (rear): friction times the static axle loads.

    Parameters
    ----------
    vehicle : Vehicle or Chassis
        Parameters (uses ``friction_coefficient``).
    speed : float
        Forward speed U [m/s].
    gravity : float, optional
        g [m/s^2].

    Returns
    -------
    ndarray, shape (9,)
        ``[m, Iz, a, b, Cf, Cr, F_max_f, F_max_r, U]``.
    """
    c = chassis_of(vehicle)
    mu_g = c.friction_coefficient * gravity * c.mass / c.wheelbase
    return np.array(
        [
            c.mass,
            c.yaw_inertia,
            c.cg_to_front,
            c.cg_to_rear,
            c.cornering_stiffness_front,
            c.cornering_stiffness_rear,
            mu_g * c.cg_to_rear,
            mu_g * c.cg_to_front,
            float(speed),
        ]
    )


@jit()
def _slips(
    v: float, r: float, steer_f: float, steer_r: float, a: float, b: float, speed: float
) -> tuple[float, float]:
    return steer_f - math.atan((v + a * r) / speed), steer_r - math.atan((v + (-b) * r) / speed)


@jit()
def _wheel_forces(
    v: float, r: float, steer_f: float, steer_r: float, p: NDArray, at: int, law: int,
    shape: float,
) -> tuple[float, float]:  # fmt: skip
    # Axle forces in the wheel frames [N]; the chassis row p[at:at + 9].
    c = CHASSIS_COLUMN
    alpha_f, alpha_r = _slips(
        v, r, steer_f, steer_r, p[at + c.cg_to_front], p[at + c.cg_to_rear], p[at + c.speed]
    )
    return (
        _force_scalar(alpha_f, p[at + c.stiffness_front], p[at + c.peak_front], law, shape),
        _force_scalar(alpha_r, p[at + c.stiffness_rear], p[at + c.peak_rear], law, shape),
    )


@jit()
def chassis_rates(
    v: float, r: float, psi: float, steer_f: float, steer_r: float, p: NDArray, at: int,
    law: int, shape: float,
) -> tuple[float, float, float, float]:  # fmt: skip
    """Time derivative of ``[v, r, psi, y]`` of the nonlinear chassis, one env (compiled).

    Parameters
    ----------
    v, r, psi : float
        Lateral velocity [m/s], yaw rate [rad/s], yaw angle [rad].
    steer_f, steer_r : float
        Steer angles [rad].
    p : ndarray
        Holds the env's :func:`chassis_parameter_row` at ``p[at : at + 9]``
        (columns :data:`CHASSIS_COLUMN`).
    at : int
        Its first column.
    law : int
        Tire law: its code in :data:`TIRE_LAW`.
    shape : float
        Pacejka shape factor.

    Returns
    -------
    tuple of 4 float
        ``v', r', psi', y'`` (see the module docstring).
    """
    c = CHASSIS_COLUMN
    speed = p[at + c.speed]
    f_f, f_r = _wheel_forces(v, r, steer_f, steer_r, p, at, law, shape)
    f_f *= math.cos(steer_f)
    f_r *= math.cos(steer_r)
    dv = (f_f + f_r) / p[at + c.mass] - speed * r
    dr = (f_f * p[at + c.cg_to_front] + f_r * (-p[at + c.cg_to_rear])) / p[at + c.yaw_inertia]
    return dv, dr, r, speed * math.sin(psi) + v * math.cos(psi)


@jit()
def lateral_acceleration_scalar(
    v: float, r: float, steer_f: float, steer_r: float, p: NDArray, at: int, law: int,
    shape: float,
) -> float:  # fmt: skip
    """``a_y = (F_f cos delta_f + F_r cos delta_r) / m`` of one env [m/s^2] (compiled).

    Parameters are as in :func:`chassis_rates`.

    Returns
    -------
    float
        Lateral acceleration [m/s^2].
    """
    f_f, f_r = _wheel_forces(v, r, steer_f, steer_r, p, at, law, shape)
    return (f_f * math.cos(steer_f) + f_r * math.cos(steer_r)) / p[at + CHASSIS_COLUMN.mass]


@jit()
def _rows(
    x: NDArray, steer: NDArray, p: NDArray, law: int, shape: float, what: int, out: NDArray
) -> None:
    # The row loop of the array functions: what = 0 slips, 1 forces, 2 derivative, 3 a_y.
    for i in range(x.shape[0]):
        v, r = x[i, 0], x[i, 1]
        sf, sr = steer[i, 0], steer[i, 1]
        if what == 0:
            c = CHASSIS_COLUMN
            out[i, 0], out[i, 1] = _slips(
                v, r, sf, sr, p[i, c.cg_to_front], p[i, c.cg_to_rear], p[i, c.speed]
            )
        elif what == 1:
            out[i, 0], out[i, 1] = _wheel_forces(v, r, sf, sr, p[i], 0, law, shape)
        elif what == 2:
            out[i, 0], out[i, 1], out[i, 2], out[i, 3] = chassis_rates(
                v, r, x[i, 2], sf, sr, p[i], 0, law, shape
            )
        else:
            out[i, 0] = lateral_acceleration_scalar(v, r, sf, sr, p[i], 0, law, shape)


def _apply(
    chassis_state: ArrayLike,
    steer: ArrayLike,
    params: ArrayLike,
    model: str,
    shape: float,
    what: int,
    columns: int,
) -> NDArray[np.float64]:
    check_choice(model, "model", TIRE_MODELS)
    shape = check_in_range(shape, "shape", 1.0, 2.0, "-", high_inclusive=False)
    x = np.atleast_2d(_floats(chassis_state))
    n = x.shape[0]
    delta = np.broadcast_to(_floats(steer), (n, 2))
    p = np.broadcast_to(_floats(params), (n, len(CHASSIS_PARAMETERS)))
    if x.shape[1] < (3 if what == 2 else 2):
        raise ParameterError(f"chassis_state must have shape (n, 4), got {x.shape}")
    out = np.empty((n, columns))
    _rows(x, delta, p, getattr(TIRE_LAW, model), shape, what, out)
    return out


def slip_angles(chassis_state: NDArray, steer: NDArray, params: NDArray) -> NDArray[np.float64]:
    """Front and rear slip angles of the nonlinear chassis [rad].

    ``alpha_f = delta_f - atan((v + a r) / U)``, ``alpha_r = delta_r - atan((v - b r) / U)``.

    Parameters
    ----------
    chassis_state : ndarray, shape (n, >=2)
        ``[v, r, ...]`` [m/s, rad/s].
    steer : ndarray, shape (n, 2)
        Front and rear steer angles [rad].
    params : ndarray, shape (n, 9)
        Rows of :func:`chassis_parameter_row`.

    Returns
    -------
    ndarray, shape (n, 2)
        ``alpha_f, alpha_r``.
    """
    return _apply(chassis_state, steer, params, "linear", DEFAULT_SHAPE, 0, 2)


def axle_forces(
    chassis_state: NDArray,
    steer: NDArray,
    params: NDArray,
    model: TireModel,
    shape: float = DEFAULT_SHAPE,
) -> NDArray[np.float64]:
    """Front and rear axle lateral forces of the nonlinear chassis [N].

    Parameters
    ----------
    chassis_state : ndarray, shape (n, >=2)
        ``[v, r, ...]``.
    steer : ndarray, shape (n, 2)
        Steer angles [rad].
    params : ndarray, shape (n, 9)
        Rows of :func:`chassis_parameter_row`.
    model : {"linear", "brush", "pacejka"}
        Tire law.
    shape : float, optional
        Pacejka shape factor.

    Returns
    -------
    ndarray, shape (n, 2)
        ``F_f, F_r`` in the wheel frames.
    """
    return _apply(chassis_state, steer, params, model, shape, 1, 2)


def chassis_derivative(
    chassis_state: NDArray,
    steer: NDArray,
    params: NDArray,
    model: TireModel,
    shape: float = DEFAULT_SHAPE,
) -> NDArray[np.float64]:
    """Time derivative of ``[v, r, psi, y]`` of the nonlinear chassis.

    Parameters
    ----------
    chassis_state : ndarray, shape (n, 4)
        ``[v, r, psi, y]`` [m/s, rad/s, rad, m].
    steer : ndarray, shape (n, 2)
        Steer angles [rad].
    params : ndarray, shape (n, 9)
        Rows of :func:`chassis_parameter_row`.
    model : {"linear", "brush", "pacejka"}
        Tire law.
    shape : float, optional
        Pacejka shape factor.

    Returns
    -------
    ndarray, shape (n, 4)
        ``[v', r', psi', y']`` (:func:`chassis_rates` per row).
    """
    return _apply(chassis_state, steer, params, model, shape, 2, 4)


def lateral_acceleration(
    chassis_state: NDArray,
    steer: NDArray,
    params: NDArray,
    model: TireModel,
    shape: float = DEFAULT_SHAPE,
) -> NDArray[np.float64]:
    """Lateral acceleration ``a_y = v' + U r = (F_f cos delta_f + F_r cos delta_r) / m``.

    Parameters
    ----------
    chassis_state : ndarray, shape (n, >=2)
        ``[v, r, ...]``.
    steer : ndarray, shape (n, 2)
        Steer angles [rad].
    params : ndarray, shape (n, 9)
        Rows of :func:`chassis_parameter_row`.
    model : {"linear", "brush", "pacejka"}
        Tire law.
    shape : float, optional
        Pacejka shape factor.

    Returns
    -------
    ndarray, shape (n,)
        ``a_y`` [m/s^2].
    """
    return _apply(chassis_state, steer, params, model, shape, 3, 1)[:, 0]
