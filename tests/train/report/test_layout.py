"""The report's layout: verdict and one compact table first, the rest folded, figures that fit.

A documentation page's text column (furo) is 736 px wide. A table cannot be narrower than
the sum of its columns' longest unbreakable words; :func:`min_width_px` estimates that sum
(about 8 px a character of the theme's fonts, plus the cell padding), so a table whose
estimate exceeds the column runs off the page's right edge at any screen width.
"""

from __future__ import annotations

import re
import struct
from pathlib import Path

import pytest

from train.evaluation.results import run_evaluation
from train.report.benchmark import benchmark_blocks
from train.report.build import build_report
from train.report.document import Block, details, to_html, to_markdown

COLUMN_PX = 736
CHAR_PX = 8.0
CELL_PADDING_PX = 16.0


def min_width_px(header: list[str], rows: list[list[str]]) -> float:
    """Estimate a table's narrowest width [px]: each column's longest word, plus padding."""
    width = 0.0
    for j in range(len(header)):
        cells = [header[j], *(str(r[j]) for r in rows if j < len(r))]
        longest = max((len(w) for c in cells for w in c.replace("`", "").split()), default=0)
        width += longest * CHAR_PX + CELL_PADDING_PX
    return width


def markdown_tables(md: str) -> list[tuple[list[str], list[list[str]]]]:
    """The pipe tables of a Markdown text, as (header, rows)."""
    tables, lines = [], md.splitlines()
    for i, line in enumerate(lines):
        if line.startswith("|") and i + 1 < len(lines) and lines[i + 1].startswith("|---"):

            def cells(text: str) -> list[str]:
                return [c.strip() for c in text.strip().strip("|").split(" | ")]

            body = []
            for row in lines[i + 2 :]:
                if not row.startswith("|"):
                    break
                body.append(cells(row))
            tables.append((cells(line), body))
    return tables


def unfolded(md: str) -> str:
    """The Markdown outside ``<details>`` blocks."""
    return re.sub(r"<details>.*?</details>", "", md, flags=re.S)


def _row(policy, kind, condition, maneuver, speed, seed, nrmse):
    return {
        "policy": policy, "kind": kind, "condition": condition, "maneuver": maneuver,
        "speed": speed, "seed": seed, "nrmse": nrmse,
    }  # fmt: skip


@pytest.fixture(scope="module")
def rows() -> list[dict]:
    # Two classical controllers with long names and a learned one with two training seeds,
    # on the protocol's three conditions.
    out = []
    for condition, base in (("nominal", 0.05), ("as_built", 0.08), ("as_built_ood", 0.2)):
        for maneuver in ("sine", "lane_change"):
            for speed in (2.5, 3.0, 3.5):
                for seed in range(4):
                    noise = 0.001 * ((seed * 7 + int(speed * 10)) % 5)
                    out.append(_row("dac", "classical", condition, maneuver, speed, seed,
                                    base + noise))  # fmt: skip
                    out.append(_row("feedforward_filtered", "classical", condition, maneuver,
                                    speed, seed, 3 * base + noise))  # fmt: skip
                    for s in range(2):
                        out.append(_row(f"ppo_residual_s{s}", "learned", condition, maneuver,
                                        speed, seed, base - 0.01 + noise + 0.002 * s))  # fmt: skip
    return out


GROUPS = {"ppo_residual_s0": "ppo_residual", "ppo_residual_s1": "ppo_residual"}


def test_the_lead_is_one_compact_table_then_the_verdict_and_the_checks(rows) -> None:
    blocks = benchmark_blocks(rows, GROUPS)
    kinds = [b.kind for b in blocks]
    assert kinds[:3] == ["h2", "p", "table"]
    header, table = blocks[2].content
    assert header == [
        "controller", "kind", "nominal IQM [95 % CI]", "as_built IQM [95 % CI]",
        "as_built_ood IQM [95 % CI]",
    ]  # fmt: skip
    assert len(table) == 3
    assert min_width_px(header, table) <= COLUMN_PX
    assert blocks[3] == Block("h3", "Verdict (generated from the numbers above)")
    # After the lead, "The statistics in full", every block of it folded.
    full = kinds.index("h2", 1)
    assert blocks[full].content == "The statistics in full"
    assert set(kinds[full + 1 :]) == {"details"}
    summaries = [b.content[0] for b in blocks[full + 1 :]]
    assert summaries == [
        "Mean NRMSE per controller and plant condition",
        "Each training seed of the learned policies",
        "Probability of improvement of each learned policy",
    ]


