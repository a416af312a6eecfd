"""What a session writes: SB3's progress CSV content, but header extensions never in place."""

from __future__ import annotations

import csv
from pathlib import Path

from stable_baselines3.common.logger import CSVOutputFormat

from train.training.logs import ProgressCSVOutputFormat

ROWS = [
    {"time/iterations": 1, "time/fps": 900},
    {"time/iterations": 2, "time/fps": 910, "train/loss": 0.5, "note": 'say "hi", twice'},
    {"time/iterations": 3, "eval/mean_reward": -12.5, "train/loss": 0.25},
    {"time/iterations": 4, "time/fps": 930},
]


def test_progress_csv_is_byte_for_byte_sb3s(tmp_path: Path):
    ours, theirs = (
        ProgressCSVOutputFormat(str(tmp_path / "a.csv")),
        CSVOutputFormat(str(tmp_path / "b.csv")),
    )
    for row in ROWS:
        ours.write(dict(row), {})
        theirs.write(dict(row), {})
        assert ours.keys == theirs.keys
    ours.close()
    theirs.close()
    assert (tmp_path / "a.csv").read_bytes() == (tmp_path / "b.csv").read_bytes()


def test_a_new_column_replaces_the_file_instead_of_rewriting_it_in_place(tmp_path: Path):
    path = tmp_path / "progress.csv"
    log = ProgressCSVOutputFormat(str(path))
    log.write(dict(ROWS[0]), {})
    before = path.read_text()
    with path.open() as reader:  # a reader of the file as it was
        log.write(dict(ROWS[1]), {})  # new columns: the header and every row change
        assert reader.read() == before  # the old file was left whole, not rewritten
    log.write(dict(ROWS[3]), {})
    log.close()
    rows = list(csv.DictReader(path.read_text().splitlines()))
    assert [r["time/iterations"] for r in rows] == ["1", "2", "4"]
    assert rows[0]["time/fps"] == "900"
    assert rows[0]["train/loss"] == ""  # padded when the column appeared
