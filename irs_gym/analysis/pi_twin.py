"""Scale transfer: the Pi-matched full-size twin of a scaled car and the time map between them.

A scaled car and a full-size car with equal Pi groups share the normalized
time ``tau = t U / L``. :func:`chassis_from_pi_groups` builds the full-size
chassis of given mass and wheelbase with a scaled car's groups;
:class:`ScaleMap` carries signals, servos, delays and controllers from one
car's time to the other's; :func:`pi_matched_vehicle` builds the whole
full-size twin (chassis, servos, delay), and :func:`friction_matched_speed`
the speed at which its friction group ``mu g L / U^2`` equals the scaled
car's too (Froude scaling).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray

from irs_gym.analysis.similitude import (
    friction_group,
    pi_group_values,
    pi_groups,
    time_scale,
)
from irs_gym.validation import ParameterError, check_nonnegative, check_positive
from irs_gym.vehicles import GRAVITY, Chassis, SteerActuator, Vehicle, chassis_of

__all__ = [
    "ScaleMap",
    "chassis_from_pi_groups",
    "friction_matched_speed",
    "pi_matched_vehicle",
]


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
        The Pi groups (keys :data:`~irs_gym.analysis.similitude.PI_GROUPS`).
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
    p1, p2, p3, p4, p5 = pi_group_values(groups)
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
            f"Pi-matched to {scale.name!r} at {scale_speed:g} m/s by irs_gym.analysis.pi_twin: "
            f"mass and wheelbase of {target_name!r}, friction {mu:.4g}, actuators and delay "
            f"scaled by the time ratio {smap.time_ratio:.6g}."
        ),
    )
