"""A --hyperparams-file path as the docs write it works from any working directory."""

from __future__ import annotations

from pathlib import Path

import pytest

from irs_gym.validation import ParameterError
from train.training.hyperparams import HYPERPARAMS_DIR, load_hyperparams

ENV = "IRS/YawTracking-v1"


@pytest.mark.parametrize("given", ["train/hyperparams/ppo_big_batch.yml", "ppo_big_batch.yml"])
def test_the_shipped_file_is_found_outside_the_checkout(
    given: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # As after a wheel install: the working directory has no train/ folder.
    monkeypatch.chdir(tmp_path)
    expected = load_hyperparams("ppo", ENV, HYPERPARAMS_DIR / "ppo_big_batch.yml")
    assert load_hyperparams("ppo", ENV, given) == expected


def test_a_local_file_comes_first(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    local = tmp_path / "train" / "hyperparams" / "ppo_big_batch.yml"
    local.parent.mkdir(parents=True)
    local.write_text(f"{ENV}:\n  n_envs: 3\n")
    assert load_hyperparams("ppo", ENV, "train/hyperparams/ppo_big_batch.yml") == {"n_envs": 3}


def test_a_missing_file_names_the_shipped_ones(tmp_path: Path) -> None:
    with pytest.raises(ParameterError, match=r"'nope.yml' does not exist .*ppo_big_batch.yml"):
        load_hyperparams("ppo", ENV, "nope.yml")
