"""Resume is append-only: every session its own record, seed and logs; nothing earlier lost."""

from __future__ import annotations

import shutil
import signal
from pathlib import Path

import numpy as np
import pytest

from irs_gym.validation import ParameterError
from tests.train.conftest import TINY_ARGV, session_records, start_irs_train, wait_for
from train.training.runs import read_evaluations
from train.training.session import SESSION_SEED_STEP, resume_training

pytestmark = pytest.mark.slow


def evaluation_count(run: Path) -> int:
    logs = dict(read_evaluations(run))
    return len(logs["evaluations.npz"]["timesteps"]) if "evaluations.npz" in logs else 0


def test_sigint_then_resume_keeps_every_evaluation_and_names_the_new_logs(tmp_path: Path):
    run = tmp_path / "K"
    flags = ["--checkpoint-freq", "256", "--eval-freq", "256", "--eval-episodes", "1"]
    proc = start_irs_train(["--timesteps", "200000", *flags, "--out", str(run), *TINY_ARGV])
    try:
        wait_for(lambda: evaluation_count(run) >= 2, proc, 120)
    finally:
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=60) == 130  # interrupted: saved and recorded
        proc.stderr.close()
    (first,) = session_records(run)
    assert first["status"] == "interrupted"
    evaluations = (run / "evaluations.npz").read_bytes()
    progress = (run / "progress.csv").read_bytes()
    monitor = (run / "monitor.csv").read_bytes()
    resume_training(run, 256, progress_bar=False)
    sessions = session_records(run)
    assert [s["session"] for s in sessions] == [0, 1]
    assert sessions[1]["status"] == "finished"
    assert sessions[1]["seed"] == sessions[0]["seed"] + SESSION_SEED_STEP
    assert sessions[1]["start_timesteps"] == first["end_timesteps"]
    assert sessions[1]["files"] == {
        "monitor": "monitor_1.monitor.csv",
        "progress": "progress_1.csv",
        "evaluations": "evaluations_1.npz",
    }
    for name in sessions[1]["files"].values():
        assert (run / name).is_file(), name
    assert not list(run.glob("*.csv.monitor.csv"))
    # The first session's logs are as it left them.
    assert (run / "evaluations.npz").read_bytes() == evaluations
    assert (run / "progress.csv").read_bytes() == progress
    assert (run / "monitor.csv").read_bytes() == monitor
    later = dict(read_evaluations(run))["evaluations_1.npz"]["timesteps"]
    assert later.min() > first["end_timesteps"] - 256


def test_best_model_is_replaced_only_by_a_better_one_than_every_session_had(tiny_run, tmp_path):
    run = Path(shutil.copytree(tiny_run, tmp_path / "run"))
    best = (run / "best" / "best_model.zip").read_bytes()
    # An earlier session that evaluated far better than any PPO of 1k steps can.
    log = dict(np.load(run / "evaluations.npz"))
    np.savez(run / "evaluations.npz", **{**log, "results": np.full_like(log["results"], 1e9)})
    resume_training(run, 512, progress_bar=False)
    assert len(dict(read_evaluations(run))["evaluations_1.npz"]["timesteps"]) >= 1
    assert (run / "best" / "best_model.zip").read_bytes() == best


def test_resume_after_a_corrupt_model_continues_from_the_newest_checkpoint(tiny_run, tmp_path):
    run = Path(shutil.copytree(tiny_run, tmp_path / "run"))
    (run / "model.zip").write_bytes(b"cut short")
    resume_training(run, 128, progress_bar=False)
    second = session_records(run)[1]
    assert second["resumed_from"] == "checkpoints/model_1024_steps.zip"
    assert second["start_timesteps"] == 1024
    assert second["end_timesteps"] >= 1024 + 128


def test_resume_with_every_model_corrupt_is_refused_without_touching_a_file(tiny_run, tmp_path):
    run = Path(shutil.copytree(tiny_run, tmp_path / "run"))
    for path in [run / "model.zip", *(run / "checkpoints").glob("*.zip")]:
        path.write_bytes(path.read_bytes()[:500])
    before = {p: p.read_bytes() for p in run.rglob("*") if p.is_file() and p.name != ".lock"}
    with pytest.raises(ParameterError, match=r"cannot resume .* none of its 3 model file"):
        resume_training(run, 128, progress_bar=False)
    after = {p: p.read_bytes() for p in run.rglob("*") if p.is_file() and p.name != ".lock"}
    assert after == before
