"""The scale transfer in the report: the tables and the section."""

from __future__ import annotations

from pathlib import Path

from tests.train.evaluation.test_scale_transfer import TINY
from train.evaluation.policies import resolve_policies
from train.evaluation.scale_transfer import (
    ScaleTransferSettings,
    evaluate_scale_transfer,
    write_scale_transfer,
)
from train.report.scale_transfer import similitude_tables, summary_table, twin_table


def test_tables_hold_every_number():
    settings = ScaleTransferSettings(tire_model="linear", **TINY)
    result = evaluate_scale_transfer(resolve_policies(["open_loop"]), settings)
    header, rows = summary_table(result.summary)
    assert len(header) == len(rows[0]) == 8
    assert rows[0][:3] == ["open_loop", "sine", "nominal"]
    header, rows = twin_table(result.twins)
    assert [r[0] for r in rows] == ["irs", "pi_twin", "friction_twin"]
    tables = similitude_tables(result.studies)
    assert len(tables) == 2
    assert all(len(t[2]) == 2 for t in tables)  # two amplitudes


def test_report_gains_the_scale_transfer_section(tmp_path: Path):
    from train.evaluation.grid import EvalSettings, evaluate_grid
    from train.evaluation.results import write_results
    from train.report.build import build_report

    grid = EvalSettings(
        speeds=(3.0,), maneuvers=("sine",), conditions=("nominal",), seeds=1, frequency=False
    )
    sources = resolve_policies(["open_loop", "dac"])
    write_results(evaluate_grid(sources, grid, progress=False), tmp_path)
    md = build_report(tmp_path).read_text()
    assert "Scale transfer" not in md  # no scale_transfer.json yet
    settings = ScaleTransferSettings(tire_model="brush", **TINY)
    result = evaluate_scale_transfer(sources, settings)
    write_scale_transfer(result, tmp_path)
    md = build_report(tmp_path).read_text()
    assert "## Scale transfer" in md
    dac = next(r for r in result.summary if r["policy"] == "dac")
    row = summary_table([dac])[1][0]
    assert "| " + " | ".join(row) + " |" in md
    assert "friction_twin: irs2 at 3 m/s" in md
    assert "Nonlinear-range similitude" in (tmp_path / "report.html").read_text()
