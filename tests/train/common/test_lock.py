"""The folder lock: one holder at a time, the refusal names it, a killed holder frees it."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from irs_gym.validation import ParameterError
from train.common.lock import LOCK_FILE, folder_lock, lock_holder

ROOT = Path(__file__).resolve().parents[3]
HOLD = (
    "import sys, time\n"
    "from train.common.lock import folder_lock\n"
    "with folder_lock(sys.argv[1], lambda h: h):\n"
    "    print('held', flush=True)\n"
    "    time.sleep(60)\n"
)


def hold_in_another_process(folder: Path) -> subprocess.Popen:
    """A process that holds the folder's lock until it is killed."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(
        [sys.executable, "-c", HOLD, str(folder)], cwd=ROOT, env=env,
        stdout=subprocess.PIPE, text=True,
    )  # fmt: skip
    assert proc.stdout is not None
    assert proc.stdout.readline().strip() == "held"
    return proc


def test_a_second_holder_in_this_process_is_refused_and_the_lock_is_released(tmp_path: Path):
    with folder_lock(tmp_path, lambda holder: f"busy: {holder}"):
        assert lock_holder(tmp_path) == f"pid {os.getpid()} on {os.uname().nodename}"
        with (
            pytest.raises(ParameterError, match=f"busy: pid {os.getpid()} on "),
            folder_lock(tmp_path, lambda holder: f"busy: {holder}"),
        ):
            pass
    with folder_lock(tmp_path, str):  # released
        pass
    assert (tmp_path / LOCK_FILE).read_text() == ""  # no stale owner left behind


def test_another_process_holding_the_lock_is_named_and_a_kill_frees_it(tmp_path: Path):
    proc = hold_in_another_process(tmp_path)
    try:
        with (
            pytest.raises(ParameterError, match=f"pid {proc.pid} on"),
            folder_lock(tmp_path, lambda holder: f"held by {holder}"),
        ):
            pass
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        proc.stdout.close()
    t0 = time.monotonic()
    with folder_lock(tmp_path, str):  # the OS released it with the process
        assert time.monotonic() - t0 < 5
