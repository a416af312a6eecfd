"""irs-eval: the grid, the metrics against independent recomputation, the files."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

from irs_gym.validation import ParameterError
from train.evaluation.frequency import FREQUENCY_COLUMNS
from train.evaluation.grid import EvalSettings, evaluate_grid
from train.evaluation.policies import resolve_policies
from train.evaluation.protocol import TEST_CAR_SEED
from train.evaluation.results import COLUMNS, run_evaluation
from train.evaluation.rollout import METRICS

SMALL = {
    "speeds": (3.0, 3.5),
    "maneuvers": ("sine", "lane_change"),
    "conditions": ("nominal", "as_built"),
    "seeds": 2,
    "trace_speeds": (3.0,),
    "frequency_speeds": (3.0,),
}


@pytest.fixture(scope="module")
def results(tmp_path_factory: pytest.TempPathFactory, tiny_run: Path) -> Path:
    out = tmp_path_factory.mktemp("eval")
    run_evaluation(["dac", "open_loop", f"ppo={tiny_run}"], out=out, progress=False, **SMALL)
    return out


def _csv(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as handle:
        return list(csv.DictReader(handle))


def test_metrics_csv_and_json_have_the_documented_columns(results: Path) -> None:
    rows = _csv(results / "metrics.csv")
    assert list(rows[0]) == list(COLUMNS)
    assert set(METRICS) <= set(COLUMNS)
    # 3 policies x 2 maneuvers x 2 speeds x (1 nominal car + 2 as-built cars)
    assert len(rows) == 3 * 2 * 2 * (1 + 2)
    data = json.loads((results / "metrics.json").read_text())
    assert list(data["columns"]) == list(COLUMNS)
    assert all(desc for desc in data["columns"].values())
    assert len(data["rows"]) == len(rows)
    assert data["settings"]["speeds"] == [3.0, 3.5]
    assert {p["label"] for p in data["policies"]} == {"dac", "open_loop", "ppo"}
    freq = _csv(results / "frequency.csv")
    assert set(FREQUENCY_COLUMNS) <= set(freq[0])
    assert len(freq) == 3 * 1 * (1 + 2)  # policies x frequency speeds x cars
    assert {r["kind"] for r in rows} == {"baseline", "learned"}


def test_nrmse_recomputed_from_the_traces(results: Path) -> None:
    rows = _csv(results / "metrics.csv")
    traces = _csv(results / "traces.csv")
    for row in rows:
        if row["seed"] != "0" or row["speed"] != "3.0":
            continue
        sel = [
            t for t in traces
            if (t["policy"], t["maneuver"], t["condition"], t["speed"])
            == (row["policy"], row["maneuver"], row["condition"], row["speed"])
        ]  # fmt: skip
        r = np.array([float(t["yaw_rate"]) for t in sel])
        ref = np.array([float(t["yaw_rate_ref"]) for t in sel])
        expected = math.sqrt(np.mean((r - ref) ** 2)) / math.sqrt(np.mean(ref**2))
        assert float(row["nrmse"]) == pytest.approx(expected, rel=1e-9)
        assert float(row["peak_error"]) == pytest.approx(np.max(np.abs(r - ref)), rel=1e-9)
        rear = np.array([float(t["rear_cmd"]) for t in sel])
        assert float(row["rear_cmd_rms"]) == pytest.approx(math.sqrt(np.mean(rear**2)), rel=1e-9)


def test_dac_tracks_to_a_few_tenths_of_a_percent_at_its_design_speed_on_the_nominal_car(
    results: Path,
) -> None:
    rows = _csv(results / "metrics.csv")
    dac = {
        (r["maneuver"], r["condition"], float(r["speed"])): float(r["nrmse"])
        for r in rows
        if r["policy"] == "dac" and r["seed"] == str(TEST_CAR_SEED)
    }
    # The paper's polynomial form at the 10 ms period: a few tenths of a percent.
    assert dac[("sine", "nominal", 3.0)] < 6e-3
    assert dac[("sine", "nominal", 3.5)] > 10 * dac[("sine", "nominal", 3.0)]
    openl = [float(r["nrmse"]) for r in rows if r["policy"] == "open_loop"]
    assert min(openl) > 0.05  # no rear steer is far from the reference


def test_as_built_seeds_are_different_test_cars_and_the_nominal_car_is_one(
    results: Path,
) -> None:
    from irs_gym.envs.randomization import AS_BUILT
    from train.evaluation.protocol import TRAINING_SEED_LIMIT

    rows = _csv(results / "metrics.csv")

    def cell(condition: str) -> dict[str, float]:
        return {
            r["seed"]: float(r["nrmse"]) for r in rows
            if (r["policy"], r["maneuver"], r["condition"], r["speed"])
            == ("open_loop", "sine", condition, "3.0")
        }  # fmt: skip

    assert list(cell("nominal")) == [str(TEST_CAR_SEED)]
    as_built = cell("as_built")
    assert list(as_built) == [str(TEST_CAR_SEED), str(TEST_CAR_SEED + 1)]
    assert len(set(as_built.values())) == 2  # two different cars
    assert TEST_CAR_SEED >= TRAINING_SEED_LIMIT  # no training run draws these cars
    cars = _csv(results / "cars.csv")
    assert [(c["condition"], c["seed"]) for c in cars] == [
        ("as_built", str(TEST_CAR_SEED)),
        ("as_built", str(TEST_CAR_SEED + 1)),
    ]
    ranges = dict(AS_BUILT.ranges)
    for car in cars:
        for field, value in car.items():
            if field not in ranges:
                continue
            low, high = ranges[field]
            assert low - 1e-12 <= float(value) <= high + 1e-12, field
    assert any(abs(float(car[f]) - 1) > 0.01 for car in cars for f in ranges)


def test_treadmill_metrics_only_on_the_treadmill(results: Path) -> None:
    rows = _csv(results / "metrics.csv")
    for r in rows:
        if r["maneuver"] == "lane_change":
            assert 0.0 < float(r["max_lateral_excursion"]) < 0.61  # half the belt width
            assert r["belt_departures"] in ("0.0", "1.0")
        else:
            assert r["max_lateral_excursion"] == ""
            assert r["belt_departures"] == ""


def test_a_learned_policy_trained_without_the_treadmill_runs_on_it(tiny_run: Path) -> None:
    result = evaluate_grid(
        resolve_policies([str(tiny_run)]),
        EvalSettings(speeds=(3.0,), maneuvers=("lane_change",), conditions=("nominal",),
                     seeds=1, frequency=False),
        progress=False,
    )  # fmt: skip
    assert result.rows[0]["policy"] == tiny_run.name
    assert result.rows[0]["steps"] > 0


def test_unknown_policy_maneuver_and_condition_raise(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="neither a baseline"):
        resolve_policies(["not_a_controller"])
    (tmp_path / "empty").mkdir()
    with pytest.raises(ValueError, match="not a run folder"):
        resolve_policies([str(tmp_path / "empty")])
    with pytest.raises(ValueError, match="unique"):
        resolve_policies(["dac", "dac"])
    with pytest.raises(ValueError, match="maneuver"):
        EvalSettings(maneuvers=("slalom",))
    with pytest.raises(ValueError, match="condition"):
        EvalSettings(conditions=("worn",))


def test_a_treadmill_trained_run_skips_the_other_envs(tmp_path: Path, capsys) -> None:
    from tests.train.conftest import TINY_PPO
    from train.training.config import TrainConfig
    from train.training.session import run_training

    out = run_training(
        TrainConfig(
            env_id="IRS/Treadmill-v1", timesteps=128, n_envs=2, env_kwargs={"episode_length": 1.0},
            hyperparams=TINY_PPO, eval_freq=0, checkpoint_freq=0, out=str(tmp_path / "t"),
            progress_bar=False, tensorboard=False,
        )
    )  # fmt: skip
    result = evaluate_grid(
        resolve_policies([str(out)]),
        EvalSettings(speeds=(3.0,), maneuvers=("sine", "lane_change"), conditions=("nominal",),
                     seeds=1, frequency_speeds=(3.0,)),
        progress=False,
    )  # fmt: skip
    assert {r["maneuver"] for r in result.rows} == {"lane_change"}
    assert result.frequency == []
    assert len(result.skipped) == 2
    # irs-eval says so on stderr and in the report; with nothing left to evaluate it fails.
    from train.commands.evaluate import main

    args = ["--policies", f"tres={out}", "--speeds", "3.0", "--conditions", "nominal",
            "--no-frequency", "--no-progress", "--trace-speeds"]  # fmt: skip
    assert main([*args, "--maneuvers", "sine", "lane_change", "--report",
                 "--out", str(tmp_path / "some")]) == 0  # fmt: skip
    err = capsys.readouterr().err
    assert (
        "irs-eval: skipped tres: maneuver sine (its observation has the treadmill entries)" in err
    )
    report = (tmp_path / "some" / "report.md").read_text()
    assert "Not evaluated: tres: maneuver sine" in report
    assert main([*args, "--maneuvers", "sine", "--out", str(tmp_path / "none")]) == 2
    err = capsys.readouterr().err
    assert "nothing to evaluate: every cell was skipped" in err.splitlines()[-1]
    assert not (tmp_path / "none").exists()


@pytest.mark.parametrize(
    ("speeds", "maneuvers", "message"),
    [
        ((3.0, 300.0), ("sine",), r"speeds must be in \(0, 100\] \[m/s\], got 300.0"),
        ((3.0, 0.0), ("sine",), r"speeds must be in \(0, 100\]"),
        ((3.0, 7.0), ("sine", "lane_change"), r"above the treadmill's top speed 6.7 m/s"),
    ],
)
def test_speeds_no_env_can_run_are_refused_before_any_cell(speeds, maneuvers, message) -> None:
    with pytest.raises(ParameterError, match=message):
        EvalSettings(speeds=speeds, maneuvers=maneuvers)
    if "lane_change" in maneuvers:  # without the treadmill maneuver 7 m/s is fine
        assert EvalSettings(speeds=speeds, maneuvers=("sine",)).speeds == speeds
