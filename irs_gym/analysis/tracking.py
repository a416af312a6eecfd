"""The tracking error measure of the benchmark: the yaw-rate NRMSE, written once.

``NRMSE = RMS(r - r_ref) / RMS(r_ref)`` over an episode (or the part of it
that is scored), per env. Every study of the project computes it here: the
benchmark's evaluation, the adaptive DAC's study, the classical competitors'
script. Masked arrays (steps after an env's episode ended) are reduced over
their unmasked entries.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["nrmse", "rms"]


def rms(values: ArrayLike, axis: int | None = 0) -> NDArray[np.float64] | Any:
    """Return the root mean square along ``axis`` (the unmasked entries of a masked array).

    Parameters
    ----------
    values : array_like or numpy.ma.MaskedArray
        The samples (steps along ``axis``).
    axis : int or None, optional
        The axis of the steps (None: every entry).

    Returns
    -------
    ndarray or float
        ``sqrt(mean(values**2))``; NaN where no entry is unmasked.
    """
    return np.sqrt(np.ma.filled(np.ma.mean(np.square(values), axis=axis), np.nan))


def nrmse(
    actual: ArrayLike, reference: ArrayLike, axis: int | None = 0
) -> NDArray[np.float64] | Any:
    """Return the normalized RMS tracking error ``RMS(actual - reference) / RMS(reference)`` [-].

    Parameters
    ----------
    actual, reference : array_like or numpy.ma.MaskedArray
        The tracked signal and its reference (e.g. the yaw rate and the
        reference yaw rate [rad/s]), steps along ``axis``.
    axis : int or None, optional
        The axis of the steps (None: every entry).

    Returns
    -------
    ndarray or float
        The NRMSE per remaining index; NaN where the reference's RMS is 0
        (nothing to normalize by) or no step is unmasked.

    Examples
    --------
    >>> import numpy as np
    >>> from irs_gym.analysis.tracking import nrmse
    >>> t = np.linspace(0.0, 1.0, 101)
    >>> float(np.round(nrmse(1.1 * np.sin(6 * t), np.sin(6 * t)), 6))
    0.1
    """
    if np.ma.isMaskedArray(actual) or np.ma.isMaskedArray(reference):
        mask = np.ma.getmaskarray(actual) | np.ma.getmaskarray(reference)  # steps both have
        actual, reference = (np.ma.masked_array(x, mask=mask) for x in (actual, reference))
    error = rms(np.subtract(actual, reference), axis)
    scale = rms(reference, axis)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.where(scale > 0, error / scale, np.nan)
    return float(out) if out.ndim == 0 else out
