"""The end of a sweep: ``cells.csv``, the ``irs-eval`` tables, ``bench.json`` and the report.

:func:`write_sweep_report` reads the finished cells' records from the store
(:mod:`train.sweep.store`), merges their evaluation tables into one
:class:`~train.evaluation.grid.EvaluationResult`, writes it with
:func:`train.evaluation.results.write_results`, writes ``bench.json`` (the command, the
spec, the training records, the report groups ``label -> algorithm/condition``,
the wall time per kind of cell) and calls :func:`train.report.build.build_report`,
the builder ``irs-bench`` uses: each learned group is the mean over its
training seeds with a 95 % t-interval. ``cells.csv`` has one row per cell.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from train.common.files import atomic_write_text
from train.sweep.cells import EVAL, TRAIN, Cell, evaluation_settings
from train.sweep.spec import SweepSpec
from train.sweep.store import SweepStore

__all__ = ["CELL_COLUMNS", "cell_rows", "write_cells_csv", "write_sweep_report"]

CELL_COLUMNS: dict[str, str] = {
    "cell": "cell id",
    "kind": "train or eval",
    "label": "policy label (learned: algorithm/condition/seed)",
    "status": "ok, failed, blocked (a cell it needs failed) or pending (not run yet)",
    "attempts": "attempts of the invocation that recorded it [-]",
    "wall_s": "wall time of the successful attempt [s]",
    "num_cpus": "CPUs the cell asks for [-]",
    "num_gpus": "GPUs the cell asks for [-]",
    "device": "torch device it ran on",
    "host": "machine it ran on",
    "invocation": "irs-sweep invocation that recorded it",
    "error": "last error of a failed cell, or why a blocked cell was skipped (one line)",
}
"""Columns of ``cells.csv``."""


def cell_rows(
    cells: Sequence[Cell], store: SweepStore, status_: Mapping[str, str]
) -> list[dict[str, Any]]:
    """Return the ``cells.csv`` rows (:data:`CELL_COLUMNS`), one per cell.

    Parameters
    ----------
    cells : sequence of Cell
        The sweep's cells.
    store : SweepStore
        Its output folder.
    status_ : mapping
        Cell id -> status of this invocation (may be empty: the records decide).

    Returns
    -------
    list of dict
        A cell is ``ok`` or ``failed`` when its record says so with its current
        fingerprint; ``blocked`` when this invocation skipped it, or its record
        says it was skipped and a cell it needs still failed (as a report of
        the records alone, ``--report-only``, sees it); else ``pending``.
    """
    records = {cell.id: store.read_record(cell.id) or {} for cell in cells}
    fingerprints = {cell.id: cell.fingerprint for cell in cells}

    def failed(cell_id: str) -> bool:
        record = records.get(cell_id, {})
        current = record.get("fingerprint") == fingerprints.get(cell_id)
        return current and record.get("status") == "failed"

    rows = []
    for cell in cells:
        record = records[cell.id]
        current = record.get("fingerprint") == cell.fingerprint
        state = status_.get(cell.id)
        if current and record.get("status") == "ok":
            state = "ok"
        elif state != "blocked":
            skipped = current and record.get("status") == "skipped"
            if failed(cell.id):
                state = "failed"
            elif skipped and any(failed(d) for d in cell.depends):
                state = "blocked"
            else:
                state = "pending"
        rows.append(
            {
                "cell": cell.id,
                "kind": cell.kind,
                "label": cell.label,
                "status": state,
                "attempts": record.get("attempts", record.get("attempt", "")) if current else "",
                "wall_s": round(record["wall_s"], 2) if current and "wall_s" in record else "",
                "num_cpus": cell.resources.num_cpus,
                "num_gpus": cell.resources.num_gpus,
                "device": record.get("device", "") if current else "",
                "host": record.get("host", "") if current else "",
                "invocation": record.get("invocation", "") if current else "",
                "error": (record.get("error") or "")
                if current and state in ("failed", "blocked")
                else "",
            }
        )
    return rows


def write_cells_csv(path: Path, rows: Sequence[Mapping[str, Any]]) -> None:
    """Write :func:`cell_rows` as CSV, atomically."""
    import csv
    import io

    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(CELL_COLUMNS))
    writer.writeheader()
    writer.writerows(rows)
    atomic_write_text(path, buffer.getvalue())


def _collect(
    cells: Sequence[Cell], store: SweepStore
) -> tuple[Any, list[dict[str, Any]], dict[str, str]]:
    # The finished cells' tables merged as one EvaluationResult, the training
    # records, and the report groups (label -> algorithm/condition).
    from train.evaluation.grid import EvaluationResult

    rows: list[dict[str, Any]] = []
    tables: dict[str, list[dict[str, Any]]] = {"frequency": [], "responses": [], "traces": []}
    cars: list[dict[str, Any]] = []
    policies: list[dict[str, Any]] = []
    skipped: list[str] = []
    training: list[dict[str, Any]] = []
    groups: dict[str, str] = {}
    wall = 0.0
    settings = None
    for cell in cells:
        record = store.finished_record(cell.id, cell.fingerprint)
        if record is None:
            continue
        result = record["result"]
        if cell.kind == TRAIN:
            training.append(result)
            continue
        if cell.kind != EVAL:
            continue
        settings = settings or evaluation_settings(cell.payload["settings"])
        rows += result["rows"]
        for key, values in tables.items():
            values += result[key]
        cars = cars or result["cars"]
        policies += result["policies"]
        skipped += result.get("skipped", [])
        wall += float(result["wall_s"])
        if cell.group is not None:
            groups[cell.label] = cell.group
    if settings is None:
        return None, training, groups
    merged = EvaluationResult(
        rows=rows,
        frequency=tables["frequency"],
        responses=tables["responses"],
        traces=tables["traces"],
        cars=cars,
        settings=settings,
        policies=policies,
        wall_s=wall,
        skipped=skipped,
    )
    return merged, training, groups


def _timings(cells: Sequence[Cell], store: SweepStore) -> dict[str, Any]:
    # Wall time per cell kind (and per algorithm for training): mean, min, max [s].
    per: dict[str, list[float]] = {}
    for cell in cells:
        record = store.finished_record(cell.id, cell.fingerprint)
        if record is None:
            continue
        if cell.kind == TRAIN:
            key = f"train {cell.meta.get('algorithm')}"
        elif cell.kind != EVAL:
            key = cell.kind
        else:
            key = "eval baseline" if cell.run is None else "eval learned"
        per.setdefault(key, []).append(float(record["wall_s"]))
    return {
        k: {
            "cells": len(v),
            "mean_s": round(sum(v) / len(v), 1),
            "min_s": round(min(v), 1),
            "max_s": round(max(v), 1),
        }
        for k, v in sorted(per.items())
    }


def _invocations(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    # The invocations whose cells the results hold (a re-run reuses finished
    # cells): each one's id, the cells it ran and their wall time together [s].
    out: dict[str, dict[str, Any]] = {}
    for r in rows:
        if r["status"] == "ok" and r.get("invocation"):
            entry = out.setdefault(r["invocation"], {"invocation": r["invocation"], "cells": 0,
                                                     "cells_wall_s": 0.0})  # fmt: skip
            entry["cells"] += 1
            entry["cells_wall_s"] = round(entry["cells_wall_s"] + float(r["wall_s"] or 0.0), 1)
    return [out[k] for k in sorted(out)]


def write_sweep_report(
    spec: SweepSpec,
    cells: Sequence[Cell],
    store: SweepStore,
    status_: Mapping[str, str],
    *,
    title: str | None = None,
    command: str = "irs-sweep",
    backend: str = "",
    wall_s: float = math.nan,
    ran: int | None = None,
    cells_without_results: bool = True,
) -> Path | None:
    """Write ``cells.csv``, the ``irs-eval`` tables, ``bench.json`` and the report.

    Parameters
    ----------
    spec : SweepSpec
        The sweep.
    cells : sequence of Cell
        Its cells.
    store : SweepStore
        Its output folder.
    status_ : mapping
        Cell id -> status of this invocation (``ok``, ``done``, ``failed``, ``blocked``...).
    title : str, optional
        Report title.
    command : str, optional
        The command line, for the report.
    backend : str, optional
        Where the cells ran, for the report.
    wall_s : float, optional
        Wall time of the invocation [s].
    ran : int, optional
        Cells this invocation ran (None: not known, as for ``--report-only``).
    cells_without_results : bool, optional
        Write ``cells.csv`` even when no evaluation has finished (a run's
        account of its cells); False writes nothing then (``--report-only``
        leaves the folder as it was).

    Returns
    -------
    Path or None
        ``report.md``; None when no evaluation cell has finished (``cells.csv`` is still written).
    """
    from train.common.files import write_json
    from train.evaluation.results import write_results
    from train.report.build import build_report

    rows = cell_rows(cells, store, status_)
    result, training, groups = _collect(cells, store)
    if result is None or not result.rows:
        if cells_without_results:
            write_cells_csv(store.root / "cells.csv", rows)
        return None
    write_cells_csv(store.root / "cells.csv", rows)
    write_results(result, store.root)
    failed = [r["cell"] for r in rows if r["status"] == "failed"]
    blocked = [r["cell"] for r in rows if r["status"] == "blocked"]
    pending = [r["cell"] for r in rows if r["status"] == "pending"]
    bench = {
        "command": command,
        "mode": "sweep",
        "config": spec.to_dict(),
        "training": training,
        "groups": groups,
        "timings_s": {"total_s": round(wall_s, 1)} if math.isfinite(wall_s) else {},
        "sweep": {
            "backend": backend,
            "cells": len(cells),
            "finished": sum(1 for r in rows if r["status"] == "ok"),
            "failed": failed,
            "blocked": blocked,
            "pending": pending,
            "wall_per_cell_s": _timings(cells, store),
            "invocations": _invocations(rows),
            "ran": ran,
            "notes": list(spec.notes),
        },
    }
    write_json(store.root / "bench.json", bench)
    if title is None:
        title = f"irs-gym benchmark sweep `{spec.name}`"
    missing = len(failed) + len(blocked) + len(pending)
    if missing:
        title += f" (incomplete: {missing} of {len(cells)} cells missing, see cells.csv)"
    return build_report(store.root, title=title)
