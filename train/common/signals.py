"""Signals: SIGTERM and SIGHUP end a command like Ctrl-C, and a save is never cut.

:func:`terminate_as_interrupt` makes ``SIGTERM`` (``kill``) and ``SIGHUP``
(the terminal closed) raise :class:`Terminated`, a :class:`KeyboardInterrupt`,
in the main thread: everything that cleans up after Ctrl-C (a training
session saves its model and records itself ``interrupted``, ``irs-bench``
stops its workers) does the same after ``kill``.
:func:`train.common.cli.run_cli` holds it for every command.

:func:`deferred_interrupts` holds back SIGINT, SIGTERM and SIGHUP for the
length of a ``with`` block (a file being written: a checkpoint, the final
model) and delivers the first one that arrived when the block ends, so the
file is complete and the interrupt still ends the program.
:func:`~train.common.files.atomic_replace` writes under it.

Both only act in the main thread (Python delivers signals there); elsewhere
they do nothing.
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
from collections.abc import Iterator
from typing import Any

__all__ = ["INTERRUPT_SIGNALS", "Terminated", "deferred_interrupts", "terminate_as_interrupt"]

INTERRUPT_SIGNALS: tuple[signal.Signals, ...] = tuple(
    getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, name)
)
"""The signals that end a command cleanly (Ctrl-C, ``kill``, the terminal closed)."""

_TERMINATING: tuple[signal.Signals, ...] = tuple(s for s in INTERRUPT_SIGNALS if s != signal.SIGINT)


class Terminated(KeyboardInterrupt):
    """SIGTERM or SIGHUP, raised like Ctrl-C's :class:`KeyboardInterrupt`.

    Parameters
    ----------
    signum : int
        The signal's number.
    """

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = int(signum)


def _raise_terminated(signum: int, frame: Any) -> None:
    raise Terminated(signum)


def _main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


@contextlib.contextmanager
def terminate_as_interrupt() -> Iterator[None]:
    """Make SIGTERM and SIGHUP raise :class:`Terminated` inside the ``with`` block.

    The previous handlers come back when the block ends. A signal the process
    ignores (``nohup`` sets SIGHUP to ignored) stays ignored.

    Yields
    ------
    None
    """
    if not _main_thread():
        yield
        return
    previous: dict[int, Any] = {}
    for sig in _TERMINATING:
        handler = signal.getsignal(sig)
        if handler is signal.SIG_IGN:
            continue
        previous[sig] = handler
        signal.signal(sig, _raise_terminated)
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


_deferring = threading.local()


def _deliver(signum: int, handler: Any) -> None:
    # Act on a held-back signal as its handler would have.
    if callable(handler):
        handler(signum, None)
    elif handler == signal.SIG_DFL:
        signal.signal(signum, signal.SIG_DFL)
        os.kill(os.getpid(), signum)


@contextlib.contextmanager
def deferred_interrupts() -> Iterator[None]:
    """Hold back SIGINT, SIGTERM and SIGHUP until the ``with`` block ends, then deliver one.

    Nested blocks deliver at the end of the outermost one. The first signal
    that arrived is delivered (to the handler that was in place before the
    block: Ctrl-C raises :class:`KeyboardInterrupt`, a default SIGTERM ends
    the process); later ones are dropped.

    Yields
    ------
    None
    """
    if not _main_thread() or getattr(_deferring, "active", False):
        yield
        return
    pending: list[int] = []

    def hold(signum: int, frame: Any) -> None:
        if not pending:
            pending.append(signum)

    previous: dict[int, Any] = {}
    for sig in INTERRUPT_SIGNALS:
        handler = signal.getsignal(sig)
        if handler is signal.SIG_IGN or handler is None:
            continue
        previous[sig] = handler
        signal.signal(sig, hold)
    _deferring.active = True
    try:
        yield
    finally:
        _deferring.active = False
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        if pending:
            _deliver(pending[0], previous[pending[0]])
