"""The residual's authority, chosen on validation cars after training.

A residual policy (:mod:`train.training.residual`) adds ``authority * scale *
correction`` to its base controller. After a residual run trains,
:func:`select_authority` evaluates the run with each authority of
:data:`AUTHORITIES` on a validation grid (the training distribution: the
nominal car and as-built cars, at the ends and the middle of the training
speed range, on the paper's sine; cars from
:data:`~train.evaluation.protocol.VALIDATION_CAR_SEED` on, which no training
run and no test uses) and keeps the authority with the lowest mean NRMSE
among those that are not worse than the base (authority 0) on any validation
cell by more than :data:`TOLERANCE`. Authority 0 always qualifies, so the
residual can fall back to exactly its base. The choice, with every candidate's
validation scores, is written to ``residual_authority.json`` in the run folder;
:class:`~train.evaluation.learned.LoadedRun` applies it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from irs_gym.validation import ParameterError
from train.common.files import write_json
from train.training.residual import AUTHORITY_FILE

__all__ = ["AUTHORITIES", "TOLERANCE", "ValidationGrid", "choose_authority", "select_authority"]

AUTHORITIES: tuple[float, ...] = (0.0, 0.125, 0.25, 0.5, 1.0)
"""Candidate authorities (gains on the learned correction)."""

TOLERANCE = 1e-4
"""How much worse than the base [NRMSE, -] a validation cell may get (0.01 % points)."""


@dataclass(frozen=True)
class ValidationGrid:
    """The validation cells of the authority choice.

    Parameters
    ----------
    speeds : tuple of float
        Speeds [m/s] (the training range's ends and middle).
    cars : int
        As-built validation cars per cell.
    conditions : tuple of str
        In-distribution plant conditions.
    maneuver : str
        Maneuver.
    """

    speeds: tuple[float, ...] = (2.0, 3.0, 4.5)
    cars: int = 8
    conditions: tuple[str, ...] = ("nominal", "as_built")
    maneuver: str = "sine"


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


def select_authority(run_dir: str | Path, grid: ValidationGrid | None = None) -> dict[str, Any]:
    """Choose a residual run's authority on the validation grid and record it.

    Parameters
    ----------
    run_dir : str or Path
        A residual run folder (trained).
    grid : ValidationGrid, optional
        The validation cells.

    Returns
    -------
    dict
        What ``residual_authority.json`` holds: ``authority``, ``tolerance``,
        the grid, and per candidate its mean NRMSE per cell and overall.
    """
    from train.evaluation.grid import EvalSettings, evaluate_grid
    from train.evaluation.learned import load_run
    from train.evaluation.policies import PolicySource
    from train.evaluation.protocol import VALIDATION_CAR_SEED

    grid = grid or ValidationGrid()
    run = load_run(run_dir)
    settings = EvalSettings(
        speeds=grid.speeds,
        maneuvers=(grid.maneuver,),
        conditions=grid.conditions,
        seeds=grid.cars,
        seed=VALIDATION_CAR_SEED,
        trace_speeds=(),
        frequency=False,
    )
    sources = [
        PolicySource(
            label=f"authority_{a:g}",
            kind="learned",
            source=str(run_dir),
            env_kwargs=run.policy_env_kwargs,
            make=lambda env, a=a: run.policy_for(env, authority=a),
        )
        for a in AUTHORITIES
    ]
    result = evaluate_grid(sources, settings, progress=False)
    cells: dict[str, dict[str, list[float]]] = {}
    for row in result.rows:
        cell = f"{row['condition']}@{row['speed']:g}"
        cells.setdefault(row["policy"], {}).setdefault(cell, []).append(float(row["nrmse"]))
    scores = {
        label: {cell: float(np.mean(v)) for cell, v in by_cell.items()}
        for label, by_cell in cells.items()
    }
    best, candidates = choose_authority(
        {a: scores[f"authority_{a:g}"] for a in AUTHORITIES}, TOLERANCE
    )
    record = {
        "authority": best,
        "tolerance": TOLERANCE,
        "grid": {
            "speeds": list(grid.speeds),
            "cars": grid.cars,
            "conditions": list(grid.conditions),
            "maneuver": grid.maneuver,
            "first_car_seed": VALIDATION_CAR_SEED,
        },
        "candidates": candidates,
    }
    write_json(Path(run_dir) / AUTHORITY_FILE, record)
    return record
