"""Command-line plumbing shared by ``irs-train``, ``irs-eval`` and ``irs-bench``.

Bad arguments, and files that cannot be read or written (a missing, truncated
or corrupt run file, a folder that cannot be made), end the program with exit
status 2 and ONE line on stderr, ``<prog>: error: <what is wrong>``, never a
traceback (set ``IRS_DEBUG=1`` to get the traceback instead). SIGTERM and
SIGHUP end a command as Ctrl-C does (:mod:`train.common.signals`): its
clean-up runs and the exit status is 128 + the signal's number.

Sizes that allocate per item (envs side by side, evaluation cars) are bounded
by :data:`MAX_ENVS` (:func:`check_count`), before anything is allocated.
"""

from __future__ import annotations

import argparse
import os
import shlex
import sys
from collections.abc import Callable, Sequence
from typing import Any, NoReturn

from irs_gym.validation import ParameterError
from train.common.signals import Terminated, terminate_as_interrupt

__all__ = [
    "MAX_ENVS",
    "MAX_THREADS",
    "ArgumentParser",
    "check_count",
    "command_line",
    "float_list",
    "run_cli",
    "status",
]

MAX_ENVS = 65_536
"""Most envs one vector env may hold (``--n-envs``, ``--eval-episodes``, and the
evaluation cars of a cell, which run side by side): 65,536 envs take a few GiB."""

MAX_THREADS = 1024
"""Most torch threads a process may ask for (``--threads``; far more than cores, torch's
thread pools fail in odd places: 100,000 broke SB3's import with a ``SystemError``)."""


def check_count(value: Any, name: str, high: int = MAX_ENVS, low: int = 1) -> int:
    """Return ``value`` if it is an int in ``[low, high]``, else raise naming the bound.

    Parameters
    ----------
    value : object
        The count (bools are refused; numpy integers are accepted).
    name : str
        Parameter name for the message.
    high : int, optional
        Largest count accepted (default :data:`MAX_ENVS`).
    low : int, optional
        Smallest count accepted (default 1).

    Returns
    -------
    int
        The count.

    Raises
    ------
    ParameterError
        If it is not an integer in ``[low, high]``.
    """
    import numbers

    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ParameterError(f"{name} must be an int in [{low}, {high}], got {value!r}")
    if not low <= int(value) <= high:
        raise ParameterError(f"{name} must be an int in [{low}, {high}], got {value!r}")
    return int(value)


class ArgumentParser(argparse.ArgumentParser):
    """An ``argparse`` parser whose usage errors are a single line."""

    def error(self, message: str) -> NoReturn:
        """Print ``<prog>: error: <message>`` and exit with status 2."""
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def run_cli(
    prog: str, main: Callable[[Sequence[str] | None], int], argv: Sequence[str] | None
) -> int:
    """Run ``main(argv)``, turning argument errors into one line and status 2.

    Parameters
    ----------
    prog : str
        Program name for the message.
    main : callable
        ``main(argv) -> exit status``.
    argv : sequence of str or None
        Arguments.

    Returns
    -------
    int
        Exit status: ``main``'s, 0 after ``--help``, 2 for a bad argument or an
        unreadable file (``ValueError``, ``OSError``), 130 on Ctrl-C, 143 on
        SIGTERM, 129 on SIGHUP.
    """
    try:
        with terminate_as_interrupt():
            return main(argv)
    except SystemExit as exc:  # argparse: --help (0) or a usage error (2)
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
    except (ParameterError, ValueError, OSError) as exc:
        if os.environ.get("IRS_DEBUG"):
            raise
        message = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        print(f"{prog}: error: {message}", file=sys.stderr)
        return 2
    except Terminated as exc:
        print(f"{prog}: interrupted ({exc})", file=sys.stderr)
        return 128 + exc.signum
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130


def float_list(values: Sequence[Any] | None, name: str) -> tuple[float, ...] | None:
    """Convert command-line numbers to floats, naming the option on error.

    Parameters
    ----------
    values : sequence or None
        Values.
    name : str
        Option name for the message.

    Returns
    -------
    tuple of float or None
        The numbers.
    """
    if values is None:
        return None
    out = []
    for v in values:
        try:
            out.append(float(v))
        except (TypeError, ValueError):
            raise ParameterError(f"{name} takes numbers, got {v!r}") from None
    return tuple(out)


def status(message: str, *, quiet: bool = False) -> None:
    """Print a short status line (flushed), unless ``quiet``."""
    if not quiet:
        print(message, flush=True)


def command_line(prog: str, argv: Sequence[str] | None) -> str:
    """Return the command as typed, for reports: ``prog`` and its arguments, shell-quoted.

    Parameters
    ----------
    prog : str
        Program name (``"irs-bench"``).
    argv : sequence of str or None
        Arguments (None: ``sys.argv[1:]``).

    Returns
    -------
    str
        E.g. ``"irs-bench --out 'my bench'"``.
    """
    words = list(sys.argv[1:] if argv is None else argv)
    return prog + ("" if not words else " " + shlex.join(words))
