"""irs-bench end to end on a tiny budget: train, evaluate, report, reuse."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from train.bench.config import TRAIN_ENV_KWARGS, TrainJob, full_config, quick_config
from train.bench.run import run_bench, spec_from_bench
from train.sweep.cells import expand_cells
from train.sweep.load import load_spec

pytestmark = pytest.mark.slow


def test_tiny_bench_trains_evaluates_reports_and_reuses_the_run(tmp_path: Path) -> None:
    config = quick_config(
        out=str(tmp_path / "bench"),
        jobs=(TrainJob("ppo", "ppo", 0, 512, group="ppo"),),
        baselines=("dac", "p"),
        speeds=(3.0, 3.5),
        maneuvers=("sine",),
        seeds=2,
        frequency_speeds=(3.0,),
        workers=2,
        train_env_kwargs={"speed": (2.5, 3.5), "episode_length": 1.0},
        progress=True,  # SB3's progress bar and tqdm must not warn
    )
    report = run_bench(config)
    out = tmp_path / "bench"
    assert report == out / "report.md"
    assert (out / "report.html").is_file()
    assert (out / "runs" / "ppo" / "model.zip").is_file()
    bench = json.loads((out / "bench.json").read_text())
    assert bench["training"][0]["reused"] is False
    assert bench["training"][0]["timesteps"] >= 512
    assert {"train-ppo_done_s", "work_s", "total_s"} <= set(bench["timings_s"])
    # The cells of the sweep store: the quick benchmark schedules and reuses as irs-sweep does.
    cells = (out / "cells.csv").read_text()
    assert all(f"{c}," in cells for c in ("train-ppo", "eval-ppo", "eval-baseline-dac"))
    md = report.read_text()
    for label in ("dac", "p", "ppo"):
        assert f"| {label} |" in md
    # A second run finds the trained policy and reuses it.
    config2 = quick_config(**{**config.__dict__, "workers": 1, "progress": False})
    run_bench(config2)
    assert json.loads((out / "bench.json").read_text())["training"][0]["reused"] is True
    # Another budget is another cell (its fingerprint changed): trained anew, as irs-sweep does.
    bigger = quick_config(**{**config2.__dict__, "jobs": (TrainJob("ppo", "ppo", 0, 1024),)})
    run_bench(bigger)
    training = json.loads((out / "bench.json").read_text())["training"][0]
    assert training["reused"] is False
    assert training["timesteps"] >= 1024


def test_full_config_trains_every_algorithm_on_five_seeds_and_groups_them() -> None:
    from train.evaluation.protocol import DEFAULT_SPEEDS, MANEUVERS
    from train.training.algos import ALGOS

    config = full_config()
    algos = [a for a in ("ppo", "sac", "td3", "a2c", "recurrentppo") if a in ALGOS]
    residuals = ("ppo_residual", "ppo_residual_robust", "ppo_asymmetric", "ppo_teacher",
                 "ppo_student")  # fmt: skip
    expected = {f"{a}_s{s}" for a in (*algos, *residuals) for s in range(5)}
    assert {j.label for j in config.jobs} == expected
    assert all(j.timesteps is None for j in config.jobs)  # each file's n_timesteps
    assert {j.group for j in config.jobs} == {*algos, *residuals}
    assert all(j.residual == "dac" for j in config.jobs if j.group == "ppo_residual")
    assert all(j.residual == "robust_dac" for j in config.jobs if j.group == residuals[1])
    assert config.speeds == DEFAULT_SPEEDS
    assert config.maneuvers == tuple(MANEUVERS)
    assert config.full


@pytest.mark.slow
def test_full_bench_runs_its_cells_on_the_sweep_and_reports(tmp_path: Path) -> None:
    """``irs-bench --full`` is a sweep: cells recorded, run folders kept, one report."""
    import csv

    config = full_config(
        algos=["ppo"],
        train_seeds=2,
        timesteps=256,
        residual=False,
        asymmetric=False,
        teacher_student=False,
        speeds=(3.0,),
        maneuvers=("sine",),
        seeds=1,
        baselines=("p",),
        conditions=("nominal",),
        frequency_speeds=(),
        scale_transfer=None,
        backend="local",
        progress=False,
        out=str(tmp_path / "full"),
    )
    report = run_bench(config)
    assert report.exists()
    with open(tmp_path / "full" / "cells.csv", newline="") as f:
        cells = list(csv.DictReader(f))
    # 2 trainings, their 2 evaluations, 1 baseline evaluation, all finished.
    assert sorted(c["kind"] for c in cells) == ["eval", "eval", "eval", "train", "train"]
    assert {c["status"] for c in cells} == {"ok"}
    runs = [p for p in (tmp_path / "full" / "runs").iterdir() if p.name[0] != "."]
    assert len(runs) == 2
    assert all((run / "config.yaml").exists() for run in runs)


def test_bench_configuration_becomes_a_one_condition_sweep() -> None:
    config = full_config(algos=["ppo"], train_seeds=2, timesteps=5000)
    spec = load_spec(spec_from_bench(config))
    assert [(a.name, a.algo, a.residual) for a in spec.algorithms] == [
        ("ppo", "ppo", None),
        ("ppo_residual", "ppo", "dac"),
        ("ppo_residual_robust", "ppo", "robust_dac"),
        ("ppo_asymmetric", "ppo", None),
        ("ppo_teacher", "ppo", None),
        ("ppo_student", "distill", None),
    ]
    assert spec.algorithms[-1].teacher == "ppo_teacher"
    assert not spec.algorithms[-2].evaluate
    assert spec.seeds == (0, 1)
    assert spec.training_conditions == {"randomized": dict(TRAIN_ENV_KWARGS)}
    assert spec.evaluation == config.eval_settings()
    cells = expand_cells(spec)
    assert sum(c.kind == "train" for c in cells) == len(config.jobs)
    assert {c.payload["timesteps"] for c in cells if c.kind == "train"} == {5000}
