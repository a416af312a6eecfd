"""One process at a time per folder: an exclusive OS lock on the folder itself.

:func:`folder_lock` takes ``fcntl.flock(LOCK_EX | LOCK_NB)`` on the folder
(its directory, opened read-only) and holds it until the ``with`` block ends.
The operating system releases it when the process ends in any way (SIGKILL
included), so a killed owner never leaves a stale lock behind. Locking the
folder rather than a file in it means that no file can be deleted to defeat
the lock: removing ``.lock`` by hand (it stays in the folder, empty, after
every run) does not let a second process in. The owner writes ``pid <pid> on
<host>`` into ``.lock``; a second process is refused at once with a one-line
:class:`~irs_gym.validation.ParameterError` that names it and says that the
lock is released when that process exits.

Run folders of ``irs-train`` (:func:`train.training.runs.lock_run_folder`) and
output folders of ``irs-sweep`` (:meth:`train.sweep.store.SweepStore.lock`)
use it. Without ``fcntl`` (not POSIX) there is no lock.
"""

from __future__ import annotations

import contextlib
import os
import socket
import time
from collections.abc import Callable, Iterator
from pathlib import Path

from irs_gym.validation import ParameterError

__all__ = ["LOCK_FILE", "folder_lock", "lock_holder"]

LOCK_FILE = ".lock"
"""Name of the lock file in a locked folder."""

_READ_TRIES = 20
_READ_PAUSE_S = 0.01


def lock_holder(folder: str | Path) -> str:
    """Return who holds a folder's lock as its file says (``pid <pid> on <host>``).

    Parameters
    ----------
    folder : str or Path
        The folder.

    Returns
    -------
    str
        The owner's line, or ``"another process"`` when the file names none.
    """
    path = Path(folder) / LOCK_FILE
    for _ in range(_READ_TRIES):  # the owner writes its line right after locking
        with contextlib.suppress(OSError):
            text = path.read_text().strip()
            if text:
                return text.splitlines()[0]
        time.sleep(_READ_PAUSE_S)
    return "another process"


@contextlib.contextmanager
def folder_lock(folder: str | Path, refusal: Callable[[str], str]) -> Iterator[Path]:
    """Hold the exclusive lock of an existing folder for the ``with`` block.

    Parameters
    ----------
    folder : str or Path
        The folder (it must exist).
    refusal : callable
        ``refusal(holder) -> message`` of the error when another process holds
        the lock (``holder``: :func:`lock_holder`'s line).

    Yields
    ------
    Path
        The lock file.

    Raises
    ------
    ParameterError
        When another process (or another open of the same folder in this
        process) holds the lock; the message ends by saying that the lock is
        released when its holder exits.
    """
    path = Path(folder) / LOCK_FILE
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX: no lock
        yield path
        return
    # The lock is on the folder (a file in it could be removed by hand).
    folder_fd = os.open(folder, os.O_RDONLY)
    try:
        try:
            fcntl.flock(folder_fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            raise ParameterError(
                f"{refusal(lock_holder(folder))} (the lock is released when that process exits)"
            ) from None
        with path.open("a+") as handle:
            handle.seek(0)
            handle.truncate()
            handle.write(f"pid {os.getpid()} on {socket.gethostname()}\n")
            handle.flush()
        try:
            yield path
        finally:
            with contextlib.suppress(OSError), path.open("r+") as handle:
                handle.truncate()  # no stale owner for the next reader
    finally:
        os.close(folder_fd)  # releases the lock
