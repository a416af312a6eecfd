"""Worker processes of a local process pool that end with their parent.

One implementation of what a pool of worker processes needs so that
Ctrl-C, SIGTERM and SIGHUP end them all and none outlives its parent:

:func:`init_worker`
    A pool's ``initializer``: one torch and BLAS thread (a worker owns one
    core), the interrupt signals handled (an idle worker ends at once, a
    running task is interrupted like Ctrl-C: a training saves its model and
    records itself ``interrupted``), and on Linux SIGTERM from the kernel when
    the parent dies however it dies (SIGKILL too).
:func:`run_task`
    Runs one task in a worker and returns its result with the CPU time [s]
    the worker spent on it; an interrupt ends the task, then the worker.
:func:`stop_workers`
    Cancels what has not started and ends every worker: SIGTERM, then
    SIGKILL for one still alive after :data:`WORKER_STOP_S`.

:class:`train.sweep.backends.PoolBackend` runs the cells of a sweep (and so
``irs-bench``) on such a pool.
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import os
import signal
import sys
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from typing import Any

from train.common.signals import INTERRUPT_SIGNALS, Terminated

__all__ = ["WORKER_STOP_S", "init_worker", "run_task", "stop_workers"]

WORKER_STOP_S = 20.0
"""Seconds a stopped worker has to end (a training saves its model) before it is killed."""

_task_running = False  # in a worker: whether a task is running (its signals interrupt it)


def _exit_worker(signum: int) -> None:
    with contextlib.suppress(Exception):
        sys.stdout.flush()
        sys.stderr.flush()
    os._exit(128 + int(signum))


def _worker_signal(signum: int, frame: Any) -> None:
    # In a worker: interrupt the running task, or end an idle worker at once.
    if _task_running:
        raise Terminated(signum)
    _exit_worker(signum)


def _end_with_parent() -> None:
    # Linux: SIGTERM when the parent dies, however it dies (SIGKILL too).
    if not sys.platform.startswith("linux"):
        return
    import ctypes

    with contextlib.suppress(OSError, AttributeError):
        pr_set_pdeathsig = 1
        ctypes.CDLL(None, use_errno=True).prctl(pr_set_pdeathsig, int(signal.SIGTERM))
        if os.getppid() == 1:  # the parent died before this line
            _exit_worker(signal.SIGTERM)


def init_worker() -> None:
    """Set up a pool worker: one thread, the interrupt signals, ending with its parent.

    Every worker owns one core: torch's and the BLAS's own thread pools would
    only fight the other workers (a cell that asks for more CPUs sets its own
    torch threads). Ctrl-C in the terminal reaches every worker, SIGTERM comes
    from the parent stopping the pool (or from the kernel when the parent died).
    """
    import torch
    from threadpoolctl import threadpool_limits

    torch.set_num_threads(1)
    threadpool_limits(1)
    for sig in INTERRUPT_SIGNALS:
        signal.signal(sig, _worker_signal)
    _end_with_parent()


def run_task(fn: Callable[..., Any], *args: Any) -> tuple[Any, float]:
    """Run a task in a pool worker.

    Parameters
    ----------
    fn : callable
        The task (a module-level function: it is pickled to the worker).
    *args
        Its arguments.

    Returns
    -------
    tuple
        ``fn(*args)`` and the CPU time [s] the worker spent on it.

    Notes
    -----
    An interrupt (the pool being stopped) ends the task as Ctrl-C would (a
    training saves), then the worker process, with status ``128 + signum``.
    """
    global _task_running
    _task_running = True
    try:
        start = time.process_time()
        result = fn(*args)
        return result, time.process_time() - start
    except KeyboardInterrupt as exc:
        _exit_worker(getattr(exc, "signum", signal.SIGINT))
        raise  # pragma: no cover - _exit_worker does not return
    finally:
        _task_running = False


def stop_workers(pool: ProcessPoolExecutor, stop_s: float = WORKER_STOP_S) -> None:
    """Cancel a pool's queued tasks and end every worker; none is left alive.

    Parameters
    ----------
    pool : ProcessPoolExecutor
        The pool (its workers are children of this process).
    stop_s : float, optional
        Seconds the workers have to end after SIGTERM before SIGKILL [s].
    """
    pool.shutdown(wait=False, cancel_futures=True)
    workers = mp.active_children()
    for proc in workers:
        with contextlib.suppress(OSError):
            proc.terminate()
    deadline = time.monotonic() + stop_s
    for proc in workers:
        proc.join(max(0.0, deadline - time.monotonic()))
        if proc.is_alive():
            proc.kill()
            proc.join(5.0)
