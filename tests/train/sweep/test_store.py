"""The sweep's results store: exact JSON, records, attempts, run folders, the folder lock."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from irs_gym.validation import ParameterError
from train.sweep.store import SweepStore, dumps


def test_dumps_round_trips_floats_exactly_and_keeps_nan() -> None:
    values = [0.1 + 0.2, 1e-300, -2.5e17, math.pi, float(np.float64(1 / 3))]
    data = {"x": values, "n": np.float64(0.7), "i": np.int64(3), "nan": math.nan, "t": (1, 2)}
    back = json.loads(dumps(data))
    assert back["x"] == values  # bit for bit
    assert back["n"] == 0.7
    assert back["i"] == 3
    assert math.isnan(back["nan"])
    assert back["t"] == [1, 2]
    with pytest.raises(TypeError, match="cannot store"):
        dumps({"f": object()})


def test_a_cell_is_finished_only_with_an_ok_record_of_its_fingerprint(tmp_path: Path) -> None:
    store = SweepStore(tmp_path)
    assert not store.is_finished("c", "fp1")
    store.write_record({"cell": "c", "status": "failed", "fingerprint": "fp1"})
    assert not store.is_finished("c", "fp1")
    store.write_record({"cell": "c", "status": "ok", "fingerprint": "fp1"})
    assert store.is_finished("c", "fp1")
    assert not store.is_finished("c", "fp2")  # its settings changed
    store.record_path("d").write_text('{"cell": "d", "status": "ok", "finger')  # torn file
    assert store.read_record("d") is None


def test_attempt_markers_record_start_and_error(tmp_path: Path) -> None:
    store = SweepStore(tmp_path)
    store.start_attempt("c", "inv", 1)
    assert store.attempt_started("c", "inv", 1)
    assert not store.attempt_started("c", "inv", 2)
    store.fail_attempt("c", "inv", 1, "ValueError: bad")
    (marker,) = store.attempts("c")
    assert marker["error"] == "ValueError: bad"
    assert marker["attempt"] == 1
    assert Path(marker["code"], "train", "sweep", "store.py").is_file()


def test_commit_run_replaces_a_stale_run_folder(tmp_path: Path) -> None:
    store = SweepStore(tmp_path)
    stale = store.run_dir("r")
    stale.mkdir(parents=True)
    (stale / "old.txt").write_text("old")
    partial = store.partial_dir("r", "tok")
    partial.mkdir(parents=True)
    (partial / "model.zip").write_text("new")
    store.partial_dir("x", "other").mkdir()
    assert store.commit_run(partial, "r") == stale
    assert sorted(p.name for p in stale.iterdir()) == ["model.zip"]
    assert store.clean_partial() == 1  # the other attempt's leftover
    assert not any(partial.parent.iterdir())


def test_second_sweep_on_the_same_folder_is_refused(tmp_path: Path) -> None:
    store = SweepStore(tmp_path)
    with (
        store.lock(),
        pytest.raises(ParameterError, match="in use by another irs-sweep"),
        SweepStore(tmp_path).lock(),
    ):
        pass
    with store.lock():  # released
        pass
