"""The tuned P controller's gain (``"p_tuned"``): a 1-D search on the nominal car.

``u = K (r_ref - r)`` with ``K`` of the rear path's sign (negative for a 4WS
car) and ``|K|`` the gain that minimizes the yaw-rate NRMSE on the nominal car
at the design speed, over the gains with a stated gain margin:

1. **Stability limit.** ``|K|_max``, where the loop ``u = -K r`` around the
   exact zero-order-hold model of the nominal rear path (delay included) loses
   stability, by bisection on its closed-loop poles
   (:func:`~baselines.discrete_lti.sampled_loop_poles`). The admissible gains
   are ``(0, |K|_max / gain_margin]``; the default margin 2 (6 dB) is the
   textbook minimum for a fielded loop.
2. **Search.** The NRMSE of one episode of the env's default maneuver (the
   paper's sine, 0.3 V at 0.5 Hz, 10 s) on the nominal car at the design speed,
   evaluated for a grid of gains at once (one native vector env, one gain per
   env), then on a finer grid around the best, twice.

For irs2 at 3.0 m/s and 10 ms the NRMSE falls monotonically with the gain up
to the stability limit, so the search returns the edge of the admissible
range: half the limit with the default 6 dB margin, and the limit itself with
``gain_margin=1`` (a marginally stable loop, not a controller anyone would
field). The paper's rule (``"p"``) gives a far smaller gain.
"""

from __future__ import annotations

import functools
import math

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from baselines.dac_design import SampledModel, vehicle_model
from baselines.discrete_lti import DiscreteLTI, sampled_loop_poles
from baselines.policy import PolicyContext
from irs_gym.observation import ObservationLayout
from irs_gym.validation import ParameterError, check_in_range, check_positive

__all__ = ["p_stability_limit", "tune_p_gain"]

Array = NDArray[np.float64]

_GRID = 24
"""Gains per search pass."""

_EPISODE = 10.0
"""Episode length of the search [s] (the envs' default)."""


def _rear_model(context: PolicyContext, speed: float) -> SampledModel:
    # Exact ZOH model of the nominal rear path (servo if simulated) with its delay.
    model = vehicle_model(
        context.vehicle,
        speed,
        context.reference,
        actuator=bool(context.chain.actuator_dynamics),
        delay=context.chain.delay,
    )
    substeps = round(context.control_period / context.chain.plant_step)
    return SampledModel.from_transfer_function(
        *model.rear, model.delay, context.chain.plant_step, substeps
    )


def p_stability_limit(context: PolicyContext, speed: float) -> float:
    """Largest ``|K|`` for which ``u = -sign K r`` is stable on the nominal car [V/(rad/s)].

    Parameters
    ----------
    context : PolicyContext
        The env's configuration (nominal car, period, chain).
    speed : float
        Forward speed [m/s].

    Returns
    -------
    float
        The limit, to a relative 1e-6 (``inf`` if none below 1e3 V/(rad/s)).
    """
    plant = _rear_model(context, check_positive(speed, "speed", "m/s"))
    sign = math.copysign(
        1.0, float(plant.frequency_response([0.0], context.control_period)[0].real)
    )
    gammas = [plant.gamma[:, i] for i in range(plant.gamma.shape[1])]

    def stable(gain: float) -> bool:
        controller = DiscreteLTI(
            a=np.zeros((0, 0)),
            b=np.zeros((0, 1)),
            c=np.zeros((1, 0)),
            d=np.array([[-sign * gain]]),
            dt=context.control_period,
        )
        poles = sampled_loop_poles(plant.phi, gammas, plant.output, controller, 0)
        return bool(np.max(np.abs(poles)) < 1.0)

    low, high = 0.0, 1.0
    while stable(high):
        low, high = high, 2.0 * high
        if high > 1e3:
            return math.inf
    while high - low > 1e-6 * high:
        mid = 0.5 * (low + high)
        low, high = (mid, high) if stable(mid) else (low, mid)
    return low


