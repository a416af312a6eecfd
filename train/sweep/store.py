"""The results store of ``irs-sweep``: one atomic record per cell in the output folder.

Layout of a sweep's output folder (a local path or a shared filesystem
every Ray node sees):

=============================  ================================================================
``sweep.yml``                  the resolved sweep spec of the last invocation
``cells/<cell>.json``          THE record of a cell: status (``ok``/``failed``), fingerprint,
                               attempts, errors, wall time, host, and its result (a training
                               record, or every table of an evaluation batch)
``attempts/<cell>/<k>.json``   one marker per attempt, written when the attempt starts
                               (``<k>`` = ``<invocation>-<attempt>``), its error added if it fails
``runs/<run>/``                the ``irs-train`` run folders of the training cells
``runs/.partial/``             run folders being written (moved into ``runs/`` when complete)
``cells.csv``                  one row per cell of the sweep (written at the end)
``.lock``                      held (``flock``) by the running ``irs-sweep``
=============================  ================================================================

Every file is written to a temporary name in the same folder and renamed over
its final name (:func:`train.common.files.atomic_write_text`, ``os.replace``), and a run folder is
built under ``runs/.partial/`` and renamed into ``runs/`` when training ends:
a reader (or a sweep started after a crash) sees a complete file or none. A
cell is finished when its record says ``ok`` with the fingerprint of the
cell's current configuration; everything else is run again.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import json
import os
import shutil
import socket
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from train.common.files import atomic_write_text
from train.common.lock import folder_lock
from train.common.versions import PROJECT_ROOT

__all__ = [
    "CELLS_DIR",
    "PARTIAL_DIR",
    "RUNS_DIR",
    "SweepStore",
    "atomic_write_json",
    "dumps",
    "host",
    "now",
]

CELLS_DIR = "cells"
ATTEMPTS_DIR = "attempts"
RUNS_DIR = "runs"
PARTIAL_DIR = ".partial"


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, tuple | set | frozenset):
        return list(value)
    raise TypeError(f"cannot store {type(value).__name__} {value!r} in a sweep record")


def dumps(data: Any) -> str:
    """Serialize a record as JSON; floats round-trip exactly, NaN stays NaN.

    Parameters
    ----------
    data : object
        Dicts, lists, strings, numbers (NumPy scalars included), bools, None.

    Returns
    -------
    str
        The JSON text (``NaN``/``Infinity`` allowed, as Python's :mod:`json` reads them).
    """
    return json.dumps(data, default=_json_default, allow_nan=True) + "\n"


def atomic_write_json(path: str | Path, data: Any) -> Path:
    """:func:`atomic_write_text` of :func:`dumps` ``(data)``."""
    return atomic_write_text(path, dumps(data))


def host() -> str:
    """Return the host name of this machine."""
    return socket.gethostname()


class SweepStore:
    """The output folder of a sweep: cell records, attempt markers, run folders.

    Parameters
    ----------
    root : str or Path
        Output folder (made absolute: Ray workers run in other folders).

    Notes
    -----
    Workers write the records of the cells they finish; the driver writes the
    record of a cell that failed on every attempt. One file per cell, so a
    cell has exactly one record however often the sweep is restarted.
    """

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root).expanduser().resolve()

    # ------------------------------------------------------------- paths

    def record_path(self, cell_id: str) -> Path:
        """Path of a cell's record."""
        return self.root / CELLS_DIR / f"{cell_id}.json"

    def attempt_dir(self, cell_id: str) -> Path:
        """Folder of a cell's attempt markers."""
        return self.root / ATTEMPTS_DIR / cell_id

    def run_dir(self, name: str) -> Path:
        """Return the final path of a training cell's run folder."""
        return self.root / RUNS_DIR / name

    def partial_dir(self, name: str, token: str) -> Path:
        """Path where a training attempt builds its run folder."""
        return self.root / RUNS_DIR / PARTIAL_DIR / f"{name}.{token}"

    # ----------------------------------------------------------- records

    def read_record(self, cell_id: str) -> dict[str, Any] | None:
        """Return a cell's record, or None if it has none (or an unreadable one)."""
        path = self.record_path(cell_id)
        try:
            data = json.loads(path.read_text())
        except (OSError, ValueError):
            return None
        return data if isinstance(data, dict) and data.get("cell") == cell_id else None

    def write_record(self, record: dict[str, Any]) -> Path:
        """Write a cell's record atomically (``record["cell"]`` names the cell)."""
        return atomic_write_json(self.record_path(str(record["cell"])), record)

    def finished_record(self, cell_id: str, fingerprint: str) -> dict[str, Any] | None:
        """Return the cell's record if it is ``ok`` and made with this fingerprint, else None."""
        record = self.read_record(cell_id)
        if record and record.get("status") == "ok" and record.get("fingerprint") == fingerprint:
            return record
        return None

    def is_finished(self, cell_id: str, fingerprint: str) -> bool:
        """Whether the cell has an ``ok`` record made with this fingerprint."""
        return self.finished_record(cell_id, fingerprint) is not None

    # ---------------------------------------------------------- attempts

    def start_attempt(self, cell_id: str, invocation: str, attempt: int) -> Path:
        """Write the marker of an attempt that starts now (host, process, project code folder)."""
        path = self.attempt_dir(cell_id) / f"{invocation}-{attempt}.json"
        atomic_write_json(
            path,
            {
                "cell": cell_id,
                "invocation": invocation,
                "attempt": attempt,
                "host": host(),
                "pid": os.getpid(),
                "code": str(PROJECT_ROOT),
                "started": now(),
            },
        )
        return path

    def attempt_started(self, cell_id: str, invocation: str, attempt: int) -> bool:
        """Whether that attempt's marker exists (the cell is running or ran)."""
        return (self.attempt_dir(cell_id) / f"{invocation}-{attempt}.json").is_file()

    def fail_attempt(self, cell_id: str, invocation: str, attempt: int, error: str) -> None:
        """Add an error to an attempt's marker."""
        path = self.attempt_dir(cell_id) / f"{invocation}-{attempt}.json"
        try:
            data = json.loads(path.read_text())
        except (OSError, ValueError):
            data = {"cell": cell_id, "invocation": invocation, "attempt": attempt}
        data.update({"error": error, "failed": now()})
        atomic_write_json(path, data)

    def attempts(self, cell_id: str) -> list[dict[str, Any]]:
        """Every attempt marker of a cell, oldest first."""
        folder = self.attempt_dir(cell_id)
        out = []
        for path in sorted(folder.glob("*.json")) if folder.is_dir() else ():
            with contextlib.suppress(OSError, ValueError):
                out.append(json.loads(path.read_text()))
        return sorted(out, key=lambda a: (str(a.get("started", "")), a.get("attempt", 0)))

    # ------------------------------------------------------ run folders

    def commit_run(self, partial: Path, name: str) -> Path:
        """Move a complete run folder from ``runs/.partial/`` to ``runs/<name>``.

        A folder already at the destination (left by an attempt that ended
        before its record was written, or by a cell whose configuration
        changed) is removed first.

        Parameters
        ----------
        partial : Path
            The complete run folder.
        name : str
            Its final name.

        Returns
        -------
        Path
            The final run folder.
        """
        final = self.run_dir(name)
        if final.exists():
            shutil.rmtree(final)
        os.replace(partial, final)
        return final

    def clean_partial(self, keep_token: str | None = None) -> int:
        """Remove run folders that attempts left half-written (not ``keep_token``'s).

        Returns
        -------
        int
            Number of folders removed.
        """
        folder = self.root / RUNS_DIR / PARTIAL_DIR
        n = 0
        for path in folder.iterdir() if folder.is_dir() else ():
            if keep_token is not None and path.name.endswith(f".{keep_token}"):
                continue
            shutil.rmtree(path, ignore_errors=True)
            n += 1
        return n

    # --------------------------------------------------------------- lock

    @contextlib.contextmanager
    def lock(self) -> Iterator[None]:
        """Hold the folder's lock: one ``irs-sweep`` at a time per output folder.

        Raises
        ------
        ParameterError
            If another process holds it (:func:`train.common.lock.folder_lock`).
        """
        self.root.mkdir(parents=True, exist_ok=True)
        root = str(self.root)
        with folder_lock(
            self.root,
            lambda holder: (
                f"output folder {root!r} is in use by another irs-sweep ({holder}); "
                "wait for it or pick another --out"
            ),
        ):
            yield


def now() -> str:
    """Local time, ISO 8601 with milliseconds."""
    return _dt.datetime.now().isoformat(timespec="milliseconds")
