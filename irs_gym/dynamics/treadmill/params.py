"""Parameters of the treadmill belt, its drive and its position servo.

See :mod:`irs_gym.dynamics.treadmill.belt` for the model these parameters enter and
where each default comes from.
"""

from __future__ import annotations

from dataclasses import dataclass

from irs_gym.validation import ParameterError, check_finite, check_nonnegative, check_positive

__all__ = ["BeltParams", "PositionServoParams"]


@dataclass(frozen=True)
class BeltParams:
    """Physical parameters of the treadmill belt and its drive.

    Parameters
    ----------
    length : float, optional
        Belt length along ``x`` [m]. Default 2.44 (8 ft).
    width : float, optional
        Belt width along ``y`` [m]. Default 1.22 (4 ft).
    top_speed : float, optional
        Largest belt speed and speed command [m/s]. Default 6.7 (15 mi/h).
    drive_acceleration_limit : float, optional
        Largest belt acceleration the drive can give, before friction,
        ``a_max`` [m/s^2]. The drive cannot brake. Default 5.0 (assumption).
    speed_loop_bandwidth : float, optional
        Bandwidth ``k_s`` of the industrial speed controller while the drive
        is within its range [rad/s] (its proportional gain is ``k_s - 1 /
        friction_time_constant``); ``k_s`` must lie in ``(1 /
        friction_time_constant, 1 / plant_step]``. Default 25.0
        (assumption: 40 ms time constant).
    friction_time_constant : float, optional
        Time constant ``tau_f`` of the viscous friction decay [s]. Default 3.0
        (assumption).
    coulomb_deceleration : float, optional
        Deceleration ``c`` of the Coulomb (dry) friction while the belt moves,
        also its breakaway threshold at rest [m/s^2]. Default 0.3
        (assumption).
    plant_step : float, optional
        Integration step [s]. Default 0.001 (the testbed's 1 kHz loop).
    """

    length: float = 2.44
    width: float = 1.22
    top_speed: float = 6.7
    drive_acceleration_limit: float = 5.0
    speed_loop_bandwidth: float = 25.0
    friction_time_constant: float = 3.0
    coulomb_deceleration: float = 0.3
    plant_step: float = 0.001

    def __post_init__(self) -> None:
        units = {
            "length": "m",
            "width": "m",
            "top_speed": "m/s",
            "drive_acceleration_limit": "m/s^2",
            "speed_loop_bandwidth": "rad/s",
            "friction_time_constant": "s",
            "plant_step": "s",
        }
        for name, unit in units.items():
            object.__setattr__(
                self, name, check_positive(getattr(self, name), f"BeltParams.{name}", unit)
            )
        object.__setattr__(
            self,
            "coulomb_deceleration",
            check_nonnegative(
                self.coulomb_deceleration, "BeltParams.coulomb_deceleration", "m/s^2"
            ),
        )
        if self.speed_loop_bandwidth * self.friction_time_constant <= 1.0:
            raise ParameterError(
                "BeltParams.speed_loop_bandwidth must be > 1 / friction_time_constant = "
                f"{1.0 / self.friction_time_constant:g} [rad/s] (the speed controller must be "
                f"faster than friction), got {self.speed_loop_bandwidth!r}"
            )
        if self.speed_loop_bandwidth * self.plant_step > 1.0:
            raise ParameterError(
                "BeltParams.speed_loop_bandwidth must be <= 1 / plant_step = "
                f"{1.0 / self.plant_step:g} [rad/s] (the step would pass the speed command), "
                f"got {self.speed_loop_bandwidth!r}"
            )

    @property
    def half_length(self) -> float:
        """Half the belt length, the ``|x|`` limit of the belt [m]."""
        return 0.5 * self.length

    @property
    def half_width(self) -> float:
        """Half the belt width, the ``|y|`` limit of the belt [m]."""
        return 0.5 * self.width


@dataclass(frozen=True)
class PositionServoParams:
    """Gains of the position servo that sets the belt's speed command.

    Parameters
    ----------
    setpoint : float, optional
        Longitudinal position the car is held at, ``x_set`` [m] in the belt
        frame. Default 0.0 (the centre of the belt).
    proportional_gain : float, optional
        ``k_p`` [1/s]: speed command per metre of position error. Default 10.
    integral_gain : float, optional
        ``k_i`` [1/s^2]: speed command per metre-second of integrated error.
        Default 25. With ``proportional_gain`` it gives the loop
        ``s^2 + k_p s + k_i`` (critically damped at 5 rad/s) for an ideal
        speed loop. 0 turns the integrator off.
    feedforward : bool, optional
        Add the car's speed to the command (default). Without it the
        integrator must supply the whole belt speed.
    """

    setpoint: float = 0.0
    proportional_gain: float = 10.0
    integral_gain: float = 25.0
    feedforward: bool = True

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "setpoint", check_finite(self.setpoint, "PositionServoParams.setpoint", "m")
        )
        object.__setattr__(
            self,
            "proportional_gain",
            check_positive(self.proportional_gain, "PositionServoParams.proportional_gain", "1/s"),
        )
        object.__setattr__(
            self,
            "integral_gain",
            check_nonnegative(self.integral_gain, "PositionServoParams.integral_gain", "1/s^2"),
        )
        if not isinstance(self.feedforward, bool):
            raise ParameterError(
                f"PositionServoParams.feedforward must be a bool, got {self.feedforward!r}"
            )
