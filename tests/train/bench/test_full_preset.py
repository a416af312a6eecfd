"""The full benchmark's preset: every learned contender to its plateau, on >= 3 seeds."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import pytest

from irs_gym.validation import ParameterError
from train.bench.config import (
    ASYMMETRIC_FILE,
    BIG_BATCH_FILE,
    FULL_EVAL_EVERY,
    TEACHER_FILE,
    BenchConfig,
    TrainJob,
    full_config,
    learned_jobs,
    quick_config,
)
from train.bench.run import _train_config, spec_from_bench
from train.commands.bench import build_parser, config_from_args
from train.sweep.cells import expand_cells
from train.sweep.load import load_spec
from train.training.hyperparams import load_hyperparams, resolve_hyperparams


def test_full_preset_trains_every_contender_on_at_least_three_seeds() -> None:
    config = full_config()
    seeds = Counter(j.group for j in config.jobs)
    contenders = {"ppo", "ppo_residual", "ppo_residual_robust", "ppo_asymmetric", "ppo_student"}
    assert contenders <= set(seeds)
    assert min(seeds.values()) >= 3
    for group in seeds:  # the same seeds for every contender (a full grid)
        assert sorted(j.seed for j in config.jobs if j.group == group) == list(range(seeds[group]))


def test_full_preset_trains_ppo_and_its_residuals_to_the_big_batch_plateau() -> None:
    config = full_config()
    ppo = [j for j in config.jobs if j.algo == "ppo"]
    assert ppo
    for job in ppo:
        assert job.hyperparams_file is not None
        files = {"ppo_asymmetric": ASYMMETRIC_FILE, "ppo_teacher": TEACHER_FILE}
        wanted = files.get(job.group, BIG_BATCH_FILE)
        assert Path(job.hyperparams_file).name == wanted
        assert job.threads == 2
        assert job.timesteps is None  # the file's budget
        hp = resolve_hyperparams(load_hyperparams("ppo", config.env_id, job.hyperparams_file))
        assert hp.n_timesteps >= 10_000_000
        assert hp.n_envs == 256
        assert hp.algo_kwargs["batch_size"] == 4096
        # at least 20 points on each seed's learning curve, so that it shows the plateau
        assert hp.n_timesteps // config.eval_freq >= 20
    assert config.eval_freq == FULL_EVAL_EVERY
    assert all(j.hyperparams_file is None for j in config.jobs if j.algo != "ppo")


def test_full_preset_becomes_a_sweep_with_its_files_threads_and_evaluations() -> None:
    config = full_config(train_seeds=3)
    spec = load_spec(spec_from_bench(config))
    entries = {a.name: a for a in spec.algorithms}
    assert entries["ppo_residual_robust"].residual == "robust_dac"
    assert entries["ppo"].resources is not None
    assert entries["ppo"].resources.threads == 2
    assert spec.seeds == (0, 1, 2)
    every = expand_cells(spec)
    cells = [c for c in every if c.kind == "train"]
    trained = [c for c in cells if c.payload["algo"] != "distill"]
    assert {c.payload["eval_freq"] for c in trained} == {FULL_EVAL_EVERY}
    big = [c for c in cells if c.payload["algo"] == "ppo"]
    files = {Path(c.payload["hyperparams_file"]).name for c in big}
    assert files == {BIG_BATCH_FILE, ASYMMETRIC_FILE, TEACHER_FILE}
    # The teacher-student contender: per seed the student waits for its teacher,
    # and only the student is evaluated.
    students = [c for c in cells if c.payload["algo"] == "distill"]
    assert [c.depends for c in students] == [
        (f"train-ppo_teacher-randomized-s{s}",) for s in range(3)
    ]
    evaluated = {c.run for c in every if c.kind == "eval" and c.run}
    assert {f"ppo_student-randomized-s{s}" for s in range(3)} <= evaluated
    assert not any(run.startswith("ppo_teacher") for run in evaluated)


def test_cli_full_keeps_three_seeds_or_more() -> None:
    args = build_parser().parse_args(["--full", "--algos", "ppo", "--train-seeds", "3"])
    config = config_from_args(args, "irs-bench --full")
    assert config.full
    assert Counter(j.group for j in config.jobs) == {
        "ppo": 3,
        "ppo_residual": 3,
        "ppo_residual_robust": 3,
        "ppo_asymmetric": 3,
        "ppo_teacher": 3,
        "ppo_student": 3,
    }


@pytest.mark.parametrize("flags", [["--address", "auto"], ["--backend", "ray"]])
def test_the_quick_benchmark_refuses_the_flags_of_where_full_runs(flags) -> None:
    args = build_parser().parse_args(flags)
    with pytest.raises(ParameterError, match=rf"{flags[0]} choose where --full runs its cells"):
        config_from_args(args, "irs-bench")
    config = config_from_args(build_parser().parse_args(["--full", *flags]), "irs-bench --full")
    assert getattr(config, flags[0].lstrip("-")) == flags[1]


def test_quick_preset_is_short_budget_with_one_adaptive_contender() -> None:
    config = quick_config()
    assert Counter(j.group for j in config.jobs) == {
        "ppo": 3, "ppo_residual": 3, "ppo_asymmetric": 3,
    }  # fmt: skip
    assert all(j.threads == 1 for j in config.jobs)
    short = [j for j in config.jobs if j.group != "ppo_asymmetric"]
    assert all(j.timesteps == 100_000 and j.hyperparams_file is None for j in short)
    adaptive = [j for j in config.jobs if j.group == "ppo_asymmetric"]
    assert all(j.timesteps == 1_000_000 for j in adaptive)
    assert all(Path(j.hyperparams_file).name == "ppo_asymmetric.yml" for j in adaptive)
    assert config.eval_freq == 20_000
    job = config.jobs[0]
    train = _train_config(config, job, progress=False)
    assert train.eval_freq == 20_000
    assert train.hyperparams_file is None


def test_asymmetric_contender_hides_the_true_car_from_its_policy_only() -> None:
    config = full_config()
    job = next(j for j in config.jobs if j.group == "ppo_asymmetric")
    hp = resolve_hyperparams(load_hyperparams("ppo", config.env_id, job.hyperparams_file))
    assert hp.policy == "AsymmetricMultiInputPolicy"
    assert hp.env_kwargs["privileged"] is True
    assert hp.n_envs == 256
    assert hp.algo_kwargs["batch_size"] == 4096


def test_bad_preset_values_are_refused() -> None:
    with pytest.raises(ParameterError, match="residual contenders"):
        learned_jobs(residual_bases=("ppo_residual_nope",))
    with pytest.raises(ParameterError, match="eval_freq"):
        BenchConfig(eval_freq=-1)
    with pytest.raises(ParameterError, match="threads"):
        TrainJob("x", "ppo", 0, 100, threads=0)
