"""irs-train on the command line: flags become the run's configuration; bad starts are one line."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
import yaml

from tests.train.conftest import TINY_ARGV
from train.commands.train import config_from_args, main, parse_args


def test_cli_flags_become_env_kwargs() -> None:
    args = parse_args(
        ["--speed", "2.0", "4.5", "--randomize", "0.1", "--noise", "0.02", "--history", "4",
         "--env-kwargs", "{episode_length: 2.0}", "--hyperparams", "n_steps=128", "gamma=0.9",
         "--residual", "dac"]
    )  # fmt: skip
    config = config_from_args(args)
    assert config.env_kwargs == {
        "episode_length": 2.0,
        "speed": (2.0, 4.5),
        "randomize": 0.1,
        "yaw_rate_noise": 0.02,
        "history": 4,
    }
    assert config.hyperparams == {"n_steps": 128, "gamma": 0.9}
    assert config.residual == "dac"
    as_built = config_from_args(parse_args(["--as-built"])).env_kwargs
    assert as_built == {"randomize": "as_built", "sensor_arm": True, "yaw_rate_noise": 0.01}


BAD_STARTS = {
    "unknown hyperparameter": (["--hyperparams", "bogus=1"], "unknown hyperparameter 'bogus'"),
    "unknown key in the file": (["--hyperparams-file", "{bad_file}"], "'not_a_ppo_key'"),
    "value the algorithm rejects": (["--hyperparams", "n_steps=-5"], "ppo rejects"),
    "unknown device": (["--device", "bogus"], "device 'bogus' is not a torch device"),
}


@pytest.mark.slow
def test_a_failed_start_is_one_line_and_leaves_nothing_that_blocks_the_next_command(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad_file = tmp_path / "hp.yml"
    bad_file.write_text("IRS/YawTracking-v1:\n  n_envs: 2\n  not_a_ppo_key: 3\n")
    out = tmp_path / "o6"
    for flags, needle in BAD_STARTS.values():
        flags = [f.replace("{bad_file}", str(bad_file)) for f in flags]
        assert main(["--timesteps", "256", "--out", str(out), *flags, "--no-progress"]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1, err
        assert needle in err
        assert "Traceback" not in err
        assert not out.exists()  # nothing left behind
    assert main(["--resume", str(out)]) == 2
    assert "no config.yaml" in capsys.readouterr().err  # not "no model.zip"
    good = ["--timesteps", "128", *TINY_ARGV, "--eval-freq", "0", "--checkpoint-freq", "0"]
    assert main([*good, "--out", str(out)]) == 0
    assert (out / "model.zip").is_file()


def test_out_under_a_regular_file_is_one_line(tmp_path: Path, capsys):
    (tmp_path / "file").write_text("")
    assert main(["--timesteps", "64", "--out", str(tmp_path / "file" / "run")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "which is a file, not a folder" in err


@pytest.mark.slow
@pytest.mark.parametrize("damage", ["malformed config.yaml", "config without resolved"])
def test_resume_of_a_malformed_config_is_one_line_naming_it(
    damage: str, tiny_run: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run = Path(shutil.copytree(tiny_run, tmp_path / "run"))
    config = run / "config.yaml"
    if damage == "malformed config.yaml":
        config.write_text(config.read_text()[:300] + "\n  - [unclosed: {\n")
    else:
        record = yaml.safe_load(config.read_text())
        del record["resolved"]
        config.write_text(yaml.safe_dump(record))
    before = {p: p.read_bytes() for p in run.rglob("*") if p.is_file()}
    assert main(["--resume", str(run), "--timesteps", "64", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert f"'{config}'" in err
    assert "Traceback" not in err
    after = {p: p.read_bytes() for p in run.rglob("*") if p.is_file() and p.name != ".lock"}
    assert after == {p: b for p, b in before.items() if p.name != ".lock"}
