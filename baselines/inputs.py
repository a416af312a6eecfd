"""The controllers' checks of their inputs: the speed a design is for, and observations.

Scripted controllers (:class:`~baselines.policy.Policy`) and learned ones (a
run's policy from ``LoadedRun.policy_for``) refuse the same bad input with the
same one-line :class:`~irs_gym.validation.ParameterError`, naming the
controller, the parameter or observation entry, and what is allowed.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from irs_gym.envs.config import MAX_SPEED
from irs_gym.observation import ObservationLayout
from irs_gym.validation import ParameterError, check_in_range
from irs_gym.vehicles import Vehicle

__all__ = ["check_observation", "design_speed_of", "speed_or_range"]


def design_speed_of(vehicle: Vehicle, design_speed: Any = None) -> float:
    """Return the speed a controller is designed at [m/s], checked.

    Parameters
    ----------
    vehicle : Vehicle
        The nominal car (the env's ``vehicle``).
    design_speed : float, optional
        The speed asked for, in (0, 100] m/s (the envs' speeds,
        :data:`~irs_gym.envs.config.MAX_SPEED`); default the vehicle's
        design speed.

    Returns
    -------
    float
        The speed [m/s].

    Raises
    ------
    ParameterError
        Naming ``design_speed`` and its range.
    """
    if design_speed is None:
        return float(vehicle.design_speed)
    return check_in_range(design_speed, "design_speed", 0.0, MAX_SPEED, "m/s", low_inclusive=False)


def speed_or_range(speed: Any) -> float | tuple[float, float]:
    """Return an env's speed, or the ``(low, high)`` range it is drawn from, checked [m/s].

    Parameters
    ----------
    speed : float or (float, float)
        In (0, 100] m/s (:data:`~irs_gym.envs.config.MAX_SPEED`), ``low <= high``.

    Returns
    -------
    float or tuple of float
        The speed, or the range.

    Raises
    ------
    ParameterError
        Naming ``speed`` and its range.
    """

    def one(value: Any, name: str) -> float:
        return check_in_range(value, name, 0.0, MAX_SPEED, "m/s", low_inclusive=False)

    if isinstance(speed, tuple | list):
        if len(speed) != 2:
            raise ParameterError(
                f"speed must be a speed or a (low, high) range [m/s], got {speed!r}"
            )
        low, high = one(speed[0], "speed[0]"), one(speed[1], "speed[1]")
        if low > high:
            raise ParameterError(f"speed range must have low <= high [m/s], got {speed!r}")
        return (low, high)
    return one(speed, "speed")


def check_observation(
    observation: ArrayLike, layout: ObservationLayout, name: str
) -> NDArray[np.float64]:
    """Validate one observation or a batch of an env of ``layout``; return it as float64.

    The one observation check of the controllers, scripted and learned
    (:meth:`baselines.policy.Policy.check_observation`, ``LoadedRun.policy_for``'s policies).

    Parameters
    ----------
    observation : array_like, shape (layout.size,) or (n_envs, layout.size)
        Env observation(s): real numbers.
    layout : ObservationLayout
        The env's observation layout (its size, and the entries' names for the message).
    name : str
        The controller, for the message.

    Returns
    -------
    ndarray of float64
        The observation(s), same shape.

    Raises
    ------
    ParameterError
        If it is not an array of real numbers (a dict, a string, ``None``,
        objects, complex numbers), has the wrong shape, or holds a NaN or
        an infinity (the message names the first such entry).
    """
    size = layout.size
    expected = f"shape ({size},) or (n_envs, {size})"
    if observation is None or isinstance(observation, dict | str | bytes):
        raise ParameterError(
            f"{name}: observation must be an array of real numbers of {expected}, "
            f"got {type(observation).__name__}"
        )
    try:
        raw = np.asarray(observation)
    except (TypeError, ValueError) as err:
        raise ParameterError(
            f"{name}: observation must be an array of real numbers of {expected} ({err})"
        ) from None
    if raw.dtype.kind not in "iuf":
        raise ParameterError(
            f"{name}: observation must hold real numbers (int or float), got dtype {raw.dtype}"
        )
    if raw.ndim not in (1, 2) or raw.shape[-1] != size or raw.size == 0:
        raise ParameterError(f"{name}: observation must have {expected}, got {raw.shape}")
    obs = raw.astype(np.float64)
    bad = ~np.isfinite(obs)
    if bad.any():
        index = tuple(int(i) for i in np.argwhere(bad)[0])
        column = index[-1]
        entry = next(k for k, sl in layout.slices.items() if sl.start <= column < sl.stop)
        where = f"env {index[0]}, " if obs.ndim == 2 else ""
        raise ParameterError(
            f"{name}: observation must be finite, got {obs[index]} at {where}index "
            f"{column} ({entry!r})"
        )
    return obs
