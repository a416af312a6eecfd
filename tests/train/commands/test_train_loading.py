"""irs-train --resume: a warning that the folder must be trusted; errors name the file."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
import yaml

from train.commands.train import main

pytestmark = pytest.mark.slow


def files_of(run: Path) -> dict[Path, bytes]:
    return {p: p.read_bytes() for p in run.rglob("*") if p.is_file() and p.name != ".lock"}


def statistics_of_another_observation_size(path: Path) -> None:
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from train.training.envs import make_env

    other = VecNormalize(DummyVecEnv([lambda: make_env("IRS/YawTracking-v1", {"history": 2})]))
    other.save(str(path))


def test_resume_of_a_config_without_sessions_is_one_line_naming_it(
    tiny_run: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run = Path(shutil.copytree(tiny_run, tmp_path / "run"))
    config = run / "config.yaml"
    record = yaml.safe_load(config.read_text())
    del record["sessions"]
    config.write_text(yaml.safe_dump(record))
    before = files_of(run)
    assert main(["--resume", str(run), "--timesteps", "64", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert f"'{config}'" in err
    assert "'sessions'" in err
    assert "Traceback" not in err
    assert files_of(run) == before


def test_resume_with_statistics_of_another_observation_size_names_the_file(
    tiny_run: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run = Path(shutil.copytree(tiny_run, tmp_path / "run"))
    shutil.rmtree(run / "checkpoints")  # nothing to fall back to
    stats = run / "vecnormalize.pkl"
    statistics_of_another_observation_size(stats)
    before = files_of(run)
    assert main(["--resume", str(run), "--timesteps", "64", "--no-progress"]) == 2
    warning, err = capsys.readouterr().err.split("\n", 1)
    assert "irs-train: warning:" in warning
    assert "load only run folders you trust" in warning
    assert err.count("\n") == 1, err
    assert f"'{stats}'" in err
    assert "belongs to another run" in err
    assert "Traceback" not in err
    assert files_of(run) == before


def test_resume_warns_the_folder_must_be_trusted_and_falls_back_past_bad_statistics(
    tiny_run: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run = Path(shutil.copytree(tiny_run, tmp_path / "run"))
    statistics_of_another_observation_size(run / "vecnormalize.pkl")
    assert main(["--resume", str(run), "--timesteps", "64", "--no-progress"]) == 0
    lines = capsys.readouterr().err.splitlines()
    assert any("trust" in line for line in lines)
    skipped = [line for line in lines if "resuming from checkpoints" in line]
    assert len(skipped) == 1
    assert f"'{run / 'vecnormalize.pkl'}'" in skipped[0]
    # The new session's save rewrote every file evaluation reads.
    assert (run / "policy.json").is_file()
    assert (run / "vecnormalize.npz").is_file()
