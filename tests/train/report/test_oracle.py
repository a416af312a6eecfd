"""The report shows the oracle bound (kind ``oracle``): a row everywhere, never a contender."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from train.evaluation.results import run_evaluation
from train.report.benchmark import benchmark_blocks, gap_closed
from train.report.benchmark_figures import figure_profiles
from train.report.build import build_report
from train.report.document import to_markdown
from train.report.tables import read_csv

LEVELS = {  # controller -> (kind, NRMSE level)
    "dac": ("baseline", 0.08),
    "robust_dac": ("baseline", 0.04),
    "dac_oracle": ("oracle", 0.005),
    "ppo": ("learned", 0.0225),  # halfway from robust_dac to the oracle
}


def _rows() -> list[dict]:
    rng = np.random.default_rng(0)
    rows = []
    for policy, (kind, level) in LEVELS.items():
        for condition in ("nominal", "as_built"):
            for speed in (2.0, 3.0, 4.5):
                for seed in range(12):
                    noise = 1.0 + 0.05 * rng.standard_normal()
                    rows.append(
                        {
                            "policy": policy,
                            "kind": kind,
                            "maneuver": "sine",
                            "condition": condition,
                            "speed": speed,
                            "seed": seed,
                            "nrmse": level * noise,
                        }
                    )
    return rows


def test_gap_closed():
    assert gap_closed(0.04, 0.0225, 0.005) == pytest.approx(0.5)
    assert gap_closed(0.04, 0.04, 0.005) == 0.0
    assert gap_closed(0.04, 0.005, 0.005) == 1.0
    assert gap_closed(0.04, 0.06, 0.005) < 0
    assert math.isnan(gap_closed(0.04, 0.03, 0.05))


def test_lead_table_verdict_and_poi_treat_the_oracle_as_a_bound():
    md = to_markdown(benchmark_blocks(_rows(), {}))
    assert re.search(r"\| `dac_oracle` \| oracle \|", md)
    assert re.search(r"\| `robust_dac` \| classical \|", md)
    assert re.search(r"\| `ppo` \| learned \|", md)
    # The oracle is the lowest IQM, yet the verdict's best is a contender.
    assert "best `ppo`" in md
    assert "best `dac_oracle`" not in md
    assert "the best classical controller `robust_dac`" in md
    assert "best classical controller `dac_oracle`" not in md
    assert "the oracle bound `dac_oracle`" in md
    closed = re.findall(r"`as_built`: `ppo` \(IQM [^)]*\) closes (\d+) % of the gap", md)
    assert closed
    assert abs(int(closed[0]) - 50) <= 5
    # The probability-of-improvement table compares with the classical controllers only.
    # (One folded table per learned policy, a row per classical controller.)
    poi = md[md.index("Probability of improvement of each learned policy") :]
    poi = poi[: poi.index("</details>")]
    assert "| `robust_dac` |" in poi
    assert "`dac_oracle`" not in poi


def test_without_an_oracle_the_verdict_has_no_gap_sentence():
    rows = [r for r in _rows() if r["kind"] != "oracle"]
    md = to_markdown(benchmark_blocks(rows, {}))
    assert "gap" not in md
    assert "oracle" not in md


def test_the_verdict_claims_no_separation_of_intervals_without_width():
    # One run per maneuver and speed (one seed, one training seed): the intervals are points.
    rows = [r for r in _rows() if r["seed"] == 0 and r["kind"] != "oracle"]
    md = to_markdown(benchmark_blocks(rows, {}))
    assert "intervals separate" not in md
    assert md.count("both have one run per maneuver and speed") == 2  # nominal, as_built
    # With runs to resample, the intervals have width and are compared.
    md = to_markdown(benchmark_blocks([r for r in _rows() if r["kind"] != "oracle"], {}))
    assert "one run per maneuver and speed" not in md
    assert "their intervals separate." in md


def test_profiles_draw_the_oracle(tmp_path: Path):
    path = tmp_path / "profiles.png"
    assert figure_profiles(_rows(), {}, ["ppo"], path, ["dac_oracle"])
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def report(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("oracle_report")
    run_evaluation(
        ["dac", "dac_oracle"],
        speeds=(3.0,),
        maneuvers=("sine",),
        conditions=("nominal", "as_built"),
        seeds=3,
        out=out,
        frequency_speeds=(3.0,),
        progress=False,
    )
    build_report(out, title="oracle report")
    return out


def test_evaluation_runs_the_oracle_on_privileged_envs_as_kind_oracle(report: Path):
    rows = read_csv(report / "metrics.csv")
    kinds = {r["policy"]: r["kind"] for r in rows}
    assert kinds == {"dac": "baseline", "dac_oracle": "oracle"}
    nominal = {r["policy"]: r["nrmse"] for r in rows if r["condition"] == "nominal"}
    assert nominal["dac_oracle"] == nominal["dac"]  # the same design on the nominal car
    as_built = {
        p: np.median(
            [r["nrmse"] for r in rows if r["policy"] == p and r["condition"] == "as_built"]
        )
        for p in kinds
    }
    assert as_built["dac_oracle"] < as_built["dac"]
    freq = read_csv(report / "frequency.csv")
    assert {r["policy"] for r in freq} == {"dac", "dac_oracle"}


def test_report_has_an_oracle_row_in_every_table(report: Path):
    md = (report / "report.md").read_text()
    assert re.search(r"\| `dac_oracle` \| oracle \|", md)
    tables = [t for t in md.split("\n\n") if t.startswith("| controller")]
    assert tables
    for table in tables:
        assert "dac_oracle" in table, table[:200]
    assert "grey and dashed" in md
    traces = read_csv(report / "traces.csv")
    assert "dac_oracle" in {t["policy"] for t in traces}


def test_verdict_states_each_learned_ratio_and_its_nominal_gap_to_dac():
    md = to_markdown(benchmark_blocks(_rows(), {}))
    # ppo's level is 0.0225 against robust_dac's 0.04: about 0.56x.
    ratio = re.findall(r"`as_built`: `ppo` against the best classical controller `robust_dac`: "
                       r"IQM [\d.]+ % vs [\d.]+ % \(([\d.]+)x\)", md)  # fmt: skip
    assert ratio
    assert float(ratio[0]) == pytest.approx(0.5625, abs=0.05)
    # Every learned contender (not only a residual) is checked against dac on the nominal car.
    gap = re.findall(r"`ppo` on the nominal car at 3 m/s \(sine\): [\d.]+ % against `dac` "
                     r"[\d.]+ % \(([-+][\d.]+) points", md)  # fmt: skip
    assert gap
    assert float(gap[0]) == pytest.approx(100 * (0.0225 - 0.08), abs=0.5)


def test_a_learned_controller_worse_than_the_best_classical_closes_none_of_the_gap():
    rows = [r for r in _rows() if r["policy"] != "ppo"]
    rows += [{**r, "policy": "ppo", "kind": "learned", "nrmse": 2 * r["nrmse"]}
             for r in _rows() if r["policy"] == "robust_dac"]  # fmt: skip
    md = to_markdown(benchmark_blocks(rows, {}))
    assert "`as_built`: `ppo` (IQM" in md
    assert "closes none of the gap between `robust_dac` and `dac_oracle` (it is worse" in md
    assert not re.search(r"closes -\d+ %", md)
