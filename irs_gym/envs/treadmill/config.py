"""Configuration of the treadmill env: belt, servo, speed profile, lateral driver.

:func:`~irs_gym.envs.treadmill.env.treadmill_config` puts a yaw-tracking
configuration on the treadmill with these settings.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

from irs_gym.dynamics.bicycle import BicycleModel
from irs_gym.dynamics.treadmill import BeltParams, PositionServoParams
from irs_gym.envs.speed_profiles import SpeedProfile, make_speed_profile
from irs_gym.validation import ParameterError, check_in_range
from irs_gym.vehicles import Vehicle

__all__ = ["MAX_OFF_BELT_PENALTY", "TREADMILL_OPTIONS", "TreadmillConfig", "lateral_accel_gain"]

MAX_OFF_BELT_PENALTY = 1e6
"""Largest ``off_belt_penalty`` [-] per step left (as the env's ``sideslip_penalty``)."""


@dataclass(frozen=True)
class TreadmillConfig:
    """Treadmill settings of an env.

    Parameters
    ----------
    speed_profile : SpeedProfile or None, optional
        Forward speed over the episode, within (0, 100] m/s like the env's
        ``speed`` (checked by the env's configuration); ``None`` (default)
        keeps the env's per-episode speed constant.
    belt : BeltParams, optional
        Belt and drive parameters.
    servo : PositionServoParams, optional
        The belt's position servo.
    off_belt_penalty : float, optional
        Reward when the car leaves the belt, per step left in the episode
        (``reward_off_belt = -off_belt_penalty * steps_left``), in [0, 1e6]
        (:data:`MAX_OFF_BELT_PENALTY`). Default 10:
        leaving never pays for a policy whose tracking cost is below 10 per
        step.
    """

    speed_profile: SpeedProfile | None = None
    belt: BeltParams = field(default_factory=BeltParams)
    servo: PositionServoParams = field(default_factory=PositionServoParams)
    off_belt_penalty: float = 10.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "speed_profile", make_speed_profile(self.speed_profile))
        if not isinstance(self.belt, BeltParams):
            raise ParameterError(f"belt must be BeltParams, got {self.belt!r}")
        if not isinstance(self.servo, PositionServoParams):
            raise ParameterError(f"servo must be PositionServoParams, got {self.servo!r}")
        object.__setattr__(
            self,
            "off_belt_penalty",
            check_in_range(
                self.off_belt_penalty, "off_belt_penalty", 0.0, MAX_OFF_BELT_PENALTY, "-"
            ),
        )


TREADMILL_OPTIONS: tuple[str, ...] = ("speed_profile", "belt", "servo", "off_belt_penalty")
"""Options ``IRS/Treadmill-v1`` adds to the yaw-tracking ones."""


@functools.lru_cache(maxsize=4096)
def lateral_accel_gain(vehicle: Vehicle, speed: float) -> float:
    """Nominal steady lateral acceleration per front volt, ``U r_ss / cmd`` [m/s^2/V].

    Parameters
    ----------
    vehicle : Vehicle
        The nominal car (with a front steer).
    speed : float
        Forward speed [m/s].

    Returns
    -------
    float
        The lateral driver's gain ``k_a(U)``.
    """
    front = vehicle.front_steer
    assert front is not None  # validated by the config
    return speed * BicycleModel(vehicle, speed).steady_state_yaw_gain("front") * front.gain
