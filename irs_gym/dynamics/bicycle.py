"""The linear bicycle model: matrices, transfer functions and handling figures.

States ``x = [v, r, psi, y]``: lateral velocity v [m/s] in the body frame, yaw
rate r [rad/s] (positive to the left), yaw angle psi [rad] and lateral
position y [m] in the road frame (small-angle). Inputs ``u = [delta_f,
delta_r]``: front and rear steer angles [rad], positive to the left.

With slip angles ``alpha_f = delta_f - (v + a r) / U`` and ``alpha_r = delta_r
- (v - b r) / U`` and linear tires ``F = C alpha`` (per axle)::

    m (v' + U r) = Cf alpha_f + Cr alpha_r
    Iz r'        = a Cf alpha_f - b Cr alpha_r
    psi'         = r
    y'           = v + U psi

A positive front angle yaws the car left; a positive rear angle yaws it right,
so the rear path's yaw gain is negative.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Literal

import numpy as np
from numpy.typing import NDArray

from irs_gym.validation import check_choice, check_positive
from irs_gym.vehicles import Chassis, Vehicle, chassis_of

if TYPE_CHECKING:
    import control

__all__ = [
    "Axle",
    "BicycleModel",
    "bicycle_matrices",
    "bicycle_matrices_batch",
    "yaw_rate_polynomials",
]

Axle = Literal["front", "rear"]
AXLES: tuple[Axle, Axle] = ("front", "rear")


def bicycle_matrices(
    vehicle: Vehicle | Chassis, speed: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Return the continuous-time matrices ``(A, B)`` of the bicycle model.

    Parameters
    ----------
    vehicle : Vehicle or Chassis
        Parameters.
    speed : float
        Forward speed U [m/s], > 0.

    Returns
    -------
    A : ndarray, shape (4, 4)
        State matrix for ``[v, r, psi, y]``.
    B : ndarray, shape (4, 2)
        Input matrix for ``[delta_f, delta_r]`` [rad].
    """
    c = chassis_of(vehicle)
    speed = check_positive(speed, "speed", "m/s")
    A, B = bicycle_matrices_batch(
        np.array([c.mass]),
        np.array([c.yaw_inertia]),
        np.array([c.cg_to_front]),
        np.array([c.cg_to_rear]),
        np.array([c.cornering_stiffness_front]),
        np.array([c.cornering_stiffness_rear]),
        np.array([speed]),
    )
    return A[0], B[0]


