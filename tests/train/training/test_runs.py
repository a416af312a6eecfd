"""The run folder: session file names, the next session, bad paths, config.yaml read back."""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml

from irs_gym.validation import ParameterError
from train.training.runs import (
    best_mean_return,
    check_run_path,
    check_run_record,
    next_session,
    read_evaluations,
    read_run_config,
    run_totals,
    session_files,
)


def test_every_session_has_its_own_files_and_sb3_keeps_the_monitor_names():
    names = [session_files(k).names() for k in range(4)]
    assert names[0] == ("monitor.csv", "progress.csv", "evaluations.npz")
    assert names[2] == ("monitor_2.monitor.csv", "progress_2.csv", "evaluations_2.npz")
    assert len({n for ns in names for n in ns}) == 12
    # SB3's ResultsWriter appends ".monitor.csv" to any other name.
    assert all(ns[0].endswith("monitor.csv") for ns in names)


def test_next_session_follows_the_records_and_never_reuses_a_log_file(tmp_path: Path):
    assert next_session(tmp_path, {"sessions": []}) == 0
    assert next_session(tmp_path, {"sessions": [{"session": 0}, {"session": 1}]}) == 2
    # A session an older irs-gym never recorded (killed), but whose logs exist.
    (tmp_path / "monitor.csv").write_text("")
    (tmp_path / "progress_1.csv").write_text("")
    assert next_session(tmp_path, {"sessions": []}) == 2


def test_a_run_path_under_a_file_is_refused(tmp_path: Path):
    (tmp_path / "f").write_text("x")
    with pytest.raises(ParameterError, match="is a file, not a folder"):
        check_run_path(tmp_path / "f")
    with pytest.raises(ParameterError, match=r"is under .* which is a file"):
        check_run_path(tmp_path / "f" / "run")
    assert check_run_path(tmp_path / "new" / "run") == tmp_path / "new" / "run"


def test_malformed_config_yaml_is_one_line_naming_the_file(tiny_run: Path, tmp_path: Path):
    run = shutil.copytree(tiny_run, tmp_path / "run")
    (run / "config.yaml").write_text("irs_train: [unclosed\n  resolved: {\n")
    with pytest.raises(ParameterError, match=r"config.yaml' is not valid YAML") as info:
        read_run_config(run)
    assert "\n" not in str(info.value)
    (run / "config.yaml").write_text("- just\n- a list\n")
    with pytest.raises(ParameterError, match="is not an irs-train config"):
        read_run_config(run)


def test_a_config_without_what_a_resume_reads_is_refused_naming_the_entry(tiny_run: Path):
    record = read_run_config(tiny_run)
    check_run_record(record, "config.yaml")
    broken = {**record, "resolved": {**record["resolved"], "n_envs": "four"}}
    with pytest.raises(ParameterError, match=r"resolved.n_envs must be an int"):
        check_run_record(broken, "config.yaml")
    with pytest.raises(ParameterError, match="'sessions' must be a list"):
        check_run_record({**record, "sessions": {"a": 1}}, "config.yaml")


def test_totals_count_only_sessions_that_ended():
    record = yaml.safe_load(
        "resolved: {timesteps: 100, num_timesteps: 300}\n"
        "sessions: [{wall_s: 2.5}, {status: running}, {wall_s: 1.0}]\n"
    )
    assert run_totals(record) == (300, 3.5)


def test_evaluations_of_every_session_are_read_and_the_best_is_their_best(tmp_path: Path):
    assert best_mean_return(tmp_path) == -math.inf
    np.savez(tmp_path / "evaluations.npz", timesteps=[10, 20], results=[[1.0, 3.0], [5.0, 5.0]])
    np.savez(tmp_path / "evaluations_2.npz", timesteps=[30], results=[[7.0, 9.0]])
    np.savez(tmp_path / "evaluations_10.npz", timesteps=[40], results=[[0.0, 0.0]])
    (tmp_path / "evaluations_1.npz").write_bytes(b"truncated")  # unreadable: left out
    logs = read_evaluations(tmp_path)
    assert [name for name, _ in logs] == ["evaluations.npz", "evaluations_2.npz",
                                          "evaluations_10.npz"]  # fmt: skip
    assert best_mean_return(tmp_path) == 8.0
