"""The report builder: every figure, and the numbers of its CSV."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from train.evaluation.results import run_evaluation
from train.report.build import build_report
from train.report.tables import aggregate, format_ci, format_percent, read_csv


@pytest.fixture(scope="module")
def report(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("report")
    run_evaluation(
        ["dac", "p"],
        speeds=(3.0, 3.5),
        maneuvers=("sine",),
        seeds=2,
        out=out,
        frequency_speeds=(3.0,),
        progress=False,
    )
    build_report(out, title="test report")
    return out


def test_report_has_every_figure_in_both_formats(report: Path) -> None:
    md = (report / "report.md").read_text()
    html = (report / "report.html").read_text()
    expected = [
        "figures/nrmse_sine.png",
        "figures/performance_profiles.png",
        "figures/error_sine_nominal.png",
        "figures/error_sine_as_built.png",
        "figures/frequency_nominal_3.png",
        "figures/frequency_as_built_3.png",
        "figures/bode.png",
    ]
    for name in expected:
        assert (report / name).is_file(), name
        assert (report / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert f"]({name})" in md
    images = re.findall(r'<img [^>]*src="data:image/png;base64,([A-Za-z0-9+/=]+)"', html)
    assert len(images) == len(expected)
    assert "<img" in html
    assert 'src="figures/' not in html


def test_report_tables_hold_the_numbers_of_the_csv(report: Path) -> None:
    md = (report / "report.md").read_text()
    rows = read_csv(report / "metrics.csv")
    for policy in ("dac", "p"):
        for condition in ("nominal", "as_built"):
            values = [
                r["nrmse"] for r in rows
                if (r["policy"], r["condition"], r["speed"]) == (policy, condition, 3.5)
            ]  # fmt: skip
            mean = float(np.mean(values))
            assert format_percent(mean) in md
    # The summary row of dac: mean over speeds and seeds with its interval.
    agg = aggregate(rows, "nrmse", ("policy", "maneuver", "condition"))
    cell = format_ci(agg[("dac", "sine", "as_built")], percent=True)
    assert re.search(r"\| dac \| [^\n]*" + re.escape(cell), md)
    freq = read_csv(report / "frequency.csv")
    bw = np.mean(
        [r["bandwidth_hz"] for r in freq if r["policy"] == "p" and r["condition"] == "nominal"]
    )
    assert f"{bw:.3g}" in md
    assert "git commit" in md


def test_confidence_interval_is_the_student_t_interval() -> None:
    from scipy import stats

    rows = [{"policy": "a", "seed": s, "x": v} for s, v in enumerate([1.0, 2.0, 4.0])]
    agg = aggregate(rows, "x", ("policy",))[("a",)]
    sem = np.std([1.0, 2.0, 4.0], ddof=1) / np.sqrt(3)
    assert agg.mean == pytest.approx(7 / 3)
    assert agg.half_width == pytest.approx(stats.t.ppf(0.975, 2) * sem)


def test_groups_average_runs_first_then_take_the_interval_across_runs() -> None:
    rows = [
        {"policy": "ppo_s0", "seed": 0, "x": 1.0},
        {"policy": "ppo_s0", "seed": 1, "x": 3.0},
        {"policy": "ppo_s1", "seed": 0, "x": 4.0},
        {"policy": "ppo_s1", "seed": 1, "x": 4.0},
    ]
    agg = aggregate(rows, "x", ("policy",), groups={"ppo_s0": "ppo", "ppo_s1": "ppo"})
    assert list(agg) == [("ppo",)]
    assert agg[("ppo",)].n == 2
    assert agg[("ppo",)].mean == pytest.approx(3.0)


def test_report_of_a_folder_without_results_raises(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"metrics\.csv"):
        build_report(tmp_path)


def test_the_as_built_cars_table_lists_each_car_under_its_own_columns(report: Path) -> None:
    md = (report / "report.md").read_text()
    cars = read_csv(report / "cars.csv")
    assert cars
    columns = list(cars[0])
    assert columns[:2] == ["condition", "seed"]
    header = "| " + " | ".join(columns) + " |"
    assert header in md
    for car in cars:
        row = f"| {car['condition']} | {int(car['seed'])} | "
        assert row in md, row
