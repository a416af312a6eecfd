"""How a session ends: SIGTERM/SIGHUP, Ctrl-C during a checkpoint, a full disk, ``--out .``.

Issue 22, defects 4 (sizes), 11, 12, 13 (irs-train) and 14.
"""

from __future__ import annotations

import errno
import os
import signal
import time
from pathlib import Path

import pytest

from tests.train.conftest import TINY_ARGV, TINY_ENV, TINY_PPO, session_records, start_irs_train
from tests.train.conftest import wait_for as wait_until
from train.commands.train import main
from train.common.cli import MAX_ENVS
from train.training.config import TrainConfig
from train.training.runs import MODEL_FILE, VECNORMALIZE_FILE
from train.training.session import resume_training, run_training


def _config(out: Path, **changes: object) -> TrainConfig:
    values: dict = {
        "algo": "ppo", "timesteps": 256, "n_envs": 2, "seed": 0, "env_kwargs": dict(TINY_ENV),
        "hyperparams": TINY_PPO, "eval_freq": 0, "checkpoint_freq": 128, "out": str(out),
        "progress_bar": False, "tensorboard": False,
    }  # fmt: skip
    values.update(changes)
    return TrainConfig(**values)


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP])
def test_a_signal_saves_the_model_and_marks_the_session_interrupted(
    sig: signal.Signals, tmp_path: Path
) -> None:
    run = tmp_path / "r"
    argv = ["--timesteps", "1000000", "--eval-freq", "0", "--checkpoint-freq", "0",
            "--out", str(run), *TINY_ARGV]  # fmt: skip
    proc = start_irs_train(argv)
    try:
        wait_until(lambda: (run / "progress.csv").is_file() and
                   len((run / "progress.csv").read_text().splitlines()) > 1, proc, 120)  # fmt: skip
        proc.send_signal(sig)
        assert proc.wait(timeout=60) == 128 + sig
        err = proc.stderr.read()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        proc.stderr.close()
    assert err == f"irs-train: interrupted ({sig.name})\n"
    (session,) = session_records(run)
    assert session["status"] == "interrupted"
    assert session["end_timesteps"] > 0
    assert (run / MODEL_FILE).is_file()  # before any checkpoint: the folder resumes
    assert resume_training(run, 64, progress_bar=False) == run


def test_ctrl_c_during_a_checkpoint_save_waits_for_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from stable_baselines3 import PPO

    save = PPO.save

    def interrupted_save(self: PPO, path: str, *args: object, **kwargs: object) -> None:
        if Path(path).parent.name == "checkpoints":
            os.kill(os.getpid(), signal.SIGINT)  # Ctrl-C as the checkpoint is written
        save(self, path, *args, **kwargs)

    monkeypatch.setattr(PPO, "save", interrupted_save)
    run = tmp_path / "r"
    with pytest.raises(KeyboardInterrupt):
        run_training(_config(run, timesteps=4096))
    (session,) = session_records(run)
    assert session["status"] == "interrupted"
    checkpoint = run / "checkpoints" / "model_128_steps.zip"
    assert checkpoint.is_file()
    PPO.load(str(checkpoint))  # whole
    assert (run / MODEL_FILE).is_file()
    assert list(run.rglob(".*tmp*")) == []


def _disk_full(*args: object, **kwargs: object) -> None:
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


def test_the_model_is_saved_before_the_statistics(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from stable_baselines3.common.vec_env import VecNormalize

    monkeypatch.setattr(VecNormalize, "save", _disk_full)
    run = tmp_path / "r"
    with pytest.raises(OSError, match="could not save the model") as info:
        run_training(_config(run, checkpoint_freq=0))
    assert "No space left on device" in str(info.value)
    assert (run / MODEL_FILE).is_file()  # the model was kept
    assert not (run / VECNORMALIZE_FILE).exists()
    (session,) = session_records(run)
    assert session["status"] == "failed"
    assert "No space left on device" in session["error"]


def test_a_failed_final_save_is_recorded_and_the_run_resumes_from_its_checkpoint(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from stable_baselines3 import PPO

    save = PPO.save

    def full_at_the_end(self: PPO, path: str, *args: object, **kwargs: object) -> None:
        if Path(path).parent.name != "checkpoints":
            _disk_full()
        save(self, path, *args, **kwargs)

    monkeypatch.setattr(PPO, "save", full_at_the_end)
    run = tmp_path / "r"
    argv = ["--timesteps", "256", "--eval-freq", "0", "--checkpoint-freq", "128",
            "--out", str(run), *TINY_ARGV]  # fmt: skip
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "could not save the model" in err
    assert "No space left on device" in err
    assert not (run / MODEL_FILE).exists()
    (session,) = session_records(run)
    assert session["status"] == "failed"
    monkeypatch.setattr(PPO, "save", save)  # space again
    assert main(["--resume", str(run), "--timesteps", "128", "--no-progress"]) == 0
    sessions = session_records(run)
    assert [s["status"] for s in sessions] == ["failed", "finished"]
    assert sessions[1]["resumed_from"] == "checkpoints/model_256_steps.zip"
    assert (run / MODEL_FILE).is_file()


def test_out_and_resume_in_the_current_folder_with_evaluation_on(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (tmp_path / "x").mkdir()
    monkeypatch.chdir(tmp_path / "x")
    argv = ["--out", ".", "--timesteps", "128", "--eval-freq", "64", "--eval-episodes", "1",
            "--checkpoint-freq", "0", *TINY_ARGV]  # fmt: skip
    assert main(argv) == 0
    assert Path("evaluations.npz").is_file()
    assert main(["--resume", ".", "--timesteps", "128", "--no-progress"]) == 0
    assert Path("evaluations_1.npz").is_file()
    assert [s["status"] for s in session_records(Path())] == ["finished", "finished"]


@pytest.mark.parametrize("flags", [["--n-envs", "100000000"], ["--eval-episodes", "100000000"]])
def test_env_counts_are_bounded_before_anything_is_allocated(
    flags: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "r"
    t0 = time.perf_counter()
    assert main(["--timesteps", "64", "--out", str(out), *TINY_ARGV, *flags]) == 2
    assert time.perf_counter() - t0 < 30
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert f"[1, {MAX_ENVS}]" in err
    assert not out.exists()


def test_irs_eval_seeds_are_bounded(capsys: pytest.CaptureFixture[str]) -> None:
    from train.commands.evaluate import main as irs_eval

    assert irs_eval(["--policies", "dac", "--seeds", "1000000000000", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("irs-eval: error: seeds must be an int in [1, 65536]")


def test_a_run_config_with_too_many_envs_is_refused_on_resume(tmp_path: Path) -> None:
    import yaml

    from irs_gym.validation import ParameterError

    run = run_training(_config(tmp_path / "r", timesteps=128, checkpoint_freq=0))
    config = yaml.safe_load((run / "config.yaml").read_text())
    config["resolved"]["n_envs"] = 100_000_000
    (run / "config.yaml").write_text(yaml.safe_dump(config))
    with pytest.raises(ParameterError, match=f"n_envs must be at most {MAX_ENVS}"):
        resume_training(run, 64, progress_bar=False)
