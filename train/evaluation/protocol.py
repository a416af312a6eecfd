"""The evaluation protocol: named maneuvers, plant conditions, the speed grid.

Maneuvers (front-steer inputs; commands in volts, before the +-1 V limit):

================  ======================  =====================================================
name              env                     driver
================  ======================  =====================================================
``sine``          ``IRS/YawTracking-v0``  the paper's sinusoidal steer: 0.3 V at 0.5 Hz, 10 s
``step``          ``IRS/YawTracking-v0``  0.3 V step at 0.5 s, 5 s
``chirp``         ``IRS/YawTracking-v0``  0.3 V linear sweep 0.1 -> 5 Hz over 10 s
``sine_large``    ``IRS/YawTracking-v0``  0.9 V at 1 Hz, 10 s: reaches the rear command limit
                                          and the rate limits
``lane_change``   ``IRS/Treadmill-v0``    lateral-position driver following 0.25 m lane
                                          changes every 3 s across the belt, 10 s
================  ======================  =====================================================

Plant conditions (the controllers are always built from the NOMINAL car):

``nominal``
    The simulated car is the nominal one; the yaw rate is measured exactly.
``as_built``
    A fixed, seeded set of as-built cars: every chassis parameter (mass,
    yaw inertia, CG position, cornering stiffnesses) and every servo
    parameter (gain, natural frequency, damping, rate limit) of both axles
    is the nominal one times a factor drawn uniformly in ``[0.85, 1.15]``
    (the env's ``randomize=0.15``), car ``k`` drawn from evaluation seed
    ``k``, so every controller meets the same cars. The yaw rate is measured
    by the quantized sensor arm (``sensor_arm=True``, 2^16 counts/rev) with
    0.01 rad/s of white noise on top: high-gain feedback pays for noise.

The default speed grid is 2.0 to 4.5 m/s in 0.25 m/s steps; the design speed
is 3.0 m/s (irs2), the paper's off-design check 3.5 m/s.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from irs_gym.validation import ParameterError

__all__ = [
    "CONDITIONS",
    "DEFAULT_MANEUVERS",
    "DEFAULT_SPEEDS",
    "DESIGN_SPEED",
    "MANEUVERS",
    "OFF_DESIGN_SPEED",
    "Maneuver",
    "PlantCondition",
    "get_condition",
    "get_maneuver",
]

DESIGN_SPEED = 3.0
"""Design speed of the canonical car irs2 [m/s]."""

OFF_DESIGN_SPEED = 3.5
"""The paper's off-design speed [m/s]."""

DEFAULT_SPEEDS: tuple[float, ...] = tuple(float(u) for u in np.round(np.arange(2.0, 4.51, 0.25), 2))
"""Default evaluation speed grid [m/s]: 2.0, 2.25, ..., 4.5."""


@dataclass(frozen=True)
class Maneuver:
    """A named front-steer maneuver.

    Parameters
    ----------
    name : str
        Name.
    env_id : str
        Env it runs on.
    env_kwargs : dict
        Env options it sets (driver, driver options, episode length).
    description : str
        One line for reports.
    """

    name: str
    env_id: str
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    description: str = ""


MANEUVERS: dict[str, Maneuver] = {
    m.name: m
    for m in (
        Maneuver(
            "sine",
            "IRS/YawTracking-v0",
            {
                "driver": "sine",
                "driver_options": {"amplitude": 0.3, "frequency": 0.5},
                "episode_length": 10.0,
            },
            "sinusoidal steer 0.3 V, 0.5 Hz, 10 s (the paper's)",
        ),
        Maneuver(
            "step",
            "IRS/YawTracking-v0",
            {
                "driver": "step",
                "driver_options": {"amplitude": 0.3, "start": 0.5},
                "episode_length": 5.0,
            },
            "0.3 V front step at 0.5 s, 5 s",
        ),
        Maneuver(
            "chirp",
            "IRS/YawTracking-v0",
            {
                "driver": "chirp",
                "driver_options": {
                    "amplitude": 0.3,
                    "start_frequency": 0.1,
                    "end_frequency": 5.0,
                    "duration": 10.0,
                },
                "episode_length": 10.0,
            },
            "0.3 V linear chirp 0.1-5 Hz over 10 s",
        ),
        Maneuver(
            "sine_large",
            "IRS/YawTracking-v0",
            {
                "driver": "sine",
                "driver_options": {"amplitude": 0.9, "frequency": 1.0},
                "episode_length": 10.0,
            },
            "sinusoidal steer 0.9 V, 1 Hz, 10 s (saturation, rate limits)",
        ),
        Maneuver(
            "lane_change",
            "IRS/Treadmill-v0",
            {"driver_options": {"path": "lane_change"}, "episode_length": 10.0},
            "treadmill: 0.25 m lane changes every 3 s across the belt, 10 s",
        ),
    )
}
"""The named maneuvers."""

DEFAULT_MANEUVERS: tuple[str, ...] = ("sine", "step", "chirp", "lane_change")
"""Maneuvers ``irs-eval`` runs by default (``sine_large`` on request)."""


@dataclass(frozen=True)
class PlantCondition:
    """How the simulated car and its sensor differ from the nominal design model.

    Parameters
    ----------
    name : str
        Name.
    randomize : float
        +- fraction of every chassis and servo parameter, drawn per seed [-].
    sensor_arm : bool
        Measure the yaw rate with the quantized sensor arm.
    yaw_rate_noise : float
        White noise on the measured yaw rate, standard deviation [rad/s].
    description : str
        One line for reports.
    """

    name: str
    randomize: float = 0.0
    sensor_arm: bool = False
    yaw_rate_noise: float = 0.0
    description: str = ""

    def env_kwargs(self) -> dict[str, Any]:
        """Return the env options of this condition."""
        out: dict[str, Any] = {}
        if self.randomize > 0:
            out["randomize"] = self.randomize
        if self.sensor_arm:
            out["sensor_arm"] = True
        if self.yaw_rate_noise > 0:
            out["yaw_rate_noise"] = self.yaw_rate_noise
        return out


CONDITIONS: dict[str, PlantCondition] = {
    c.name: c
    for c in (
        PlantCondition("nominal", description="nominal car, exact yaw-rate measurement"),
        PlantCondition(
            "as_built",
            randomize=0.15,
            sensor_arm=True,
            yaw_rate_noise=0.01,
            description=(
                "as-built cars: chassis and servo parameters x U[0.85, 1.15] per seed; "
                "sensor-arm yaw rate + 0.01 rad/s noise"
            ),
        ),
    )
}
"""The plant conditions."""


def get_maneuver(name: str) -> Maneuver:
    """Return a named maneuver (raises for an unknown name)."""
    if name not in MANEUVERS:
        raise ParameterError(f"unknown maneuver {name!r}; maneuvers: {list(MANEUVERS)}")
    return MANEUVERS[name]


def get_condition(name: str) -> PlantCondition:
    """Return a named plant condition (raises for an unknown name)."""
    if name not in CONDITIONS:
        raise ParameterError(f"unknown plant condition {name!r}; conditions: {list(CONDITIONS)}")
    return CONDITIONS[name]
