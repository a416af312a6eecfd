"""Where the cells of a sweep run: Ray tasks, a local process pool, or this process.

The backends run the same function, :func:`train.sweep.cells.execute_cell`,
and offer the same calls to the scheduler (:mod:`train.sweep.schedule`):
``submit(cell, attempt)`` -> handle, ``wait(handles, timeout)`` -> the
``(handle, outcome)`` pairs that ended, ``cancel(handles)`` (on interrupt),
``shutdown()``.

:class:`RayBackend`
    One Ray task per cell, with the cell's declared resources (``num_cpus``,
    ``num_gpus``). With no address it starts a local Ray on this machine
    (``ray.init(address="local", num_cpus=...)``); ``"auto"`` joins the
    cluster this machine belongs to, ``"ray://host:port"`` a remote one
    through Ray Client. The workers find the project either because it is
    installed on every node (``code="installed"``) or because the driver
    uploads this checkout as the job's working directory
    (``code="upload"``; ``"auto"``: upload when joining a cluster from a
    source checkout). Ray's own task retries are off: the scheduler retries,
    so a worker that dies counts as a failed attempt like a cell that raises.
:class:`PoolBackend`
    No Ray: a pool of ``jobs`` worker processes on this machine (spawned,
    one torch thread each). A cell takes as many slots as the CPUs it asks
    for (``ceil(num_cpus)``, at least 1: a training cell asking 2 CPUs takes
    2 of the ``jobs``), cells start in the order they were submitted, and
    one that does not fit waits for slots to free. Ctrl-C, SIGTERM and
    SIGHUP stop every worker (a training in progress saves and records
    itself ``interrupted``) and no worker outlives the sweep
    (:mod:`train.sweep.workers`); a worker that dies counts as a failed
    attempt and the pool is started afresh.
:class:`LocalBackend`
    No Ray: each ``wait`` runs the next submitted cell here, to completion.
"""

from __future__ import annotations

import contextlib
import dataclasses
import itertools
import math
from collections import deque
from collections.abc import Callable, Sequence
from typing import Any

from irs_gym.validation import ParameterError
from train.common.versions import PROJECT_ROOT
from train.sweep.cells import Cell, execute_cell

__all__ = ["CODE_MODES", "LocalBackend", "PoolBackend", "RayBackend", "ray_available"]

CODE_MODES = ("auto", "upload", "installed")
"""How Ray workers get the project code."""

_UPLOAD_EXCLUDES = [
    ".git",
    ".venv",
    ".ci-venv",
    "runs",
    "results",
    "reports",
    "irs_bench*",
    "**/__pycache__",
    "*.egg-info",
    ".pytest_cache",
    ".ruff_cache",
    ".hypothesis",
]


def ray_available() -> bool:
    """Whether Ray can be imported (the ``sweep`` extra is installed)."""
    try:
        import ray  # noqa: F401
    except ImportError:
        return False
    return True


def _cuda_available() -> bool:
    try:
        import torch
    except ImportError:  # pragma: no cover - torch is a dependency of training
        return False
    return bool(torch.cuda.is_available())


class LocalBackend:
    """Run cells one after another in this process.

    Parameters
    ----------
    root : str
        Output folder.
    invocation : str
        Id of this ``irs-sweep`` invocation.
    on_start : callable, optional
        ``on_start(cell)``, called right before a cell runs (progress display).
    """

    name = "local"

    def __init__(
        self, root: str, invocation: str, on_start: Callable[[Cell], None] | None = None
    ) -> None:
        self.root = root
        self.invocation = invocation
        self.on_start = on_start
        self._queue: deque[tuple[int, Cell, int]] = deque()
        self._ids = itertools.count()
        self._gpu = _cuda_available()
        self.notes: list[str] = []

    def describe(self) -> str:
        """One line: where the cells run."""
        return "in this process, one cell after another"

    def device(self, cell: Cell) -> str:
        """Torch device of a cell: ``cuda`` if it asks for a GPU and one is visible."""
        return "cuda" if cell.resources.num_gpus > 0 and self._gpu else "cpu"

    def submit(self, cell: Cell, attempt: int) -> int:
        """Queue a cell; returns its handle."""
        handle = next(self._ids)
        self._queue.append((handle, cell, attempt))
        return handle

    def wait(self, handles: Sequence[int], timeout: float) -> list[tuple[int, dict[str, Any]]]:
        """Run the next queued cell to completion; returns its ``(handle, outcome)``."""
        if not self._queue:
            return []
        handle, cell, attempt = self._queue.popleft()
        if self.on_start is not None:
            self.on_start(cell)
        outcome = execute_cell(cell, self.root, self.invocation, attempt, self.device(cell))
        return [(handle, outcome)]

    def cancel(self, handles: Sequence[int] = ()) -> None:
        """Drop the queued cells."""
        self._queue.clear()

    def shutdown(self) -> None:
        """Nothing to stop."""
        self._queue.clear()


