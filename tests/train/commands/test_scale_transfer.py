"""irs-scale-transfer on the command line: the folder, the printed tables, bad arguments."""

from __future__ import annotations

import json
import math
from pathlib import Path

from train.commands.scale_transfer import main


def test_cli_writes_the_folder_and_prints_the_tables(tmp_path: Path, capsys):
    out = tmp_path / "st"
    argv = ["--policies", "open_loop", "--episode-length", "0.5", "--amplitudes", "0.2",
            "--tire-model", "linear", "--out", str(out), "--no-progress"]  # fmt: skip
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "| open_loop | sine | nominal |" in printed
    assert (out / "scale_transfer.json").is_file()
    assert main(["--policies", "open_loop", "--tire-model", "fiala"]) == 2
    assert "tire_model" in capsys.readouterr().err
    assert math.isfinite(json.loads((out / "scale_transfer.json").read_text())["wall_s"])


def test_cli_says_what_it_skipped_and_fails_when_nothing_is_left(tmp_path: Path, capsys):
    oracle = "irs-scale-transfer: skipped dac_oracle: scale transfer (an oracle reads"
    assert main(["--policies", "dac_oracle", "--out", str(tmp_path / "none"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert oracle in err
    assert "nothing to evaluate: every policy was skipped" in err.splitlines()[-1]
    assert not (tmp_path / "none").exists()
    out = str(tmp_path / "some")
    argv = ["--policies", "dac_oracle", "dac", "--seeds", "1", "--maneuvers", "sine",
            "--conditions", "nominal", "--out", out, "--no-progress"]  # fmt: skip
    assert main(argv) == 0
    assert oracle in capsys.readouterr().err
