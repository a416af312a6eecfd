"""The lock is on the folder: deleting ``.lock`` by hand does not let a second process in."""

from __future__ import annotations

import signal
from pathlib import Path

import pytest

from irs_gym.validation import ParameterError
from tests.train.common.test_lock import hold_in_another_process
from train.common.lock import LOCK_FILE, folder_lock


def test_deleting_the_lock_file_does_not_defeat_the_lock(tmp_path: Path) -> None:
    proc = hold_in_another_process(tmp_path)
    try:
        (tmp_path / LOCK_FILE).unlink()  # "stale", a user thinks
        with (
            pytest.raises(ParameterError, match="released when that process exits"),
            folder_lock(tmp_path, lambda holder: f"busy: {holder}"),
        ):
            pass
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        proc.stdout.close()
    with folder_lock(tmp_path, str):  # the owner is gone: free again
        pass


def test_deleting_the_lock_file_in_this_process_does_not_defeat_it(tmp_path: Path) -> None:
    with folder_lock(tmp_path, lambda holder: f"busy: {holder}"):
        (tmp_path / LOCK_FILE).unlink()
        with pytest.raises(ParameterError, match="another process"), folder_lock(tmp_path, str):
            pass
    with folder_lock(tmp_path, str):
        pass


def test_a_run_folder_refusal_says_the_lock_is_released_when_its_owner_exits(
    tmp_path: Path,
) -> None:
    from train.training.runs import lock_run_folder

    with lock_run_folder(tmp_path), pytest.raises(ParameterError) as info:
        lock_run_folder(tmp_path).__enter__()
    message = str(info.value)
    assert "in use by another training process" in message
    assert message.endswith("(the lock is released when that process exits)")
