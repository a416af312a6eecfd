"""The residual's authority, chosen per speed on validation cars after training.

A residual policy (:mod:`train.training.residual`) adds ``gain(U) * scale *
correction`` to its base controller. After a residual run trains,
:func:`select_authority` evaluates the run with each gain of
:data:`AUTHORITIES` on a validation grid: as-built cars (the training
distribution) at the speeds of the training range, on the
paper's sine and on the lane change (a run trained on ``IRS/Treadmill-v1``,
whose policy reads the treadmill's entries: on the lane change only), with cars from
:data:`~train.evaluation.protocol.VALIDATION_CAR_SEED` on, which no training
run and no test uses. The nominal car is not a validation car: it is one
deterministic car, so its validation episodes would be the test's own
nominal episodes (:class:`ValidationGrid` refuses a condition without
random cars). At each validation speed it keeps the gain with the
lowest mean NRMSE among those not worse than the base (gain 0) on any of
that speed's cells (condition x maneuver) by more than :data:`TOLERANCE`
(:func:`choose_authority`). Gain 0 always qualifies, so at every speed the
residual can fall back to exactly its base. The gains make an
:class:`~train.training.authority.AuthoritySchedule` (linear between the
validation speeds, held past the ends), written with every candidate's
validation scores to ``residual_authority.json`` in the run folder;
:class:`~train.evaluation.learned.LoadedRun` applies it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from irs_gym.validation import ParameterError
from train.common.files import write_json
from train.training.authority import AUTHORITY_FILE, AuthoritySchedule

__all__ = ["AUTHORITIES", "TOLERANCE", "ValidationGrid", "choose_authority", "select_authority"]

AUTHORITIES: tuple[float, ...] = (0.0, 0.125, 0.25, 0.5, 1.0)
"""Candidate gains on the learned correction."""

TOLERANCE = 1e-4
"""How much worse than the base [NRMSE, -] a validation cell may get (0.01 % points)."""


@dataclass(frozen=True)
class ValidationGrid:
    """The validation cells of the authority choice.

    Parameters
    ----------
    speeds : tuple of float
        Speeds [m/s]: the schedule's nodes (the training range 2.0-4.5 m/s).
    cars : int
        As-built validation cars per cell.
    conditions : tuple of str
        In-distribution plant conditions, each drawing random cars (the
        validation cars, from
        :data:`~train.evaluation.protocol.VALIDATION_CAR_SEED` on). A
        condition with one fixed car, such as ``"nominal"``, is refused: its
        episodes are the test's.
    maneuvers : tuple of str
        Maneuvers.

    Raises
    ------
    irs_gym.validation.ParameterError
        If a condition does not draw random cars.
    """

    speeds: tuple[float, ...] = (2.0, 2.5, 3.0, 3.5, 4.0, 4.5)
    cars: int = 8
    conditions: tuple[str, ...] = ("as_built",)
    maneuvers: tuple[str, ...] = ("sine", "lane_change")

    def __post_init__(self) -> None:
        from train.evaluation.protocol import get_condition

        if not self.conditions:
            raise ParameterError("ValidationGrid.conditions must hold at least one condition")
        held_out = [c for c in self.conditions if not get_condition(c).in_distribution]
        if held_out:
            raise ParameterError(
                f"ValidationGrid.conditions: {held_out} are held-out test conditions; "
                "validate on the training distribution (e.g. 'as_built')"
            )
        fixed = [c for c in self.conditions if not get_condition(c).random_cars]
        if fixed:
            raise ParameterError(
                f"ValidationGrid.conditions: {fixed} have no random cars, so their "
                "validation episodes would be the test's own; use conditions that draw "
                "cars (e.g. 'as_built')"
            )


def choose_authority(
    scores: dict[float, dict[str, float]], tolerance: float = TOLERANCE
) -> tuple[float, dict[str, dict[str, Any]]]:
    """Pick the authority with the lowest mean score that is nowhere worse than authority 0.

    Parameters
    ----------
    scores : dict of float to dict of str to float
        Per candidate authority (0 among them: the base controller), its mean
        NRMSE [-] per validation cell.
    tolerance : float, optional
        How much worse than authority 0 a cell may be [NRMSE, -].

    Returns
    -------
    authority : float
        The choice (0 when no other candidate qualifies).
    candidates : dict
        Per candidate (``f"{authority:g}"``): ``cells``, ``mean`` and ``safe``.

    Raises
    ------
    ParameterError
        Without a candidate 0, or when a candidate lacks one of its cells.
    """
    if 0.0 not in scores:
        raise ParameterError("choose_authority needs the scores of authority 0 (the base)")
    base = scores[0.0]
    best, best_mean = 0.0, float(np.mean(list(base.values())))
    candidates: dict[str, dict[str, Any]] = {}
    for a, cells in sorted(scores.items()):
        if set(cells) != set(base):
            raise ParameterError(f"authority {a:g} was scored on other cells than authority 0")
        mean = float(np.mean(list(cells.values())))
        safe = all(cells[c] <= base[c] + tolerance for c in base)
        candidates[f"{a:g}"] = {"cells": dict(cells), "mean": mean, "safe": safe}
        if safe and mean < best_mean:
            best, best_mean = a, mean
    return best, candidates


def _maneuvers_of(run: Any, grid: ValidationGrid) -> tuple[str, ...]:
    # The grid's maneuvers the run can be evaluated on: a run that reads the
    # treadmill's entries only those of IRS/Treadmill-v1 (as irs-eval skips the rest).
    from train.evaluation.protocol import get_maneuver

    if not run.layout.treadmill:
        return grid.maneuvers
    kept = tuple(m for m in grid.maneuvers if get_maneuver(m).env_id == "IRS/Treadmill-v1")
    if not kept:
        raise ParameterError(
            f"the validation grid's maneuvers {list(grid.maneuvers)} have none on "
            "IRS/Treadmill-v1, the only env this run's policy can be evaluated on"
        )
    return kept


def select_authority(run_dir: str | Path, grid: ValidationGrid | None = None) -> dict[str, Any]:
    """Choose a residual run's authority schedule on the validation grid and record it.

    Parameters
    ----------
    run_dir : str or Path
        A residual run folder (trained).
    grid : ValidationGrid, optional
        The validation cells.

    Returns
    -------
    dict
        What ``residual_authority.json`` holds: ``schedule`` (speeds and
        gains), ``tolerance``, the grid, and per validation speed and
        candidate gain its mean NRMSE per cell and overall.
    """
    from train.evaluation.grid import run_cell
    from train.evaluation.learned import load_run
    from train.evaluation.policies import PolicySource
    from train.evaluation.protocol import VALIDATION_CAR_SEED
    from train.evaluation.rollout import episode_metrics
    from train.training.residual import ResidualPolicy

    grid = grid or ValidationGrid()
    run = load_run(run_dir)

    def side_by_side(env: Any) -> ResidualPolicy:
        # Every candidate gain on every car in one vector env: env i has gain
        # AUTHORITIES[i // cars] on car i % cars.
        full = run.policy_for(env, authority=1.0)
        gains = np.repeat(AUTHORITIES, env.num_envs // len(AUTHORITIES))
        return ResidualPolicy(full.correction, full.base, full.scale, env_gains=gains)

    source = PolicySource(
        label="validation",
        kind="learned",
        source=str(run_dir),
        env_kwargs=run.policy_env_kwargs,
        make=side_by_side,
    )
    runs: dict[tuple[float, float], dict[str, list[float]]] = {}
    maneuvers = _maneuvers_of(run, grid)
    for maneuver in maneuvers:
        for condition in grid.conditions:
            cars = grid.cars
            seeds = [VALIDATION_CAR_SEED + k for _ in AUTHORITIES for k in range(cars)]
            for speed in grid.speeds:
                traj = run_cell(source, maneuver, condition, speed, seeds)
                scores = [m["nrmse"] for m in episode_metrics(traj)]
                for i, gain in enumerate(np.repeat(AUTHORITIES, cars)):
                    by_cell = runs.setdefault((round(speed, 9), float(gain)), {})
                    by_cell.setdefault(f"{maneuver}/{condition}", []).append(float(scores[i]))
    gains, per_speed = [], {}
    for speed in grid.speeds:
        scores = {
            a: {cell: float(np.mean(v)) for cell, v in runs[(round(speed, 9), a)].items()}
            for a in AUTHORITIES
        }
        best, candidates = choose_authority(scores, TOLERANCE)
        gains.append(best)
        per_speed[f"{speed:g}"] = candidates
    schedule = AuthoritySchedule(tuple(grid.speeds), tuple(gains))
    record = {
        "schedule": schedule.as_dict(),
        "tolerance": TOLERANCE,
        "grid": {
            "speeds": list(grid.speeds),
            "cars": grid.cars,
            "conditions": list(grid.conditions),
            "maneuvers": list(maneuvers),
            "first_car_seed": VALIDATION_CAR_SEED,
        },
        "candidates": per_speed,
    }
    write_json(Path(run_dir) / AUTHORITY_FILE, record)
    return record
