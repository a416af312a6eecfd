"""Scale transfer: IRS policies on the Pi-matched full-size car, and how much carries over.

The testbed's claim is that the scaled car on the treadmill behaves like a
full-size car whose Pi groups it matches (:mod:`irs_gym.analysis.similitude`). This
module tests that claim on controllers: a policy designed or trained on the
IRS car (a scripted baseline or an ``irs-train`` run) is run, unchanged, on
the full-size twin in normalized time, and its yaw-rate NRMSE against the
twin's own reference model is compared with the NRMSE it has on the IRS car.

Two twins are built (:func:`twin_vehicles`): ``pi_twin`` has the IRS car's
five Pi groups at highway speed, ``friction_twin`` also its friction group
(the Froude speed); the twin env and the observation mapping are
:mod:`train.evaluation.twin`.


Scores
------
``nrmse`` is dimensionless: RMS(r - r_ref) / RMS(r_ref) over the episode,
each car against its own reference model. The carried-over fraction of a
twin is ``NRMSE_IRS / NRMSE_twin`` (1: the twin tracks as well as the IRS
car; 0.5: twice the error). Each summary also gives the nonlinear-range
similitude study (:func:`~irs_gym.analysis.similitude_study.nonlinear_similitude_study`) of
both twins: front command steps of increasing amplitude, the normalized yaw

:func:`evaluate_scale_transfer` runs it from Python and
:func:`write_scale_transfer` writes ``scale_transfer.csv`` (one row per
policy, maneuver, condition, car and seed) and ``scale_transfer.json``
(settings, twins, summary, similitude study); ``irs-scale-transfer``
(:mod:`train.commands.scale_transfer`) does both and prints the tables
(:mod:`train.report.scale_transfer`), and ``irs-bench`` runs it on its
policies (:mod:`train.bench.run`).
"""

from __future__ import annotations

import dataclasses
import json
import math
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
from irs_gym.envs.config import MAX_SPEED
from irs_gym.validation import (
    ParameterError,
    check_choice,
    check_in_range,
    check_positive,
)
from irs_gym.vehicles import Vehicle
from train.common.cli import check_count, status
from train.common.files import write_json
from train.common.versions import versions
from train.evaluation.protocol import get_condition, get_maneuver
from train.evaluation.results import write_csv
from train.evaluation.rollout import episode_metrics, rollout
from train.evaluation.twin import ScaledObservationPolicy, twin_env_config
from train.training.envs import make_native_vector_env

__all__ = [
    "CARS",
    "METRICS",
    "ROW_COLUMNS",
    "ScaleTransferResult",
    "ScaleTransferSettings",
    "evaluate_scale_transfer",
    "read_scale_transfer",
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
"""Metrics of :data:`train.evaluation.rollout.METRICS` kept per run: the dimensionless ones."""

ROW_COLUMNS: tuple[str, ...] = (
    "policy", "kind", "maneuver", "condition", "car", "vehicle", "speed", "time_ratio", "seed",
    *METRICS,
)  # fmt: skip
"""Columns of ``scale_transfer.csv``."""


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
    speed = check_in_range(speed, "highway_speed", 0.0, MAX_SPEED, "m/s", low_inclusive=False)
    c = target.chassis
    froude = friction_matched_speed(scale, scale_speed, c.wheelbase, c.friction_coefficient)
    if not froude <= MAX_SPEED:
        top = scale_speed * MAX_SPEED / froude
        raise ParameterError(
            f"speed {scale_speed:g} m/s of the IRS car puts its friction-matched twin "
            f"({target.name}) at {froude:.4g} m/s, beyond the envs' {MAX_SPEED:g} m/s: use a "
            f"speed of at most {top:.4g} m/s"
        )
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
        Maneuvers of :data:`train.evaluation.protocol.MANEUVERS` (not the treadmill's).
    conditions : tuple of str
        Plant conditions of :data:`train.evaluation.protocol.CONDITIONS`.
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
            if get_maneuver(name).env_id == "IRS/Treadmill-v1":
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
        check_count(self.seeds, "seeds")  # (a cell's cars run side by side)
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
        The controllers (:func:`train.evaluation.policies.resolve_policies`); each is
        built from the IRS car's env (``source.make``) and run unchanged on
        the twins through :class:`~train.evaluation.twin.ScaledObservationPolicy`.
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
    runnable = [p for p in policies if not p.treadmill_only and p.kind != "oracle"]
    skipped = [
        f"{p.label}: scale transfer (its observation has the treadmill entries)"
        for p in policies
        if p.treadmill_only
    ] + [
        f"{p.label}: scale transfer (an oracle reads the IRS car's true factors)"
        for p in policies
        if p.kind == "oracle"
    ]
    rows: list[dict[str, Any]] = []
    twins_of: dict[Vehicle, dict[str, Vehicle]] = {}
    for maneuver_name in settings.maneuvers:
        for condition in settings.conditions:
            for group_kwargs, sources in _groups(runnable):
                if progress:
                    labels = ", ".join(s.label for s in sources)
                    status(f"irs-scale-transfer: {maneuver_name} {condition}: {labels}")
                rows += _group_cell(
                    sources, group_kwargs, maneuver_name, condition, settings, target, twins_of
                )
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


def _group_cell(
    sources: Sequence[Any],
    group_kwargs: dict[str, Any],
    maneuver_name: str,
    condition: str,
    settings: ScaleTransferSettings,
    target: Vehicle,
    twins_of: dict[Vehicle, dict[str, Vehicle]],
) -> list[dict[str, Any]]:
    # One maneuver and condition for policies that share env options: every
    # seed of every policy side by side, on the IRS car and on both twins
    # (built once per scale car, in twins_of). Returns the rows.
    maneuver = get_maneuver(maneuver_name)
    per = settings.seeds
    seeds = [settings.seed + s for s in range(per)]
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
    # The controllers are built once, from the IRS env (their episode state
    # lives in what predict returns).
    stacked = _StackedPolicies([s.make(irs_env) for s in sources], per)
    rows: list[dict[str, Any]] = []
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
    return rows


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
