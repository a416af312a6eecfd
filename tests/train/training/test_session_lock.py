"""One process writes a run folder at a time: every second writer is refused, naming the owner."""

from __future__ import annotations

import os
import signal
import threading
from pathlib import Path

import pytest

from irs_gym.validation import ParameterError
from tests.train.common.test_lock import hold_in_another_process
from tests.train.conftest import (
    TINY_ARGV,
    TINY_ENV,
    TINY_PPO,
    session_records,
    start_irs_train,
    wait_for,
)
from train.commands.train import main
from train.training.config import TrainConfig
from train.training.session import run_training

pytestmark = pytest.mark.slow


def tiny_config(out: Path, **changes) -> TrainConfig:
    fields = {"timesteps": 128, "n_envs": 2, "env_kwargs": dict(TINY_ENV), "hyperparams": TINY_PPO,
              "eval_freq": 0, "checkpoint_freq": 0, "out": str(out), "progress_bar": False,
              "tensorboard": False}  # fmt: skip
    return TrainConfig(**{**fields, **changes})


def test_training_into_a_folder_another_process_holds_is_refused_naming_it(tmp_path: Path):
    out = tmp_path / "run"
    out.mkdir()
    holder = hold_in_another_process(out)
    try:
        owner = f"in use by another training process \\(pid {holder.pid} on"
        with pytest.raises(ParameterError, match=owner):
            run_training(tiny_config(out))
        assert sorted(p.name for p in out.iterdir()) == [".lock"]  # nothing written
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait()
        holder.stdout.close()
    run_training(tiny_config(out))  # the killed owner left no lock behind
    assert [s["status"] for s in session_records(out)] == ["finished"]


def test_resume_while_the_run_trains_is_refused_and_the_run_is_untouched(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run = tmp_path / "R"
    proc = start_irs_train(["--timesteps", "200000", "--checkpoint-freq", "256", "--eval-freq", "0",
                            "--out", str(run), *TINY_ARGV])  # fmt: skip
    try:
        # The session is recorded when it starts, with the pid that owns the folder.
        wait_for(lambda: [s.get("pid") for s in session_records(run)] == [proc.pid], proc, 90)
        wait_for(lambda: (run / "checkpoints" / "model_256_steps.zip").is_file(), proc, 60)
        for argv in (["--resume", str(run), "--timesteps", "64"],
                     ["--timesteps", "64", "--out", str(run)]):  # fmt: skip
            assert main([*argv, "--no-progress"]) == 2
            err = capsys.readouterr().err
            assert err.count("\n") == 1, err
            assert f"is in use by another training process (pid {proc.pid} on " in err
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        proc.stderr.close()
    (session,) = session_records(run)
    assert session["status"] == "running"  # killed: the record says it never ended
    for name in ("progress.csv", "monitor.csv"):
        assert b"\0" not in (run / name).read_bytes()


def test_two_in_process_runs_started_at_once_on_one_folder_give_one_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "R"
    argv = ["--timesteps", "256", "--eval-freq", "0", "--checkpoint-freq", "0", "--out", str(out),
            *TINY_ARGV]  # fmt: skip
    start = threading.Barrier(2)
    codes: list[int] = []

    def run() -> None:
        start.wait()
        codes.append(main(argv))

    threads = [threading.Thread(target=run) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=120)
    assert sorted(codes) == [0, 2]
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert f"in use by another training process (pid {os.getpid()}" in err or "already holds" in err
    sessions = session_records(out)
    assert [s["status"] for s in sessions] == ["finished"]
    lines = (out / "progress.csv").read_text().splitlines()
    assert "\0" not in "".join(lines)
    assert len({len(line.split(",")) for line in lines}) == 1  # one writer's rows only
