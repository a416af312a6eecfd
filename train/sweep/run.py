"""Running a sweep: the benchmark grid as independent cells, on Ray or here.

How it runs
-----------
The spec (:mod:`train.sweep.spec`, :mod:`train.sweep.load`) is validated
first: a bad spec exits with status 2 and one line before any cell starts. It is expanded into cells
(:mod:`train.sweep.cells`): one training run per algorithm x training
condition x seed, one evaluation batch (the whole evaluation grid) per trained
run, which waits for its training cell, and one per scripted baseline. The
cells run as Ray tasks with their declared resources
(:mod:`train.sweep.backends`, scheduled by
:mod:`train.sweep.schedule`), or one after another in this process when Ray
is not installed (``irs-gym[sweep]``) or ``--backend local`` is given, or
in a pool of ``--num-cpus`` worker processes on this machine (``--backend
pool``, what ``irs-bench`` uses: a cell takes as many processes as the CPUs
it asks for).

Every cell writes its run folder and its record atomically into the output
folder (:mod:`train.sweep.store`). Running the same command again skips the
finished cells and runs the rest: cells that failed, cells a killed sweep did
not finish, cells whose settings changed (and the cells that depend on them).
A cell that raises is tried ``1 + max_retries`` times, then recorded as failed
with its error; the other cells go on, and the cells that need it are
skipped. A progress bar counts running, queued, finished and failed cells.

At the end the output folder holds, beside ``cells/`` and ``runs/``, what
``irs-bench`` writes: the ``irs-eval`` tables (``metrics.csv`` ...),
``bench.json`` and the report (``report.md``, ``report.html``, ``figures/``),
each learned algorithm x training condition as the mean over its training
seeds with a 95 % t-interval; and ``cells.csv``, one row per cell (status,
attempts, wall time, host, error). The exit status is 0 when every cell
finished, 1 when some failed.

:func:`run_sweep` does it all from Python; ``irs-sweep`` is
:mod:`train.commands.sweep`, and :func:`train.bench.run.spec_from_bench` turns an
``irs-bench`` configuration into a spec (``irs-bench --full`` on this engine).
"""

from __future__ import annotations

import datetime as _dt
import time
import uuid
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from irs_gym.validation import ParameterError
from train.common.cli import check_count, status
from train.common.files import atomic_write_text
from train.sweep.backends import CODE_MODES, LocalBackend, PoolBackend, RayBackend, ray_available
from train.sweep.cells import TRAIN, Cell, expand_cells
from train.sweep.load import load_spec
from train.sweep.report import cell_rows, write_cells_csv, write_sweep_report
from train.sweep.schedule import Progress, schedule
from train.sweep.spec import MAX_CELL_RESOURCES, SweepSpec
from train.sweep.store import SweepStore

__all__ = [
    "BACKENDS",
    "DEFAULT_OUT_DIR",
    "BackendOptions",
    "SweepOutcome",
    "run_cells",
    "run_sweep",
]

BACKENDS = ("auto", "ray", "local", "pool")
"""``--backend`` choices: Ray when installed, Ray, in this process, or a local process pool."""

DEFAULT_OUT_DIR = Path("runs") / "sweeps"
"""Parent of the default output folders (``runs/sweeps/<spec name>``)."""


@dataclass
class SweepOutcome:
    """What a sweep did.

    Attributes
    ----------
    out : Path
        Output folder.
    cells : list of Cell
        Every cell of the sweep.
    status : dict
        Cell id -> ``"ok"`` (finished now), ``"done"`` (finished before),
        ``"failed"``, ``"blocked"`` (a cell it needs failed).
    ran : list of str
        Cells this invocation ran to success.
    report : Path or None
        ``report.md``, or None (no evaluation finished, or no report asked).
    backend : str
        Where the cells ran.
    wall_s : float
        Wall time [s].
    notes : list of str
        What the sweep told the user on the way.
    """

    out: Path
    cells: list[Cell]
    status: dict[str, str]
    ran: list[str] = field(default_factory=list)
    report: Path | None = None
    backend: str = ""
    wall_s: float = 0.0
    notes: list[str] = field(default_factory=list)

    @property
    def failed(self) -> list[str]:
        """Cells that failed on every attempt."""
        return [c for c, s in self.status.items() if s == "failed"]

    @property
    def blocked(self) -> list[str]:
        """Cells not run because a cell they need failed."""
        return [c for c, s in self.status.items() if s == "blocked"]

    @property
    def complete(self) -> bool:
        """Whether every cell has finished."""
        return all(s in ("ok", "done") for s in self.status.values())


def _invocation_id() -> str:
    return f"{_dt.datetime.now():%Y%m%d-%H%M%S}-{uuid.uuid4().hex[:6]}"


