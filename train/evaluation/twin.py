"""The full-size twin of an IRS env, in the same normalized time.

The twin
--------
:func:`~irs_gym.analysis.pi_twin.pi_matched_vehicle` builds the car with a
full-size target's mass and wheelbase and the IRS car's five Pi groups at the
full-size speed ``U_f``, its servos and delay mapped to the same normalized
time: time runs ``lambda = (L_f / U_f) / (L_s / U_s)`` times slower. Two
twins are built:

``pi_twin``
    Pi groups only, at highway speed (default: the target's design speed,
    25 m/s for the CommonRoad BMW 320i), with the target's friction
    coefficient: the friction group ``mu g L / U^2`` is several times smaller
    than the IRS car's, so with saturating tires the twin slides where the
    IRS car does not.
``friction_twin``
    The friction group matched too, at the Froude speed
    :func:`~irs_gym.analysis.pi_twin.friction_matched_speed`: with equal Pi groups
    and equal friction groups the two cars are similar at every amplitude,
    tires included.

The twin env (:func:`twin_env_config`) is the IRS env mapped to the twin:
plant step and control period times ``lambda`` (the same number of plant
steps per period, the same delay steps), episode length times ``lambda``,
the driver time-scaled (:class:`TimeScaledDriver`: full-size control step
``k`` gets the IRS driver's command of step ``k``), sensor noise divided by
``lambda``, the same reward weights, tire law and as-built factors.

The policy sees IRS units (:class:`ScaledObservationPolicy`): every yaw rate
of the observation is multiplied by ``lambda``, the speed divided by ``U_f /
U_s``; commands (volts: both cars have the same steer gains and command
limits) and the scaled tracking error pass unchanged, and so does the
action. With linear tires the three runs are then the same in normalized
variables, up to float32 rounding of the observations: a policy's NRMSE
carries over exactly. With saturating tires the ``friction_twin`` still
reproduces it; the ``pi_twin`` shows how much is lost when only the five
groups of the linear model are matched.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from irs_gym.analysis.pi_twin import ScaleMap
from irs_gym.envs.config import SensorConfig, YawTrackingConfig
from irs_gym.envs.drivers import Driver, LateralPositionDriver, OpenLoopDriver
from irs_gym.observation import ObservationLayout
from irs_gym.validation import ParameterError, check_positive
from irs_gym.vehicles import Vehicle

__all__ = ["ScaledObservationPolicy", "TimeScaledDriver", "twin_env_config"]

_YAW_RATE_ENTRIES = ("yaw_rate", "yaw_rate_ref", "yaw_rate_history")


@dataclass(frozen=True)
class TimeScaledDriver(OpenLoopDriver):
    """A driver played in the time of a car whose time runs ``time_ratio`` times slower.

    The env evaluates drivers at its control-step times ``k T_f`` with ``T_f =
    time_ratio * scale_period``; each time is mapped to the scale car's step of
    the same index, ``k T_s`` (rounded to the nearest step), so full-size step
    ``k`` gets exactly the command the scale car's env gives at its step ``k``.

    Parameters
    ----------
    driver : Driver
        The scale car's driver (fixed or randomized; not the treadmill's
        closed-loop lateral driver).
    time_ratio : float
        ``lambda``: full-size seconds per scale second [-].
    scale_period : float
        The scale car's control period ``T_s`` [s].
    """

    driver: Driver
    time_ratio: float
    scale_period: float

    def __post_init__(self) -> None:
        if not isinstance(self.driver, Driver) or isinstance(self.driver, LateralPositionDriver):
            raise ParameterError(
                f"driver must be an open-loop Driver (not the treadmill's lateral driver), "
                f"got {self.driver!r}"
            )
        object.__setattr__(self, "time_ratio", check_positive(self.time_ratio, "time_ratio", "-"))
        object.__setattr__(
            self, "scale_period", check_positive(self.scale_period, "scale_period", "s")
        )

    def episode(self, rng: np.random.Generator) -> Driver:
        """Return the time-scaled fixed driver of one episode (draws as the wrapped one does)."""
        inner = self.driver.episode(rng)
        return self if inner is self.driver else dataclasses.replace(self, driver=inner)

    def command(self, t: NDArray[np.floating]) -> NDArray[np.float64]:  # noqa: D102
        inner = self.driver
        if not isinstance(inner, OpenLoopDriver):
            raise ParameterError(
                f"call episode() first: {type(inner).__name__} is randomized, not open loop"
            )
        steps = np.rint(np.asarray(t, dtype=float) / (self.time_ratio * self.scale_period))
        return inner.command(steps * self.scale_period)


def twin_env_config(
    config: YawTrackingConfig, full: Vehicle, full_speed: float | None = None
) -> tuple[YawTrackingConfig, ScaleMap]:
    """Map an IRS env configuration to a full-size car in the same normalized time.

    Parameters
    ----------
    config : YawTrackingConfig
        The scale car's env (one speed, the nominal car simulated: domain
        randomization is allowed, ``plant_vehicle`` must be ``vehicle``; not
        the treadmill).
    full : Vehicle
        The full-size car, normally from :func:`~irs_gym.analysis.pi_twin.pi_matched_vehicle`
        (its delay must be a whole number of the mapped plant steps).
    full_speed : float, optional
        Its speed [m/s]; default ``full.design_speed``.

    Returns
    -------
    config : YawTrackingConfig
        The full-size car's env: the same chain, tire law, reward, history and
        randomization; plant step, control period, episode length, driver,
        sensor time constant times ``lambda``, sensor noise divided by it, a
        frozen reference speed times ``U_f / U_s``.
    scale_map : ScaleMap
        The map from the scale car to the full-size car.
    """
    if not isinstance(config, YawTrackingConfig):
        raise ParameterError(f"config must be a YawTrackingConfig, got {config!r}")
    if config.treadmill is not None:
        raise ParameterError("the treadmill env has no full-size twin: use IRS/YawTracking-v1")
    if isinstance(config.speed, tuple):
        raise ParameterError(f"the scale env needs one speed [m/s], got the range {config.speed}")
    if config.plant_vehicle != config.vehicle:
        raise ParameterError(
            "the scale env must simulate its nominal car (plant_vehicle = vehicle); as-built "
            "cars come from randomize, which maps to the twin unchanged"
        )
    if not isinstance(full, Vehicle):
        raise ParameterError(f"full must be a Vehicle, got {full!r}")
    full.require_actuators(rear=True)
    u_f = full.design_speed if full_speed is None else check_positive(full_speed, "full_speed")
    smap = ScaleMap.between(config.vehicle, config.speed, full, u_f)
    lam = smap.time_ratio
    sensor = config.sensor
    reference = config.reference
    if reference.speed is not None:
        reference = dataclasses.replace(reference, speed=reference.speed * smap.speed_ratio)
    twin = YawTrackingConfig(
        vehicle=full,
        plant_vehicle=full,
        speed=float(u_f),
        driver=TimeScaledDriver(config.driver, lam, config.control_period),
        reference=reference,
        chain=dataclasses.replace(
            config.chain, plant_step=smap.plant_step(config.chain.plant_step)
        ),
        control_period=lam * config.control_period,
        episode_length=lam * config.episode_length,
        history=config.history,
        sensor=SensorConfig(
            yaw_rate_noise=sensor.yaw_rate_noise / lam,
            arm=sensor.arm,
            yaw_rate_filter=sensor.yaw_rate_filter * lam,
        ),
        reward=config.reward,
        randomize=config.randomize,
    )
    return twin, smap


class ScaledObservationPolicy:
    """Run a scale-car policy on the full-size car, its observations mapped back to scale units.

    Yaw-rate entries are multiplied by ``lambda`` (``r_s = lambda r_f``), the
    speed divided by ``U_f / U_s``; commands [V] and the scaled tracking error
    are the same on both cars, and the action passes unchanged.

    Parameters
    ----------
    policy : object
        ``predict(obs, state, episode_start, deterministic) -> (action, state)``
        built for the scale car's env.
    layout : ObservationLayout
        The observation layout (the same on both cars: the delay and the
        control period scale together).
    scale_map : ScaleMap
        Scale car -> full-size car.
    """

    def __init__(self, policy: Any, layout: ObservationLayout, scale_map: ScaleMap) -> None:
        if layout.treadmill:
            raise ParameterError("the treadmill's belt entries have no full-size counterpart")
        self.policy = policy
        self.layout = layout
        self.scale_map = scale_map
        self._gain = np.ones(layout.size)
        for name in _YAW_RATE_ENTRIES:
            self._gain[layout.slices[name]] = scale_map.time_ratio
        self._gain[layout.slices["speed"]] = 1.0 / scale_map.speed_ratio

    def to_scale(self, observation: NDArray[np.floating]) -> NDArray[np.floating]:
        """Return a full-size observation in scale-car units (same dtype, a new array)."""
        obs = np.asarray(observation)
        return (obs * self._gain).astype(obs.dtype, copy=False)

    def predict(
        self,
        observation: NDArray[np.floating],
        state: Any = None,
        episode_start: NDArray[np.bool_] | None = None,
        deterministic: bool = True,
    ) -> tuple[NDArray[np.float32], Any]:
        """Return the wrapped policy's action for the mapped observation(s)."""
        return self.policy.predict(self.to_scale(observation), state, episode_start, deterministic)
