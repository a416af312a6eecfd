"""The report's checks of residual runs and of unscored runs."""

from __future__ import annotations

import math

import numpy as np

from train.report.benchmark import Residual, benchmark_blocks
from train.report.document import to_markdown

SPEEDS = (2.0, 3.0)
GROUPS = {f"res/s{s}": "res" for s in range(2)}


def _rows(nan_runs: int = 0) -> list[dict]:
    # dac at 0.10, robust_dac at 0.05; the residual on robust_dac at 0.06: worse
    # than its own base everywhere, better than dac everywhere.
    rng = np.random.default_rng(0)
    rows = []
    levels = {"dac": 0.10, "robust_dac": 0.05, "res/s0": 0.06, "res/s1": 0.06}
    for policy, level in levels.items():
        kind = "learned" if policy.startswith("res") else "baseline"
        for speed in SPEEDS:
            for car in range(4):
                rows.append(
                    {"policy": policy, "kind": kind, "condition": "as_built", "maneuver": "sine",
                     "speed": speed, "seed": car, "nrmse": level * (1 + 0.01 * rng.random())}
                )  # fmt: skip
    for row in [r for r in rows if r["policy"] == "dac"][:nan_runs]:
        row["nrmse"] = math.nan
    return rows


def _report(rows: list[dict], residuals: dict[str, Residual]) -> str:
    return to_markdown(benchmark_blocks(rows, GROUPS, residuals))


def test_a_residual_is_checked_against_its_own_base_and_its_gains_are_listed() -> None:
    residuals = {
        "res/s0": Residual("robust_dac", SPEEDS, (0.0, 0.0)),
        "res/s1": Residual("robust_dac", SPEEDS, (0.25, 0.5)),
    }
    text = _report(_rows(), residuals)
    assert "`res` against its base `robust_dac` in the in-distribution cells" in text
    assert "worse in 2: as_built sine 2 m/s, as_built sine 3 m/s." in text
    assert "against its base `dac`" not in text
    assert "`res/s0` 0, 0 (exactly its base `robust_dac` everywhere)" in text
    assert "`res/s1` 0.25, 0.5." in text


def test_without_a_known_base_no_residual_check_is_made() -> None:
    text = _report(_rows(), {})
    assert "against its base" not in text


def test_unscored_runs_are_counted_in_the_checks() -> None:
    assert "Every run has a finite NRMSE" in _report(_rows(), {})
    text = _report(_rows(nan_runs=3), {})
    assert (
        "Runs without a finite NRMSE, left out of every statistic above: `dac` as_built 3 of 8"
        in text
    )


def test_an_irs_eval_report_finds_the_residual_runs_it_evaluated(tmp_path) -> None:
    # irs-eval writes no bench.json: the run folders come from metrics.json's policies.
    from train.report.residuals import residual_runs
    from train.training.authority import read_authority

    meta = {"policies": [
        {"label": "mine", "kind": "learned", "source": "pretrained:ppo_residual_s0"},
        {"label": "plain", "kind": "learned", "source": "pretrained:ppo_s0"},
        {"label": "dac", "kind": "baseline", "source": "dac"},
    ]}  # fmt: skip
    found = residual_runs({}, meta, tmp_path, lambda record: record["run_dir"])
    assert list(found) == ["mine"]
    from train.evaluation.learned import pretrained_run_dir

    schedule = read_authority(pretrained_run_dir("pretrained:ppo_residual_s0"))
    assert found["mine"] == Residual("dac", schedule.speeds, schedule.gains)