@dataclass(frozen=True)
class BackendOptions:
    """Where the cells of a sweep run (see :func:`run_sweep` for the fields)."""

    backend: str = "auto"
    address: str | None = None
    num_cpus: int | None = None
    num_gpus: int | None = None
    code: str = "auto"
    log_to_driver: bool = False

    def check(self) -> None:
        """Refuse impossible choices (Ray asked for but not installed...) with one line."""
        if self.backend not in BACKENDS:
            raise ParameterError(f"backend must be one of {list(BACKENDS)}, got {self.backend!r}")
        if self.code not in CODE_MODES:
            raise ParameterError(f"code must be one of {list(CODE_MODES)}, got {self.code!r}")
        for name, low in (("num_cpus", 1), ("num_gpus", 0)):
            value = getattr(self, name)
            if value is not None:
                check_count(value, f"--{name.replace('_', '-')}", MAX_CELL_RESOURCES, low)
        if self.backend == "ray" and not ray_available():
            raise ParameterError("--backend ray needs Ray: pip install 'irs-gym[sweep]'")
        if self.address is not None and (
            self.backend == "local" or (self.backend == "auto" and not ray_available())
        ):
            raise ParameterError(
                f"--address {self.address} needs Ray (pip install 'irs-gym[sweep]') and "
                "--backend ray/auto"
            )

    def make(self, store: SweepStore, invocation: str) -> tuple[Any, str | None]:
        """Start the backend; returns it and a note for the user (or None)."""
        if self.backend == "pool":
            import os

            jobs = self.num_cpus if self.num_cpus is not None else os.cpu_count() or 1
            return PoolBackend(str(store.root), invocation, jobs), None
        if self.backend == "local" or (self.backend == "auto" and not ray_available()):
            note = (
                "--backend local: running the cells one after another in this process"
                if self.backend == "local"
                else "Ray is not installed (pip install 'irs-gym[sweep]'): running the cells "
                "one after another in this process"
            )
            return LocalBackend(str(store.root), invocation), note
        runner = RayBackend(
            str(store.root),
            invocation,
            address=self.address,
            num_cpus=self.num_cpus,
            num_gpus=self.num_gpus,
            code=self.code,
            log_to_driver=self.log_to_driver,
        )
        return runner, None


def run_sweep(
    spec: str | Path | Mapping[str, Any] | SweepSpec | None = None,
    out: str | Path | None = None,
    *,
    backend: str = "auto",
    address: str | None = None,
    num_cpus: int | None = None,
    num_gpus: int | None = None,
    code: str = "auto",
    force: bool = False,
    progress: bool = True,
    report: bool = True,
    verbose: bool = True,
    title: str | None = None,
    command: str = "irs-sweep",
    log_to_driver: bool = False,
) -> SweepOutcome:
    """Run a sweep to completion (what is not finished yet) and write its report.

    Parameters
    ----------
    spec : str, Path, mapping or SweepSpec, optional
        The sweep (a YAML file, its content, or a spec); default the shipped
        ``train/sweep/specs/paper.yml``.
    out : str or Path, optional
        Output folder (a path every Ray node sees); default ``runs/sweeps/<name>``.
    backend : str, optional
        ``"auto"`` (Ray when installed), ``"ray"``, ``"local"`` (this process) or
        ``"pool"`` (``num_cpus`` worker processes here).
    address : str, optional
        Ray cluster to join (``"auto"``, ``"ray://host:port"``); None: a local Ray.
    num_cpus, num_gpus : int, optional
        CPUs and GPUs of a local Ray, ``num_cpus`` the processes of the pool
        (default: this machine's).
    code : str, optional
        How Ray workers get the project: ``"auto"``, ``"upload"``, ``"installed"``.
    force : bool, optional
        Run every cell again, finished or not.
    progress : bool, optional
        Progress bar.
    report : bool, optional
        Write the report at the end.
    verbose : bool, optional
        Status lines.
    title : str, optional
        Report title.
    command : str, optional
        The command line, for the report.
    log_to_driver : bool, optional
        Show the Ray workers' output.

    Returns
    -------
    SweepOutcome
        What ran, what failed, the report.

    Raises
    ------
    ParameterError
        For a bad spec or argument (before any cell runs), or an output
        folder another ``irs-sweep`` is using.
    """
    t0 = time.perf_counter()
    options = BackendOptions(backend, address, num_cpus, num_gpus, code, log_to_driver)
    options.check()
    spec = load_spec(spec)
    cells = expand_cells(spec)
    store = SweepStore(out if out is not None else DEFAULT_OUT_DIR / spec.name)
    say = (lambda text: status(text)) if verbose else (lambda text: None)
    for note in spec.notes:
        say(f"irs-sweep: {note}")
    outcome = SweepOutcome(out=store.root, cells=cells, status={}, notes=list(spec.notes))
    with store.lock():
        atomic_write_text(store.root / "sweep.yml", yaml.safe_dump(spec.to_dict(), sort_keys=False))
        status_ = run_cells(
            cells,
            store,
            options,
            outcome,
            max_retries=spec.max_retries,
            force=force,
            progress=progress,
            verbose=verbose,
            name=spec.name,
        )
        outcome.wall_s = time.perf_counter() - t0
        if report:
            outcome.report = write_sweep_report(
                spec,
                cells,
                store,
                status_,
                title=title,
                command=command,
                backend=outcome.backend,
                wall_s=outcome.wall_s,
                ran=len(outcome.ran),
            )
        else:
            write_cells_csv(store.root / "cells.csv", cell_rows(cells, store, status_))
    finished = sum(1 for s in status_.values() if s in ("ok", "done"))
    say(
        f"irs-sweep: {finished}/{len(cells)} cells finished ({len(outcome.ran)} now), "
        f"{len(outcome.failed)} failed, {len(outcome.blocked)} skipped, in "
        f"{outcome.wall_s:.0f} s" + (f"; report: {outcome.report}" if outcome.report else "")
    )
    return outcome


