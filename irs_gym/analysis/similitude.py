"""Dynamic similitude of bicycle-model cars: Pi groups, normalized poles, the dimensionless model.

The linear bicycle model has eight parameters (a, b, L, m, U, Cf, Cr, Iz) in
three dimensions (mass, length, time). With m, U and L as repeating
parameters, the Buckingham Pi theorem leaves five groups (Brennan & Alleyne
2000, section III-C, eq. 17):

===================  ==================  ===========================
key                  group               meaning
===================  ==================  ===========================
``front_length``     a / L               CG position from the front
``rear_length``      b / L               CG position from the rear
``front_stiffness``  Cf L / (m U^2)      front tire force per inertial force
``rear_stiffness``   Cr L / (m U^2)      rear tire force per inertial force
``yaw_inertia``      Iz / (m L^2)        yaw inertia per point-mass inertia
===================  ==================  ===========================

Two cars with equal groups have equal normalized poles ``s L / U`` and the same
response in the normalized time ``tau = t U / L`` (:func:`dimensionless_matrices`).
With a saturating tire model a sixth group enters, ``mu g L / U^2``
(:func:`friction_group`): the tire force limit per inertial force.

This module is the algebra on the parameters. The rest of the similitude
tools build on it:

- :mod:`irs_gym.analysis.similitude_tables`: the groups and poles of the
  catalogue as a table (the paper's Table II);
- :mod:`irs_gym.analysis.pi_matching`: the treadmill speed and ballast that
  make a scaled car match a full-size one (:func:`~irs_gym.analysis.pi_matching.match_pi_groups`);
- :mod:`irs_gym.analysis.pi_twin`: the full-size car whose groups equal a
  scaled car's, with its actuators and delay scaled to the same normalized
  time (:func:`~irs_gym.analysis.pi_twin.pi_matched_vehicle`,
  :class:`~irs_gym.analysis.pi_twin.ScaleMap`);
- :mod:`irs_gym.analysis.similitude_study`: both cars simulated through
  increasing steer amplitude with a saturating tire model.
"""

from __future__ import annotations

from collections.abc import Mapping

import control
import numpy as np
from numpy.typing import NDArray

from irs_gym.dynamics.bicycle import BicycleModel
from irs_gym.validation import ParameterError, check_positive
from irs_gym.vehicles import GRAVITY, Chassis, Vehicle, chassis_of

__all__ = [
    "PI_GROUPS",
    "PI_GROUP_FORMULAS",
    "dimensionless_matrices",
    "dimensionless_state_space",
    "friction_group",
    "normalized_poles",
    "pi_group_values",
    "pi_groups",
    "time_scale",
]

PI_GROUPS: tuple[str, ...] = (
    "front_length",
    "rear_length",
    "front_stiffness",
    "rear_stiffness",
    "yaw_inertia",
)
"""Keys of :func:`pi_groups`, in the paper's order."""

PI_GROUP_FORMULAS: dict[str, str] = {
    "front_length": "a/L",
    "rear_length": "b/L",
    "front_stiffness": "Cf L/(m U^2)",
    "rear_stiffness": "Cr L/(m U^2)",
    "yaw_inertia": "Iz/(m L^2)",
}
"""Each Pi group's formula, for tables."""


