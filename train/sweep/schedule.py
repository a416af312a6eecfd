"""Running the cells of a sweep on a backend: dependencies, retries, progress.

:func:`schedule` submits every pending cell whose dependencies have
finished, waits for outcomes, retries a cell that failed up to
``max_retries`` more times, records a cell that failed on every attempt
(:func:`failed_record`) and skips the cells that need it, each with a
record that names the cell it needed (:func:`skipped_record`). :class:`Progress`
shows the running, queued, finished and failed counts.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from typing import Any

from train.sweep.backends import LocalBackend
from train.sweep.cells import Cell
from train.sweep.store import SweepStore, now

__all__ = ["POLL_S", "Progress", "failed_record", "schedule", "skipped_record"]

POLL_S = 0.5
"""How long one wait for cell outcomes lasts [s]."""


class Progress:
    """A tqdm bar over cells with running/queued/finished/failed counts (or plain lines).

    Parameters
    ----------
    total : int
        Cells of the sweep.
    finished : int
        Cells finished before this invocation.
    enabled : bool
        Show the bar.
    verbose : bool
        Print status lines.
    """

    def __init__(self, total: int, finished: int, enabled: bool, verbose: bool) -> None:
        self.enabled = enabled
        self.verbose = verbose
        self.bar = None
        self.text = ""
        if enabled:
            from tqdm.auto import tqdm

            self.bar = tqdm(
                total=total, initial=finished, desc="irs-sweep", unit="cell", dynamic_ncols=True
            )

    def counts(self, counts: Mapping[str, int]) -> None:
        """Show the cell counts beside the bar."""
        text = ", ".join(f"{k} {v}" for k, v in counts.items() if v or k != "blocked")
        if self.bar is not None and text != self.text:
            self.text = text
            self.bar.set_postfix_str(text, refresh=True)

    def advance(self) -> None:
        """Count one more cell as done (finished, failed or skipped)."""
        if self.bar is not None:
            self.bar.update(1)

    def line(self, text: str) -> None:
        """Print a status line (above the bar), when verbose."""
        if not self.verbose:
            return
        if self.bar is not None:
            self.bar.write(text)
        else:
            print(text, flush=True)

    def close(self) -> None:
        """Close the bar."""
        if self.bar is not None:
            self.bar.close()


def failed_record(
    cell: Cell, invocation: str, errors: list[dict[str, Any]], traceback_text: str | None
) -> dict[str, Any]:
    """Return the record of a cell that failed on every attempt.

    Parameters
    ----------
    cell : Cell
        The cell.
    invocation : str
        Id of the ``irs-sweep`` invocation.
    errors : list of dict
        One per attempt: ``attempt``, ``error``, ``host``.
    traceback_text : str or None
        The last attempt's traceback.

    Returns
    -------
    dict
        The record (``status`` ``"failed"``).
    """
    return {
        "cell": cell.id,
        "kind": cell.kind,
        "label": cell.label,
        "status": "failed",
        "fingerprint": cell.fingerprint,
        "invocation": invocation,
        "attempts": len(errors),
        "errors": errors,
        "error": errors[-1]["error"] if errors else None,
        "traceback": traceback_text,
        "finished": now(),
        "resources": dataclasses.asdict(cell.resources),
    }


def skipped_record(cell: Cell, invocation: str, reason: str) -> dict[str, Any]:
    """Return the record of a cell not run because a cell it needs failed.

    Parameters
    ----------
    cell : Cell
        The cell.
    invocation : str
        Id of the sweep invocation.
    reason : str
        Why (``"skipped: it needs train-..., which failed"``).

    Returns
    -------
    dict
        The record (``status`` ``"skipped"``; never taken for a finished cell).
    """
    return {
        "cell": cell.id,
        "kind": cell.kind,
        "label": cell.label,
        "status": "skipped",
        "fingerprint": cell.fingerprint,
        "invocation": invocation,
        "depends": list(cell.depends),
        "error": reason,
        "finished": now(),
        "resources": dataclasses.asdict(cell.resources),
    }


class _Scheduler:
    # The state of one schedule() call: what is in flight, attempts, errors.
    def __init__(
        self,
        cells: Sequence[Cell],
        store: SweepStore,
        backend: Any,
        status_: dict[str, str],
        invocation: str,
        max_retries: int,
        display: Progress,
    ) -> None:
        self.cells = cells
        self.store = store
        self.backend = backend
        self.status = status_
        self.invocation = invocation
        self.max_retries = max_retries
        self.display = display
        ids = [c.id for c in cells]
        self.attempts: dict[str, int] = dict.fromkeys(ids, 0)
        self.errors: dict[str, list[dict[str, Any]]] = {c: [] for c in ids}
        self.inflight: dict[Any, tuple[Cell, int]] = {}
        self.started: set[tuple[str, int]] = set()
        self.ran: list[str] = []
        self.current: list[str] = []  # the cell the local backend is running

    def counts(self) -> dict[str, int]:
        running = sum(
            1
            for cell, attempt in self.inflight.values()
            if (cell.id, attempt) in self.started or cell.id in self.current
        )
        states = self.status.values()
        return {
            "running": running,
            "queued": len(self.inflight) - running,
            "waiting": sum(1 for s in states if s == "pending"),
            "finished": sum(1 for s in states if s in ("ok", "done")),
            "failed": sum(1 for s in states if s == "failed"),
            "blocked": sum(1 for s in states if s == "blocked"),
        }

    def on_start(self, cell: Cell) -> None:
        self.current[:] = [cell.id]
        self.display.counts(self.counts())

    def submit_ready(self) -> None:
        # Submit the pending cells whose dependencies finished; block the
        # cells whose dependencies failed.
        for cell in self.cells:
            if self.status[cell.id] != "pending":
                continue
            needs = [self.status[d] for d in cell.depends]
            lost = [d for d in cell.depends if self.status[d] in ("failed", "blocked")]
            if lost:
                self.status[cell.id] = "blocked"
                reason = f"skipped: it needs {lost[0]}, which " + (
                    "failed" if self.status[lost[0]] == "failed" else "was skipped"
                )
                self.store.write_record(skipped_record(cell, self.invocation, reason))
                self.display.advance()
                self.display.line(f"irs-sweep: {cell.id} {reason}")
                continue
            if all(s in ("ok", "done") for s in needs):
                self.attempts[cell.id] += 1
                handle = self.backend.submit(cell, self.attempts[cell.id])
                self.inflight[handle] = (cell, self.attempts[cell.id])
                self.status[cell.id] = "inflight"

    def finish(self, handle: Any, outcome: dict[str, Any]) -> None:
        # One attempt ended: success, a retry, or a failure for good.
        cell, attempt = self.inflight.pop(handle)
        self.current[:] = []
        display = self.display
        if outcome["status"] == "ok":
            self.status[cell.id] = "ok"
            self.ran.append(cell.id)
            display.advance()
            display.line(
                f"irs-sweep: finished {cell.id} in {outcome['wall_s']:.1f} s"
                + (f" on {outcome['host']}" if outcome.get("host") else "")
            )
            return
        self.errors[cell.id].append(
            {"attempt": attempt, "error": outcome["error"], "host": outcome.get("host")}
        )
        if outcome.get("crashed"):  # the worker could not record it
            self.store.fail_attempt(cell.id, self.invocation, attempt, outcome["error"])
        if attempt <= self.max_retries:
            self.status[cell.id] = "pending"
            display.line(
                f"irs-sweep: {cell.id} attempt {attempt} failed ({outcome['error']}); retrying"
            )
            return
        self.status[cell.id] = "failed"
        self.store.write_record(
            failed_record(cell, self.invocation, self.errors[cell.id], outcome.get("traceback"))
        )
        display.advance()
        display.line(f"irs-sweep: {cell.id} FAILED after {attempt} attempt(s): {outcome['error']}")

    def note_started(self) -> None:
        # Attempts whose marker appeared are running (not merely queued).
        for cell, attempt in self.inflight.values():
            if (cell.id, attempt) not in self.started and self.store.attempt_started(
                cell.id, self.invocation, attempt
            ):
                self.started.add((cell.id, attempt))

    def run(self) -> list[str]:
        if isinstance(self.backend, LocalBackend):
            self.backend.on_start = self.on_start
        try:
            while True:
                self.submit_ready()
                if not self.inflight:
                    break
                self.display.counts(self.counts())
                for handle, outcome in self.backend.wait(list(self.inflight), POLL_S):
                    self.finish(handle, outcome)
                self.note_started()
                self.display.counts(self.counts())
        except BaseException:
            self.backend.cancel(list(self.inflight))
            raise
        return self.ran


def schedule(
    cells: Sequence[Cell],
    store: SweepStore,
    backend: Any,
    status_: dict[str, str],
    *,
    invocation: str,
    max_retries: int,
    display: Progress,
) -> list[str]:
    """Run every ``"pending"`` cell on a backend, dependencies first.

    Parameters
    ----------
    cells : sequence of Cell
        The sweep's cells, in scheduling order.
    store : SweepStore
        Its output folder.
    backend : LocalBackend or RayBackend
        Where the cells run.
    status_ : dict
        Cell id -> ``"pending"`` or ``"done"``; updated in place to ``"ok"``,
        ``"failed"`` or ``"blocked"``.
    invocation : str
        Id of this ``irs-sweep`` invocation.
    max_retries : int
        Extra attempts of a cell that fails.
    display : Progress
        The progress display.

    Returns
    -------
    list of str
        The cells that finished now.
    """
    return _Scheduler(cells, store, backend, status_, invocation, max_retries, display).run()