def bicycle_matrices_batch(
    mass: NDArray[np.float64],
    yaw_inertia: NDArray[np.float64],
    a: NDArray[np.float64],
    b: NDArray[np.float64],
    cf: NDArray[np.float64],
    cr: NDArray[np.float64],
    speed: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Batched :func:`bicycle_matrices` over a leading env axis.

    Parameters
    ----------
    mass, yaw_inertia, a, b, cf, cr, speed : ndarray, shape (n,)
        Per-env parameters [kg, kg m^2, m, m, N/rad, N/rad, m/s]. Not validated
        here (the dataclasses validate); ``speed`` must be > 0.

    Returns
    -------
    A : ndarray, shape (n, 4, 4)
    B : ndarray, shape (n, 4, 2)
    """
    n = speed.shape[0]
    A = np.zeros((n, 4, 4))
    B = np.zeros((n, 4, 2))
    mu = mass * speed
    iu = yaw_inertia * speed
    A[:, 0, 0] = -(cf + cr) / mu
    A[:, 0, 1] = -(a * cf - b * cr) / mu - speed
    A[:, 1, 0] = -(a * cf - b * cr) / iu
    A[:, 1, 1] = -(a * a * cf + b * b * cr) / iu
    A[:, 2, 1] = 1.0
    A[:, 3, 0] = 1.0
    A[:, 3, 2] = speed
    B[:, 0, 0] = cf / mass
    B[:, 0, 1] = cr / mass
    B[:, 1, 0] = a * cf / yaw_inertia
    B[:, 1, 1] = -b * cr / yaw_inertia
    return A, B


def yaw_rate_polynomials(
    vehicle: Vehicle | Chassis, speed: float, axle: Axle
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Analytic steer-angle -> yaw-rate numerator and denominator.

    ``r / delta_f = (a Cf / Iz) (s + Cr L / (m a U)) / D(s)`` and
    ``r / delta_r = -(b Cr / Iz) (s + Cf L / (m b U)) / D(s)`` with the monic
    ``D(s) = s^2 + [(Cf + Cr) / (m U) + (a^2 Cf + b^2 Cr) / (Iz U)] s
    + Cf Cr L^2 / (m Iz U^2) + (b Cr - a Cf) / Iz``.

    Parameters
    ----------
    vehicle : Vehicle or Chassis
        Parameters.
    speed : float
        Forward speed U [m/s].
    axle : {"front", "rear"}
        Which steer angle is the input.

    Returns
    -------
    num : ndarray, shape (2,)
        Numerator coefficients, highest power first [1/s per rad].
    den : ndarray, shape (3,)
        Monic denominator coefficients, highest power first.
    """
    c = chassis_of(vehicle)
    check_choice(axle, "axle", AXLES)
    U = check_positive(speed, "speed", "m/s")
    m, iz, a, b = c.mass, c.yaw_inertia, c.cg_to_front, c.cg_to_rear
    cf, cr, L = c.cornering_stiffness_front, c.cornering_stiffness_rear, c.wheelbase
    den = np.array(
        [
            1.0,
            (cf + cr) / (m * U) + (a * a * cf + b * b * cr) / (iz * U),
            cf * cr * L * L / (m * iz * U * U) + (b * cr - a * cf) / iz,
        ]
    )
    if axle == "front":
        num = np.array([a * cf / iz, cf * cr * L / (m * iz * U)])
    else:
        num = np.array([-b * cr / iz, -cf * cr * L / (m * iz * U)])
    return num, den


class BicycleModel:
    """The linear bicycle model of a vehicle at one forward speed.

    Parameters
    ----------
    vehicle : Vehicle or Chassis
        Parameters (only the chassis is used).
    speed : float
        Forward speed U [m/s], > 0.

    Examples
    --------
    >>> import irs_gym
    >>> model = irs_gym.BicycleModel(irs_gym.get_vehicle("irs2"), speed=3.0)
    >>> round(model.steady_state_yaw_gain("front"), 3)
    6.333
    """

    def __init__(self, vehicle: Vehicle | Chassis, speed: float) -> None:
        self.chassis = chassis_of(vehicle)
        self.speed = check_positive(speed, "speed", "m/s")
        self.A, self.B = bicycle_matrices(self.chassis, self.speed)

    def __repr__(self) -> str:
        return f"BicycleModel(chassis={self.chassis!r}, speed={self.speed!r})"

    def state_space(self) -> control.StateSpace:
        """Return the model as a python-control ``StateSpace``.

        Returns
        -------
        control.StateSpace
            States ``v, r, psi, y``; inputs ``delta_f, delta_r`` [rad];
            outputs equal to the states.
        """
        import control  # (lazy: python-control imports matplotlib)

        return control.ss(
            self.A,
            self.B,
            np.eye(4),
            np.zeros((4, 2)),
            states=["v", "r", "psi", "y"],
            inputs=["delta_f", "delta_r"],
            outputs=["v", "r", "psi", "y"],
        )

    def transfer_function(self, axle: Axle) -> control.TransferFunction:
        """Return the steer-angle -> yaw-rate transfer function.

        Parameters
        ----------
        axle : {"front", "rear"}
            Which steer angle is the input.

        Returns
        -------
        control.TransferFunction
            ``r(s) / delta(s)`` [(rad/s)/rad].
        """
        import control  # (lazy: python-control imports matplotlib)

        num, den = yaw_rate_polynomials(self.chassis, self.speed, axle)
        return control.tf(num, den)

    def poles(self) -> NDArray[np.complex128]:
        """Return the two poles of the lateral/yaw dynamics [1/s].

        The two integrator poles of ``psi`` and ``y`` are left out.

        Returns
        -------
        ndarray, shape (2,)
            Roots of the characteristic polynomial.
        """
        _, den = yaw_rate_polynomials(self.chassis, self.speed, "front")
        return np.roots(den).astype(complex)

    def zero(self, axle: Axle) -> float:
        """Return the zero of the steer -> yaw-rate path of ``axle`` [1/s].

        Parameters
        ----------
        axle : {"front", "rear"}
            Which steer angle is the input.

        Returns
        -------
        float
            The zero (negative: both paths are minimum phase).
        """
        num, _ = yaw_rate_polynomials(self.chassis, self.speed, axle)
        return float(-num[1] / num[0])

    @property
    def natural_frequency(self) -> float:
        """Natural frequency of the yaw/lateral poles, sqrt(D(0)) [rad/s].

        ``nan`` when the car is unstable at this speed (D(0) <= 0).
        """
        _, den = yaw_rate_polynomials(self.chassis, self.speed, "front")
        return math.sqrt(den[2]) if den[2] > 0 else math.nan

    @property
    def damping_ratio(self) -> float:
        """Damping ratio of the yaw/lateral poles, D1 / (2 wn) [-]."""
        _, den = yaw_rate_polynomials(self.chassis, self.speed, "front")
        wn = self.natural_frequency
        return den[1] / (2 * wn) if math.isfinite(wn) else math.nan

    @property
    def understeer_gradient(self) -> float:
        """Understeer gradient K_us [rad/(m/s^2)] (see :class:`Chassis`)."""
        return self.chassis.understeer_gradient

    @property
    def is_stable(self) -> bool:
        """Whether both poles lie in the open left half plane."""
        return bool(np.all(self.poles().real < 0))

    def steady_state_yaw_gain(self, axle: Axle = "front") -> float:
        """Steady-state yaw rate per steer angle, +-U / (L + K_us U^2) [1/s].

        Parameters
        ----------
        axle : {"front", "rear"}
            Which steer angle is the input (the rear gain is the negative of the
            front gain).

        Returns
        -------
        float
            The DC gain [(rad/s)/rad].
        """
        check_choice(axle, "axle", AXLES)
        U = self.speed
        gain = U / (self.chassis.wheelbase + self.understeer_gradient * U * U)
        return gain if axle == "front" else -gain

    def steady_state_sideslip_rear_ratio(self) -> float:
        """Rear/front steer ratio that zeroes steady-state sideslip, k(U) [-].

        With ``delta_r = k delta_f`` the steady-state lateral velocity is zero:
        ``k = Cf (m a U^2 - Cr b L) / (Cr (m b U^2 + Cf a L))``, negative
        (counter-phase) at low speed and positive (in-phase) above
        ``sqrt(Cr b L / (m a))``.

        Returns
        -------
        float
            The ratio k(U).
        """
        c = self.chassis
        U2 = self.speed**2
        L = c.wheelbase
        cf, cr = c.cornering_stiffness_front, c.cornering_stiffness_rear
        num = cf * (c.mass * c.cg_to_front * U2 - cr * c.cg_to_rear * L)
        den = cr * (c.mass * c.cg_to_rear * U2 + cf * c.cg_to_front * L)
        return num / den

    def lateral_acceleration_output(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Output row ``(C, D)`` of lateral acceleration ``a_y = v' + U r`` [m/s^2].

        Returns
        -------
        C : ndarray, shape (4,)
        D : ndarray, shape (2,)
        """
        C = self.A[0].copy()
        C[1] += self.speed
        return C, self.B[0].copy()

    @property
    def characteristic_speed(self) -> float:
        """Speed at which an understeering car has its largest yaw gain, sqrt(L / K_us) [m/s].

        ``nan`` for neutral or oversteering cars.
        """
        k = self.understeer_gradient
        return math.sqrt(self.chassis.wheelbase / k) if k > 0 else math.nan

    @property
    def critical_speed(self) -> float:
        """Speed above which an oversteering car is unstable, sqrt(-L / K_us) [m/s].

        ``nan`` for neutral or understeering cars (they have none).
        """
        k = self.understeer_gradient
        return math.sqrt(-self.chassis.wheelbase / k) if k < 0 else math.nan
