"""Driver models: the front-steer command of the IRS envs.

A driver is a frozen dataclass. Per episode the env calls
:meth:`Driver.episode` with a :class:`numpy.random.Generator` derived from its
own ``np_random``; a fixed (evaluation) driver returns itself, a randomized
(training) driver draws its parameters and returns a fixed one. The env
evaluates the fixed driver's :meth:`OpenLoopDriver.command` on blocks of
control-step times, one command per env and step, so a driver is reproducible
from the env seed and costs nothing per step (:meth:`OpenLoopDriver.commands`
evaluates the drivers of one class together, as a reset of many envs does).

==================  ===============================  ==========  =========================
name                class                            randomized  what it does
==================  ===============================  ==========  =========================
``"sine"``          :class:`SineDriver`              no          A sin(2 pi f t), the paper's
                                                                 sinusoidal steer (0.5 Hz)
``"step"``          :class:`StepDriver`              no          a step of A at ``start``
``"chirp"``         :class:`ChirpDriver`             no          linear frequency sweep
``"lane_change"``   :class:`LaneChangeDriver`        no          one-period sine steer out
                                                                 (and back: double change)
``"multisine"``     :class:`MultisineDriver`         yes         random sum of sines
``"random"``        :class:`RandomDriver`            yes         the training default: a random
                                                                 multi-sine, step sequence,
                                                                 sine or chirp, reaching
                                                                 saturation and rate limits
``"lateral"``       :class:`LateralPositionDriver`   path        treadmill: steers to follow a
                                                                 target path across the belt
==================  ===============================  ==========  =========================

Fixed building blocks: :class:`SumOfSinesDriver`, :class:`StepSequenceDriver`;
target paths of the lateral driver: :class:`LaneChangePath`,
:class:`RandomLanePath`. Commands are in volts [V] before the command limit
(the plant saturates them); paths are in metres [m] across the belt.
"""

from __future__ import annotations

from typing import Any

from irs_gym.envs.driver_base import Driver, OpenLoopDriver
from irs_gym.envs.fixed_drivers import (
    MAX_AMPLITUDE,
    MAX_DRIVER_TIME,
    MAX_FREQUENCY,
    MAX_SINES,
    MAX_SWITCHES,
    MIN_DURATION,
    MIN_HOLD,
    ChirpDriver,
    LaneChangeDriver,
    SineDriver,
    StepDriver,
    StepSequenceDriver,
    SumOfSinesDriver,
)
from irs_gym.envs.lateral_driver import LaneChangePath, LateralPositionDriver, Path, RandomLanePath
from irs_gym.envs.random_drivers import MultisineDriver, RandomDriver
from irs_gym.validation import ParameterError, check_no_unknown_keys

__all__ = [
    "DRIVERS",
    "MAX_AMPLITUDE",
    "MAX_DRIVER_TIME",
    "MAX_FREQUENCY",
    "MAX_SINES",
    "MAX_SWITCHES",
    "MIN_DURATION",
    "MIN_HOLD",
    "ChirpDriver",
    "Driver",
    "LaneChangeDriver",
    "LaneChangePath",
    "LateralPositionDriver",
    "MultisineDriver",
    "OpenLoopDriver",
    "Path",
    "RandomDriver",
    "RandomLanePath",
    "SineDriver",
    "StepDriver",
    "StepSequenceDriver",
    "SumOfSinesDriver",
    "make_driver",
]


# ------------------------------------------------------------------ factory

DRIVERS: dict[str, type[Driver]] = {
    "sine": SineDriver,
    "step": StepDriver,
    "chirp": ChirpDriver,
    "lane_change": LaneChangeDriver,
    "multisine": MultisineDriver,
    "random": RandomDriver,
    "lateral": LateralPositionDriver,
}
"""Driver names accepted by the envs' ``driver=`` option."""


def make_driver(driver: str | Driver, options: dict[str, Any] | None = None) -> Driver:
    """Build a driver from a name and options, or check a driver object.

    Parameters
    ----------
    driver : str or Driver
        A name in :data:`DRIVERS` or a :class:`Driver`.
    options : dict, optional
        The named driver's options (its dataclass fields); not allowed with a
        driver object.

    Returns
    -------
    Driver
        The driver.

    Raises
    ------
    ParameterError
        For an unknown name or option, or options given with an object.
    """
    if isinstance(driver, Driver):
        if options:
            raise ParameterError(
                "driver_options apply to a driver given by name; got a Driver object "
                f"{driver!r} and driver_options {options!r}"
            )
        return driver
    if not isinstance(driver, str) or driver not in DRIVERS:
        raise ParameterError(f"driver must be a Driver or one of {sorted(DRIVERS)}, got {driver!r}")
    cls = DRIVERS[driver]
    if options is not None and not isinstance(options, dict):
        raise ParameterError(
            f"driver_options must be a dict of the {driver!r} driver's options, got {options!r}"
        )
    options = dict(options or {})
    known = [f for f in cls.__dataclass_fields__ if not f.startswith("_")]  # type: ignore[attr-defined]
    check_no_unknown_keys(options, known, f"{driver!r} driver option")
    return cls(**options)
