"""Dynamic similitude of bicycle-model cars: Pi groups, normalized poles, matching.

The linear bicycle model has eight parameters (a, b, L, m, U, Cf, Cr, Iz) in
three dimensions (mass, length, time). With m, U and L as repeating
parameters, the Buckingham Pi theorem leaves five groups (Brennan & Alleyne
2000, section III-C, eq. 17):

==================  ==================  ===========================
key                 group               meaning
==================  ==================  ===========================
``front_length``    a / L               CG position from the front
``rear_length``     b / L               CG position from the rear
``front_stiffness`` Cf L / (m U^2)      front tire force per inertial force
``rear_stiffness``  Cr L / (m U^2)      rear tire force per inertial force
``yaw_inertia``     Iz / (m L^2)        yaw inertia per point-mass inertia
==================  ==================  ===========================

Two cars with equal groups have equal normalized poles ``s L / U`` and the same
response in the normalized time ``tau = t U / L`` (:func:`dimensionless_matrices`).
With a saturating tire model a sixth group enters, ``mu g L / U^2``
(:func:`friction_group`): the tire force limit per inertial force.

This module computes the groups and poles, tabulates them for the catalogue
(the paper's Table II), finds the treadmill speed and ballast that make a
scaled car match a full-size one (:func:`match_pi_groups`), builds the
full-size car whose groups equal a scaled car's, with its actuators and delay
scaled to the same normalized time (:func:`pi_matched_vehicle`,
:class:`ScaleMap`), and runs both through increasing steer amplitude with a
saturating tire model (:func:`nonlinear_similitude_study`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import control
import numpy as np
import scipy.optimize
from numpy.typing import ArrayLike, NDArray

from irs_gym.dynamics import tires
from irs_gym.dynamics.bicycle import BicycleModel
from irs_gym.dynamics.chain import ChainConfig
from irs_gym.dynamics.plant import Plant
from irs_gym.validation import (
    ParameterError,
    check_in_range,
    check_nonnegative,
    check_positive,
)
from irs_gym.vehicles import (
    GRAVITY,
    Chassis,
    SteerActuator,
    Vehicle,
    chassis_of,
    get_vehicle,
    list_vehicles,
)

__all__ = [
    "PI_GROUPS",
    "PI_GROUP_FORMULAS",
    "TREADMILL_MAX_SPEED",
    "NonlinearSimilitudeRow",
    "NonlinearSimilitudeStudy",
    "PiMatch",
    "ScaleMap",
    "SimilitudeRow",
    "add_point_masses",
    "chassis_from_pi_groups",
    "dimensionless_matrices",
    "dimensionless_state_space",
    "friction_group",
    "friction_matched_speed",
    "match_pi_groups",
    "nonlinear_similitude_study",
    "normalized_poles",
    "pi_groups",
    "pi_matched_vehicle",
    "similitude_table",
    "similitude_table_markdown",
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

TREADMILL_MAX_SPEED = 6.7
"""Top belt speed of the IRS treadmill, 15 mi/h [m/s]."""

SCALE_WHEELBASE_LIMIT = 1.0
"""Wheelbase below which :func:`similitude_table` calls a car a scale car [m]."""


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
    >>> from irs_gym.similitude import pi_groups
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


def _groups_array(groups: Mapping[str, float]) -> NDArray[np.float64]:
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
    p1, p2, p3, p4, p5 = _groups_array(groups)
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


# --------------------------------------------------------------------------
# Table (the paper's Table II)
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class SimilitudeRow:
    """One car at one speed in a similitude table.

    Attributes
    ----------
    name : str
        Vehicle name.
    kind : str
        ``"scale"`` (wheelbase below 1 m) or ``"full-size"``.
    speed : float
        Forward speed U [m/s].
    wheelbase : float
        L [m].
    mass : float
        m [kg].
    groups : dict of str to float
        The five Pi groups (:func:`pi_groups`).
    friction_group : float
        ``mu g L / U^2`` (:func:`friction_group`).
    poles : ndarray of complex, shape (2,)
        Normalized poles ``s L / U`` (:func:`normalized_poles`).
    """

    name: str
    kind: str
    speed: float
    wheelbase: float
    mass: float
    groups: dict[str, float]
    friction_group: float
    poles: NDArray[np.complex128]


def similitude_table(
    vehicles: Sequence[Vehicle | str] | None = None,
    speeds: Mapping[str, float] | None = None,
) -> list[SimilitudeRow]:
    """Pi groups and normalized poles of several cars: the paper's Table II.

    Parameters
    ----------
    vehicles : sequence of Vehicle or str, optional
        The cars (catalogue names or vehicles). Default: every catalogue car
        (:func:`~irs_gym.vehicles.list_vehicles`).
    speeds : mapping of str to float, optional
        Speed per vehicle name [m/s]; a car not in it runs at its
        ``design_speed`` (IRS cars at their treadmill design speed, full-size
        cars at highway speed in the catalogue).

    Returns
    -------
    list of SimilitudeRow
        Scale cars first, then full-size cars, each group in the given order.
    """
    if vehicles is None:
        vehicles = list_vehicles()
    speeds = dict(speeds or {})
    rows = []
    for item in vehicles:
        vehicle = get_vehicle(item) if isinstance(item, str) else item
        if not isinstance(vehicle, Vehicle):
            raise ParameterError(f"vehicles must hold Vehicle objects or names, got {item!r}")
        speed = check_positive(
            speeds.pop(vehicle.name, vehicle.design_speed), f"speeds[{vehicle.name!r}]", "m/s"
        )
        c = vehicle.chassis
        rows.append(
            SimilitudeRow(
                name=vehicle.name,
                kind="scale" if c.wheelbase < SCALE_WHEELBASE_LIMIT else "full-size",
                speed=speed,
                wheelbase=c.wheelbase,
                mass=c.mass,
                groups=pi_groups(c, speed),
                friction_group=friction_group(c, speed),
                poles=normalized_poles(c, speed),
            )
        )
    if speeds:
        raise ParameterError(f"speeds names vehicles not in the table: {sorted(speeds)}")
    return sorted(rows, key=lambda r: r.kind != "scale")


def _format_poles(poles: NDArray[np.complex128]) -> str:
    p = np.sort_complex(poles)
    if abs(p[0].imag) > 1e-12 * max(1.0, abs(p[0])):
        return f"{p[1].real:.3f} ± {abs(p[1].imag):.3f}j"
    return f"{p[0].real:.3f}, {p[1].real:.3f}"


def similitude_table_markdown(rows: Sequence[SimilitudeRow]) -> str:
    """Render :func:`similitude_table` rows as a Markdown table.

    Parameters
    ----------
    rows : sequence of SimilitudeRow
        The rows.

    Returns
    -------
    str
        A GitHub-flavoured Markdown table, one line per car, ending in a newline.
    """
    head = (
        ["vehicle", "kind", "U [m/s]", "L [m]", "m [kg]"]
        + [PI_GROUP_FORMULAS[k] for k in PI_GROUPS]
        + ["mu g L/U^2", "poles s L/U"]
    )
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        cells = [r.name, r.kind, f"{r.speed:.2f}", f"{r.wheelbase:.3f}", f"{r.mass:.4g}"]
        cells += [f"{r.groups[k]:.4f}" for k in PI_GROUPS]
        cells += [f"{r.friction_group:.4f}", _format_poles(r.poles)]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------
# Ballast and the matcher
# --------------------------------------------------------------------------


def add_point_masses(
    chassis: Chassis,
    masses: ArrayLike,
    positions: ArrayLike,
    cornering_load_exponent: float = 0.0,
) -> Chassis:
    """Return the chassis with point masses (ballast) added along its x axis.

    The new mass is ``M = m + sum m_i``; the CG moves forward by ``x_c = sum
    m_i x_i / M`` (so ``a' = a - x_c``, ``b' = b + x_c``); the yaw inertia
    about the new CG follows from the parallel-axis theorem, ``Iz' = Iz + m
    x_c^2 + sum m_i (x_i - x_c)^2`` (point masses have no inertia of their own).

    Parameters
    ----------
    chassis : Chassis
        The unballasted car.
    masses : array_like, shape (k,)
        Ballast masses, >= 0 [kg].
    positions : array_like, shape (k,)
        Their x positions, measured forward from the unballasted car's CG [m].
    cornering_load_exponent : float, optional
        How the axle cornering stiffness follows its static normal load:
        ``C' = C (Fz' / Fz) ** exponent``. 0 (default) keeps the identified
        stiffnesses; 1 is a load-proportional tire (``C = C_S Fz``).

    Returns
    -------
    Chassis
        The ballasted chassis.
    """
    if not isinstance(chassis, Chassis):
        raise ParameterError(f"chassis must be a Chassis, got {chassis!r}")
    m_i = np.atleast_1d(np.asarray(masses, dtype=float))
    x_i = np.atleast_1d(np.asarray(positions, dtype=float))
    if m_i.shape != x_i.shape or m_i.ndim != 1:
        raise ParameterError(
            f"masses and positions must be 1-D of one length, got shapes {m_i.shape}, {x_i.shape}"
        )
    if not (np.all(np.isfinite(m_i)) and np.all(m_i >= 0)):
        raise ParameterError(f"masses must be finite numbers >= 0 [kg], got {m_i}")
    if not np.all(np.isfinite(x_i)):
        raise ParameterError(f"positions must be finite [m], got {x_i}")
    k = check_in_range(cornering_load_exponent, "cornering_load_exponent", 0.0, 2.0, "-")
    m0 = chassis.mass
    M = m0 + m_i.sum()
    x_c = float(m_i @ x_i) / M
    a = chassis.cg_to_front - x_c
    b = chassis.cg_to_rear + x_c
    if a <= 0 or b <= 0:
        raise ParameterError(
            f"ballast moves the CG by {x_c:.4g} m, outside the wheelbase (a={a:.4g}, b={b:.4g} m)"
        )
    iz = chassis.yaw_inertia + m0 * x_c * x_c + float(m_i @ (x_i - x_c) ** 2)
    L = chassis.wheelbase
    load_front = (M * b) / (m0 * chassis.cg_to_rear)  # Fz' / Fz, front
    load_rear = (M * a) / (m0 * chassis.cg_to_front)
    return dataclasses.replace(
        chassis,
        mass=M,
        yaw_inertia=iz,
        cg_to_front=a,
        cg_to_rear=L - a,
        cornering_stiffness_front=chassis.cornering_stiffness_front * load_front**k,
        cornering_stiffness_rear=chassis.cornering_stiffness_rear * load_rear**k,
    )


@dataclass(frozen=True)
class PiMatch:
    """Result of :func:`match_pi_groups`.

    Attributes
    ----------
    speed : float
        Treadmill speed of the scaled car [m/s].
    masses : ndarray, shape (k,)
        Ballast mass at each position [kg].
    positions : ndarray, shape (k,)
        The ballast positions, forward of the unballasted CG [m].
    chassis : Chassis
        The ballasted chassis.
    groups : dict of str to float
        Its Pi groups at ``speed``.
    target_groups : dict of str to float
        The target's Pi groups.
    relative_error : dict of str to float
        ``groups / target_groups - 1`` per group [-]: the residual mismatch.
    max_relative_error : float
        Largest absolute relative error [-].
    pole_error : float
        Largest distance between the two cars' normalized poles, relative to
        the target's largest normalized pole magnitude [-].
    success : bool
        Whether the optimizer converged.
    message : str
        The optimizer's message.
    """

    speed: float
    masses: NDArray[np.float64]
    positions: NDArray[np.float64]
    chassis: Chassis
    groups: dict[str, float]
    target_groups: dict[str, float]
    relative_error: dict[str, float]
    max_relative_error: float
    pole_error: float
    success: bool
    message: str

    def vehicle(self, base: Vehicle) -> Vehicle:
        """Return ``base`` with the ballasted chassis and the matched design speed.

        Parameters
        ----------
        base : Vehicle
            The scaled car that was ballasted.

        Returns
        -------
        Vehicle
            A copy named ``<base>_ballasted``.
        """
        return base.replace(
            name=f"{base.name}_ballasted", chassis=self.chassis, design_speed=self.speed
        )


def _pole_distance(groups_a: Mapping[str, float], groups_b: Mapping[str, float]) -> float:
    pa = np.sort_complex(np.linalg.eigvals(dimensionless_matrices(groups_a)[0][:2, :2]))
    pb = np.sort_complex(np.linalg.eigvals(dimensionless_matrices(groups_b)[0][:2, :2]))
    return float(np.max(np.abs(pa - pb)) / np.max(np.abs(pb)))


def match_pi_groups(
    scale: Vehicle | Chassis,
    target: Vehicle | Chassis | Mapping[str, float],
    target_speed: float | None = None,
    *,
    positions: ArrayLike,
    max_mass: float | ArrayLike,
    speed_bounds: tuple[float, float] = (0.5, TREADMILL_MAX_SPEED),
    speed: float | None = None,
    weights: Mapping[str, float] | None = None,
    cornering_load_exponent: float = 0.0,
) -> PiMatch:
    """Find the treadmill speed and ballast that best match a target's Pi groups.

    Minimizes ``sum_i w_i log(pi_i / pi_target_i)^2`` over the speed and the
    ballast masses (bounded least squares, :func:`scipy.optimize.least_squares`,
    from several starts), with the ballast applied by :func:`add_point_masses`.

    Parameters
    ----------
    scale : Vehicle or Chassis
        The scaled car before ballast.
    target : Vehicle, Chassis or mapping of str to float
        The full-size car (with ``target_speed``) or its Pi groups directly.
    target_speed : float, optional
        The target's speed [m/s]; needed unless ``target`` is a mapping of groups.
    positions : array_like, shape (k,)
        Where ballast may be added, forward of the scaled car's CG [m].
    max_mass : float or array_like, shape (k,)
        Largest ballast mass at each position [kg].
    speed_bounds : tuple of float, optional
        Allowed treadmill speeds [m/s]. Default 0.5 to the belt's 6.7.
    speed : float, optional
        Fix the treadmill speed instead of searching for it [m/s].
    weights : mapping of str to float, optional
        Weight per group (default 1 each); a weight 0 ignores a group.
    cornering_load_exponent : float, optional
        See :func:`add_point_masses`. Default 0 (stiffnesses unchanged).

    Returns
    -------
    PiMatch
        The best speed and ballast, the ballasted chassis and the residual
        mismatch per group.

    Examples
    --------
    >>> import irs_gym
    >>> from irs_gym.similitude import match_pi_groups
    >>> match = match_pi_groups(irs_gym.get_vehicle("irs2"),
    ...     irs_gym.get_vehicle("rajamani_sedan"), 25.0,
    ...     positions=[0.12, -0.12], max_mass=2.0)
    >>> bool(match.max_relative_error < 0.5)
    True
    """
    base = chassis_of(scale)
    if isinstance(target, Mapping):
        if target_speed is not None:
            raise ParameterError("target_speed must be None when target is a mapping of groups")
        target_groups = dict(zip(PI_GROUPS, _groups_array(target), strict=True))
    else:
        if target_speed is None:
            raise ParameterError("target_speed [m/s] is required when target is a car")
        target_groups = pi_groups(target, target_speed)
    x_i = np.atleast_1d(np.asarray(positions, dtype=float))
    if x_i.ndim != 1 or x_i.size < 1 or not np.all(np.isfinite(x_i)):
        raise ParameterError(f"positions must be a non-empty 1-D array of finite [m], got {x_i}")
    m_max = np.broadcast_to(np.asarray(max_mass, dtype=float), x_i.shape).copy()
    if not (np.all(np.isfinite(m_max)) and np.all(m_max > 0)):
        raise ParameterError(f"max_mass must be finite numbers > 0 [kg], got {m_max}")
    lo = check_positive(speed_bounds[0], "speed_bounds[0]", "m/s")
    hi = check_positive(speed_bounds[1], "speed_bounds[1]", "m/s")
    if not lo < hi:
        raise ParameterError(f"speed_bounds must be increasing, got {speed_bounds}")
    fixed_speed = None if speed is None else check_positive(speed, "speed", "m/s")
    w = {k: 1.0 for k in PI_GROUPS}
    if weights is not None:
        unknown = sorted(set(weights) - set(PI_GROUPS))
        if unknown:
            raise ParameterError(f"weights has unknown groups {unknown}; known: {list(PI_GROUPS)}")
        w.update({k: check_nonnegative(v, f"weights[{k!r}]", "-") for k, v in weights.items()})
    sqrt_w = np.sqrt([w[k] for k in PI_GROUPS])
    log_target = np.log([target_groups[k] for k in PI_GROUPS])
    k_exp = check_in_range(cornering_load_exponent, "cornering_load_exponent", 0.0, 2.0, "-")

    def ballasted(masses: NDArray[np.float64]) -> Chassis | None:
        try:
            return add_point_masses(base, masses, x_i, k_exp)
        except ParameterError:
            return None  # CG pushed out of the wheelbase

    def best_speed(c: Chassis) -> float:
        # Speed that best fits the two stiffness groups in the log sense, clipped.
        if fixed_speed is not None:
            return fixed_speed
        u2 = [
            c.cornering_stiffness_front * c.wheelbase / (c.mass * target_groups["front_stiffness"]),
            c.cornering_stiffness_rear * c.wheelbase / (c.mass * target_groups["rear_stiffness"]),
        ]
        return float(np.clip(math.sqrt(math.sqrt(u2[0] * u2[1])), lo, hi))

    def unpack(z: NDArray[np.float64]) -> tuple[float, NDArray[np.float64]]:
        if fixed_speed is None:
            return lo + z[0] * (hi - lo), z[1:] * m_max
        return fixed_speed, z * m_max

    def residual(z: NDArray[np.float64]) -> NDArray[np.float64]:
        u, masses = unpack(z)
        c = ballasted(masses)
        if c is None:
            return np.full(len(PI_GROUPS), 1e3)
        g = pi_groups(c, u)
        return sqrt_w * (np.log([g[k] for k in PI_GROUPS]) - log_target)

    n_speed = 1 if fixed_speed is None else 0
    best = None
    for frac in (0.0, 0.25, 0.5, 0.75, 1.0):
        start_m = np.full(x_i.shape, frac)
        c0 = ballasted(start_m * m_max) or base
        z0 = start_m
        if n_speed:
            z0 = np.concatenate([[(best_speed(c0) - lo) / (hi - lo)], start_m])
        sol = scipy.optimize.least_squares(
            residual, z0, bounds=(0.0, 1.0), x_scale=1.0, xtol=1e-12, ftol=1e-12, gtol=1e-12
        )
        if best is None or sol.cost < best.cost:
            best = sol
    assert best is not None
    u, masses = unpack(best.x)
    chassis = ballasted(masses)
    if chassis is None:  # every start diverged out of the wheelbase: report no ballast
        masses = np.zeros_like(x_i)
        chassis = base
    groups = pi_groups(chassis, u)
    rel = {k: groups[k] / target_groups[k] - 1.0 for k in PI_GROUPS}
    return PiMatch(
        speed=float(u),
        masses=np.asarray(masses, dtype=float),
        positions=x_i,
        chassis=chassis,
        groups=groups,
        target_groups=target_groups,
        relative_error=rel,
        max_relative_error=float(max(abs(v) for v in rel.values())),
        pole_error=_pole_distance(groups, target_groups),
        success=bool(best.success),
        message=str(best.message),
    )


# --------------------------------------------------------------------------
# Scale transfer: the Pi-matched full-size car and the time map
# --------------------------------------------------------------------------


def chassis_from_pi_groups(
    groups: Mapping[str, float],
    mass: float,
    wheelbase: float,
    speed: float,
    friction_coefficient: float = 1.0,
) -> Chassis:
    """Build the chassis of mass m and wheelbase L whose Pi groups at U are ``groups``.

    ``a = p1 L``, ``b = p2 L`` (renormalized so that ``a + b = L``),
    ``Cf = p3 m U^2 / L``, ``Cr = p4 m U^2 / L``, ``Iz = p5 m L^2``.

    Parameters
    ----------
    groups : mapping of str to float
        The Pi groups (keys :data:`PI_GROUPS`).
    mass : float
        m [kg].
    wheelbase : float
        L [m].
    speed : float
        U [m/s].
    friction_coefficient : float, optional
        mu [-] of the new chassis.

    Returns
    -------
    Chassis
        The chassis.
    """
    p1, p2, p3, p4, p5 = _groups_array(groups)
    m = check_positive(mass, "mass", "kg")
    L = check_positive(wheelbase, "wheelbase", "m")
    U = check_positive(speed, "speed", "m/s")
    inertial = m * U * U / L
    return Chassis(
        mass=m,
        yaw_inertia=p5 * m * L * L,
        cg_to_front=L * p1 / (p1 + p2),
        cg_to_rear=L * p2 / (p1 + p2),
        cornering_stiffness_front=p3 * inertial,
        cornering_stiffness_rear=p4 * inertial,
        friction_coefficient=friction_coefficient,
    )


def friction_matched_speed(
    scale: Vehicle | Chassis,
    scale_speed: float,
    wheelbase: float,
    friction_coefficient: float,
) -> float:
    """Speed of a car of wheelbase L and friction mu with the scale car's friction group [m/s].

    ``mu_f g L_f / U_f^2 = mu_s g L_s / U_s^2`` gives ``U_f = U_s sqrt(mu_f L_f /
    (mu_s L_s))``: Froude scaling, since g is the same for both cars.

    Parameters
    ----------
    scale : Vehicle or Chassis
        The scaled car.
    scale_speed : float
        Its speed [m/s].
    wheelbase : float
        The full-size car's wheelbase [m].
    friction_coefficient : float
        The full-size car's friction coefficient [-].

    Returns
    -------
    float
        ``U_f`` [m/s].
    """
    c = chassis_of(scale)
    U = check_positive(scale_speed, "scale_speed", "m/s")
    L = check_positive(wheelbase, "wheelbase", "m")
    mu = check_positive(friction_coefficient, "friction_coefficient", "-")
    return U * math.sqrt(mu * L / (c.friction_coefficient * c.wheelbase))


@dataclass(frozen=True)
class ScaleMap:
    """Map signals and parameters of a scale car to a full-size car in normalized time.

    Both cars share the normalized time ``tau = t U / L``; the full-size car's
    time runs ``time_ratio = (L_f / U_f) / (L_s / U_s)`` times slower. Angles
    (steer, slip, heading, sideslip) and commands in volts (with equal steer
    gains) map one to one.

    Attributes
    ----------
    scale_time : float
        ``L_s / U_s`` of the scale car [s].
    full_time : float
        ``L_f / U_f`` of the full-size car [s].
    length_ratio : float
        ``L_f / L_s`` [-].
    speed_ratio : float
        ``U_f / U_s`` [-].
    """

    scale_time: float
    full_time: float
    length_ratio: float
    speed_ratio: float

    @classmethod
    def between(
        cls,
        scale: Vehicle | Chassis,
        scale_speed: float,
        full: Vehicle | Chassis,
        full_speed: float,
    ) -> ScaleMap:
        """Build the map from a scale car at ``scale_speed`` to a full car at ``full_speed``.

        Parameters
        ----------
        scale, full : Vehicle or Chassis
            The two cars.
        scale_speed, full_speed : float
            Their speeds [m/s].

        Returns
        -------
        ScaleMap
            The map.
        """
        return cls(
            scale_time=time_scale(scale, scale_speed),
            full_time=time_scale(full, full_speed),
            length_ratio=chassis_of(full).wheelbase / chassis_of(scale).wheelbase,
            speed_ratio=check_positive(full_speed, "full_speed", "m/s")
            / check_positive(scale_speed, "scale_speed", "m/s"),
        )

    @property
    def time_ratio(self) -> float:
        """``lambda = (L_f / U_f) / (L_s / U_s)``: full-size seconds per scale second [-]."""
        return self.full_time / self.scale_time

    def time(self, t: ArrayLike) -> NDArray[np.float64]:
        """Full-size time of a scale time, ``lambda t`` [s]."""
        return np.asarray(t, dtype=float) * self.time_ratio

    def yaw_rate(self, yaw_rate: ArrayLike) -> NDArray[np.float64]:
        """Full-size yaw rate of a scale yaw rate, ``r / lambda`` [rad/s]."""
        return np.asarray(yaw_rate, dtype=float) / self.time_ratio

    def lateral_velocity(self, v: ArrayLike) -> NDArray[np.float64]:
        """Full-size lateral velocity, ``v U_f / U_s`` [m/s] (equal sideslip)."""
        return np.asarray(v, dtype=float) * self.speed_ratio

    def lateral_position(self, y: ArrayLike) -> NDArray[np.float64]:
        """Full-size lateral position, ``y L_f / L_s`` [m]."""
        return np.asarray(y, dtype=float) * self.length_ratio

    def lateral_acceleration(self, a: ArrayLike) -> NDArray[np.float64]:
        """Full-size lateral acceleration, ``a (U_f^2 / L_f) / (U_s^2 / L_s)`` [m/s^2]."""
        return np.asarray(a, dtype=float) * self.speed_ratio / self.time_ratio

    def actuator(self, actuator: SteerActuator) -> SteerActuator:
        """Return the full-size servo with the same normalized dynamics.

        Natural frequency and rate limit are divided by ``lambda``; gain, damping
        and command limit are unchanged.

        Parameters
        ----------
        actuator : SteerActuator
            The scale car's servo.

        Returns
        -------
        SteerActuator
            The scaled servo.
        """
        return dataclasses.replace(
            actuator,
            natural_frequency=actuator.natural_frequency / self.time_ratio,
            rate_limit=actuator.rate_limit / self.time_ratio,
        )

    def delay(self, delay: float) -> float:
        """Full-size delay with the same normalized length, ``lambda delay`` [s]."""
        return check_nonnegative(delay, "delay", "s") * self.time_ratio

    def plant_step(self, plant_step: float) -> float:
        """Full-size plant step with the same normalized length [s]."""
        return check_positive(plant_step, "plant_step", "s") * self.time_ratio

    def controller(
        self, controller: control.TransferFunction, input_is_yaw_rate: bool = True
    ) -> control.TransferFunction:
        """Carry a scale-car controller to the full-size car in normalized time.

        A controller ``u = K_s(s) r_s`` (volts from yaw rate) becomes ``K_f(s) =
        lambda K_s(lambda s)``; one whose input is itself a command or an angle
        (feedforward on the driver's command) becomes ``K_s(lambda s)``. A
        discrete-time controller keeps its coefficients and gets the period
        ``lambda dt`` (and the factor ``lambda`` for a yaw-rate input).

        Parameters
        ----------
        controller : control.TransferFunction
            SISO controller of the scale car.
        input_is_yaw_rate : bool, optional
            Whether its input is a yaw rate [rad/s] (default) rather than a
            dimensionless signal (volts, rad).

        Returns
        -------
        control.TransferFunction
            The full-size controller.
        """
        if not isinstance(controller, control.TransferFunction) or not controller.issiso():
            raise ParameterError(f"controller must be a SISO TransferFunction, got {controller!r}")
        lam = self.time_ratio
        gain = lam if input_is_yaw_rate else 1.0
        num = np.atleast_1d(np.asarray(controller.num[0][0], dtype=float))
        den = np.atleast_1d(np.asarray(controller.den[0][0], dtype=float))
        if controller.isdtime(strict=True):
            return control.tf(gain * num, den, controller.dt * lam)
        # p(lambda s): coefficient of s^i times lambda^i (highest power first).
        n_pow = lam ** np.arange(num.size - 1, -1, -1)
        d_pow = lam ** np.arange(den.size - 1, -1, -1)
        return control.tf(gain * num * n_pow, den * d_pow)


def pi_matched_vehicle(
    scale: Vehicle,
    scale_speed: float,
    target: Vehicle | Chassis,
    speed: float,
    *,
    friction_coefficient: float | None = None,
    match_friction_group: bool = False,
    name: str | None = None,
) -> Vehicle:
    """Build the full-size car whose Pi groups, actuators and delay match a scale car's.

    The new car has the target's mass and wheelbase and the scale car's Pi
    groups at ``speed`` (:func:`chassis_from_pi_groups`); its servos and delay
    are the scale car's mapped to the same normalized time by :class:`ScaleMap`
    (time ratio ``(L_f / U_f) / (L_s / U_s)``), so that the whole
    command-to-yaw-rate chain is the same in normalized time.

    Parameters
    ----------
    scale : Vehicle
        The scale car (with its actuators).
    scale_speed : float
        Its treadmill speed [m/s].
    target : Vehicle or Chassis
        Gives the full-size mass, wheelbase, friction (and body, for a Vehicle).
    speed : float
        The full-size speed [m/s].
    friction_coefficient : float, optional
        The new car's mu; default the target's.
    match_friction_group : bool, optional
        Choose mu so that the friction group ``mu g L / U^2`` equals the scale
        car's too (then the saturating-tire responses match as well).
    name : str, optional
        Name of the new car; default ``"<scale>_as_<target>"``.

    Returns
    -------
    Vehicle
        The Pi-matched full-size car, ``design_speed = speed``.
    """
    if not isinstance(scale, Vehicle):
        raise ParameterError(f"scale must be a Vehicle (with actuators), got {scale!r}")
    tc = chassis_of(target)
    mu = tc.friction_coefficient if friction_coefficient is None else friction_coefficient
    if match_friction_group:
        mu = friction_group(scale, scale_speed) * speed * speed / (GRAVITY * tc.wheelbase)
    chassis = chassis_from_pi_groups(
        pi_groups(scale, scale_speed), tc.mass, tc.wheelbase, speed, friction_coefficient=mu
    )
    smap = ScaleMap.between(scale, scale_speed, chassis, speed)
    target_name = target.name if isinstance(target, Vehicle) else "full_size"
    body = (
        target.body
        if isinstance(target, Vehicle)
        else dataclasses.replace(
            scale.body,
            length=scale.body.length * smap.length_ratio,
            width=scale.body.width * smap.length_ratio,
        )
    )
    return Vehicle(
        name=name or f"{scale.name}_as_{target_name}",
        chassis=chassis,
        front_steer=None if scale.front_steer is None else smap.actuator(scale.front_steer),
        rear_steer=None if scale.rear_steer is None else smap.actuator(scale.rear_steer),
        delay=smap.delay(scale.delay),
        design_speed=float(speed),
        body=body,
        source=(
            f"Pi-matched to {scale.name!r} at {scale_speed:g} m/s by irs_gym.similitude: mass and "
            f"wheelbase of {target_name!r}, friction {mu:.4g}, actuators and delay scaled by "
            f"the time ratio {smap.time_ratio:.6g}."
        ),
    )


# --------------------------------------------------------------------------
# Similitude in the nonlinear range
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class NonlinearSimilitudeRow:
    """Both cars' normalized yaw-rate responses to one front steer step.

    Attributes
    ----------
    amplitude : float
        Front command step [V].
    steer_angle : float
        Its steady front steer angle, gain times amplitude [rad].
    scale_peak, full_peak : float
        Peak normalized yaw rate ``r L / U`` [-].
    scale_final, full_final : float
        Normalized yaw rate at the end of the run [-].
    linear_final : float
        The linear model's steady normalized yaw rate at this amplitude [-].
    difference : float
        ``max |rho_s - rho_f|`` over the run divided by ``max |rho_s|`` [-].
    scale_slip, full_slip : float
        Largest front slip angle over the front saturation slip angle [-]
        (> 1: the front axle slid).
    """

    amplitude: float
    steer_angle: float
    scale_peak: float
    full_peak: float
    scale_final: float
    full_final: float
    linear_final: float
    difference: float
    scale_slip: float
    full_slip: float


@dataclass(frozen=True)
class NonlinearSimilitudeStudy:
    """Result of :func:`nonlinear_similitude_study`.

    Attributes
    ----------
    scale_name, full_name : str
        The cars.
    scale_speed, full_speed : float
        Their speeds [m/s].
    tire_model : str
        Tire law used.
    time_ratio : float
        Full-size seconds per scale second [-].
    pi_mismatch : float
        Largest relative difference of the five Pi groups [-].
    scale_friction_group, full_friction_group : float
        ``mu g L / U^2`` of each car [-].
    duration : float
        Normalized length of each run, in units of ``L / U`` [-].
    rows : tuple of NonlinearSimilitudeRow
        One per amplitude.
    """

    scale_name: str
    full_name: str
    scale_speed: float
    full_speed: float
    tire_model: str
    time_ratio: float
    pi_mismatch: float
    scale_friction_group: float
    full_friction_group: float
    duration: float
    rows: tuple[NonlinearSimilitudeRow, ...]

    def markdown(self) -> str:
        """Render the rows as a Markdown table.

        Returns
        -------
        str
            One line per amplitude.
        """
        head = (
            "| cmd [V] | delta_f [rad] | rho_final scale | rho_final full | rho_final linear "
            "| rho_peak scale | rho_peak full | max diff / peak | slip/slip_sat scale "
            "| slip/slip_sat full |"
        )
        lines = [head, "|" + "---|" * 10]
        for r in self.rows:
            lines.append(
                f"| {r.amplitude:.3f} | {r.steer_angle:.4f} | {r.scale_final:.4f} | "
                f"{r.full_final:.4f} | {r.linear_final:.4f} | {r.scale_peak:.4f} | "
                f"{r.full_peak:.4f} | {r.difference:.2e} | {r.scale_slip:.3f} | "
                f"{r.full_slip:.3f} |"
            )
        return "\n".join(lines) + "\n"


def _normalized_step_runs(
    vehicle: Vehicle,
    speed: float,
    amplitudes: NDArray[np.float64],
    config: ChainConfig,
    substeps: int,
    n_steps: int,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    # One env per amplitude; returns normalized yaw rate (n_steps, k) and the
    # largest front slip / saturation slip per amplitude.
    k = amplitudes.size
    plant = Plant([vehicle] * k, speed, config, substeps=substeps)
    params = np.tile(tires.chassis_parameter_row(vehicle, speed), (k, 1))
    c = vehicle.chassis
    sat = tires.saturation_slip(
        c.cornering_stiffness_front,
        c.friction_coefficient * c.normal_load_front,
        config.tire_model,
        config.tire_shape,
    )
    T = time_scale(vehicle, speed)
    cmd = np.zeros((k, 2))
    cmd[:, 0] = amplitudes
    rho = np.empty((n_steps, k))
    slip = np.zeros(k)
    for j in range(n_steps):
        plant.step(cmd)
        rho[j] = plant.state[:, 1] * T
        alpha = tires.slip_angles(plant.state, plant.steer_angles, params)[:, 0]
        slip = np.maximum(slip, np.abs(alpha))
    return rho, slip / sat


def nonlinear_similitude_study(
    scale: Vehicle,
    full: Vehicle,
    scale_speed: float | None = None,
    full_speed: float | None = None,
    amplitudes: ArrayLike = (0.01, 0.05, 0.1, 0.2, 0.4, 0.7, 1.0),
    tire_model: str = "brush",
    duration: float = 40.0,
    config: ChainConfig | None = None,
    control_period: float = 0.01,
) -> NonlinearSimilitudeStudy:
    """Test whether a scale car and a full-size car stay similar as the tires saturate.

    Both cars get front command steps of increasing amplitude and run for the
    same normalized time with a saturating tire model; their normalized yaw
    rates ``r L / U`` are compared on the common normalized time grid. The
    full-size car is simulated with its plant step and control period scaled
    by the time ratio, so that with equal Pi groups, equal friction groups and
    actuators scaled by :func:`pi_matched_vehicle` the two discrete simulations
    are the same in normalized variables.

    Parameters
    ----------
    scale, full : Vehicle
        The cars (both need a front steer actuator; build the full-size one
        with :func:`pi_matched_vehicle`).
    scale_speed, full_speed : float, optional
        Their speeds [m/s]; default each car's ``design_speed``.
    amplitudes : array_like, optional
        Front command steps [V].
    tire_model : {"brush", "pacejka", "linear"}, optional
        Tire law. Default ``"brush"``.
    duration : float, optional
        Normalized length of each run (units of ``L / U``). Default 40.
    config : ChainConfig, optional
        Other chain options for the scale car (default: the full chain); the
        full-size car gets the same with its plant step scaled.
    control_period : float, optional
        Scale car's control period [s]; an integer number of plant steps.

    Returns
    -------
    NonlinearSimilitudeStudy
        Per amplitude, both cars' peak and final normalized yaw rates, their
        largest difference and how far the front tires went past saturation.
    """
    for name, car in (("scale", scale), ("full", full)):
        if not isinstance(car, Vehicle):
            raise ParameterError(f"{name} must be a Vehicle, got {car!r}")
        car.require_actuators(rear=False)
    u_s = scale.design_speed if scale_speed is None else scale_speed
    u_f = full.design_speed if full_speed is None else full_speed
    amps = np.atleast_1d(np.asarray(amplitudes, dtype=float))
    if amps.ndim != 1 or amps.size < 1 or not np.all(np.isfinite(amps) & (amps > 0)):
        raise ParameterError(f"amplitudes must be finite numbers > 0 [V], got {amps}")
    tau_end = check_positive(duration, "duration", "-")
    base = config if config is not None else ChainConfig()
    cfg_s = dataclasses.replace(base, tire_model=tire_model)
    smap = ScaleMap.between(scale, u_s, full, u_f)
    cfg_f = dataclasses.replace(cfg_s, plant_step=smap.plant_step(cfg_s.plant_step))
    period = check_positive(control_period, "control_period", "s")
    substeps = round(period / cfg_s.plant_step)
    if substeps < 1 or not math.isclose(substeps * cfg_s.plant_step, period, rel_tol=1e-9):
        raise ParameterError(
            f"control_period ({period} s) must be an integer multiple of the plant step "
            f"({cfg_s.plant_step} s)"
        )
    n_steps = max(1, round(tau_end * time_scale(scale, u_s) / period))
    rho_s, slip_s = _normalized_step_runs(scale, u_s, amps, cfg_s, substeps, n_steps)
    rho_f, slip_f = _normalized_step_runs(full, u_f, amps, cfg_f, substeps, n_steps)
    g_s, g_f = pi_groups(scale, u_s), pi_groups(full, u_f)
    dc = BicycleModel(scale, u_s).steady_state_yaw_gain("front") * time_scale(scale, u_s)
    assert scale.front_steer is not None
    gain = scale.front_steer.gain
    rows = []
    for i, a in enumerate(amps):
        peak_s = float(np.max(np.abs(rho_s[:, i])))
        rows.append(
            NonlinearSimilitudeRow(
                amplitude=float(a),
                steer_angle=float(gain * min(a, scale.front_steer.command_limit)),
                scale_peak=float(rho_s[np.argmax(np.abs(rho_s[:, i])), i]),
                full_peak=float(rho_f[np.argmax(np.abs(rho_f[:, i])), i]),
                scale_final=float(rho_s[-1, i]),
                full_final=float(rho_f[-1, i]),
                linear_final=float(dc * gain * min(a, scale.front_steer.command_limit)),
                difference=float(np.max(np.abs(rho_s[:, i] - rho_f[:, i])) / peak_s),
                scale_slip=float(slip_s[i]),
                full_slip=float(slip_f[i]),
            )
        )
    return NonlinearSimilitudeStudy(
        scale_name=scale.name,
        full_name=full.name,
        scale_speed=float(u_s),
        full_speed=float(u_f),
        tire_model=tire_model,
        time_ratio=smap.time_ratio,
        pi_mismatch=float(max(abs(g_f[k] / g_s[k] - 1) for k in PI_GROUPS)),
        scale_friction_group=friction_group(scale, u_s),
        full_friction_group=friction_group(full, u_f),
        duration=tau_end,
        rows=tuple(rows),
    )