def _nrmse_of_gains(context: PolicyContext, speed: float, gains: Array, sign: float) -> Array:
    # One episode of the default maneuver on the nominal car, one gain per env.
    venv = gym.make_vec(
        "IRS/YawTracking-v1",
        num_envs=gains.size,
        vectorization_mode="vector_entry_point",
        vehicle=context.vehicle,
        speed=speed,
        control_period=context.control_period,
        reference=context.reference,
        chain=context.chain,
        driver="sine",
        episode_length=_EPISODE,
        max_episode_steps=round(_EPISODE / context.control_period),
    )
    try:
        layout = venv.observation_layout
        limit = context.rear_command_limit
        obs, _ = venv.reset(seed=0)
        squared_error = np.zeros(gains.size)
        squared_reference = np.zeros(gains.size)
        done = np.zeros(gains.size, bool)
        while not done.all():
            error = layout.read(obs, "yaw_rate_ref") - layout.read(obs, "yaw_rate")
            action = np.clip(sign * gains * error / limit, -1.0, 1.0)[:, None]
            obs, _, terminated, truncated, info = venv.step(action.astype(np.float32))
            live = ~done
            squared_error[live] += (info["yaw_rate"] - info["yaw_rate_ref"])[live] ** 2
            squared_reference[live] += info["yaw_rate_ref"][live] ** 2
            done |= terminated | truncated
    finally:
        venv.close()
    return np.sqrt(squared_error / np.maximum(squared_reference, 1e-300))


@functools.lru_cache(maxsize=32)
def _tune(context: PolicyContext, speed: float, gain_margin: float) -> tuple[float, float, float]:
    limit = p_stability_limit(context, speed)
    if not math.isfinite(limit):
        raise ParameterError(
            f"p_tuned: the P loop on {context.vehicle.name!r} at {speed} m/s is stable for every "
            "gain up to 1e3 V/(rad/s); give p a gain instead"
        )
    plant = _rear_model(context, speed)
    sign = math.copysign(
        1.0, float(plant.frequency_response([0.0], context.control_period)[0].real)
    )
    top = limit / gain_margin * (1.0 - 1e-6)
    gains = np.geomspace(top * 1e-3, top, _GRID)
    best_gain, best_score = math.nan, math.inf
    for _ in range(3):
        scores = _nrmse_of_gains(context, speed, gains, sign)
        best = int(np.argmin(scores))
        if scores[best] < best_score:
            best_gain, best_score = float(gains[best]), float(scores[best])
        gains = np.linspace(gains[max(best - 1, 0)], gains[min(best + 1, gains.size - 1)], _GRID)
    return best_gain, best_score, limit


def tune_p_gain(
    context: PolicyContext, speed: float, gain_margin: float = 2.0
) -> tuple[float, float, float]:
    """Return the admissible P gain with the least nominal NRMSE.

    See :mod:`baselines.p_tuning` for the search. Results are cached per car,
    period, reference, chain, speed and margin.

    Parameters
    ----------
    context : PolicyContext
        The env's configuration (nominal car, period, reference, chain).
    speed : float
        Speed of the nominal car [m/s].
    gain_margin : float, optional
        Required gain margin [-], >= 1: gains up to the stability limit
        divided by it. Default 2 (6 dB).

    Returns
    -------
    gain : float
        ``|K|`` [V/(rad/s)].
    nrmse : float
        Its NRMSE on the episode [-].
    limit : float
        The stability limit of ``|K|`` [V/(rad/s)].
    """
    margin = check_in_range(gain_margin, "gain_margin", 1.0, 1e6)
    # The result depends on the car, the period, the reference and the chain only.
    key = PolicyContext(
        vehicle=context.vehicle,
        speed=check_positive(speed, "speed", "m/s"),
        control_period=context.control_period,
        reference=context.reference,
        chain=context.chain,
        layout=ObservationLayout(context.layout.delay_history),
    )
    return _tune(key, key.speed_range[0], margin)
