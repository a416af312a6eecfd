"""Vehicle parameter sets: chassis, steer actuators, body, delay.

A :class:`Vehicle` bundles what the linear bicycle model and the steer
actuator chain need. Every dataclass is frozen and validated at construction:
a bad field raises :class:`~irs_gym.validation.ParameterError` (a
``ValueError``) naming the field, the bad value and the allowed range. The
named cars are in :mod:`irs_gym.catalogue`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from irs_gym.validation import (
    ParameterError,
    check_in_range,
    check_nonnegative,
    check_positive,
)

__all__ = [
    "Body",
    "Chassis",
    "SteerActuator",
    "Vehicle",
    "chassis_of",
]

GRAVITY = 9.81
"""Gravitational acceleration [m/s^2]."""


@dataclass(frozen=True)
class Chassis:
    """Rigid-body and tire parameters of the linear bicycle model.

    Parameters
    ----------
    mass : float
        Vehicle mass m [kg].
    yaw_inertia : float
        Yaw moment of inertia about the CG, Iz [kg m^2].
    cg_to_front : float
        Distance from the CG to the front axle, a [m].
    cg_to_rear : float
        Distance from the CG to the rear axle, b [m].
    cornering_stiffness_front : float
        Front axle cornering stiffness Cf (both tires together) [N/rad].
    cornering_stiffness_rear : float
        Rear axle cornering stiffness Cr (both tires together) [N/rad].
    friction_coefficient : float, optional
        Tire-road friction coefficient mu [-], used only by the optional
        saturating tire model. Default 1.0.
    """

    mass: float
    yaw_inertia: float
    cg_to_front: float
    cg_to_rear: float
    cornering_stiffness_front: float
    cornering_stiffness_rear: float
    friction_coefficient: float = 1.0

    def __post_init__(self) -> None:
        units = {
            "mass": "kg",
            "yaw_inertia": "kg m^2",
            "cg_to_front": "m",
            "cg_to_rear": "m",
            "cornering_stiffness_front": "N/rad",
            "cornering_stiffness_rear": "N/rad",
            "friction_coefficient": "-",
        }
        for name, unit in units.items():
            object.__setattr__(
                self, name, check_positive(getattr(self, name), f"Chassis.{name}", unit)
            )

    @property
    def wheelbase(self) -> float:
        """Wheelbase L = a + b [m]."""
        return self.cg_to_front + self.cg_to_rear

    @property
    def understeer_gradient(self) -> float:
        """Understeer gradient K_us = (m / L) (b / Cf - a / Cr) [rad/(m/s^2)].

        Positive for an understeering car, negative for an oversteering one,
        and exactly 0.0 for a neutral-steer car (``b / Cf == a / Cr`` to within
        1e-12 relative, so that rounding in a load-proportional tire model such
        as CommonRoad's does not make a neutral car "oversteer" with a
        critical speed of 1e9 m/s).
        """
        front = self.cg_to_rear / self.cornering_stiffness_front
        rear = self.cg_to_front / self.cornering_stiffness_rear
        if abs(front - rear) <= 1e-12 * (front + rear):
            return 0.0
        return (self.mass / self.wheelbase) * (front - rear)

    @property
    def normal_load_front(self) -> float:
        """Static front axle normal load m g b / L [N]."""
        return self.mass * GRAVITY * self.cg_to_rear / self.wheelbase

    @property
    def normal_load_rear(self) -> float:
        """Static rear axle normal load m g a / L [N]."""
        return self.mass * GRAVITY * self.cg_to_front / self.wheelbase

    def scaled(self, **factors: float) -> Chassis:
        """Return a copy with fields multiplied by the given factors.

        Parameters
        ----------
        **factors : float
            Field name -> multiplicative factor, e.g. ``mass=1.1``.

        Returns
        -------
        Chassis
            The scaled copy (validated like any other).
        """
        return dataclasses.replace(self, **_scaled_fields(self, factors, "Chassis"))


@dataclass(frozen=True)
class SteerActuator:
    """One steer servo: command volts -> steer angle.

    The servo is the second-order system ``angle(s) / cmd(s) = gain * wn^2 /
    (s^2 + 2 zeta wn s + wn^2)`` with its angular rate limited to
    ``rate_limit`` by the gearing; the command is saturated to
    ``+-command_limit`` before it enters the servo.

    Parameters
    ----------
    gain : float
        Static gain from command to steer angle [rad/V].
    natural_frequency : float
        Servo natural frequency wn [rad/s].
    damping : float
        Servo damping ratio zeta [-], > 0.
    rate_limit : float, optional
        Largest steer angle rate [rad/s]; ``inf`` for none. Default 6.0.
    command_limit : float, optional
        Command saturation [V]; the accepted command is ``[-limit, limit]``.
        Default 1.0.
    """

    gain: float
    natural_frequency: float
    damping: float
    rate_limit: float = 6.0
    command_limit: float = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "gain", check_positive(self.gain, "SteerActuator.gain", "rad/V"))
        object.__setattr__(
            self,
            "natural_frequency",
            check_positive(self.natural_frequency, "SteerActuator.natural_frequency", "rad/s"),
        )
        object.__setattr__(
            self,
            "damping",
            check_in_range(
                self.damping, "SteerActuator.damping", 0.0, 10.0, "-", low_inclusive=False
            ),
        )
        object.__setattr__(
            self,
            "rate_limit",
            check_positive(self.rate_limit, "SteerActuator.rate_limit", "rad/s", allow_inf=True),
        )
        object.__setattr__(
            self,
            "command_limit",
            check_positive(self.command_limit, "SteerActuator.command_limit", "V"),
        )

    @property
    def max_angle(self) -> float:
        """Steady-state steer angle at full command, gain * command_limit [rad]."""
        return self.gain * self.command_limit

    def scaled(self, **factors: float) -> SteerActuator:
        """Return a copy with fields multiplied by the given factors.

        Parameters
        ----------
        **factors : float
            Field name -> multiplicative factor, e.g. ``natural_frequency=0.9``.

        Returns
        -------
        SteerActuator
            The scaled copy (validated like any other).
        """
        return dataclasses.replace(self, **_scaled_fields(self, factors, "SteerActuator"))


@dataclass(frozen=True)
class Body:
    """Rectangular footprint of the car body, centred on the CG.

    Parameters
    ----------
    length : float
        Body length along the car's x axis [m].
    width : float
        Body width [m].
    """

    length: float
    width: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "length", check_positive(self.length, "Body.length", "m"))
        object.__setattr__(self, "width", check_positive(self.width, "Body.width", "m"))


@dataclass(frozen=True)
class Vehicle:
    """A complete vehicle: chassis, steer actuators, delay, body and provenance.

    Parameters
    ----------
    name : str
        Catalogue name.
    chassis : Chassis
        Bicycle-model parameters.
    front_steer : SteerActuator or None
        Front steer servo; ``None`` for a chassis-only entry (full-size cars
        whose steering system is not published).
    rear_steer : SteerActuator or None
        Rear steer servo; ``None`` for a front-steer-only (2WS) car.
    delay : float
        Communication delay from the computer's command to the servo's
        reference, both channels [s].
    design_speed : float
        Nominal forward speed the car is studied at [m/s].
    body : Body
        Footprint (treadmill departure check, rendering).
    source : str
        Where every number comes from.
    """

    name: str
    chassis: Chassis
    front_steer: SteerActuator | None
    rear_steer: SteerActuator | None
    delay: float
    design_speed: float
    body: Body
    source: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ParameterError(f"Vehicle.name must be a non-empty str, got {self.name!r}")
        if not isinstance(self.source, str):
            raise ParameterError(f"Vehicle.source must be a str, got {self.source!r}")
        if not isinstance(self.chassis, Chassis):
            raise ParameterError(f"Vehicle.chassis must be a Chassis, got {self.chassis!r}")
        for name in ("front_steer", "rear_steer"):
            value = getattr(self, name)
            if value is not None and not isinstance(value, SteerActuator):
                raise ParameterError(
                    f"Vehicle.{name} must be a SteerActuator or None, got {value!r}"
                )
        if not isinstance(self.body, Body):
            raise ParameterError(f"Vehicle.body must be a Body, got {self.body!r}")
        object.__setattr__(self, "delay", check_nonnegative(self.delay, "Vehicle.delay", "s"))
        object.__setattr__(
            self, "design_speed", check_positive(self.design_speed, "Vehicle.design_speed", "m/s")
        )

    @property
    def has_rear_steer(self) -> bool:
        """Whether the car can steer its rear wheels."""
        return self.rear_steer is not None

    def require_actuators(self, *, rear: bool = True) -> None:
        """Raise a clear error unless the car has the steer actuators an env needs.

        Parameters
        ----------
        rear : bool, optional
            Whether a rear steer actuator is needed too.
        """
        if self.front_steer is None:
            raise ParameterError(
                f"vehicle {self.name!r} has no steer actuator parameters (a chassis-only "
                "entry); give it some with vehicle.with_actuators(...)"
            )
        if rear and self.rear_steer is None:
            raise ParameterError(
                f"vehicle {self.name!r} has no rear steer (front-steer only); "
                "rear-steer tasks need a 4WS car such as 'irs2'"
            )

    def with_actuators(
        self,
        front_steer: SteerActuator | None,
        rear_steer: SteerActuator | None,
        delay: float | None = None,
    ) -> Vehicle:
        """Return a copy with other steer actuators (and delay).

        Parameters
        ----------
        front_steer, rear_steer : SteerActuator or None
            The new actuators.
        delay : float, optional
            The new delay [s]; unchanged if omitted.

        Returns
        -------
        Vehicle
            The modified copy.
        """
        return dataclasses.replace(
            self,
            front_steer=front_steer,
            rear_steer=rear_steer,
            delay=self.delay if delay is None else delay,
        )

    def replace(self, **changes: object) -> Vehicle:
        """Return a copy with fields replaced (``dataclasses.replace``).

        Parameters
        ----------
        **changes
            Field name -> new value.

        Returns
        -------
        Vehicle
            The modified, validated copy.

        Raises
        ------
        ParameterError
            If a name is not a field of :class:`Vehicle`.
        """
        names = {f.name for f in dataclasses.fields(self)}
        unknown = sorted(set(changes) - names)
        if unknown:
            raise ParameterError(f"Vehicle has no field {unknown[0]!r}; fields: {sorted(names)}")
        return dataclasses.replace(self, **changes)


def _scaled_fields(obj: object, factors: dict[str, float], cls_name: str) -> dict[str, float]:
    names = {f.name for f in dataclasses.fields(obj)}  # type: ignore[arg-type]
    out = {}
    for key, factor in factors.items():
        if key not in names:
            raise ParameterError(f"{cls_name} has no field {key!r}; fields: {sorted(names)}")
        check_positive(factor, f"{cls_name}.scaled({key}=...)", "-")
        out[key] = getattr(obj, key) * factor
    return out


def chassis_of(vehicle: Vehicle | Chassis) -> Chassis:
    """Return the chassis of a vehicle, or the chassis itself.

    Parameters
    ----------
    vehicle : Vehicle or Chassis
        A vehicle or its chassis.

    Returns
    -------
    Chassis
        The chassis parameters.
    """
    if isinstance(vehicle, Vehicle):
        return vehicle.chassis
    if isinstance(vehicle, Chassis):
        return vehicle
    raise ParameterError(f"vehicle must be a Vehicle or Chassis, got {vehicle!r}")
