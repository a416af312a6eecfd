"""The output folder of an evaluation: ``metrics.csv`` and the other tables.

:func:`write_results` writes an :class:`~train.evaluation.grid.EvaluationResult`;
:func:`run_evaluation` resolves the policies, runs the grid and writes it, all
from Python (``irs-eval`` is :mod:`train.commands.evaluate`).

Output folder
-------------
``metrics.csv`` / ``metrics.json``
    One row per (policy, maneuver, condition, speed, seed): the id columns
    below, then the metrics of :data:`train.evaluation.rollout.METRICS`. The JSON file
    holds ``columns`` (name -> description), ``settings``, ``versions``,
    ``policies`` and ``rows``.
``frequency.csv``
    One row per (policy, condition, speed, seed): the closed-loop frequency
    score of :mod:`train.evaluation.frequency` (gain and phase errors against the
    reference model at 0.5, 1, 2 Hz, -3 dB bandwidths).
``frequency_response.csv``
    The measured responses themselves: policy, condition, speed, seed,
    ``frequency_hz``, ``gain_db``, ``phase_deg``, ``reference_gain_db``,
    ``reference_phase_deg``.
``traces.csv``
    Time series at the trace speeds (default 3.0 and 3.5 m/s), first seed:
    policy, maneuver, condition, speed, seed, ``time`` [s], ``yaw_rate``,
    ``yaw_rate_ref`` [rad/s], ``front_cmd``, ``rear_cmd`` [V].
``cars.csv``
    The random cars: condition, seed and, per chassis and servo parameter
    and the delay, its factor over the nominal value.

Id columns of ``metrics.csv``:

=================  ==================================================================
``policy``         label (baseline name, run folder name, or the LABEL of LABEL=PATH)
``kind``           ``baseline`` or ``learned``
``source``         baseline name or run folder path
``maneuver``       maneuver name
``env_id``         env the maneuver runs on
``condition``      ``nominal``, ``as_built`` or ``as_built_ood``
``speed``          forward speed [m/s]
``design_speed``   whether ``speed`` is the design speed (3.0 m/s)
``seed``           episode seed (the car's seed in a random-car condition)
=================  ==================================================================
"""

from __future__ import annotations

import csv
import dataclasses
import math
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from train.common.files import write_json
from train.common.versions import versions
from train.evaluation.frequency import FREQUENCY_COLUMNS
from train.evaluation.grid import CHECK_SPEEDS, EvalSettings, EvaluationResult, evaluate_grid
from train.evaluation.policies import resolve_policies
from train.evaluation.protocol import (
    CONDITIONS,
    DEFAULT_MANEUVERS,
    DEFAULT_SPEEDS,
    get_condition,
    get_maneuver,
)
from train.evaluation.rollout import METRICS

__all__ = [
    "COLUMNS",
    "FREQUENCY_ID_COLUMNS",
    "ID_COLUMNS",
    "RESPONSE_COLUMNS",
    "TRACE_COLUMNS",
    "run_evaluation",
    "write_csv",
    "write_results",
]

ID_COLUMNS: dict[str, str] = {
    "policy": "controller label",
    "kind": "baseline, oracle (reads the true car) or learned",
    "source": "baseline name or run folder",
    "maneuver": "maneuver name",
    "env_id": "env the maneuver runs on",
    "condition": "plant condition: nominal, as_built or as_built_ood",
    "speed": "forward speed [m/s]",
    "design_speed": "whether the speed is the design speed 3.0 m/s [bool]",
    "seed": "episode seed; in a random-car condition also the car's seed [-]",
}
"""Id columns of ``metrics.csv``."""

COLUMNS: dict[str, str] = {**ID_COLUMNS, **METRICS}
"""Every column of ``metrics.csv``, in order, with its description."""

FREQUENCY_ID_COLUMNS = ("policy", "kind", "condition", "speed", "design_speed", "seed")
"""Id columns of ``frequency.csv``."""

TRACE_COLUMNS = (
    "policy", "maneuver", "condition", "speed", "seed",
    "time", "yaw_rate", "yaw_rate_ref", "front_cmd", "rear_cmd",
)  # fmt: skip
"""Columns of ``traces.csv``."""

RESPONSE_COLUMNS = (
    "policy", "condition", "speed", "seed", "frequency_hz",
    "gain_db", "phase_deg", "reference_gain_db", "reference_phase_deg",
)  # fmt: skip
"""Columns of ``frequency_response.csv``."""