def _crash_outcome(exc: BaseException) -> dict[str, Any]:
    # The outcome of an attempt whose worker died or could not return.
    text = str(exc).strip().splitlines()
    return {
        "status": "error",
        "error": f"{type(exc).__name__}: {text[0] if text else ''}".rstrip(": "),
        "traceback": str(exc),
        "wall_s": float("nan"),
        "host": None,
        "crashed": True,
    }


class PoolBackend:
    """Run cells in a pool of worker processes on this machine.

    Parameters
    ----------
    root : str
        Output folder.
    invocation : str
        Id of this sweep invocation.
    jobs : int
        Worker processes, and the CPU slots the cells share [-], at least 1.

    Attributes
    ----------
    cpu_s : dict
        Cell id -> CPU time [s] its worker spent on its last attempt.

    Notes
    -----
    A worker that dies (killed for memory, say) breaks the whole
    ``ProcessPoolExecutor``: every cell in flight loses its attempt, and the
    pool cannot say whose worker died. The backend starts a new pool and runs
    those cells again one at a time, none beside them: the one whose worker
    dies alone is the one that fails (its attempt counted); the others finish
    as if nothing happened. Then the cells share the pool again.
    """

    name = "pool"

    def __init__(self, root: str, invocation: str, jobs: int) -> None:
        from train.common.cli import check_count
        from train.sweep.spec import MAX_CELL_RESOURCES

        self.root = root
        self.invocation = invocation
        self.jobs = check_count(jobs, "jobs", MAX_CELL_RESOURCES, 1)
        self.notes: list[str] = []
        self.cpu_s: dict[str, float] = {}
        self._ids = itertools.count()
        self._queue: deque[tuple[int, Cell, int]] = deque()
        self._running: dict[int, tuple[Any, Cell, int]] = {}
        self._suspects: set[int] = set()  # in flight when the pool broke: run alone
        self._gpu = _cuda_available()
        self._pool = self._new_pool()

    def _new_pool(self) -> Any:
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor

        from train.sweep.workers import init_worker

        return ProcessPoolExecutor(
            max_workers=self.jobs, mp_context=mp.get_context("spawn"), initializer=init_worker
        )

    def describe(self) -> str:
        """One line: where the cells run."""
        return f"in a pool of {self.jobs} worker process(es) on this machine"

    def device(self, cell: Cell) -> str:
        """Torch device of a cell: ``cuda`` if it asks for a GPU and one is visible."""
        return "cuda" if cell.resources.num_gpus > 0 and self._gpu else "cpu"

    def slots(self, cell: Cell) -> int:
        """CPU slots a cell takes: ``ceil(num_cpus)``, at least 1."""
        return max(1, math.ceil(cell.resources.num_cpus))

    def check(self, cells: Sequence[Cell]) -> None:
        """Refuse cells the pool can never run (more CPUs than it has processes).

        Raises
        ------
        ParameterError
            If a cell asks for more CPUs than ``jobs``.
        """
        for cell in cells:
            if self.slots(cell) > self.jobs:
                raise ParameterError(
                    f"cell {cell.id} asks for {cell.resources.num_cpus:g} CPUs, the pool has "
                    f"{self.jobs} processes: lower its num_cpus or give more jobs"
                )

    def submit(self, cell: Cell, attempt: int) -> int:
        """Queue a cell (it starts when slots are free); returns its handle."""
        handle = next(self._ids)
        self._queue.append((handle, cell, attempt))
        self._start()
        return handle

    def _free(self) -> int:
        return self.jobs - sum(self.slots(cell) for _, cell, _ in self._running.values())

    def _start(self) -> None:
        # Start queued cells in submission order while the first one fits.
        from train.sweep.workers import run_task

        while self._queue and min(self.slots(self._queue[0][1]), self.jobs) <= self._free():
            if self._suspects and (self._running or self._queue[0][0] not in self._suspects):
                break  # (after a broken pool: its cells run one at a time, first)
            handle, cell, attempt = self._queue.popleft()
            args = (cell, self.root, self.invocation, attempt, self.device(cell))
            future = self._pool.submit(run_task, execute_cell, *args)
            self._running[handle] = (future, cell, attempt)

    def wait(self, handles: Sequence[int], timeout: float) -> list[tuple[int, dict[str, Any]]]:
        """Return the cells that ended within ``timeout`` [s], with their outcomes."""
        from concurrent.futures import FIRST_COMPLETED
        from concurrent.futures import wait as wait_futures
        from concurrent.futures.process import BrokenProcessPool

        if not self._running:
            return []
        by_future = {future: handle for handle, (future, _, _) in self._running.items()}
        done, _ = wait_futures(list(by_future), timeout=timeout, return_when=FIRST_COMPLETED)
        out = []
        broken: BaseException | None = None
        for future in sorted(done, key=lambda f: by_future[f]):
            handle = by_future[future]
            try:
                outcome, cpu = future.result()
            except BrokenProcessPool as exc:
                broken = exc  # (the cell stays in _running: lost with the pool, below)
                continue
            except Exception as exc:  # the result could not come back (pickling...)
                outcome = _crash_outcome(exc)
            else:
                self.cpu_s[self._running[handle][1].id] = cpu
            self._running.pop(handle)
            self._suspects.discard(handle)
            out.append((handle, outcome))
        if broken is not None:  # a worker died: every attempt in flight is lost
            from train.sweep.workers import stop_workers

            lost = sorted(self._running.items())
            self._running.clear()
            stop_workers(self._pool)
            self._pool = self._new_pool()
            if len(lost) == 1:  # it ran alone: its worker is the one that died
                handle = lost[0][0]
                self._suspects.discard(handle)
                out.append((handle, _crash_outcome(broken)))
            else:  # whose worker died is unknown: each runs again, alone, first
                for handle, (_, cell, attempt) in reversed(lost):
                    self._queue.appendleft((handle, cell, attempt))
                    self._suspects.add(handle)
        self._start()
        return out

    def cancel(self, handles: Sequence[int] = ()) -> None:
        """Drop the queued cells and stop every worker (on interrupt); none is left alive."""
        from train.sweep.workers import stop_workers

        self._queue.clear()
        self._running.clear()
        self._suspects.clear()
        stop_workers(self._pool)

    def shutdown(self) -> None:
        """Stop the pool (its workers end)."""
        from train.sweep.workers import stop_workers

        self._queue.clear()
        if self._running:
            self._running.clear()
            stop_workers(self._pool)
        else:
            self._pool.shutdown(wait=True)


