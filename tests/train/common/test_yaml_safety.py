"""One YAML loader for everything irs-train and irs-sweep read: aliases and deep nesting refused.

A YAML alias bomb (issue 22, defect 2) is a few hundred bytes whose aliases
stand for 9**9 leaves; expanded, it took 2.1 GB in 21 s. Every reader refuses
it at once, with one line.
"""

from __future__ import annotations

import time
from pathlib import Path

import pytest
import yaml

from irs_gym.validation import ParameterError
from train.common.files import YAML_MAX_DEPTH, load_yaml

BOMB = (
    "{driver_options: {"
    + ", ".join(
        f"l{i}: &l{i} [" + ",".join([f"*l{i - 1}" if i else "1"] * 9) + "]" for i in range(9)
    )
    + "}}"
)


def test_load_yaml_reads_plain_yaml_as_safe_load_does() -> None:
    text = "a: [1, 2.5, x]\nb: {c: null, d: true}\ne: &anchor 3\n"
    assert load_yaml(text) == yaml.safe_load(text)
    assert load_yaml("") is None


def test_load_yaml_refuses_an_alias_and_deep_nesting() -> None:
    with pytest.raises(yaml.YAMLError, match=r"aliases \(\*a\) are not accepted"):
        load_yaml("x: &a [1]\ny: *a\n")
    deep = "[" * (YAML_MAX_DEPTH + 1) + "]" * (YAML_MAX_DEPTH + 1)
    with pytest.raises(yaml.YAMLError, match=f"deeper than {YAML_MAX_DEPTH}"):
        load_yaml(deep)
    ok = "[" * YAML_MAX_DEPTH + "]" * YAML_MAX_DEPTH
    assert load_yaml(ok) is not None


def test_the_alias_bomb_is_refused_in_under_a_second_by_env_kwargs() -> None:
    from train.training.env_options import parse_env_kwargs

    t0 = time.perf_counter()
    with pytest.raises(ParameterError, match="aliases") as info:
        parse_env_kwargs(BOMB)
    assert time.perf_counter() - t0 < 1.0
    assert "\n" not in str(info.value)


def test_the_alias_bomb_is_refused_by_irs_train(capsys: pytest.CaptureFixture[str]) -> None:
    from train.commands.train import main

    t0 = time.perf_counter()
    assert main(["--env-kwargs", BOMB, "--timesteps", "64"]) == 2
    assert time.perf_counter() - t0 < 1.0
    err = capsys.readouterr().err
    assert err.startswith("irs-train: error: --env-kwargs is not valid YAML/JSON: ")
    assert "aliases" in err
    assert err.count("\n") == 1
    assert main(["--hyperparams", "gamma=*x", "--timesteps", "64"]) == 2


def test_the_alias_bomb_is_refused_in_a_run_config(tmp_path: Path) -> None:
    from train.training.runs import read_run_config

    (tmp_path / "config.yaml").write_text(f"irs_train: {{}}\nenv_kwargs: {BOMB}\n")
    (tmp_path / "model.zip").write_bytes(b"")
    t0 = time.perf_counter()
    with pytest.raises(ParameterError, match=r"is not valid YAML: .*aliases"):
        read_run_config(tmp_path)
    assert time.perf_counter() - t0 < 1.0


def test_the_alias_bomb_is_refused_in_a_sweep_training_condition(tmp_path: Path) -> None:
    from train.sweep.load import load_spec

    spec = tmp_path / "spec.yml"
    spec.write_text(
        f"name: bomb\nseeds: [0]\nalgorithms: {{ppo: {{}}}}\ntraining_conditions: {{c: {BOMB}}}\n"
    )
    t0 = time.perf_counter()
    with pytest.raises(ParameterError, match=r"is not valid YAML: .*aliases"):
        load_spec(spec)
    assert time.perf_counter() - t0 < 1.0


def test_a_hyperparameter_file_with_an_alias_is_refused(tmp_path: Path) -> None:
    from train.training.hyperparams import load_hyperparams

    path = tmp_path / "hp.yml"
    path.write_text("IRS/YawTracking-v1:\n  a: &a [1, 2]\n  b: *a\n")
    with pytest.raises(ParameterError, match="not valid YAML"):
        load_hyperparams("ppo", "IRS/YawTracking-v1", path)
