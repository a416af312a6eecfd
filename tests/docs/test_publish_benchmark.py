"""The README's results are the committed report's, and ``publish_benchmark`` keeps them so."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "docs"))

import publish_benchmark  # noqa: E402

REPORT = ROOT / "docs" / "benchmark" / "latest" / "report.md"


def test_readme_results_are_the_committed_reports() -> None:
    report = REPORT.read_text()
    readme = (ROOT / "README.md").read_text()
    for heading in (
        publish_benchmark.LEAD_HEADING,
        publish_benchmark.VERDICT_HEADING,
        publish_benchmark.CHECKS_HEADING,
    ):
        assert publish_benchmark.section(report, heading) in readme, heading
    for line in report.splitlines():  # every figure the report shows is committed
        if line.startswith("![") and "](" in line:
            target = line.split("](", 1)[1].rstrip(")")
            assert (REPORT.parent / target).is_file(), target


def test_publish_rewrites_only_the_results_section(tmp_path, monkeypatch) -> None:
    run = tmp_path / "run"
    (run / "figures").mkdir(parents=True)
    report = "\n".join(
        [
            "# irs-gym benchmark (quick)",
            publish_benchmark.LEAD_HEADING,
            "",
            "| controller | IQM |",
            "|---|---|",
            "| `dac` | 1.0 |",
            publish_benchmark.VERDICT_HEADING,
            "`nominal`: best `dac`.",
            publish_benchmark.CHECKS_HEADING,
            "never worse.",
            "## Settings, seeds and versions",
            "git commit: `0123456789abcdef`",
        ]
    )
    (run / "report.md").write_text(report)
    (run / "bench.json").write_text(json.dumps({"command": "irs-bench"}))
    (run / "figures" / "a.png").write_bytes(b"png")
    readme = tmp_path / "README.md"
    readme.write_text(
        f"# top\n\n{publish_benchmark.START}\nold\n{publish_benchmark.END}\n\n## after\n"
    )
    latest = tmp_path / "latest"
    monkeypatch.setattr(publish_benchmark, "README", readme)
    monkeypatch.setattr(publish_benchmark, "LATEST", latest)
    monkeypatch.setattr(publish_benchmark, "ROOT", tmp_path)
    assert publish_benchmark.main([str(run), "--wall", "5 min 1 s"]) == 0
    text = readme.read_text()
    assert text.startswith("# top\n")
    assert text.endswith("\n\n## after\n")
    assert "old" not in text
    assert "| `dac` | 1.0 |" in text
    assert "never worse." in text
    assert "`irs-bench` on an idle 2-core machine (no GPU) took 5 min 1 s" in text
    assert "`0123456789`" in text
    assert (latest / "report.md").read_text() == report
    assert (latest / "figures" / "a.png").read_bytes() == b"png"


def test_publish_names_a_missing_section(tmp_path) -> None:
    with pytest.raises(SystemExit, match="no section '### Protocol checks'"):
        publish_benchmark.section("# a\n## b\n", publish_benchmark.CHECKS_HEADING)


def test_the_results_section_names_the_preset_and_the_machine() -> None:
    report = "\n".join(
        [
            "# irs-gym benchmark (full, multi-seed)",
            publish_benchmark.LEAD_HEADING,
            "| a |",
            publish_benchmark.VERDICT_HEADING,
            "v",
            publish_benchmark.CHECKS_HEADING,
            "c",
        ]
    )
    text = publish_benchmark.results_section(
        report, "irs-bench --full", "1 h", "0123456789ab", "a busy machine"
    )
    assert "## Results: the full benchmark" in text
    assert "`irs-bench --full` on a busy machine took 1 h wall" in text
    quick = publish_benchmark.results_section(
        report.replace("(full, multi-seed)", "(quick)"), "irs-bench", "5 min", "0123456789ab"
    )
    assert "## Results: the quick benchmark" in quick
    assert f"on {publish_benchmark.IDLE_MACHINE} took" in quick
