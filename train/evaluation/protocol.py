"""The evaluation protocol: named maneuvers, plant conditions, the speed grid.

Maneuvers (front-steer inputs; commands in volts, before the +-1 V limit):

================  ======================  =====================================================
name              env                     driver
================  ======================  =====================================================
``sine``          ``IRS/YawTracking-v1``  the paper's sinusoidal steer: 0.3 V at 0.5 Hz, 10 s
``step``          ``IRS/YawTracking-v1``  0.3 V step at 0.5 s, 5 s
``chirp``         ``IRS/YawTracking-v1``  0.3 V linear sweep 0.1 -> 5 Hz over 10 s
``sine_large``    ``IRS/YawTracking-v1``  0.9 V at 1 Hz, 10 s: reaches the rear command limit
                                          and the rate limits
``lane_change``   ``IRS/Treadmill-v1``    lateral-position driver following 0.25 m lane
                                          changes every 3 s across the belt, 10 s
================  ======================  =====================================================

Plant conditions (the controllers are always built from the NOMINAL car):

``nominal``
    The simulated car is the nominal one; the yaw rate is measured exactly.
    A sanity check: at the design speed a fixed feedforward filter alone
    (``dac_inverse``) tracks it to a tiny fraction of a percent (the report's
    protocol checks give the figure).
``as_built``
    The real car the paper drove: a fixed, seeded set of as-built cars, each
    parameter off by what identifying it on the testbed leaves
    (:data:`irs_gym.envs.randomization.AS_BUILT`: mass +-1 %, CG position
    along the fixed wheelbase +-3 %, yaw inertia +-5 %, cornering
    stiffnesses +-15 %, servo gain +-5 %, natural frequency +-10 %, damping
    +-15 %, rate limit +-10 %), the yaw rate measured by the quantized sensor
    arm (2^16 counts/rev) with 0.01 rad/s of white noise on top. Car ``k`` is
    drawn from seed ``TEST_CAR_SEED + k``, so every controller meets the same
    cars, and no training run uses those seeds. In-distribution: training
    draws from the same distribution.
``as_built_ood``
    Held out from training: every parameter +-25 %, the delay 15 to 25 ms
    (:data:`irs_gym.envs.randomization.AS_BUILT_OOD`), 0.02 rad/s of noise,
    and its own speeds outside the training range (1.5 and 5.0 m/s).

The default speed grid is 2.0 to 4.5 m/s in 0.25 m/s steps (the training
range); the design speed is 3.0 m/s (irs2), the paper's off-design check
3.5 m/s.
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
    "TEST_CAR_SEED",
    "TRAINING_SEED_LIMIT",
    "VALIDATION_CAR_SEED",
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
"""Default evaluation speed grid [m/s]: 2.0, 2.25, ..., 4.5 (the training range)."""

TRAINING_SEED_LIMIT = 1_000_000
"""Training seeds are below this; a run's envs and its evaluation callback use seeds
below ``3 * TRAINING_SEED_LIMIT`` (:mod:`train.training.config`)."""

VALIDATION_CAR_SEED = 4_000_000
"""First seed of the validation cars (model selection during training, e.g. the residual's
authority), disjoint from every training and test seed."""

TEST_CAR_SEED = 5_000_000
"""First seed of the evaluation (test) cars, disjoint from every training and validation seed."""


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
            "IRS/YawTracking-v1",
            {
                "driver": "sine",
                "driver_options": {"amplitude": 0.3, "frequency": 0.5},
                "episode_length": 10.0,
            },
            "sinusoidal steer 0.3 V, 0.5 Hz, 10 s (the paper's)",
        ),
        Maneuver(
            "step",
            "IRS/YawTracking-v1",
            {
                "driver": "step",
                "driver_options": {"amplitude": 0.3, "start": 0.5},
                "episode_length": 5.0,
            },
            "0.3 V front step at 0.5 s, 5 s",
        ),
        Maneuver(
            "chirp",
            "IRS/YawTracking-v1",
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
            "IRS/YawTracking-v1",
            {
                "driver": "sine",
                "driver_options": {"amplitude": 0.9, "frequency": 1.0},
                "episode_length": 10.0,
            },
            "sinusoidal steer 0.9 V, 1 Hz, 10 s (saturation, rate limits)",
        ),
        Maneuver(
            "lane_change",
            "IRS/Treadmill-v1",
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
    randomize : str or float or None
        The env's ``randomize`` option: a preset name (``"as_built"``,
        ``"as_built_ood"``), a fraction, or None (the nominal car).
    sensor_arm : bool
        Measure the yaw rate with the quantized sensor arm.
    yaw_rate_noise : float
        White noise on the measured yaw rate, standard deviation [rad/s].
    speeds : tuple of float or None
        The condition's own speeds [m/s] (held out of training); None: the
        evaluation grid's.
    in_distribution : bool
        Whether training draws from this condition's distribution.
    description : str
        One line for reports.
    """

    name: str
    randomize: str | float | None = None
    sensor_arm: bool = False
    yaw_rate_noise: float = 0.0
    speeds: tuple[float, ...] | None = None
    in_distribution: bool = True
    description: str = ""

    @property
    def random_cars(self) -> bool:
        """Whether each seed is another car (else every seed is the nominal car)."""
        return self.randomize is not None

    def env_kwargs(self) -> dict[str, Any]:
        """Return the env options of this condition."""
        out: dict[str, Any] = {}
        if self.randomize is not None:
            out["randomize"] = self.randomize
        if self.sensor_arm:
            out["sensor_arm"] = True
        if self.yaw_rate_noise > 0:
            out["yaw_rate_noise"] = self.yaw_rate_noise
        return out

    def speeds_of(self, grid: tuple[float, ...]) -> tuple[float, ...]:
        """Return the condition's speeds on an evaluation grid [m/s]."""
        return self.speeds if self.speeds is not None else grid


CONDITIONS: dict[str, PlantCondition] = {
    c.name: c
    for c in (
        PlantCondition("nominal", description="nominal car, exact yaw-rate measurement"),
        PlantCondition(
            "as_built",
            randomize="as_built",
            sensor_arm=True,
            yaw_rate_noise=0.01,
            description=(
                "as-built cars (each parameter off by its identification uncertainty, the "
                "wheelbase kept); sensor-arm yaw rate + 0.01 rad/s noise"
            ),
        ),
        PlantCondition(
            "as_built_ood",
            randomize="as_built_ood",
            sensor_arm=True,
            yaw_rate_noise=0.02,
            speeds=(1.5, 5.0),
            in_distribution=False,
            description=(
                "held out: parameters +-25 %, delay 15-25 ms, sensor-arm yaw rate + 0.02 rad/s "
                "noise, speeds 1.5 and 5.0 m/s"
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