def run_cells(
    cells: list[Cell],
    store: SweepStore,
    options: BackendOptions,
    outcome: SweepOutcome,
    *,
    max_retries: int,
    force: bool = False,
    progress: bool = True,
    verbose: bool = True,
    name: str = "sweep",
) -> dict[str, str]:
    """Run the cells not finished yet on a backend (the caller holds the store's lock).

    What :func:`run_sweep` and ``irs-bench`` share: the finished cells of
    the store (their fingerprint unchanged) are reused, the others run on
    the backend, dependencies first, and the cells that need a failed cell
    are skipped.

    Parameters
    ----------
    cells : list of Cell
        Every cell, in scheduling order.
    store : SweepStore
        The output folder (locked by the caller).
    options : BackendOptions
        Where the cells run.
    outcome : SweepOutcome
        Filled in: ``status``, ``ran``, ``backend``, ``notes``.
    max_retries : int
        Extra attempts of a cell that fails.
    force : bool, optional
        Run every cell again, finished or not.
    progress : bool, optional
        Progress bar.
    verbose : bool, optional
        Status lines.
    name : str, optional
        Name in the first status line.

    Returns
    -------
    dict
        Cell id -> ``"done"`` (finished before), ``"ok"``, ``"failed"`` or ``"blocked"``.
    """
    say = (lambda text: status(text)) if verbose else (lambda text: None)
    store.clean_partial()
    status_: dict[str, str] = {}
    for cell in cells:
        done = not force and store.is_finished(cell.id, cell.fingerprint)
        status_[cell.id] = "done" if done else "pending"
    n_done = sum(1 for s in status_.values() if s == "done")
    n_train = sum(1 for c in cells if c.kind == TRAIN)
    say(
        f"irs-sweep: {name}: {n_train} training + {len(cells) - n_train} other "
        f"cells, {n_done} already finished, {len(cells) - n_done} to run -> {store.root}/"
    )
    where = "nothing to run"
    if n_done < len(cells):
        where = _run_cells(
            cells, store, status_, options, outcome, say, progress, verbose, max_retries
        )
    outcome.status = status_
    outcome.backend = where
    return status_


def _run_cells(
    cells: list[Cell],
    store: SweepStore,
    status_: dict[str, str],
    options: BackendOptions,
    outcome: SweepOutcome,
    say: Callable[[str], None],
    progress: bool,
    verbose: bool,
    max_retries: int,
) -> str:
    # Start the backend, run the pending cells on it, stop it. Fills
    # outcome.ran and outcome.notes; returns where the cells ran.
    invocation = _invocation_id()
    runner, note = options.make(store, invocation)
    try:
        if note:
            say(f"irs-sweep: {note}")
            outcome.notes.append(note)
        if isinstance(runner, RayBackend | PoolBackend):
            runner.check([c for c in cells if status_[c.id] == "pending"])
        where = runner.describe()
        say(f"irs-sweep: cells run {where}")
        n_done = sum(1 for s in status_.values() if s == "done")
        display = Progress(len(cells), n_done, progress, verbose)
        try:
            outcome.ran = schedule(
                cells,
                store,
                runner,
                status_,
                invocation=invocation,
                max_retries=max_retries,
                display=display,
            )
        finally:
            display.close()
        for note in runner.notes:
            say(f"irs-sweep: {note}")
            outcome.notes.append(note)
    finally:
        runner.shutdown()
    return where
