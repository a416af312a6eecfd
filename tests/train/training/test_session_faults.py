"""SIGKILL at random points, then resume: every earlier row of every log is still there.

A run is killed three times, each time at a random moment of its session (while
it trains, evaluates, writes a checkpoint or a log), and resumed after each
kill; the last session runs to its end. Every log (``progress*.csv``, the
monitor files, ``evaluations*.npz``) is read just before each kill and just
after it, and every row read then must still be there, unchanged, at the end.
The kill moments come from ``IRS_FAULT_SEED`` when it is set (to replay a
failure), else from a fresh seed that failure messages print.
"""

from __future__ import annotations

import csv
import io
import os
import random
import signal
import time
from pathlib import Path

import numpy as np
import pytest

from tests.train.conftest import TINY_ARGV, session_records, start_irs_train, wait_for
from train.training.runs import read_evaluations

pytestmark = pytest.mark.slow

KILLS = 3
SEED = int(os.environ.get("IRS_FAULT_SEED", random.SystemRandom().randrange(2**31)))


def csv_rows(path: Path) -> list[dict[str, str]]:
    """The complete rows of a CSV log (a monitor's JSON first line skipped)."""
    text = path.read_text()
    text = text[: text.rfind("\n") + 1]  # a row still being written is not a row yet
    if text.startswith("#"):
        text = text.split("\n", 1)[1]
    return list(csv.DictReader(io.StringIO(text)))


def snapshot(run: Path) -> dict[str, list]:
    """Every row of every log of the run, by file."""
    logs: dict[str, list] = {}
    for path in [*run.glob("progress*.csv"), *run.glob("monitor*.csv")]:
        logs[path.name] = csv_rows(path)
    for name, data in read_evaluations(run):
        logs[name] = [
            (int(t), tuple(r))
            for t, r in zip(data["timesteps"], np.asarray(data["results"]), strict=True)
        ]
    return logs


def assert_kept(earlier: dict[str, list], final: dict[str, list], when: str) -> None:
    for name, rows in earlier.items():
        assert name in final, f"{name} ({when}) is gone; IRS_FAULT_SEED={SEED}"
        later = final[name]
        assert len(later) >= len(rows), f"{name} lost rows ({when}); IRS_FAULT_SEED={SEED}"
        for i, row in enumerate(rows):
            if isinstance(row, dict):  # a new column may pad a CSV row; its values stay
                kept = {k: later[i].get(k) for k in row}
                assert kept == row, f"{name} row {i} changed ({when}); IRS_FAULT_SEED={SEED}"
            else:
                assert later[i] == row, f"{name} row {i} changed ({when}); IRS_FAULT_SEED={SEED}"


def test_sigkill_at_random_points_then_resume_keeps_every_earlier_log_row(tmp_path: Path):
    rng = random.Random(SEED)
    run = tmp_path / "K"
    flags = ["--checkpoint-freq", "128", "--eval-freq", "256", "--eval-episodes", "1"]
    first = ["--timesteps", "200000", *flags, "--out", str(run), *TINY_ARGV]
    seen: list[tuple[str, dict[str, list]]] = []
    t0 = time.monotonic()
    for kill in range(KILLS):
        argv = first if kill == 0 else ["--resume", str(run), "--timesteps", "200000",
                                        "--no-progress"]  # fmt: skip
        proc = start_irs_train(argv)
        try:
            # Wait until this session trains (its record, one checkpoint of its own), then
            # let it run for a random while.
            wait_for(lambda k=kill: len(session_records(run)) == k + 1, proc, 90)
            done = len(list((run / "checkpoints").glob("model_*_steps.zip")))
            wait_for(
                lambda d=done: len(list((run / "checkpoints").glob("model_*_steps.zip"))) > d,
                proc, 60,
            )  # fmt: skip
            time.sleep(rng.uniform(0.0, 1.5))
            seen.append((f"before kill {kill}", snapshot(run)))
        finally:
            proc.send_signal(signal.SIGKILL)
            proc.wait()
            proc.stderr.close()
        seen.append((f"after kill {kill}", snapshot(run)))
    proc = start_irs_train(["--resume", str(run), "--timesteps", "256", "--no-progress"])
    assert proc.wait(timeout=120) == 0, proc.stderr.read()
    proc.stderr.close()
    final = snapshot(run)
    for when, earlier in seen:
        assert_kept(earlier, final, when)
    sessions = session_records(run)
    assert [s["session"] for s in sessions] == list(range(KILLS + 1))
    assert [s["status"] for s in sessions] == ["running"] * KILLS + ["finished"]
    assert len({s["seed"] for s in sessions}) == KILLS + 1
    assert len({n for s in sessions for n in s["files"].values()}) == 3 * (KILLS + 1)
    assert time.monotonic() - t0 < 240, "the fault test should stay near a minute"
