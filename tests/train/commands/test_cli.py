"""The commands: --help, and one-line errors for bad arguments."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from train.commands import bench, evaluate, scale_transfer, sweep, train


@pytest.mark.parametrize(
    "main", [train.main, evaluate.main, bench.main, sweep.main, scale_transfer.main]
)
def test_help_works(main, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--help"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: irs-")


@pytest.mark.parametrize(
    ("main", "argv", "needle"),
    [
        (train.main, ["--algo", "dqn"], "invalid choice: 'dqn'"),
        (train.main, ["--env", "CartPole-v1"], "unknown env id"),
        (train.main, ["--env-kwargs", "{history: [1"], "not valid YAML"),
        (train.main, ["--speed", "1", "2", "3"], "--speed"),
        (train.main, ["--resume", "no/such/run"], "cannot resume"),
        (train.main, ["--residual", "pid"], "unknown residual base policy"),
        (evaluate.main, ["--policies", "pid"], "neither a baseline"),
        (evaluate.main, ["--policies", "no/such/run"], "neither a baseline"),
        (evaluate.main, ["--policies", "dac", "--maneuvers", "slalom"], "unknown maneuver"),
        (evaluate.main, ["--policies", "dac", "--speeds", "fast"], "--speeds takes numbers"),
        (evaluate.main, [], "required: --policies"),
        (bench.main, ["--algos", "dqn"], "unknown algo"),
        (bench.main, ["--baselines", "pid", "--out", "{tmp}"], "neither a baseline"),
        (train.main, ["--threads", "100000", "--out", "{tmp}"], "must be an int in [1, 1024]"),
        (evaluate.main, ["--policies", "dac", "--threads", "100000"], "--threads must be an int"),
        (scale_transfer.main, ["--policies", "dac", "--threads", "0"], "--threads must be an int"),
        (
            scale_transfer.main,
            ["--policies", "dac", "--seeds", "100000000"],
            "seeds must be an int in [1, 65536]",
        ),
        (
            scale_transfer.main,
            ["--policies", "dac", "--speed", "50", "--no-progress", "--out", "{tmp}"],
            "speed 50 m/s of the IRS car puts its friction-matched twin",
        ),
        (
            scale_transfer.main,
            ["--policies", "dac", "--highway-speed", "1e9", "--no-progress", "--out", "{tmp}"],
            "highway_speed must be in (0, 100]",
        ),
    ],
)
def test_bad_argument_exits_2_with_one_line(
    main, argv: list[str], needle: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = [a.replace("{tmp}", str(tmp_path / "b")) for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert needle in err
    assert "Traceback" not in err


def test_console_script_error_has_no_traceback(tmp_path: Path) -> None:
    code = "import sys; from train.commands.evaluate import main; sys.exit(main())"
    proc = subprocess.run(
        [sys.executable, "-c", code, "--policies", str(tmp_path / "missing_run")],
        capture_output=True,
        text=True,
        check=False,
        timeout=120,
    )
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("irs-eval: error: policy ")
    assert "is neither a baseline" in lines[0]
    assert "Traceback" not in proc.stderr
