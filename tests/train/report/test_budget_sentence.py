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
