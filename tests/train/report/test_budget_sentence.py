"""The report says that the quick benchmark's learned rows are a short-budget run."""

from __future__ import annotations

from train.report.build import _budget_sentence


def test_quick_report_says_its_learned_rows_are_short_budget() -> None:
    bench = {"mode": "quick", "training": [{"timesteps": 100_352}, {"timesteps": 100_352}]}
    text = _budget_sentence(bench, {})
    assert "short-budget" in text
    assert "100,352" in text
    assert "--full" in text


def test_full_report_states_wall_time_and_machine() -> None:
    bench = {"mode": "sweep", "timings_s": {"total_s": 7200.0}, "training": [{"timesteps": 1}]}
    text = _budget_sentence(bench, {"versions": {"platform": "Linux-6.1-x86_64"}})
    assert "2.00 h" in text
    assert "Linux-6.1-x86_64" in text


def test_no_sentence_without_learned_rows() -> None:
    assert _budget_sentence({"mode": "quick", "training": []}, {}) == ""


def test_a_sweep_run_in_two_invocations_says_which_cells_each_ran() -> None:
    from train.sweep.report import _invocations

    rows = [
        {"status": "ok", "invocation": "20261224-061922-aa", "wall_s": 1800.0},
        {"status": "ok", "invocation": "20261224-061922-aa", "wall_s": 1800.0},
        {"status": "ok", "invocation": "20261224-164410-bb", "wall_s": 360.0},
        {"status": "failed", "invocation": "20261224-164410-bb", "wall_s": 5.0},
    ]
    runs = _invocations(rows)
    assert [(r["cells"], r["cells_wall_s"]) for r in runs] == [(2, 3600.0), (1, 360.0)]
    bench = {"mode": "sweep", "timings_s": {"total_s": 400.0}, "sweep": {"invocations": runs}}
    text = _budget_sentence(bench, {"versions": {"platform": "Linux"}})
    assert "2 invocation(s)" in text
    assert "`20261224-061922-aa` 2 cell(s), 1.00 h of cell time" in text
    assert "`20261224-164410-bb` 1 cell(s), 0.10 h" in text
    assert "last invocation's wall time: 0.11 h" in text


def test_a_re_run_that_ran_no_cell_does_not_give_its_time_as_the_sweep_s() -> None:
    runs = [{"invocation": "20261224-061922-aa", "cells": 3, "cells_wall_s": 3600.0}]
    bench = {"mode": "sweep", "timings_s": {"total_s": 4.0},
             "sweep": {"invocations": runs, "ran": 0}}  # fmt: skip
    text = _budget_sentence(bench, {})
    assert "Wall time of the sweep" not in text
    assert "`20261224-061922-aa` 3 cell(s), 1.00 h of cell time" in text
    assert "The last invocation ran 0 cell(s)" in text
