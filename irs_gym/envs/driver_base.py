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
from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from irs_gym.validation import (
    ParameterError,
    check_in_range,
    check_nonnegative,
    check_positive,
    is_real,
)

__all__ = [
    "TWO_PI",
    "Driver",
    "OpenLoopDriver",
    "check_within",
    "field_rows",
    "log_uniform",
    "time_array",
    "value_range",
]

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
    if is_real(value):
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


def check_within(pair: tuple[float, float], name: str, low: float, high: float, unit: str) -> None:
    """Check that both ends of a range lie in ``[low, high]``.

    Parameters
    ----------
    pair : (float, float)
        The range.
    name : str
        The option's name (an error names ``name[0]`` or ``name[1]``).
    low, high : float
        The allowed interval, in ``unit``.
    unit : str
        The unit, for the error message.

    Raises
    ------
    ParameterError
        If an end lies outside ``[low, high]``.
    """
    for i, x in enumerate(pair):
        check_in_range(x, f"{name}[{i}]", low, high, unit)


def time_array(t: NDArray[np.floating]) -> NDArray[np.float64]:
    """Return times ``t`` [s] as a float64 array."""
    return np.asarray(t, dtype=float)


def field_rows(drivers: Sequence[Any], *names: str) -> tuple[NDArray[np.float64], ...]:
    """Return each named field of ``drivers`` as a row, shape ``(1, len(drivers))``.

    The batched commands (:meth:`OpenLoopDriver.commands`) broadcast these
    against a column of times; float64 arithmetic on a row gives each column
    the bits that the same arithmetic on the driver's scalar field gives.
    """
    return tuple(np.array([getattr(d, name) for d in drivers], float)[None, :] for name in names)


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
    """A driver whose command is a fixed function of time.

    :meth:`commands` evaluates many drivers of one class at once (the envs'
    resets); a subclass that overrides it evaluates the formula of its
    :meth:`command` on rows of its fields, so each column has the bits of the
    driver's own :meth:`command`.
    """

    @classmethod
    def commands(cls, drivers: Sequence[OpenLoopDriver], t: NDArray[np.float64]) -> NDArray:
        """Front commands of several drivers of this class at the same times.

        Parameters
        ----------
        drivers : sequence of OpenLoopDriver
            Drivers of this class.
        t : ndarray, shape (n_times,)
            Times since the episode start [s].

        Returns
        -------
        ndarray, shape (n_times, len(drivers))
            Column ``i`` is ``drivers[i].command(t)`` [V], to the bit (time
            first, as the envs' signals lie).
        """
        t = time_array(t)
        if not drivers:
            return np.zeros((t.shape[0], 0))
        return np.stack([d.command(t) for d in drivers], axis=1)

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
