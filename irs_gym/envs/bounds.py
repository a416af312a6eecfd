"""The observation space's bounds and the yaw-rate scale they are built on.

:func:`yaw_rate_scale` normalizes the tracking error (the reference DC gain
times the front command limit); :func:`observation_bounds` gives the box of
:class:`~irs_gym.envs.core.YawTrackingCore`'s observation space, from the
configuration's speed range and command limits, :data:`YAW_RATE_BOUND` and
the stages' own entries. After each period the core checks the observations
against it (:func:`irs_gym.envs.kernel.bound`).
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numpy.typing import NDArray

from irs_gym.dynamics.bicycle import BicycleModel
from irs_gym.dynamics.reference import ReferenceConfig
from irs_gym.envs.config import YawTrackingConfig
from irs_gym.observation import ObservationLayout
from irs_gym.validation import ParameterError
from irs_gym.vehicles import Vehicle

__all__ = ["YAW_RATE_BOUND", "observation_bounds", "yaw_rate_scale"]

YAW_RATE_BOUND = 50.0
"""Observation-space bound on yaw rates [rad/s] (far beyond what the cars reach)."""


@functools.lru_cache(maxsize=4096)
def yaw_rate_scale(vehicle: Vehicle, speed: float, reference: ReferenceConfig) -> float:
    """Return the reference DC gain times the front command limit [rad/s].

    ``|dc_gain_scale * U / (L + K_us U^2) * front gain| * command_limit`` at
    the reference speed (``reference.speed`` when frozen, else ``speed``):
    the steady reference yaw rate of a full front command.

    Parameters
    ----------
    vehicle : Vehicle
        Nominal vehicle.
    speed : float
        Current forward speed [m/s].
    reference : ReferenceConfig
        Reference settings.

    Returns
    -------
    float
        The scale [rad/s].
    """
    front = vehicle.front_steer
    if front is None:
        raise ParameterError(f"vehicle {vehicle.name!r} has no front steer actuator")
    at = reference.speed if reference.speed is not None else speed
    gain = BicycleModel(vehicle, at).steady_state_yaw_gain("front")
    return abs(reference.dc_gain_scale * gain * front.gain) * front.command_limit


def observation_bounds(
    config: YawTrackingConfig,
    layout: ObservationLayout,
    stage_bounds: dict[str, tuple[NDArray, NDArray]],
    front_limit: float,
    rear_scale: float,
) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    """Return the observation space's lower and upper bounds.

    Parameters
    ----------
    config : YawTrackingConfig
        The env configuration (speed range, cars, reference, saturation).
    layout : ObservationLayout
        The observation layout.
    stage_bounds : dict of str to (ndarray, ndarray)
        The stages' own entries' bounds, by layout entry name.
    front_limit : float
        The saturation of the front command [V] (``inf`` without saturation).
    rear_scale : float
        The rear command per unit action [V].

    Returns
    -------
    low, high : ndarray of float32, shape (layout.size,)
        The bounds: yaw rates to +-:data:`YAW_RATE_BOUND` [rad/s], the
        tracking error to twice that over the smallest :func:`yaw_rate_scale`
        of the speed range, commands to their limits [V] (the front to ten
        times its limit without saturation), the speed to ``[0, highest]``
        [m/s].
    """
    low_speed, high_speed = config.speed_range
    scales = [yaw_rate_scale(config.vehicle, u, config.reference) for u in (low_speed, high_speed)]
    # The DC yaw gain U / (L + K U^2) is unimodal in U: its minimum on a
    # range is at an end.
    error_bound = 2.0 * YAW_RATE_BOUND / min(scales)
    front_command = config.plant_vehicle.front_steer.command_limit  # type: ignore[union-attr]
    front_bound = front_limit if math.isfinite(front_limit) else 10.0 * front_command
    rear = config.plant_vehicle.rear_steer
    rear_limit = rear.command_limit if config.chain.saturation and rear else math.inf
    rear_bound = min(rear_scale, rear_limit)
    bounds = {
        "yaw_rate": YAW_RATE_BOUND,
        "yaw_rate_ref": YAW_RATE_BOUND,
        "tracking_error": error_bound,
        "front_cmd": front_bound,
        "rear_cmd_history": rear_bound,
        "front_cmd_history": front_bound,
        "yaw_rate_history": YAW_RATE_BOUND,
    }
    high = np.zeros(layout.size)
    low = np.zeros(layout.size)
    for name, sl in layout.slices.items():
        if name == "speed":
            # [0, highest speed]: a fixed speed must not give an empty range.
            low[sl], high[sl] = 0.0, high_speed
        elif name in bounds:
            low[sl], high[sl] = -bounds[name], bounds[name]
    for name, (lo, hi) in stage_bounds.items():
        low[layout.slices[name]], high[layout.slices[name]] = lo, hi
    return low.astype(np.float32), high.astype(np.float32)