def pi_groups(vehicle: Vehicle | Chassis, speed: float) -> dict[str, float]:
    """Return the five Pi groups of the bicycle model (repeating m, U, L).

    Parameters
    ----------
    vehicle : Vehicle or Chassis
        Parameters (only the chassis is used). Any consistent unit system.
    speed : float
        Forward speed U, > 0, in the unit system of ``vehicle`` [m/s].

    Returns
    -------
    dict of str to float
        Keys :data:`PI_GROUPS`: ``a/L``, ``b/L``, ``Cf L/(m U^2)``,
        ``Cr L/(m U^2)``, ``Iz/(m L^2)`` [-].

    Notes
    -----
    Angles (steer, slip) are dimensionless and form their own groups. The
    groups ``a/L`` and ``b/L`` sum to one, so four are independent.

    Examples
    --------
    >>> import irs_gym
    >>> from irs_gym.analysis.similitude import pi_groups
    >>> round(pi_groups(irs_gym.get_vehicle("irs2"), 3.0)["yaw_inertia"], 4)
    0.2503
    """
    c = chassis_of(vehicle)
    U = check_positive(speed, "speed", "m/s")
    m, L = c.mass, c.wheelbase
    inertial = m * U * U / L
    return {
        "front_length": c.cg_to_front / L,
        "rear_length": c.cg_to_rear / L,
        "front_stiffness": c.cornering_stiffness_front / inertial,
        "rear_stiffness": c.cornering_stiffness_rear / inertial,
        "yaw_inertia": c.yaw_inertia / (m * L * L),
    }


def friction_group(vehicle: Vehicle | Chassis, speed: float, gravity: float = GRAVITY) -> float:
    """Return the sixth group of a saturating tire model, ``mu g L / U^2`` [-].

    The lateral force of an axle saturates at ``mu`` times its normal load
    ``m g b / L`` (front) or ``m g a / L`` (rear). Divided by the inertial force
    ``m U^2 / L`` that is ``mu g L / U^2`` times ``b/L`` or ``a/L``: the tire
    force limit in normalized units. Two cars with equal :func:`pi_groups` and
    equal ``friction_group`` have the same normalized response with a brush or
    Pacejka tire (of the same shape) at every amplitude.

    Parameters
    ----------
    vehicle : Vehicle or Chassis
        Parameters; uses ``chassis.friction_coefficient``.
    speed : float
        Forward speed U [m/s], > 0.
    gravity : float, optional
        Gravitational acceleration g [m/s^2], in the unit system of ``vehicle``.

    Returns
    -------
    float
        ``mu g L / U^2`` [-].
    """
    c = chassis_of(vehicle)
    U = check_positive(speed, "speed", "m/s")
    g = check_positive(gravity, "gravity", "m/s^2")
    return c.friction_coefficient * g * c.wheelbase / (U * U)


def time_scale(vehicle: Vehicle | Chassis, speed: float) -> float:
    """Return the time the car takes to travel one wheelbase, ``L / U`` [s].

    The normalized time is ``tau = t / time_scale`` and the normalized Laplace
    variable ``s * time_scale``.

    Parameters
    ----------
    vehicle : Vehicle or Chassis
        Parameters.
    speed : float
        Forward speed U [m/s], > 0.

    Returns
    -------
    float
        ``L / U`` [s].
    """
    return chassis_of(vehicle).wheelbase / check_positive(speed, "speed", "m/s")


def normalized_poles(vehicle: Vehicle | Chassis, speed: float) -> NDArray[np.complex128]:
    """Return the two lateral/yaw poles in normalized units, ``s L / U`` [-].

    Computed from the dimensional bicycle model's poles (the integrators of
    heading and lateral position are left out), sorted by real part, then
    imaginary part (:func:`numpy.sort_complex`).

    Parameters
    ----------
    vehicle : Vehicle or Chassis
        Parameters.
    speed : float
        Forward speed U [m/s], > 0.

    Returns
    -------
    ndarray of complex, shape (2,)
        The normalized poles.
    """
    poles = BicycleModel(chassis_of(vehicle), speed).poles() * time_scale(vehicle, speed)
    return np.sort_complex(poles)