class RayBackend:
    """Run cells as Ray tasks with their declared resources.

    Parameters
    ----------
    root : str
        Output folder (a path every node sees).
    invocation : str
        Id of this ``irs-sweep`` invocation.
    address : str or None
        None: start a local Ray; ``"auto"``, ``"host:port"`` or
        ``"ray://host:port"``: join that cluster.
    num_cpus : int or None
        CPUs of a local Ray (default: all of this machine's); ignored when joining.
    num_gpus : int or None
        GPUs of a local Ray (default: Ray's detection); ignored when joining.
    code : str
        ``"auto"``, ``"upload"`` or ``"installed"`` (see the module docs).
    log_to_driver : bool
        Show the workers' output here.
    """

    name = "ray"

    def __init__(
        self,
        root: str,
        invocation: str,
        address: str | None = None,
        num_cpus: int | None = None,
        num_gpus: int | None = None,
        code: str = "auto",
        log_to_driver: bool = False,
    ) -> None:
        import logging

        import ray

        if code not in CODE_MODES:
            raise ParameterError(f"code must be one of {list(CODE_MODES)}, got {code!r}")
        self.root = root
        self.invocation = invocation
        self.notes: list[str] = []
        self._ray = ray
        self._started = False
        if ray.is_initialized():
            # A session the caller started (e.g. a notebook or a test): use it as is.
            self.where = "the Ray session already running in this process"
        else:
            upload = code == "upload" or (
                code == "auto"
                and address is not None
                and (PROJECT_ROOT / "pyproject.toml").is_file()
            )
            kwargs: dict[str, Any] = {
                "include_dashboard": False,
                "log_to_driver": log_to_driver,
                "logging_level": logging.WARNING,
            }
            if upload:
                kwargs["runtime_env"] = {
                    "working_dir": str(PROJECT_ROOT),
                    "excludes": list(_UPLOAD_EXCLUDES),
                }
            if address is None:
                ray.init(address="local", num_cpus=num_cpus, num_gpus=num_gpus, **kwargs)
                self.where = "a local Ray on this machine"
            else:
                ray.init(address=address, **kwargs)
                self.where = f"the Ray cluster at {address}"
            if upload:
                self.where += " (project code uploaded as the working directory)"
            self._started = True
        self._local = address is None
        resources = ray.cluster_resources()
        self.cpus = float(resources.get("CPU", 0.0))
        self.gpus = float(resources.get("GPU", 0.0))
        self._remote = ray.remote(execute_cell)
        self._no_gpu_noted = False

    def describe(self) -> str:
        """One line: where the cells run and what the cluster has."""
        return f"as Ray tasks on {self.where} ({self.cpus:g} CPUs, {self.gpus:g} GPUs)"

    def device(self, cell: Cell) -> str:
        """Torch device of a cell: ``cuda`` if it asks for a GPU and the cluster has one."""
        return "cuda" if cell.resources.num_gpus > 0 and self.gpus > 0 else "cpu"

    def check(self, cells: Sequence[Cell]) -> None:
        """Refuse cells a local Ray can never schedule (more CPUs than it has).

        Raises
        ------
        ParameterError
            If a cell asks for more CPUs than the local Ray has.
        """
        if not self._local:
            return  # a cluster may add nodes (autoscaler)
        for cell in cells:
            if cell.resources.num_cpus > self.cpus:
                raise ParameterError(
                    f"cell {cell.id} asks for {cell.resources.num_cpus:g} CPUs, the local Ray "
                    f"has {self.cpus:g}: lower resources.num_cpus or pass --num-cpus"
                )

    def submit(self, cell: Cell, attempt: int) -> Any:
        """Start a cell as a Ray task; returns its object reference."""
        device = self.device(cell)
        num_gpus = cell.resources.num_gpus if device == "cuda" else 0.0
        if cell.resources.num_gpus > 0 and device == "cpu" and not self._no_gpu_noted:
            self.notes.append("the cluster has no GPU: cells that ask for one train on the CPU")
            self._no_gpu_noted = True
        resources = dataclasses.replace(cell.resources, num_gpus=num_gpus)
        return self._remote.options(
            num_cpus=resources.num_cpus,
            num_gpus=resources.num_gpus,
            max_retries=0,
            name=cell.id,
        ).remote(cell, self.root, self.invocation, attempt, device)

    def wait(self, handles: Sequence[Any], timeout: float) -> list[tuple[Any, dict[str, Any]]]:
        """Return the tasks that ended within ``timeout`` [s], with their outcomes."""
        ray = self._ray
        if not handles:
            return []
        ready, rest = ray.wait(list(handles), num_returns=1, timeout=timeout)
        if ready and rest:
            more, _ = ray.wait(rest, num_returns=len(rest), timeout=0)
            ready += more
        out = []
        for ref in ready:
            try:
                outcome = ray.get(ref)
            except ray.exceptions.RayError as exc:
                # The worker died (killed, out of memory, node lost) or Ray failed.
                outcome = _crash_outcome(exc)
            out.append((ref, outcome))
        return out

    def cancel(self, handles: Sequence[Any] = ()) -> None:
        """Cancel running tasks (on interrupt)."""
        for ref in handles:
            with contextlib.suppress(self._ray.exceptions.RayError, ValueError, TypeError):
                self._ray.cancel(ref, force=True)

    def shutdown(self) -> None:
        """Stop the Ray session this backend started (a caller's session is left running)."""
        if self._started:
            self._ray.shutdown()
            self._started = False
