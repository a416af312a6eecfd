"""``irs-sweep --dry-run`` refuses what would fail every cell; a report makes nothing.

Issue 22, defects 4 (evaluation seeds) and 17.
"""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from tests.train.sweep.test_spec import small_spec
from train.commands.sweep import main


def _write(tmp_path: Path, spec: dict | str) -> str:
    path = tmp_path / "spec.yml"
    path.write_text(spec if isinstance(spec, str) else yaml.safe_dump(spec))
    return str(path)


BAD_SPECS = [
    (small_spec(algorithms={"ppo": {"algo": "ppo", "hyperparams": {"bogus_lr": 0.1}}}),
     "unknown hyperparameter 'bogus_lr'"),
    (small_spec(algorithms={"ppo": {"algo": "ppo", "hyperparams": {"env_wrapper": "os.getcwd"}}}),
     "getcwd"),
    (small_spec(algorithms={"ppo": {"algo": "ppo", "hyperparams": {"normalize": "dict(bogus=1)"}}}),
     "bogus"),
    (small_spec(evaluation={"speeds": [1e9], "maneuvers": ["step"], "conditions": ["nominal"]}),
     "evaluation.speeds must be in (0, 100] [m/s], got 1000000000.0"),
    (small_spec(evaluation={"seeds": 10**12}), "seeds must be an int in [1, 65536]"),
    (small_spec(evaluation={"frequency": "false"}), "frequency must be a bool, got 'false'"),
    (small_spec(train={"verbose": "abc"}), "verbose must be an int >= 0"),
    (small_spec(resources={"train": {"num_cpus": float("nan")}}), "num_cpus must be a number"),
    (small_spec(resources={"train": {"num_cpus": float("inf")}}), "num_cpus must be a number"),
]  # fmt: skip


@pytest.mark.parametrize(("spec", "needle"), BAD_SPECS)
def test_dry_run_refuses_a_spec_whose_cells_would_all_fail(
    spec: dict, needle: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    assert main([_write(tmp_path, spec), "--out", str(out), "--dry-run"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("irs-sweep: error:")
    assert err.count("\n") == 1
    assert needle in err
    assert not out.exists()


def test_resources_written_as_yaml_nan_and_inf_are_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    for value in (".nan", ".inf"):
        text = yaml.safe_dump(small_spec()) + f"resources:\n  train: {{num_cpus: {value}}}\n"
        assert main([_write(tmp_path, text), "--dry-run"]) == 2
        err = capsys.readouterr().err
        assert "resources num_cpus must be a number in [0, 4096]" in err
        assert err.count("\n") == 1


@pytest.mark.parametrize("flags", [["--num-cpus", "-4"], ["--num-cpus", "0"], ["--num-gpus", "-1"]])
def test_negative_local_ray_resources_are_refused(
    flags: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    assert main([_write(tmp_path, small_spec()), "--out", str(out), *flags]) == 2
    err = capsys.readouterr().err
    assert f"{flags[0]} must be an int in [" in err
    assert not out.exists()


def test_report_only_on_a_missing_folder_creates_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "missing"
    assert main([_write(tmp_path, small_spec()), "--out", str(out), "--report-only"]) == 2
    err = capsys.readouterr().err
    assert "holds no sweep" in err
    assert not out.exists()
