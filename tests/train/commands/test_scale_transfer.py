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
