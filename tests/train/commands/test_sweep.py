"""irs-sweep on the command line: bad specs refused up front, dry runs, --help."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import yaml

from tests.train.sweep.test_spec import small_spec
from train.commands.sweep import main


def _write(tmp_path: Path, spec: dict) -> str:
    path = tmp_path / "spec.yml"
    path.write_text(yaml.safe_dump(spec))
    return str(path)


@pytest.mark.parametrize(
    ("spec", "argv", "needle"),
    [
        (small_spec(algorithms={"x": {"algo": "dqn"}}), [], "unknown algo 'dqn'"),
        (small_spec(env_id="CartPole-v1"), [], "unknown env id 'CartPole-v1'"),
        (small_spec(baselines=["pid"]), [], "unknown baseline 'pid'"),
        (small_spec(algorithms={}, baselines=[]), [], "empty grid"),
        (small_spec(seeds=[]), [], "empty grid: seeds is empty"),
        (small_spec(training_conditions={}), [], "empty grid: training_conditions"),
        (small_spec(seed=[0]), [], "unknown key(s) ['seed']"),
        (small_spec(evaluation={"maneuvers": ["slalom"]}), [], "unknown maneuver 'slalom'"),
        (small_spec(training_conditions={"c": {"sped": 3.0}}), [], "training_conditions.c"),
        (small_spec(algorithms={"p p": {}}), [], "algorithm name 'p p'"),
        (small_spec(), ["--algos", "dqn"], "unknown algorithm 'dqn'"),
        (small_spec(), ["--conditions", "wet"], "unknown training condition"),
        (small_spec(), ["--speeds", "fast"], "--speeds takes numbers"),
        (small_spec(), ["--backend", "local", "--address", "auto"], "--address auto needs Ray"),
        (small_spec(), ["--timesteps", "0"], "timesteps"),
        ("no/such/spec.yml", [], "does not exist"),
    ],
)
def test_bad_spec_exits_2_with_one_line_before_any_cell(
    spec: dict | str,
    argv: list[str],
    needle: str,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    path = spec if isinstance(spec, str) else _write(tmp_path, spec)
    out = tmp_path / "out"
    assert main([path, "--out", str(out), "--backend", "local", *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("irs-sweep: error:")
    assert err.count("\n") == 1
    assert needle in err
    assert not out.exists()  # nothing started


def test_dry_run_lists_the_cells_and_writes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    assert main([_write(tmp_path, small_spec()), "--out", str(out), "--dry-run"]) == 0
    text = capsys.readouterr().out
    assert "train-a2c-fixed-s1" in text
    assert re.search(r"eval-ppo-fixed-s0 +eval .* train-ppo-fixed-s0", text)
    assert "9 cells (4 training, 5 evaluation)" in text
    assert not out.exists()


def test_help_works(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--help"]) == 0
    assert capsys.readouterr().out.startswith("usage: irs-sweep")


def test_algos_flag_without_names_keeps_only_the_baselines(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = _write(tmp_path, small_spec())
    assert main([path, "--out", str(tmp_path / "o"), "--algos", "--dry-run"]) == 0
    assert "1 cells (0 training, 1 evaluation)" in capsys.readouterr().out
