"""Checks of sampled records (time series) shared by the identification fits."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from irs_gym.validation import ParameterError

__all__ = ["check_record", "check_uniform_step"]


def check_record(
    t: ArrayLike, x: ArrayLike, t_name: str, x_name: str
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Return a record's sample times and values as float arrays, checked.

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times [s]: finite, strictly increasing, n >= 8.
    x : array_like, shape (n,)
        The sampled signal (any unit), finite.
    t_name, x_name : str
        The arguments' names, for the error messages.

    Returns
    -------
    t, x : ndarray, shape (n,)
        The record as float64.

    Raises
    ------
    ParameterError
        If the shapes differ, the record is shorter than 8 samples, a value is
        not finite or the times do not increase.
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    if t.ndim != 1 or t.shape != x.shape or t.size < 8:
        raise ParameterError(
            f"{t_name} and {x_name} must be 1-D arrays of one length >= 8, got shapes "
            f"{t.shape} and {x.shape}"
        )
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(x))):
        raise ParameterError(f"{t_name} and {x_name} must be finite")
    if not np.all(np.diff(t) > 0):
        raise ParameterError(f"{t_name} must be strictly increasing [s]")
    return t, x


def check_uniform_step(t: NDArray[np.float64], name: str) -> float:
    """Return the sample step of uniformly sampled times.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Increasing sample times [s] (e.g. from :func:`check_record`).
    name : str
        The argument's name, for the error message.

    Returns
    -------
    float
        The mean step [s].

    Raises
    ------
    ParameterError
        If a step differs from the mean by more than 1e-6 of it.
    """
    dt = np.diff(t)
    step = float(dt.mean())
    if np.max(np.abs(dt - step)) > 1e-6 * step:
        raise ParameterError(f"{name} must be uniformly sampled (steps vary by more than 1e-6)")
    return step