def test_probability_of_improvement_is_one_narrow_table_per_learned_policy(rows) -> None:
    poi = benchmark_blocks(rows, GROUPS)[-1].content[1]
    tables = [b.content for b in poi if b.kind == "table"]
    assert len(tables) == 1  # one learned policy
    header, table = tables[0]
    assert header == ["classical controller", "nominal", "as_built", "as_built_ood"]
    assert [r[0] for r in table] == ["`dac`", "`feedforward_filtered`"]
    assert min_width_px(header, table) <= COLUMN_PX
    # Every folded statistics table fits the column too.
    for block in benchmark_blocks(rows, GROUPS):
        if block.kind == "details":
            for inner in block.content[1]:
                if inner.kind == "table":
                    assert min_width_px(*inner.content) <= COLUMN_PX, inner.content[0]


def test_folded_blocks_are_markdown_inside_details_and_html_details() -> None:
    blocks = [
        Block("h2", "Section"),
        *details("The `dac` table", [Block("h3", "nominal"), Block("table", (["a"], [["1"]]))]),
    ]
    md = to_markdown(blocks)
    # Blank lines around the inner Markdown: GitHub and MyST parse it as Markdown.
    assert "<details>\n<summary>The <code>dac</code> table</summary>\n\n**nominal**\n" in md
    assert "| a |\n|---|\n| 1 |\n\n</details>" in md
    assert "### nominal" not in md  # no page heading inside a folded section
    html = to_html(blocks, Path("."), "t")
    assert "<details><summary>The <code>dac</code> table</summary>" in html
    assert "<p><strong>nominal</strong></p><table>" in html.replace("\n", "")
    assert details("nothing", []) == []


@pytest.fixture(scope="module")
def report(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("report")
    run_evaluation(
        ["dac", "p"], speeds=(2.5, 3.0, 3.5), maneuvers=("sine",), seeds=2, out=out,
        frequency_speeds=(3.0,), progress=False,
    )  # fmt: skip
    build_report(out, title="test report")
    return out


def test_every_figure_fits_the_text_column(report: Path) -> None:
    figures = sorted((report / "figures").glob("*.png"))
    assert len(figures) >= 6
    for figure in figures:
        width, _ = struct.unpack(">II", figure.read_bytes()[16:24])
        assert width <= COLUMN_PX, (figure.name, width)


def test_the_tables_shown_unfolded_fit_the_text_column(report: Path) -> None:
    md = (report / "report.md").read_text()
    assert md.count("<details>") == md.count("</details>") >= 5
    shown = markdown_tables(unfolded(md))
    assert shown, "the lead table is shown"
    for header, table in shown:
        assert min_width_px(header, table) <= COLUMN_PX, header
    # The per-speed and metric tables are folded, each within the column as well.
    for header, table in markdown_tables(md):
        if header[0] == "controller":
            assert min_width_px(header, table) <= COLUMN_PX, header
    html = (report / "report.html").read_text()
    assert html.count("<details>") == md.count("<details>")


def test_the_old_wide_tables_are_what_the_estimate_refuses() -> None:
    # The lead table with its three mean columns ran off the right edge at 1280 px.
    header = ["controller", "kind"] + [
        f"{k} {s}"
        for s in ("IQM [95 % CI]", "mean")
        for k in ("nominal", "as_built", "as_built_ood")
    ]
    row = ["`feedforward_filtered`", "classical"] + ["37.5 [37.5, 37.5]"] * 3 + ["35.8"] * 3
    assert min_width_px(header, [row]) > COLUMN_PX
