"""``irs-scale-transfer``: run IRS policies on the Pi-matched full-size car, score the transfer.

The testbed's claim is that the scaled car on the treadmill behaves like a
full-size car whose Pi groups it matches (:mod:`irs_gym.similitude`). This
module tests that claim on controllers: a policy designed or trained on the
IRS car (a scripted baseline or an ``irs-train`` run) is run, unchanged, on
the full-size twin in normalized time, and its yaw-rate NRMSE against the
twin's own reference model is compared with the NRMSE it has on the IRS car.

The twin
--------
:func:`~irs_gym.similitude.pi_matched_vehicle` builds the car with a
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
    :func:`~irs_gym.similitude.friction_matched_speed`: with equal Pi groups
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

Scores
------
``nrmse`` is dimensionless: RMS(r - r_ref) / RMS(r_ref) over the episode,
each car against its own reference model. The carried-over fraction of a
twin is ``NRMSE_IRS / NRMSE_twin`` (1: the twin tracks as well as the IRS
car; 0.5: twice the error). Each summary also gives the nonlinear-range
similitude study (:func:`~irs_gym.similitude.nonlinear_similitude_study`) of
both twins: front command steps of increasing amplitude, the normalized yaw
rates of the IRS car and the twin side by side.

Example::

    irs-scale-transfer --policies dac p scheduled_dac runs/ppo_1 --maneuvers sine step

(``python -m train.scale_transfer`` runs the same.) It writes
``scale_transfer.csv`` (one row per policy, maneuver, condition, car and
seed), ``scale_transfer.json`` (settings, twins, summary, similitude study)
and prints the summary table. :func:`evaluate_scale_transfer` does it from
Python; ``irs-bench`` runs it on its policies (:mod:`train.bench`).
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from irs_gym.analysis.pi_twin import ScaleMap, friction_matched_speed, pi_matched_vehicle
from irs_gym.analysis.similitude import PI_GROUPS, friction_group, pi_groups
from irs_gym.analysis.similitude_study import nonlinear_similitude_study
from irs_gym.catalogue import get_vehicle
from irs_gym.dynamics.tires import TIRE_MODELS
from irs_gym.envs.config import SensorConfig, YawTrackingConfig
from irs_gym.envs.drivers import Driver, LateralPositionDriver, OpenLoopDriver
from irs_gym.observation import ObservationLayout
from irs_gym.validation import (
    ParameterError,
    check_choice,
    check_positive,
    check_positive_int,
)
from irs_gym.vehicles import Vehicle
from train.cli import ArgumentParser, float_list, run_cli, status
from train.envs import make_native_vector_env
from train.protocol import get_condition, get_maneuver
from train.report import format_percent, markdown_table
from train.rollout import episode_metrics, rollout
from train.runs import versions, write_json

__all__ = [
    "CARS",
    "METRICS",
    "ScaleTransferResult",
    "ScaleTransferSettings",
    "ScaledObservationPolicy",
    "TimeScaledDriver",
    "evaluate_scale_transfer",
    "main",
    "similitude_tables",
    "summary_table",
    "twin_env_config",
    "twin_table",
    "twin_vehicles",
    "write_scale_transfer",
]

CARS: dict[str, str] = {
    "irs": "the IRS car on the treadmill (the policy's own car)",
    "pi_twin": "full-size twin with the five Pi groups, at highway speed",
    "friction_twin": "full-size twin with the Pi groups and the friction group, at the "
    "Froude speed",
}
"""The cars each policy runs on."""

METRICS: tuple[str, ...] = (
    "nrmse",
    "saturation_front",
    "saturation_rear",
    "rate_limit_front",
    "rate_limit_rear",
    "return",
)
"""Metrics of :data:`train.rollout.METRICS` kept per run: the dimensionless ones."""

ROW_COLUMNS: tuple[str, ...] = (
    "policy", "kind", "maneuver", "condition", "car", "vehicle", "speed", "time_ratio", "seed",
    *METRICS,
)  # fmt: skip
"""Columns of ``scale_transfer.csv``."""

_YAW_RATE_ENTRIES = ("yaw_rate", "yaw_rate_ref", "yaw_rate_history")


# ------------------------------------------------------------ the twin env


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
        The full-size car, normally from :func:`~irs_gym.similitude.pi_matched_vehicle`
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
        raise ParameterError("the treadmill env has no full-size twin: use IRS/YawTracking-v0")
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


class _StackedPolicies:
    # Several policies side by side in one vector env: policy i owns rows
    # i * per .. (i + 1) * per - 1 (its seeds).
    def __init__(self, policies: Sequence[Any], per: int) -> None:
        self.policies = list(policies)
        self.per = per

    def predict(
        self,
        observation: NDArray[np.floating],
        state: Any = None,
        episode_start: NDArray[np.bool_] | None = None,
        deterministic: bool = True,
    ) -> tuple[NDArray[np.float32], list[Any]]:
        actions, states = [], []
        for i, policy in enumerate(self.policies):
            rows = slice(i * self.per, (i + 1) * self.per)
            start = None if episode_start is None else np.asarray(episode_start)[rows]
            action, s = policy.predict(
                observation[rows], None if state is None else state[i], start, deterministic
            )
            actions.append(np.asarray(action, dtype=np.float32).reshape(self.per, -1))
            states.append(s)
        return np.concatenate(actions), states


def twin_vehicles(
    scale: Vehicle, scale_speed: float, target: Vehicle, highway_speed: float | None = None
) -> dict[str, Vehicle]:
    """Build the two full-size twins of a scale car (see the module docs).

    Parameters
    ----------
    scale : Vehicle
        The IRS car (with its actuators).
    scale_speed : float
        Its treadmill speed [m/s].
    target : Vehicle
        The full-size car giving mass, wheelbase and friction coefficient.
    highway_speed : float, optional
        Speed of the ``pi_twin`` [m/s]; default ``target.design_speed``.

    Returns
    -------
    dict of str to Vehicle
        ``{"pi_twin": ..., "friction_twin": ...}``, each with its speed as
        ``design_speed``.
    """
    speed = target.design_speed if highway_speed is None else highway_speed
    speed = check_positive(speed, "highway_speed", "m/s")
    c = target.chassis
    froude = friction_matched_speed(scale, scale_speed, c.wheelbase, c.friction_coefficient)
    return {
        "pi_twin": pi_matched_vehicle(
            scale, scale_speed, target, speed, name=f"{scale.name}_as_{target.name}_pi"
        ),
        "friction_twin": pi_matched_vehicle(
            scale, scale_speed, target, froude, name=f"{scale.name}_as_{target.name}_friction"
        ),
    }


# --------------------------------------------------------------- settings


@dataclass(frozen=True)
class ScaleTransferSettings:
    """What :func:`evaluate_scale_transfer` runs.

    Parameters
    ----------
    target : str
        Catalogue name of the full-size car whose mass, wheelbase and friction
        the twins take. Default ``"commonroad_bmw_320i"``.
    speed : float
        The IRS car's speed [m/s]. Default 3.0 (the design speed).
    highway_speed : float or None
        Speed of the ``pi_twin`` [m/s]; default the target's design speed.
    maneuvers : tuple of str
        Maneuvers of :data:`train.protocol.MANEUVERS` (not the treadmill's).
    conditions : tuple of str
        Plant conditions of :data:`train.protocol.CONDITIONS`.
    seeds : int
        Seeds per cell.
    seed : int
        First seed.
    tire_model : {"brush", "pacejka", "linear"}
        Tire law of every car. Default ``"brush"``.
    episode_length : float or None
        IRS episode length [s] instead of the maneuver's (the twins' is
        ``lambda`` times it).
    amplitudes : tuple of float
        Front command steps of the similitude study [V].
    study_duration : float
        Length of each step of the similitude study, in units of ``L / U``
        [-]. Default 40.
    """

    target: str = "commonroad_bmw_320i"
    speed: float = 3.0
    highway_speed: float | None = None
    maneuvers: tuple[str, ...] = ("sine",)
    conditions: tuple[str, ...] = ("nominal",)
    seeds: int = 1
    seed: int = 0
    tire_model: str = "brush"
    episode_length: float | None = None
    amplitudes: tuple[float, ...] = (0.01, 0.05, 0.1, 0.2, 0.4, 0.7, 1.0)
    study_duration: float = 40.0

    def __post_init__(self) -> None:
        get_vehicle(self.target)
        check_positive(self.speed, "speed", "m/s")
        if self.highway_speed is not None:
            check_positive(self.highway_speed, "highway_speed", "m/s")
        if not self.maneuvers:
            raise ParameterError("maneuvers must hold at least one maneuver")
        for name in self.maneuvers:
            if get_maneuver(name).env_id == "IRS/Treadmill-v0":
                raise ParameterError(
                    f"maneuver {name!r} runs on the treadmill, which has no full-size twin"
                )
        if not self.conditions:
            raise ParameterError("conditions must hold at least one plant condition")
        for name in self.conditions:
            get_condition(name)
        for name in ("maneuvers", "conditions"):
            values = getattr(self, name)
            if len(set(values)) != len(values):
                raise ParameterError(f"{name} has repeated entries: {list(values)}")
        check_positive_int(self.seeds, "seeds")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ParameterError(f"seed must be an int >= 0, got {self.seed!r}")
        check_choice(self.tire_model, "tire_model", TIRE_MODELS)
        if self.episode_length is not None:
            check_positive(self.episode_length, "episode_length", "s")
        amps = tuple(check_positive(a, "amplitudes", "V") for a in self.amplitudes)
        if not amps:
            raise ParameterError("amplitudes must hold at least one command step [V]")
        object.__setattr__(self, "amplitudes", amps)
        check_positive(self.study_duration, "study_duration", "-")


@dataclass
class ScaleTransferResult:
    """Every table of a scale-transfer evaluation.

    Attributes
    ----------
    rows : list of dict
        One per policy, maneuver, condition, car and seed (:data:`ROW_COLUMNS`).
    summary : list of dict
        One per policy, maneuver and condition: the mean NRMSE on each car and
        each twin's carried-over fraction ``NRMSE_irs / NRMSE_twin``.
    twins : list of dict
        The cars: label, name, speed, mass, wheelbase, friction, time ratio,
        friction group, largest relative Pi-group mismatch to the IRS car.
    studies : list of dict
        The nonlinear-range similitude study of each twin.
    settings : ScaleTransferSettings
        The settings.
    skipped : list of str
        Policies that cannot run off the treadmill.
    wall_s : float
        Wall time [s].
    """

    rows: list[dict[str, Any]]
    summary: list[dict[str, Any]]
    twins: list[dict[str, Any]]
    studies: list[dict[str, Any]]
    settings: ScaleTransferSettings
    skipped: list[str] = field(default_factory=list)
    wall_s: float = 0.0


# ------------------------------------------------------------- evaluation


def _groups(policies: Sequence[Any]) -> list[tuple[dict[str, Any], list[Any]]]:
    # Policies with equal env options share the vector envs, in order.
    out: list[tuple[dict[str, Any], list[Any]]] = []
    for source in policies:
        for kwargs, members in out:
            if kwargs == source.env_kwargs:
                members.append(source)
                break
        else:
            out.append((dict(source.env_kwargs), [source]))
    return out


def _car_record(label: str, vehicle: Vehicle, speed: float, scale: Vehicle, u_s: float) -> dict:
    c = vehicle.chassis
    g, g_s = pi_groups(vehicle, speed), pi_groups(scale, u_s)
    return {
        "car": label,
        "vehicle": vehicle.name,
        "speed": float(speed),
        "mass": c.mass,
        "wheelbase": c.wheelbase,
        "friction_coefficient": c.friction_coefficient,
        "time_ratio": ScaleMap.between(scale, u_s, vehicle, speed).time_ratio,
        "friction_group": friction_group(vehicle, speed),
        "pi_mismatch": max(abs(g[k] / g_s[k] - 1.0) for k in PI_GROUPS),
    }


def _study_record(label: str, scale: Vehicle, full: Vehicle, settings: Any) -> dict[str, Any]:
    study = nonlinear_similitude_study(
        scale,
        full,
        scale_speed=settings.speed,
        full_speed=full.design_speed,
        amplitudes=settings.amplitudes,
        tire_model=settings.tire_model,
        duration=settings.study_duration,
    )
    record = dataclasses.asdict(study)
    record["car"] = label
    return record


def evaluate_scale_transfer(
    policies: Sequence[Any],
    settings: ScaleTransferSettings | None = None,
    *,
    progress: bool = False,
) -> ScaleTransferResult:
    """Run policies on the IRS car and on its two full-size twins, and score the transfer.

    Parameters
    ----------
    policies : sequence of PolicySource
        The controllers (:func:`train.evaluate.resolve_policies`); each is
        built from the IRS car's env (``source.make``) and run unchanged on
        the twins through :class:`ScaledObservationPolicy`.
    settings : ScaleTransferSettings, optional
        What to run (default :class:`ScaleTransferSettings`).
    progress : bool, optional
        Print a status line per cell.

    Returns
    -------
    ScaleTransferResult
        The tables.
    """
    settings = settings or ScaleTransferSettings()
    t0 = time.perf_counter()
    target = get_vehicle(settings.target)
    runnable = [p for p in policies if not p.treadmill_only]
    skipped = [
        f"{p.label}: scale transfer (its observation has the treadmill entries)"
        for p in policies
        if p.treadmill_only
    ]
    per = settings.seeds
    seeds = [settings.seed + s for s in range(per)]
    rows: list[dict[str, Any]] = []
    twins_of: dict[Vehicle, dict[str, Vehicle]] = {}
    for maneuver_name in settings.maneuvers:
        maneuver = get_maneuver(maneuver_name)
        for condition in settings.conditions:
            for group_kwargs, sources in _groups(runnable):
                if progress:
                    labels = ", ".join(s.label for s in sources)
                    status(f"irs-scale-transfer: {maneuver_name} {condition}: {labels}")
                kwargs = {
                    **group_kwargs,
                    **maneuver.env_kwargs,
                    **get_condition(condition).env_kwargs(),
                    "speed": float(settings.speed),
                    "tire_model": settings.tire_model,
                }
                if settings.episode_length is not None:
                    kwargs["episode_length"] = settings.episode_length
                n = len(sources) * per
                irs_env = make_native_vector_env(maneuver.env_id, n, kwargs)
                config = irs_env.unwrapped.config
                layout = irs_env.unwrapped.observation_layout
                if config.vehicle not in twins_of:
                    twins_of[config.vehicle] = twin_vehicles(
                        config.vehicle, settings.speed, target, settings.highway_speed
                    )
                cars: list[tuple[str, Any, Any, Vehicle, float]] = [
                    ("irs", irs_env, None, config.vehicle, float(settings.speed))
                ]
                for label, twin in twins_of[config.vehicle].items():
                    twin_config, smap = twin_env_config(config, twin)
                    venv = make_native_vector_env(maneuver.env_id, n, {"config": twin_config})
                    cars.append((label, venv, smap, twin, twin.design_speed))
                # The controllers are built once, from the IRS env (their
                # episode state lives in what predict returns).
                stacked = _StackedPolicies([s.make(irs_env) for s in sources], per)
                for car, venv, smap, vehicle, speed in cars:
                    policy: Any = stacked
                    if smap is not None:
                        policy = ScaledObservationPolicy(policy, layout, smap)
                    metrics = episode_metrics(rollout(policy, venv, seeds * len(sources)))
                    ratio = 1.0 if smap is None else smap.time_ratio
                    for i, source in enumerate(sources):
                        for s, seed in enumerate(seeds):
                            m = metrics[i * per + s]
                            rows.append(
                                {
                                    "policy": source.label,
                                    "kind": source.kind,
                                    "maneuver": maneuver_name,
                                    "condition": condition,
                                    "car": car,
                                    "vehicle": vehicle.name,
                                    "speed": speed,
                                    "time_ratio": ratio,
                                    "seed": seed,
                                    **{k: m[k] for k in METRICS},
                                }
                            )
                for _, venv, *_ in cars:
                    venv.close()
    twins: list[dict[str, Any]] = []
    studies: list[dict[str, Any]] = []
    for scale, pair in twins_of.items():
        twins.append(_car_record("irs", scale, settings.speed, scale, settings.speed))
        for label, twin in pair.items():
            twins.append(_car_record(label, twin, twin.design_speed, scale, settings.speed))
            studies.append(_study_record(label, scale, twin, settings))
    return ScaleTransferResult(
        rows=rows,
        summary=_summary(rows),
        twins=twins,
        studies=studies,
        settings=settings,
        skipped=skipped,
        wall_s=time.perf_counter() - t0,
    )


def _summary(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    cells: dict[tuple[str, str, str], dict[str, list[float]]] = {}
    kinds: dict[str, str] = {}
    for r in rows:
        key = (r["policy"], r["maneuver"], r["condition"])
        cells.setdefault(key, {}).setdefault(r["car"], []).append(float(r["nrmse"]))
        kinds[r["policy"]] = r["kind"]
    out = []
    for (policy, maneuver, condition), cars in cells.items():
        mean = {car: float(np.mean(v)) for car, v in cars.items()}
        row: dict[str, Any] = {
            "policy": policy,
            "kind": kinds[policy],
            "maneuver": maneuver,
            "condition": condition,
            "nrmse_irs": mean["irs"],
        }
        for car in ("pi_twin", "friction_twin"):
            row[f"nrmse_{car}"] = mean[car]
            row[f"carried_{car}"] = mean["irs"] / mean[car] if mean[car] > 0 else math.nan
        out.append(row)
    return out


# ----------------------------------------------------------------- tables


def summary_table(summary: Sequence[dict[str, Any]]) -> tuple[list[str], list[list[str]]]:
    """Return the summary as a table: NRMSE [%] on each car and the carried-over fractions [%].

    Parameters
    ----------
    summary : sequence of dict
        :attr:`ScaleTransferResult.summary` rows.

    Returns
    -------
    header : list of str
    rows : list of list of str
    """
    header = [
        "controller", "maneuver", "condition", "IRS NRMSE [%]", "Pi twin NRMSE [%]",
        "carried [%]", "friction twin NRMSE [%]", "carried [%]",
    ]  # fmt: skip
    table = [
        [
            r["policy"],
            r["maneuver"],
            r["condition"],
            format_percent(r["nrmse_irs"]),
            format_percent(r["nrmse_pi_twin"]),
            format_percent(r["carried_pi_twin"]),
            format_percent(r["nrmse_friction_twin"]),
            format_percent(r["carried_friction_twin"]),
        ]
        for r in summary
    ]
    return header, table


def twin_table(twins: Sequence[dict[str, Any]]) -> tuple[list[str], list[list[str]]]:
    """Return the cars as a table: speed, size, friction, time ratio, friction group, mismatch.

    Parameters
    ----------
    twins : sequence of dict
        :attr:`ScaleTransferResult.twins` rows.

    Returns
    -------
    header : list of str
    rows : list of list of str
    """
    header = [
        "car", "vehicle", "speed [m/s]", "mass [kg]", "wheelbase [m]", "mu [-]",
        "time ratio lambda [-]", "mu g L / U^2 [-]", "Pi mismatch [-]",
    ]  # fmt: skip
    table = [
        [
            t["car"],
            t["vehicle"],
            f"{t['speed']:.4g}",
            f"{t['mass']:.4g}",
            f"{t['wheelbase']:.4g}",
            f"{t['friction_coefficient']:.4g}",
            f"{t['time_ratio']:.4g}",
            f"{t['friction_group']:.4g}",
            f"{t['pi_mismatch']:.1e}",
        ]
        for t in twins
    ]
    return header, table


def similitude_tables(
    studies: Sequence[dict[str, Any]],
) -> list[tuple[str, list[str], list[list[str]]]]:
    """Return one table per twin of the nonlinear-range similitude study.

    Parameters
    ----------
    studies : sequence of dict
        :attr:`ScaleTransferResult.studies` records.

    Returns
    -------
    list of (title, header, rows)
        Per front command step: the steady front angle, the final and peak
        normalized yaw rates ``r L / U`` of both cars and of the linear model,
        the largest difference over the IRS car's peak, and the largest front
        slip over the saturation slip of each car.
    """
    header = [
        "cmd [V]", "delta_f [rad]", "rho final IRS", "rho final twin", "rho final linear",
        "rho peak IRS", "rho peak twin", "max diff / peak", "slip / slip_sat IRS",
        "slip / slip_sat twin",
    ]  # fmt: skip
    out = []
    for s in studies:
        title = (
            f"{s['car']}: {s['scale_name']} at {s['scale_speed']:g} m/s vs {s['full_name']} at "
            f"{s['full_speed']:.4g} m/s, {s['tire_model']} tires, friction groups "
            f"{s['scale_friction_group']:.3g} vs {s['full_friction_group']:.3g}, "
            f"{s['duration']:g} L/U per step"
        )
        rows = [
            [
                f"{r['amplitude']:.3g}",
                f"{r['steer_angle']:.4f}",
                f"{r['scale_final']:.4f}",
                f"{r['full_final']:.4f}",
                f"{r['linear_final']:.4f}",
                f"{r['scale_peak']:.4f}",
                f"{r['full_peak']:.4f}",
                f"{r['difference']:.2e}",
                f"{r['scale_slip']:.3f}",
                f"{r['full_slip']:.3f}",
            ]
            for r in s["rows"]
        ]
        out.append((title, header, rows))
    return out


def write_scale_transfer(result: ScaleTransferResult, out: str | Path) -> Path:
    """Write ``scale_transfer.csv`` and ``scale_transfer.json`` into a folder.

    Parameters
    ----------
    result : ScaleTransferResult
        The tables.
    out : str or Path
        Folder (created).

    Returns
    -------
    Path
        ``scale_transfer.json``.
    """
    from train.evaluate import write_csv

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_csv(out / "scale_transfer.csv", result.rows, ROW_COLUMNS)
    path = out / "scale_transfer.json"
    write_json(
        path,
        {
            "settings": dataclasses.asdict(result.settings),
            "cars": CARS,
            "twins": result.twins,
            "summary": result.summary,
            "studies": result.studies,
            "skipped": result.skipped,
            "wall_s": round(result.wall_s, 2),
            "versions": versions(),
        },
    )
    return path


def read_scale_transfer(folder: str | Path) -> dict[str, Any] | None:
    """Return the ``scale_transfer.json`` of a folder, or None if there is none."""
    path = Path(folder) / "scale_transfer.json"
    return json.loads(path.read_text()) if path.is_file() else None


# ---------------------------------------------------------------------- CLI


def build_parser() -> ArgumentParser:
    """Build the ``irs-scale-transfer`` argument parser."""
    defaults = ScaleTransferSettings()
    p = ArgumentParser(
        prog="irs-scale-transfer",
        description="Run IRS policies on the Pi-matched full-size twins in normalized time and "
        "score how much of their tracking carries over.",
    )
    p.add_argument(
        "--policies", nargs="+", required=True, metavar="POLICY",
        help="baseline names and/or run folders (LABEL=PATH to name one)",
    )  # fmt: skip
    p.add_argument("--target", default=defaults.target, help="full-size catalogue car")
    p.add_argument("--speed", type=float, default=defaults.speed, help="IRS speed [m/s]")
    p.add_argument("--highway-speed", type=float, help="Pi twin's speed [m/s] (target's)")
    p.add_argument("--maneuvers", nargs="+", default=list(defaults.maneuvers), help="maneuvers")
    p.add_argument(
        "--conditions", nargs="+", default=list(defaults.conditions), help="plant conditions"
    )
    p.add_argument("--seeds", type=int, default=defaults.seeds, help="seeds per cell")
    p.add_argument("--seed", type=int, default=defaults.seed, help="first seed")
    p.add_argument(
        "--tire-model", default=defaults.tire_model, help=f"tire law ({', '.join(TIRE_MODELS)})"
    )
    p.add_argument("--episode-length", type=float, help="IRS episode length [s]")
    p.add_argument(
        "--amplitudes", nargs="+", metavar="V", help="similitude-study command steps [V]"
    )
    p.add_argument("--out", default="scale_transfer", help="output folder")
    p.add_argument("--no-progress", action="store_true", help="no status lines")
    p.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    return p


def _main(argv: Sequence[str] | None) -> int:
    args = build_parser().parse_args(argv)
    import torch

    from train.evaluate import resolve_policies

    torch.set_num_threads(check_positive_int(args.threads, "--threads"))
    amplitudes = float_list(args.amplitudes, "--amplitudes")
    settings = ScaleTransferSettings(
        target=args.target,
        speed=args.speed,
        highway_speed=args.highway_speed,
        maneuvers=tuple(args.maneuvers),
        conditions=tuple(args.conditions),
        seeds=args.seeds,
        seed=args.seed,
        tire_model=args.tire_model,
        episode_length=args.episode_length,
        **({"amplitudes": amplitudes} if amplitudes else {}),
    )
    sources = resolve_policies(args.policies)
    result = evaluate_scale_transfer(sources, settings, progress=not args.no_progress)
    path = write_scale_transfer(result, args.out)
    print(markdown_table(*twin_table(result.twins)) + "\n")
    print(markdown_table(*summary_table(result.summary)) + "\n")
    for title, header, rows in similitude_tables(result.studies):
        print(title + "\n\n" + markdown_table(header, rows) + "\n")
    status(f"irs-scale-transfer: {len(result.rows)} runs in {result.wall_s:.1f} s; wrote {path}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``irs-scale-transfer`` on ``argv`` (default ``sys.argv[1:]``); return the exit status.

    Bad arguments give status 2 and one line on stderr (:func:`train.cli.run_cli`).
    """
    return run_cli("irs-scale-transfer", _main, argv)


if __name__ == "__main__":
    sys.exit(main())
