"""The evaluation grid: every policy x maneuver x plant condition x speed x seed.

:func:`evaluate_grid` runs the cells of an :class:`EvalSettings` grid for
each :class:`~train.evaluation.policies.PolicySource`. Each policy runs every
maneuver (:data:`train.evaluation.protocol.MANEUVERS`), at every speed, in
every plant condition (``nominal``, ``as_built``, ``as_built_ood``:
:data:`train.evaluation.protocol.CONDITIONS`; a condition with its own speeds
runs at those). The cars of one cell run side by side in one native vector
env: in a condition with random cars, ``seeds`` cars, car ``k`` from seed
``seed + k`` (by default :data:`~train.evaluation.protocol.TEST_CAR_SEED` on:
seeds no training run uses), the same car for every controller, maneuver and
speed; the nominal condition has one car. Scripted controllers are built from the
nominal car and the cell's env; a run is evaluated with its own observation
options (history, control period...) and its frozen ``VecNormalize``
statistics. The closed-loop frequency score (:mod:`train.evaluation.frequency`)
adds one cell per condition and frequency speed.

The tables come back as an :class:`EvaluationResult`;
:mod:`train.evaluation.results` writes them.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from irs_gym.validation import ParameterError, check_in_range, check_positive, check_positive_int
from train.evaluation.frequency import (
    FREQUENCIES_HZ,
    SETTLE_TIME,
    WINDOW,
    frequency_score,
    measure_closed_loop,
    multisine_driver,
)
from train.evaluation.policies import PolicySource
from train.evaluation.protocol import (
    CONDITIONS,
    DEFAULT_MANEUVERS,
    DEFAULT_SPEEDS,
    DESIGN_SPEED,
    MANEUVERS,
    OFF_DESIGN_SPEED,
    TEST_CAR_SEED,
    get_condition,
    get_maneuver,
)
from train.evaluation.rollout import Trajectory, episode_metrics, rollout
from train.training.envs import make_native_vector_env

__all__ = ["CHECK_SPEEDS", "EvalSettings", "EvaluationResult", "evaluate_grid", "run_cell"]

CHECK_SPEEDS: tuple[float, ...] = (DESIGN_SPEED, OFF_DESIGN_SPEED)
"""Default speeds of the traces and of the frequency score [m/s]."""


@dataclass(frozen=True)
class EvalSettings:
    """What :func:`evaluate_grid` runs.

    Parameters
    ----------
    speeds : tuple of float
        Speed grid [m/s].
    maneuvers : tuple of str
        Maneuver names.
    conditions : tuple of str
        Plant conditions.
    seeds : int
        Cars per cell of a condition with random cars (the nominal condition
        has one).
    seed : int
        First car seed (cars are ``seed, seed + 1, ...``); default
        :data:`~train.evaluation.protocol.TEST_CAR_SEED`.
    trace_speeds : tuple of float
        Speeds of the grid whose time series are kept (first seed) [m/s];
        speeds that are not in ``speeds`` have no cells and give no traces.
    frequency : bool
        Measure the closed-loop frequency score.
    frequency_speeds : tuple of float
        Speeds of the frequency score [m/s].
    frequency_conditions : tuple of str or None
        Conditions of the frequency score; None: every evaluated condition
        whose speeds hold the frequency speeds' range (not the held-out ones).
    frequency_amplitude : float
        Amplitude of each multisine component [V].
    """

    speeds: tuple[float, ...] = DEFAULT_SPEEDS
    maneuvers: tuple[str, ...] = DEFAULT_MANEUVERS
    conditions: tuple[str, ...] = tuple(CONDITIONS)
    seeds: int = 20
    seed: int = TEST_CAR_SEED
    trace_speeds: tuple[float, ...] = CHECK_SPEEDS
    frequency: bool = True
    frequency_speeds: tuple[float, ...] = CHECK_SPEEDS
    frequency_conditions: tuple[str, ...] | None = None
    frequency_amplitude: float = 0.04

    def __post_init__(self) -> None:
        from irs_gym.dynamics.treadmill.params import BeltParams
        from irs_gym.envs.config import MAX_SPEED

        for name in ("speeds", "trace_speeds", "frequency_speeds"):
            values = tuple(
                check_in_range(u, name, 0.0, MAX_SPEED, "m/s", low_inclusive=False)
                for u in getattr(self, name)
            )
            object.__setattr__(self, name, values)
        if not self.speeds:
            raise ParameterError("speeds must hold at least one speed [m/s]")
        if not self.maneuvers:
            raise ParameterError(f"maneuvers must hold at least one of {list(MANEUVERS)}")
        top = BeltParams().top_speed
        for m in self.maneuvers:
            if get_maneuver(m).env_id == "IRS/Treadmill-v1" and max(self.speeds) > top:
                raise ParameterError(
                    f"speeds: {max(self.speeds):g} m/s is above the treadmill's top speed "
                    f"{top:g} m/s (its default belt), where the maneuver {m!r} runs (drop it "
                    "or the speed)"
                )
        for c in (*self.conditions, *(self.frequency_conditions or ())):
            get_condition(c)
        if not self.conditions:
            raise ParameterError(f"conditions must hold at least one of {list(CONDITIONS)}")
        check_positive_int(self.seeds, "seeds")
        from train.common.cli import MAX_ENVS  # a cell's cars run side by side

        if self.seeds > MAX_ENVS:
            raise ParameterError(f"seeds must be an int in [1, {MAX_ENVS}], got {self.seeds!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ParameterError(f"seed must be an int >= 0, got {self.seed!r}")
        check_positive(self.frequency_amplitude, "frequency_amplitude", "V")
        if not isinstance(self.frequency, bool):
            raise ParameterError(f"frequency must be a bool, got {self.frequency!r}")
        for name in ("maneuvers", "conditions", "speeds"):
            values = getattr(self, name)
            if len(set(values)) != len(values):
                raise ParameterError(f"{name} has repeated entries: {list(values)}")

    def speeds_of(self, condition: str) -> tuple[float, ...]:
        """Return the speeds a condition runs at on this grid [m/s]."""
        return get_condition(condition).speeds_of(self.speeds)

    def cars_of(self, condition: str) -> int:
        """Return the cars per cell of a condition (one for the nominal car)."""
        return self.seeds if get_condition(condition).random_cars else 1

    @property
    def scored_conditions(self) -> tuple[str, ...]:
        """Conditions of the frequency score."""
        if self.frequency_conditions is not None:
            return self.frequency_conditions
        return tuple(c for c in self.conditions if get_condition(c).speeds is None)

    @property
    def n_cells(self) -> int:
        """Vector-env episodes the grid needs per policy (frequency score included)."""
        per = sum(len(self.speeds_of(c)) for c in self.conditions)
        freq = len(self.frequency_speeds) * len(self.scored_conditions) if self.frequency else 0
        return len(self.maneuvers) * per + freq


@dataclass
class EvaluationResult:
    """Every table of an evaluation.

    Attributes
    ----------
    rows : list of dict
        ``metrics.csv`` rows.
    frequency : list of dict
        ``frequency.csv`` rows.
    responses : list of dict
        ``frequency_response.csv`` rows.
    traces : list of dict
        ``traces.csv`` rows.
    cars : list of dict
        ``cars.csv`` rows.
    settings : EvalSettings
        The settings.
    policies : list of dict
        The controllers: ``label``, ``kind``, ``source``, ``env_kwargs``.
    wall_s : float
        Wall time [s].
    skipped : list of str
        Cells a controller cannot run (a treadmill-trained run off the treadmill).
    """

    rows: list[dict[str, Any]]
    frequency: list[dict[str, Any]]
    responses: list[dict[str, Any]]
    traces: list[dict[str, Any]]
    cars: list[dict[str, Any]]
    settings: EvalSettings
    policies: list[dict[str, Any]]
    wall_s: float = 0.0
    skipped: list[str] = field(default_factory=list)

    def merged(self, other: EvaluationResult) -> EvaluationResult:
        """Return this result with another one's policies appended (same settings).

        Parameters
        ----------
        other : EvaluationResult
            A result of other policies on the same grid.

        Returns
        -------
        EvaluationResult
            Both, this one's rows first; ``wall_s`` is the sum.
        """
        if other.settings != self.settings:
            raise ParameterError("can only merge evaluations of the same settings")
        return EvaluationResult(
            rows=self.rows + other.rows,
            frequency=self.frequency + other.frequency,
            responses=self.responses + other.responses,
            traces=self.traces + other.traces,
            cars=self.cars or other.cars,
            settings=self.settings,
            policies=self.policies + other.policies,
            wall_s=self.wall_s + other.wall_s,
            skipped=self.skipped + other.skipped,
        )


# ---------------------------------------------------------------- the grid


# ---------------------------------------------------------------- the grid


def _cell_kwargs(
    source: PolicySource, maneuver_kwargs: dict[str, Any], condition: str, speed: float
) -> dict[str, Any]:
    return {
        **source.env_kwargs,
        **maneuver_kwargs,
        **get_condition(condition).env_kwargs(),
        "speed": float(speed),
    }


def _progress(total: int, enabled: bool, desc: str) -> Any:
    from tqdm.auto import tqdm

    return tqdm(total=total, disable=not enabled, desc=desc, unit="cell", leave=True)


def _cars(settings: EvalSettings) -> list[dict[str, Any]]:
    # Each random-car condition's cars: the factor of every parameter on the
    # nominal car (cars.csv).
    from irs_gym.envs.randomization import Randomization

    rows = []
    for name in settings.conditions:
        condition = get_condition(name)
        if not condition.random_cars:
            continue
        env = gym.make("IRS/YawTracking-v1", **condition.env_kwargs())
        nominal = env.unwrapped.config.plant_vehicle
        for k in range(settings.seeds):
            env.reset(seed=settings.seed + k)
            car = env.unwrapped.plant_vehicle
            row = {"condition": name, "seed": settings.seed + k}
            rows.append({**row, **Randomization.factors_of(car, nominal)})
        env.close()
    return rows


def evaluate_grid(
    policies: Sequence[PolicySource],
    settings: EvalSettings | None = None,
    *,
    progress: bool = True,
    on_cell: Callable[[], None] | None = None,
) -> EvaluationResult:
    """Evaluate every policy on the grid of ``settings``.

    Parameters
    ----------
    policies : sequence of PolicySource
        The controllers (:func:`~train.evaluation.policies.resolve_policies`).
    settings : EvalSettings, optional
        The grid (default :class:`EvalSettings`).
    progress : bool, optional
        Show a tqdm bar.
    on_cell : callable, optional
        Called after every cell (e.g. to report progress from another process).

    Returns
    -------
    EvaluationResult
        Every table.
    """
    settings = settings or EvalSettings()
    t0 = time.perf_counter()
    rows: list[dict[str, Any]] = []
    traces: list[dict[str, Any]] = []
    freq_rows: list[dict[str, Any]] = []
    responses: list[dict[str, Any]] = []
    bar = _progress(len(policies) * settings.n_cells, progress, "irs-eval")
    skipped: list[str] = []

    def done(cells: int = 1) -> None:
        bar.update(cells)
        for _ in range(cells if on_cell is not None else 0):
            on_cell()  # type: ignore[misc]

    def skip(source: PolicySource, what: str, cells: int) -> None:
        skipped.append(f"{source.label}: {what} (its observation has the treadmill entries)")
        done(cells)

    for source in policies:
        for maneuver_name in settings.maneuvers:
            maneuver = get_maneuver(maneuver_name)
            if source.treadmill_only and maneuver.env_id != "IRS/Treadmill-v1":
                cells = sum(len(settings.speeds_of(c)) for c in settings.conditions)
                skip(source, f"maneuver {maneuver_name}", cells)
                continue
            for condition in settings.conditions:
                for speed in settings.speeds_of(condition):
                    bar.set_postfix_str(f"{source.label} {maneuver_name} {condition} {speed:g}")
                    cell_rows, cell_traces = _maneuver_cell(
                        source, maneuver_name, condition, speed, settings
                    )
                    rows.extend(cell_rows)
                    traces.extend(cell_traces)
                    done()
        if settings.frequency and source.treadmill_only:
            cells = len(settings.scored_conditions) * len(settings.frequency_speeds)
            skip(source, "frequency score", cells)
        elif settings.frequency:
            for condition in settings.scored_conditions:
                for speed in settings.frequency_speeds:
                    bar.set_postfix_str(f"{source.label} frequency {condition} {speed:g}")
                    f_rows, r_rows = _frequency_cell(source, condition, speed, settings)
                    freq_rows.extend(f_rows)
                    responses.extend(r_rows)
                    done()
    bar.close()
    return EvaluationResult(
        rows=rows,
        frequency=freq_rows,
        responses=responses,
        traces=traces,
        cars=_cars(settings),
        settings=settings,
        policies=[
            {"label": p.label, "kind": p.kind, "source": p.source, "env_kwargs": p.env_kwargs}
            for p in policies
        ],
        wall_s=time.perf_counter() - t0,
        skipped=skipped,
    )


def run_cell(
    source: PolicySource, maneuver_name: str, condition: str, speed: float, seeds: Sequence[int]
) -> Trajectory:
    """Run one grid cell: one episode per seed of a maneuver, side by side in one vector env.

    Parameters
    ----------
    source : PolicySource
        The controller (built once for the cell's vector env).
    maneuver_name : str
        Maneuver.
    condition : str
        Plant condition.
    speed : float
        Speed [m/s].
    seeds : sequence of int
        Env ``i``'s reset seed (its car in a random-car condition; a seed may
        repeat).

    Returns
    -------
    Trajectory
        The recorded episodes (:func:`~train.evaluation.rollout.episode_metrics`
        scores them).
    """
    maneuver = get_maneuver(maneuver_name)
    kwargs = _cell_kwargs(source, maneuver.env_kwargs, condition, speed)
    venv = make_native_vector_env(maneuver.env_id, len(seeds), kwargs)
    try:
        return rollout(source.make(venv), venv, [int(k) for k in seeds])
    finally:
        venv.close()


def _maneuver_cell(
    source: PolicySource, maneuver_name: str, condition: str, speed: float, settings: EvalSettings
) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    # One cell: every seed of one maneuver, condition and speed side by side.
    # Returns its metric rows and (at a trace speed) the first seed's trace.
    maneuver = get_maneuver(maneuver_name)
    seeds = [settings.seed + i for i in range(settings.cars_of(condition))]
    traj = run_cell(source, maneuver_name, condition, speed, seeds)
    ident = {
        "policy": source.label,
        "kind": source.kind,
        "source": source.source,
        "maneuver": maneuver_name,
        "env_id": maneuver.env_id,
        "condition": condition,
        "speed": float(speed),
        "design_speed": math.isclose(speed, DESIGN_SPEED),
    }
    rows = [{**ident, "seed": seeds[i], **m} for i, m in enumerate(episode_metrics(traj))]
    trace_speeds = {round(u, 9) for u in settings.trace_speeds}
    traces = _trace_rows(ident, seeds[0], traj) if round(speed, 9) in trace_speeds else []
    return rows, traces


def _trace_rows(ident: dict[str, Any], seed: int, traj: Trajectory) -> list[dict[str, Any]]:
    s = traj.signals
    keep = traj.valid[:, 0]
    out = []
    for k in np.flatnonzero(keep):
        out.append(
            {
                "policy": ident["policy"],
                "maneuver": ident["maneuver"],
                "condition": ident["condition"],
                "speed": ident["speed"],
                "seed": seed,
                "time": float(s["time"][k, 0]),
                "yaw_rate": float(s["yaw_rate"][k, 0]),
                "yaw_rate_ref": float(s["yaw_rate_ref"][k, 0]),
                "front_cmd": float(s["front_cmd"][k, 0]),
                "rear_cmd": float(s["rear_cmd"][k, 0]),
            }
        )
    return out


def _frequency_cell(
    source: PolicySource, condition: str, speed: float, settings: EvalSettings
) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    maneuver_kwargs = {
        "driver": multisine_driver(settings.frequency_amplitude),
        "episode_length": SETTLE_TIME + WINDOW,
    }
    kwargs = _cell_kwargs(source, maneuver_kwargs, condition, speed)
    n_cars = settings.cars_of(condition)
    venv = make_native_vector_env("IRS/YawTracking-v1", n_cars, kwargs)
    policy = source.make(venv)
    h, h_ref = measure_closed_loop(policy, venv, settings.seed)
    venv.close()
    rows, responses = [], []
    for i in range(n_cars):
        seed = settings.seed + i
        ident = {
            "policy": source.label,
            "kind": source.kind,
            "condition": condition,
            "speed": float(speed),
            "design_speed": math.isclose(speed, DESIGN_SPEED),
            "seed": seed,
        }
        rows.append({**ident, **frequency_score(h[:, i], h_ref[:, i])})
        for j, f in enumerate(FREQUENCIES_HZ):
            responses.append(
                {
                    "policy": source.label,
                    "condition": condition,
                    "speed": float(speed),
                    "seed": seed,
                    "frequency_hz": f,
                    "gain_db": float(20 * np.log10(abs(h[j, i]))),
                    "phase_deg": float(np.degrees(np.angle(h[j, i]))),
                    "reference_gain_db": float(20 * np.log10(abs(h_ref[j, i]))),
                    "reference_phase_deg": float(np.degrees(np.angle(h_ref[j, i]))),
                }
            )
    return rows, responses
