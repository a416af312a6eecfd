"""Teacher-student distillation (DAgger): the student learns the teacher's actions from history."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from irs_gym.validation import ParameterError
from train.training.config import TrainConfig
from train.training.distill import distill, main
from train.training.distill_config import DistillConfig
from train.training.envs import make_env
from train.training.hyperparams import HYPERPARAMS_DIR
from train.training.runs import read_run_config
from train.training.session import run_training
from train.training.teacher import history_prefix_index, load_teacher

ENV = {"speed": (2.5, 3.5), "randomize": 0.15, "episode_length": 2.0}


@pytest.fixture(scope="module")
def teacher(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A tiny privileged teacher whose action is large enough to learn (its head scaled up)."""
    from stable_baselines3 import PPO

    out = tmp_path_factory.mktemp("distill") / "teacher"
    run_training(
        TrainConfig(
            timesteps=20_480,
            n_envs=32,
            env_kwargs=ENV,
            hyperparams={"n_steps": 64, "batch_size": 512},
            hyperparams_file=str(HYPERPARAMS_DIR / "ppo_teacher.yml"),
            eval_freq=0,
            checkpoint_freq=0,
            out=str(out),
            progress_bar=False,
            tensorboard=False,
        )
    )
    model = PPO.load(str(out / "model.zip"), device="cpu")
    with torch.no_grad():  # from ortho_init's 0.01 gain to actions of a few tenths
        model.policy.action_net.weight.mul_(30.0)
    model.save(str(out / "model.zip"))
    return out


def test_teacher_sees_the_privileged_entry(teacher: Path) -> None:
    t = load_teacher(teacher)
    assert t.env_kwargs["privileged"] is True
    assert t.env_kwargs["history"] == 8


def test_distillation_reduces_the_students_action_error(teacher: Path, tmp_path: Path) -> None:
    config = DistillConfig(
        teacher=str(teacher),
        out=str(tmp_path / "student"),
        timesteps=6_000,
        history=50,
        n_envs=8,
        rollout_steps=150,
        gradient_steps=100,
        batch_size=256,
        net_arch=(64, 64),
    )
    out = distill(config)
    record = read_run_config(out)
    info = record["distill"]
    # (untrained, the two are equal: the same student on the same evaluation seeds)
    assert info["final_action_rmse"] < 0.75 * info["initial_action_rmse"]
    assert len(info["action_rmse_per_iteration"]) == 5
    # The student is a standard run: no privileged entry, the long history.
    assert "privileged" not in record["env_kwargs"]
    assert record["env_kwargs"]["history"] == 50
    from train.evaluation.learned import load_run

    run = load_run(out)
    env = make_env("IRS/YawTracking-v1", record["env_kwargs"])
    obs, _ = env.reset(seed=0)
    assert obs.shape == run.model.observation_space.shape
    env.close()


def test_the_teacher_observation_is_the_prefix_of_the_students() -> None:
    long = make_env("IRS/YawTracking-v1", {**ENV, "history": 20, "privileged": True})
    short = make_env("IRS/YawTracking-v1", {**ENV, "history": 8})
    index = history_prefix_index(
        long.unwrapped.observation_layout, short.unwrapped.observation_layout
    )
    a, _ = long.reset(seed=3)
    b, _ = short.reset(seed=3)
    rng = np.random.default_rng(0)
    for _ in range(30):
        action = rng.uniform(-1, 1, 1).astype(np.float32)
        a, *_ = long.step(action)
        b, *_ = short.step(action)
        np.testing.assert_array_equal(a["observation"][index], b)
    with pytest.raises(ParameterError, match="history"):
        history_prefix_index(short.unwrapped.observation_layout, long.unwrapped.observation_layout)


def test_bad_settings_are_refused(teacher: Path, tmp_path: Path) -> None:
    with pytest.raises(ParameterError, match="history"):
        distill(DistillConfig(teacher=str(teacher), out=str(tmp_path / "s"), history=4))
    with pytest.raises(ParameterError, match="n_envs"):
        DistillConfig(teacher="t", out="s", n_envs=0)
    with pytest.raises(ParameterError, match="seed"):
        DistillConfig(teacher="t", out="s", seed=-1)
    with pytest.raises(ParameterError, match="already holds a run"):
        distill(DistillConfig(teacher=str(teacher), out=str(teacher)))
    assert main(["--teacher", str(teacher), "--out", str(tmp_path / "s"), "--history", "2"]) == 2


def test_irs_train_algo_distill_writes_a_student(teacher: Path, tmp_path: Path) -> None:
    from train.commands.train import main as irs_train

    out = tmp_path / "student"
    argv = ["--algo", "distill", "--teacher", str(teacher), "--out", str(out)]
    assert irs_train([*argv, "--timesteps", "1000", "--n-envs", "4", "--history", "16"]) == 0
    record = read_run_config(out)
    assert record["env_kwargs"]["history"] == 16
    assert record["distill"]["n_envs"] == 4
    assert irs_train(["--algo", "distill", "--out", str(tmp_path / "x")]) == 2  # no teacher


def test_the_validation_study_scores_a_teacher_on_the_validation_cars(teacher: Path) -> None:
    import importlib.util

    path = Path(__file__).resolve().parents[3] / "benchmarks" / "teacher_validation.py"
    spec = importlib.util.spec_from_file_location("teacher_validation", path)
    study = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(study)
    source = study.teacher_source(str(teacher))
    assert source.kind == "oracle"  # it reads the car: never a contender
    assert source.env_kwargs == {"history": 8, "privileged": True}
    iqm = study.validation_iqm(source, cars=1)
    assert np.isfinite(iqm)
    assert iqm > 0