def _csv_value(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return ""
    return value


def write_csv(path: str | Path, rows: Iterable[dict[str, Any]], columns: Sequence[str]) -> None:
    """Write rows as CSV with the given column order (NaN as an empty field).

    Parameters
    ----------
    path : str or Path
        File.
    rows : iterable of dict
        Rows.
    columns : sequence of str
        Column order (every row must have these keys).
    """
    with Path(path).open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(columns), extrasaction="raise")
        writer.writeheader()
        for row in rows:
            writer.writerow({k: _csv_value(row[k]) for k in columns})


def _json_value(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def write_results(result: EvaluationResult, out: str | Path) -> Path:
    """Write the files of the output folder (see the module docs).

    Parameters
    ----------
    result : EvaluationResult
        The tables.
    out : str or Path
        Output folder (created).

    Returns
    -------
    Path
        The folder.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_csv(out / "metrics.csv", result.rows, list(COLUMNS))
    freq_columns = [*FREQUENCY_ID_COLUMNS, *FREQUENCY_COLUMNS]
    write_csv(out / "frequency.csv", result.frequency, freq_columns)
    write_csv(out / "frequency_response.csv", result.responses, RESPONSE_COLUMNS)
    write_csv(out / "traces.csv", result.traces, TRACE_COLUMNS)
    from irs_gym.envs.randomization import Randomization

    car_columns = ["condition", "seed", *Randomization.FIELDS]
    write_csv(out / "cars.csv", result.cars, car_columns)
    settings = dataclasses.asdict(result.settings)
    settings["maneuver_descriptions"] = {
        m: get_maneuver(m).description for m in result.settings.maneuvers
    }
    settings["condition_descriptions"] = {
        c: get_condition(c).description for c in result.settings.conditions
    }
    settings["wall_s"] = round(result.wall_s, 2)
    write_json(
        out / "metrics.json",
        {
            "columns": COLUMNS,
            "frequency_columns": {**dict.fromkeys(FREQUENCY_ID_COLUMNS, ""), **FREQUENCY_COLUMNS},
            "settings": settings,
            "versions": versions(),
            "policies": result.policies,
            "skipped": result.skipped,
            "rows": [{k: _json_value(v) for k, v in row.items()} for row in result.rows],
            "frequency": [{k: _json_value(v) for k, v in row.items()} for row in result.frequency],
        },
    )
    return out


def run_evaluation(
    policies: Sequence[str],
    speeds: Sequence[float] = DEFAULT_SPEEDS,
    maneuvers: Sequence[str] = DEFAULT_MANEUVERS,
    conditions: Sequence[str] = tuple(CONDITIONS),
    seeds: int = EvalSettings.seeds,
    seed: int = EvalSettings.seed,
    out: str | Path | None = None,
    *,
    trace_speeds: Sequence[float] = CHECK_SPEEDS,
    frequency: bool = True,
    frequency_speeds: Sequence[float] = CHECK_SPEEDS,
    progress: bool = True,
    device: str = "cpu",
) -> list[dict[str, Any]]:
    """Evaluate policies (baseline names or run folders) and write the output folder.

    Parameters
    ----------
    policies : sequence of str
        Baseline names, run folders or ``LABEL=...`` items.
    speeds : sequence of float, optional
        Speed grid [m/s]; default 2.0 to 4.5 in 0.25 steps.
    maneuvers : sequence of str, optional
        Maneuver names.
    conditions : sequence of str, optional
        Plant conditions.
    seeds : int, optional
        Cars per cell of a random-car condition (the nominal car is one).
    seed : int, optional
        First car seed; default the test cars
        (:data:`~train.evaluation.protocol.TEST_CAR_SEED`), which no training
        run uses.
    out : str or Path, optional
        Output folder; None: nothing is written.
    trace_speeds : sequence of float, optional
        Speeds whose time series are kept.
    frequency : bool, optional
        Measure the frequency score.
    frequency_speeds : sequence of float, optional
        Speeds of the frequency score.
    progress : bool, optional
        Show a progress bar.
    device : str, optional
        Torch device.

    Returns
    -------
    list of dict
        The ``metrics.csv`` rows.
    """
    settings = EvalSettings(
        speeds=tuple(speeds),
        maneuvers=tuple(maneuvers),
        conditions=tuple(conditions),
        seeds=seeds,
        seed=seed,
        trace_speeds=tuple(trace_speeds),
        frequency=frequency,
        frequency_speeds=tuple(frequency_speeds),
    )
    sources = resolve_policies(policies, device=device)
    result = evaluate_grid(sources, settings, progress=progress)
    if out is not None:
        write_results(result, out)
    return result.rows