def pi_group_values(groups: Mapping[str, float]) -> NDArray[np.float64]:
    """Return a mapping of the five Pi groups as an array, in :data:`PI_GROUPS` order.

    Parameters
    ----------
    groups : mapping of str to float
        Exactly the keys :data:`PI_GROUPS`, each value > 0 [-].

    Returns
    -------
    ndarray, shape (5,)
        ``[a/L, b/L, Cf L/(m U^2), Cr L/(m U^2), Iz/(m L^2)]`` [-].

    Raises
    ------
    ParameterError
        If a key is missing or unknown, or a value is not > 0.
    """
    if not isinstance(groups, Mapping):
        raise ParameterError(f"groups must be a mapping with keys {PI_GROUPS}, got {groups!r}")
    missing = [k for k in PI_GROUPS if k not in groups]
    extra = sorted(set(groups) - set(PI_GROUPS))
    if missing or extra:
        raise ParameterError(
            f"groups must have exactly the keys {list(PI_GROUPS)}; missing {missing}, "
            f"unknown {extra}"
        )
    return np.array([check_positive(groups[k], f"groups[{k!r}]", "-") for k in PI_GROUPS])


def dimensionless_matrices(
    groups: Mapping[str, float],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Bicycle model in normalized time ``tau = t U / L``: matrices ``(A, B)``.

    States ``[beta, rho, psi, eta]`` with sideslip ``beta = v / U``, normalized
    yaw rate ``rho = r L / U``, heading ``psi`` and lateral position ``eta =
    y / L``; inputs ``[delta_f, delta_r]`` [rad]. With ``p1 .. p5`` the groups
    of :data:`PI_GROUPS` and ``' = d / d tau``::

        alpha_f = delta_f - beta - p1 rho,   alpha_r = delta_r - beta + p2 rho
        beta'   = p3 alpha_f + p4 alpha_r - rho
        rho'    = (p1 p3 alpha_f - p2 p4 alpha_r) / p5
        psi'    = rho
        eta'    = beta + psi

    Parameters
    ----------
    groups : mapping of str to float
        The Pi groups (keys :data:`PI_GROUPS`), e.g. from :func:`pi_groups`.

    Returns
    -------
    A : ndarray, shape (4, 4)
    B : ndarray, shape (4, 2)

    Notes
    -----
    Follows from the dimensional model (:mod:`irs_gym.dynamics.bicycle`) by
    ``d/dt = (U/L) d/dtau``: e.g. ``beta' = (L/U^2) v' = (L/(m U^2)) (Cf
    alpha_f + Cr alpha_r) - r L / U``. Its first two eigenvalues are the
    normalized poles of :func:`normalized_poles`.
    """
    p1, p2, p3, p4, p5 = pi_group_values(groups)
    A = np.zeros((4, 4))
    B = np.zeros((4, 2))
    # alpha_f = d_f - beta - p1 rho, alpha_r = d_r - beta + p2 rho
    A[0, 0] = -(p3 + p4)
    A[0, 1] = -(p3 * p1 - p4 * p2) - 1.0
    A[1, 0] = -(p1 * p3 - p2 * p4) / p5
    A[1, 1] = -(p1 * p1 * p3 + p2 * p2 * p4) / p5
    A[2, 1] = 1.0
    A[3, 0] = 1.0
    A[3, 2] = 1.0
    B[0, 0], B[0, 1] = p3, p4
    B[1, 0], B[1, 1] = p1 * p3 / p5, -p2 * p4 / p5
    return A, B


def dimensionless_state_space(vehicle: Vehicle | Chassis, speed: float) -> control.StateSpace:
    """Return the normalized-time bicycle model of a car as a ``StateSpace``.

    Parameters
    ----------
    vehicle : Vehicle or Chassis
        Parameters.
    speed : float
        Forward speed U [m/s], > 0.

    Returns
    -------
    control.StateSpace
        States and outputs ``beta, rho, psi, eta``; inputs ``delta_f, delta_r``
        [rad]; its time unit is ``L / U`` (see :func:`dimensionless_matrices`).
    """
    A, B = dimensionless_matrices(pi_groups(vehicle, speed))
    names = ["beta", "rho", "psi", "eta"]
    return control.ss(
        A,
        B,
        np.eye(4),
        np.zeros((4, 2)),
        states=names,
        inputs=["delta_f", "delta_r"],
        outputs=names,
    )
