"""Loading a run's files back: a bad file is one line naming it; a resume falls back."""

from __future__ import annotations

import shutil
import zipfile
from pathlib import Path

import pytest

from irs_gym.validation import ParameterError
from train.training.algos import algo_class
from train.training.loading import load_model, load_normalizer, model_timesteps, resume_point

PPO = algo_class("ppo")


def garbage_policy(path: Path) -> None:
    """Replace the policy weights inside an SB3 zip with garbage."""
    with zipfile.ZipFile(path) as archive:
        members = {n: archive.read(n) for n in archive.namelist()}
    members["policy.pth"] = b"not a torch file" * 100
    with zipfile.ZipFile(path, "w") as archive:
        for name, data in members.items():
            archive.writestr(name, data)


@pytest.fixture
def run(tiny_run: Path, tmp_path: Path) -> Path:
    return Path(shutil.copytree(tiny_run, tmp_path / "run"))


@pytest.mark.parametrize("damage", ["truncate", "garbage_policy", "empty"])
def test_a_damaged_model_is_one_line_naming_the_file(run: Path, damage: str):
    path = run / "model.zip"
    if damage == "truncate":
        path.write_bytes(path.read_bytes()[: path.stat().st_size // 3])
    elif damage == "garbage_policy":
        garbage_policy(path)
    else:
        path.write_bytes(b"")
    with pytest.raises(ParameterError, match=r"model\.zip' is not a loadable PPO model") as info:
        load_model(PPO, path)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("content", [b"\x80\x04\x95", b"", "a pickled str"])
def test_damaged_statistics_are_one_line_naming_the_file(run: Path, content: bytes | str):
    import pickle

    path = run / "vecnormalize.pkl"
    path.write_bytes(content if isinstance(content, bytes) else pickle.dumps(content))
    with pytest.raises(ParameterError, match=r"vecnormalize\.pkl' holds") as info:
        load_normalizer(path)
    assert "\n" not in str(info.value)


def test_resume_starts_from_the_newest_model_that_loads(run: Path):
    assert model_timesteps(run / "model.zip") == 1024
    point = resume_point(run, PPO, normalize=True)
    assert point.model == run / "model.zip"
    assert point.timesteps == 1024
    assert point.skipped == ()
    # A corrupt model.zip falls back to the newest checkpoint with its statistics.
    (run / "model.zip").write_bytes(b"PK\x03\x04 cut short")
    point = resume_point(run, PPO, normalize=True)
    assert point.model == run / "checkpoints" / "model_1024_steps.zip"
    assert point.normalizer == run / "checkpoints" / "model_vecnormalize_1024_steps.pkl"
    # A checkpoint without its statistics does not count when the run normalizes.
    point.normalizer.unlink()
    point = resume_point(run, PPO, normalize=True)
    assert point.model.name == "model_512_steps.zip"
    assert any("statistics" in s for s in point.skipped)


def test_resume_with_no_loadable_model_is_refused_naming_the_newest(run: Path):
    for path in [run / "model.zip", *(run / "checkpoints").glob("*.zip")]:
        path.write_bytes(path.read_bytes()[:100])
    with pytest.raises(ParameterError, match=r"none of its 3 model file\(s\) loads") as info:
        resume_point(run, PPO, normalize=True)
    assert "model_1024_steps.zip" in str(info.value)
    assert "\n" not in str(info.value)
