"""The driver interface of the IRS envs and the helpers the drivers share.

A driver is a frozen dataclass. Per episode the env calls
:meth:`Driver.episode` with a :class:`numpy.random.Generator` derived from its
own ``np_random``; a fixed (evaluation) driver returns itself, a randomized
(training) driver draws its parameters and returns a fixed one. The drivers
are in :mod:`irs_gym.envs.drivers` (open loop) and
:mod:`irs_gym.envs.lateral_driver` (the treadmill's).
"""

from __future__ import annotations

import abc
import math
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from irs_gym.validation import ParameterError, check_nonnegative, check_positive

__all__ = ["TWO_PI", "Driver", "OpenLoopDriver", "log_uniform", "time_array", "value_range"]

TWO_PI = 2.0 * math.pi


def value_range(value: Any, name: str, unit: str, *, positive: bool = True) -> tuple[float, float]:
    """Validate a ``(low, high)`` option with ``low <= high``; a number gives ``(x, x)``.

    Parameters
    ----------
    value : float or (float, float)
        The option.
    name, unit : str
        Its name and unit, for the message.
    positive : bool, optional
        Require > 0 (else >= 0).

    Returns
    -------
    tuple of 2 float
        ``(low, high)``.
    """
    if isinstance(value, int | float) and not isinstance(value, bool):
        low = high = value
    else:
        try:
            low, high = value
        except (TypeError, ValueError):
            raise ParameterError(
                f"{name} must be a number or a (low, high) pair [{unit}], got {value!r}"
            ) from None
    check = check_positive if positive else check_nonnegative
    low, high = check(low, f"{name}[0]", unit), check(high, f"{name}[1]", unit)
    if low > high:
        raise ParameterError(f"{name} must have low <= high [{unit}], got {value!r}")
    return low, high


def time_array(t: NDArray[np.floating]) -> NDArray[np.float64]:
    """Return times ``t`` [s] as a float64 array."""
    return np.asarray(t, dtype=float)


def log_uniform(rng: np.random.Generator, low: float, high: float, size: int | None = None) -> Any:
    """Draw log-uniformly from ``[low, high]`` (both > 0)."""
    return np.exp(rng.uniform(math.log(low), math.log(high), size))


# --------------------------------------------------------------------- base


class Driver(abc.ABC):  # noqa: B024 (abstract by intent, its one method has a default)
    """Base class of the front-steer drivers.

    Subclasses are frozen dataclasses: their fields are the driver's options.
    """

    #: Whether :meth:`episode` draws from the generator (the envs pass ``None``
    #: to a driver that does not).
    randomized: ClassVar[bool] = False

    def episode(self, rng: np.random.Generator | None) -> Driver:
        """Return the fixed driver of one episode.

        Parameters
        ----------
        rng : numpy.random.Generator or None
            Generator the env derives from its ``np_random`` for this episode
            (``None`` when :attr:`randomized` is false).

        Returns
        -------
        Driver
            ``self`` for a fixed driver; a fixed driver drawn from ``rng`` for
            a randomized one.
        """
        return self


class OpenLoopDriver(Driver):
    """A driver whose command is a fixed function of time."""

    @abc.abstractmethod
    def command(self, t: NDArray[np.floating]) -> NDArray[np.float64]:
        """Front command at times ``t``.

        Parameters
        ----------
        t : ndarray
            Times since the episode start [s].

        Returns
        -------
        ndarray
            Front command [V] (before the command limit), the shape of ``t``.
        """
