"""Speed profiles of the treadmill env: the car's forward speed over an episode.

The plant's exact maps are computed and cached per speed, so a profile is
rounded to its ``resolution`` (default 0.01 m/s): a ramp is a staircase of
1 cm/s steps, and a repeated episode reuses every map.
"""

from __future__ import annotations

import abc
import itertools
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from irs_gym.validation import ParameterError, check_nonnegative, check_positive, is_real

__all__ = [
    "ConstantSpeed",
    "SpeedProfile",
    "SpeedRamp",
    "SpeedSteps",
    "make_speed_profile",
    "speed_table",
]


class SpeedProfile(abc.ABC):
    """Forward speed of the car as a function of time, rounded to ``resolution``.

    The plant's exact maps are computed and cached per speed, so the profile
    is rounded to ``resolution`` [m/s] (default 0.01): a ramp is a staircase
    of 1 cm/s steps, and a repeated episode reuses every map.
    """

    resolution: float

    @abc.abstractmethod
    def _raw(self, t: NDArray[np.float64]) -> NDArray[np.float64]: ...

    def at(self, t: NDArray[np.floating]) -> NDArray[np.float64]:
        """Speed at times ``t`` [m/s].

        Parameters
        ----------
        t : ndarray
            Times since the episode start [s].

        Returns
        -------
        ndarray
            Speeds [m/s], rounded to ``resolution``, the shape of ``t``.
        """
        raw = self._raw(np.asarray(t, dtype=float))
        return np.round(raw / self.resolution) * self.resolution

    @property
    def bounds(self) -> tuple[float, float]:
        """Lowest and highest speed of the profile [m/s]."""
        values = self._levels()
        res = self.resolution
        return (round(min(values) / res) * res, round(max(values) / res) * res)

    @abc.abstractmethod
    def _levels(self) -> tuple[float, ...]: ...


def _check_resolution(value: float) -> float:
    return check_positive(value, "speed profile resolution", "m/s")


@dataclass(frozen=True)
class ConstantSpeed(SpeedProfile):
    """A constant speed.

    Parameters
    ----------
    value : float
        Speed [m/s].
    resolution : float, optional
        Rounding [m/s]. Default 0.01.
    """

    value: float
    resolution: float = 0.01

    def __post_init__(self) -> None:
        object.__setattr__(self, "value", check_positive(self.value, "speed profile value", "m/s"))
        object.__setattr__(self, "resolution", _check_resolution(self.resolution))

    def _raw(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.full_like(t, self.value)

    def _levels(self) -> tuple[float, ...]:
        return (self.value,)


@dataclass(frozen=True)
class SpeedSteps(SpeedProfile):
    """Speed steps: ``speeds[i]`` from ``times[i]`` on (``speeds[0]`` before).

    Parameters
    ----------
    times : sequence of float, optional
        Step times [s], increasing. Default (0, 3, 6).
    speeds : sequence of float, optional
        Speeds [m/s]. Default (3.0, 3.5, 2.5).
    resolution : float, optional
        Rounding [m/s]. Default 0.01.
    """

    times: tuple[float, ...] = (0.0, 3.0, 6.0)
    speeds: tuple[float, ...] = (3.0, 3.5, 2.5)
    resolution: float = 0.01

    def __post_init__(self) -> None:
        times = tuple(check_nonnegative(t, "speed steps times", "s") for t in self.times)
        speeds = tuple(check_positive(u, "speed steps speeds", "m/s") for u in self.speeds)
        if len(times) != len(speeds) or not times:
            raise ParameterError(
                f"speed steps times and speeds must have one equal length >= 1, got "
                f"{len(times)} and {len(speeds)}"
            )
        if any(b <= a for a, b in itertools.pairwise(times)):
            raise ParameterError(f"speed steps times must increase, got {times}")
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "speeds", speeds)
        object.__setattr__(self, "resolution", _check_resolution(self.resolution))

    def _raw(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        idx = np.searchsorted(np.asarray(self.times), t, side="right") - 1
        return np.asarray(self.speeds)[np.clip(idx, 0, None)]

    def _levels(self) -> tuple[float, ...]:
        return self.speeds


@dataclass(frozen=True)
class SpeedRamp(SpeedProfile):
    """A linear ramp from ``start_speed`` to ``end_speed``.

    Parameters
    ----------
    start_speed, end_speed : float, optional
        Speeds before and after the ramp [m/s]. Default 2.5 and 3.5.
    start_time : float, optional
        Ramp start [s]. Default 2.
    duration : float, optional
        Ramp duration [s]. Default 6.
    resolution : float, optional
        Rounding [m/s]. Default 0.01.
    """

    start_speed: float = 2.5
    end_speed: float = 3.5
    start_time: float = 2.0
    duration: float = 6.0
    resolution: float = 0.01

    def __post_init__(self) -> None:
        for name in ("start_speed", "end_speed", "duration"):
            unit = "s" if name == "duration" else "m/s"
            object.__setattr__(
                self, name, check_positive(getattr(self, name), f"speed ramp {name}", unit)
            )
        object.__setattr__(
            self, "start_time", check_nonnegative(self.start_time, "speed ramp start_time", "s")
        )
        object.__setattr__(self, "resolution", _check_resolution(self.resolution))

    def _raw(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        s = np.clip((t - self.start_time) / self.duration, 0.0, 1.0)
        return self.start_speed + (self.end_speed - self.start_speed) * s

    def _levels(self) -> tuple[float, ...]:
        return (self.start_speed, self.end_speed)


_PROFILES: dict[str, Any] = {
    "steps": SpeedSteps,
    "ramp": SpeedRamp,
}


def make_speed_profile(value: Any) -> SpeedProfile | None:
    """Build the ``speed_profile`` option's profile.

    Parameters
    ----------
    value : None, float, str or SpeedProfile
        ``None`` (none: the env's speed), a speed [m/s] (constant), ``"steps"``,
        ``"ramp"`` (the defaults of :class:`SpeedSteps`, :class:`SpeedRamp`) or a profile.

    Returns
    -------
    SpeedProfile or None
        The profile.
    """
    if value is None or isinstance(value, SpeedProfile):
        return value
    if is_real(value):
        return ConstantSpeed(value)
    if isinstance(value, str) and value in _PROFILES:
        return _PROFILES[value]()
    raise ParameterError(
        "speed_profile must be None (the env's speed, constant), a speed [m/s], "
        f"one of {sorted(_PROFILES)} or a SpeedProfile; got {value!r}"
    )


def speed_table(
    profile: SpeedProfile | None, dt: float, horizon: int
) -> NDArray[np.float64] | None:
    """Return the profile's speeds at control steps 0 to ``horizon + 1`` [m/s], or None.

    For the built-in profiles (whose ``at`` is a pure function of time); an
    episode and the vector env's autoreset step. ``None`` for other profiles
    (they are called per step).

    Parameters
    ----------
    profile : SpeedProfile or None
        The profile.
    dt : float
        Control period [s].
    horizon : int
        Control steps per episode.

    Returns
    -------
    ndarray or None
        Read-only speeds.
    """
    if type(profile) not in (ConstantSpeed, SpeedSteps, SpeedRamp):
        return None
    assert profile is not None
    table = profile.at(np.arange(horizon + 2) * dt)
    table.setflags(write=False)
    return table
