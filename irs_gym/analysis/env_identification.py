"""Frequency response of the IRS envs themselves, measured through Gymnasium.

:func:`env_frequency_response` steps an env (``IRS/YawTracking-v1`` or
``IRS/BicycleYaw-v1``, or a ready configuration) with stepped sines and
reads the yaw rate from its observation; :func:`env_model_frequency_response`
gives the model of the chain the same env simulates, for comparison with
:func:`~irs_gym.analysis.frequency_response.compare_frequency_responses`.
This is the one analysis module that drives the envs.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import ArrayLike, NDArray

from irs_gym import ENV_IDS
from irs_gym.analysis.frequency_response import (
    FrequencyResponse,
    check_frequencies,
    model_frequency_response,
    stepped_sine_response,
)
from irs_gym.dynamics.bicycle import AXLES, Axle
from irs_gym.envs.config import SensorConfig, YawTrackingConfig
from irs_gym.envs.drivers import SineDriver
from irs_gym.envs.vector import YawTrackingVectorEnv
from irs_gym.validation import ParameterError, check_choice, check_positive

__all__ = ["env_frequency_response", "env_model_frequency_response"]


def _env_config(
    env: str | YawTrackingConfig, env_options: dict[str, Any] | None
) -> YawTrackingConfig:
    # The configuration of an IRS env id (with options) or a ready one, checked
    # to be one car at one speed with the front command open loop.
    if isinstance(env, YawTrackingConfig):
        if env_options:
            raise ParameterError("pass env options or a YawTrackingConfig, not both")
        config = env
    elif isinstance(env, str):
        if env not in ENV_IDS:
            raise ParameterError(f"env must be one of {list(ENV_IDS)} or a config, got {env!r}")
        probe = gym.make(env, **dict(env_options or {}))
        config = probe.unwrapped.config
        probe.close()
    else:
        raise ParameterError(f"env must be an IRS env id or a YawTrackingConfig, got {env!r}")
    if config.treadmill is not None:
        raise ParameterError(
            "the treadmill's lateral driver closes a loop around the front command: measure "
            "IRS/YawTracking-v1 or IRS/BicycleYaw-v1"
        )
    if isinstance(config.speed, tuple):
        raise ParameterError(f"the env needs one speed [m/s], got the range {config.speed}")
    if config.randomize.active:
        raise ParameterError("the env must simulate one car: leave randomize off")
    return config


def env_frequency_response(
    env: str | YawTrackingConfig,
    frequencies: ArrayLike,
    axle: Axle = "front",
    *,
    env_options: dict[str, Any] | None = None,
    amplitude: float = 0.1,
    settle_time: float = 2.0,
    cycles: int = 4,
) -> FrequencyResponse:
    """Stepped-sine frequency response of an IRS env: command volts -> yaw rate.

    The env itself is stepped through Gymnasium's API, one env per frequency
    (:func:`stepped_sine_response`), with its sensor model off; the yaw rate
    is read from the observation (:class:`~irs_gym.observation.ObservationLayout`)
    after each control period, and the hold correction removes the control
    period's zero-order hold. The rear channel is excited through the action
    (one native vector env of all frequencies, front command 0); the front
    channel through the env's ``"sine"`` driver (one env per frequency, rear
    action 0). Everything else is the env's: servos, delay, rate limit,
    saturation and tire model act as in training.

    Parameters
    ----------
    env : str or YawTrackingConfig
        ``"IRS/YawTracking-v1"`` or ``"IRS/BicycleYaw-v1"`` (with
        ``env_options``), or a ready configuration. One car (no
        ``randomize``) at one speed.
    frequencies : array_like, shape (k,)
        Angular frequencies [rad/s], below the Nyquist frequency ``pi /
        control_period``.
    axle : {"front", "rear"}, optional
        The command that is excited. Default ``"front"``.
    env_options : dict, optional
        The env's options (``gymnasium.make(env, **env_options)``).
    amplitude : float, optional
        Command amplitude [V]. Default 0.1 V, small enough for the rate limits
        of the catalogue cars to stay idle below 10 Hz.
    settle_time : float, optional
        Transient allowance [s].
    cycles : int, optional
        Periods measured at each frequency.

    Returns
    -------
    FrequencyResponse
        Yaw rate per command [(rad/s)/V]; compare it with
        :func:`env_model_frequency_response`.

    Examples
    --------
    >>> import numpy as np
    >>> from irs_gym.analysis.env_identification import (
    ...     env_frequency_response, env_model_frequency_response)
    >>> from irs_gym.analysis.frequency_response import compare_frequency_responses
    >>> w = 2 * np.pi * np.array([0.5, 2.0, 8.0])
    >>> est = env_frequency_response("IRS/YawTracking-v1", w, "rear", cycles=2)
    >>> model = env_model_frequency_response("IRS/YawTracking-v1", w, "rear")
    >>> gain_db, phase_deg = compare_frequency_responses(est, model)
    >>> bool(gain_db < 0.01 and phase_deg < 0.1)
    True
    """
    config = _env_config(env, env_options)
    check_choice(axle, "axle", AXLES)
    amp = check_positive(amplitude, "amplitude", "V")
    rear_limit = config.vehicle.rear_steer.command_limit
    if axle == "rear" and amp > rear_limit:
        raise ParameterError(
            f"amplitude must be <= the rear command limit {rear_limit} V, got {amplitude!r}"
        )
    w = check_frequencies(frequencies)
    period = config.control_period

    def run(cfg: YawTrackingConfig, actions: NDArray[np.float64]) -> NDArray[np.float64]:
        # Yaw rate of the observation after each step of the given actions.
        venv = YawTrackingVectorEnv(num_envs=actions.shape[0], config=cfg)
        obs, _ = venv.reset(seed=0)
        layout = venv.observation_layout
        y = np.empty(actions.shape)
        for j in range(actions.shape[1]):
            obs, *_ = venv.step(actions[:, j : j + 1])
            y[:, j] = layout.read(obs, "yaw_rate")
        venv.close()
        return y

    def simulate(u: NDArray[np.float64]) -> NDArray[np.float64]:
        base = dataclasses.replace(
            config, sensor=SensorConfig(), episode_length=u.shape[1] * period
        )
        if axle == "rear":
            return run(dataclasses.replace(base, driver=SineDriver(amplitude=0.0)), u / rear_limit)
        y = np.empty_like(u)
        for i, omega in enumerate(w):
            driver = SineDriver(amplitude=amp, frequency=float(omega) / (2.0 * math.pi))
            y[i] = run(dataclasses.replace(base, driver=driver), np.zeros((1, u.shape[1])))[0]
        return y

    return stepped_sine_response(
        simulate, w, period, amplitude=amp, settle_time=settle_time, cycles=cycles
    )


def env_model_frequency_response(
    env: str | YawTrackingConfig,
    frequencies: ArrayLike,
    axle: Axle = "front",
    *,
    env_options: dict[str, Any] | None = None,
) -> FrequencyResponse:
    """Return the model's Bode data of the chain an IRS env simulates.

    :func:`model_frequency_response` of the env's as-built car at its speed,
    with the servos and the delay when its chain simulates them (the linear
    model: with saturating tires, their small-signal model).

    Parameters
    ----------
    env : str or YawTrackingConfig
        As for :func:`env_frequency_response`.
    frequencies : array_like, shape (k,)
        Angular frequencies [rad/s].
    axle : {"front", "rear"}, optional
        The channel.
    env_options : dict, optional
        The env's options.

    Returns
    -------
    FrequencyResponse
        ``G(j omega)`` [(rad/s)/V].
    """
    config = _env_config(env, env_options)
    return model_frequency_response(
        config.plant_vehicle,
        float(config.speed),
        frequencies,
        axle,
        actuator=config.chain.actuator_dynamics,
        delay=config.chain.delay,
    )
