"""Training sessions: run folders, determinism, resume, residual policies, every algorithm."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from tests.train.conftest import TINY_ENV, TINY_PPO
from train.evaluation.learned import load_run
from train.training.authority import AUTHORITY_FILE, read_authority
from train.training.config import TrainConfig
from train.training.residual_gate import AUTHORITIES, ValidationGrid
from train.training.runs import read_run_config
from train.training.session import resume_training, run_training

pytestmark = pytest.mark.slow


def test_run_folder_holds_model_statistics_config_and_versions(tiny_run: Path) -> None:
    for name in (
        "model.zip",
        "vecnormalize.pkl",
        "config.yaml",
        "versions.json",
        "monitor.csv",
        "progress.csv",
        "evaluations.npz",
        "best/best_model.zip",
        "checkpoints/model_512_steps.zip",
        "checkpoints/model_vecnormalize_512_steps.pkl",
    ):
        assert (tiny_run / name).is_file(), name
    assert any((tiny_run / "tensorboard").iterdir())
    config = read_run_config(tiny_run)
    assert config["irs_train"]["algo"] == "ppo"
    assert config["irs_train"]["seed"] == 3
    # The file's env kwargs (history 8) merged with the given ones.
    assert config["env_kwargs"] == {"history": 8, **TINY_ENV, "speed": [2.5, 3.5], "randomize": 0.1}
    # Every env option after defaults.
    options = config["env_options"]
    assert options["history"] == 8
    assert options["control_period"] == 0.01
    assert options["vehicle"] == "irs2"
    assert options["chain"] == "full"
    assert config["hyperparams"]["n_steps"] == TINY_PPO["n_steps"]
    assert config["hyperparams"]["policy_kwargs"].startswith("dict(log_std_init=-2")
    assert config["resolved"]["num_timesteps"] >= 1024
    versions = json.loads((tiny_run / "versions.json").read_text())
    for key in ("python", "numpy", "gymnasium", "stable_baselines3", "torch", "irs_gym"):
        assert versions[key], key
    assert "git_commit" in versions


def test_training_is_deterministic_given_the_seed(tmp_path: Path) -> None:
    def train(out: Path) -> np.ndarray:
        run_training(
            TrainConfig(
                timesteps=256, n_envs=2, seed=5, env_kwargs=dict(TINY_ENV),
                hyperparams=TINY_PPO, eval_freq=0, checkpoint_freq=0, out=str(out),
                progress_bar=False, tensorboard=False,
            )
        )  # fmt: skip
        run = load_run(out)
        obs = np.zeros((3, run.layout.size), np.float32)
        obs[:, 3] = [0.1, -0.2, 0.3]
        return run.model.predict(run.normalizer.normalize_obs(obs), deterministic=True)[0]

    np.testing.assert_array_equal(train(tmp_path / "a"), train(tmp_path / "b"))


def test_resume_continues_the_step_count(tmp_path: Path) -> None:
    out = tmp_path / "run"
    config = TrainConfig(
        timesteps=512, n_envs=2, seed=1, env_kwargs=dict(TINY_ENV), hyperparams=TINY_PPO,
        eval_freq=0, checkpoint_freq=0, out=str(out), progress_bar=False, tensorboard=False,
    )  # fmt: skip
    run_training(config)
    first = read_run_config(out)["resolved"]["num_timesteps"]
    resume_training(out, 256, progress_bar=False)
    record = read_run_config(out)
    assert record["resolved"]["num_timesteps"] == first + 256
    sessions = record["sessions"]
    assert [s["start_timesteps"] for s in sessions] == [0, first]
    assert sessions[1]["end_timesteps"] == first + 256
    assert (out / "progress_1.csv").is_file()
    # The saved model carries the continued count too.
    assert load_run(out).model.num_timesteps == first + 256


def test_existing_run_folder_is_not_overwritten(tiny_run: Path) -> None:
    with pytest.raises(ValueError, match="--resume"):
        run_training(TrainConfig(timesteps=64, out=str(tiny_run), progress_bar=False))


def test_a_treadmill_residual_run_chooses_its_authority_on_the_treadmill_maneuvers(
    tmp_path: Path,
) -> None:
    # Its policy reads the belt's entries, so the YawTracking sine cannot evaluate it.
    out = tmp_path / "treadmill_residual"
    run_training(
        TrainConfig(
            env_id="IRS/Treadmill-v1", timesteps=128, n_envs=2, env_kwargs=dict(TINY_ENV),
            hyperparams=TINY_PPO, residual="dac", eval_freq=0, checkpoint_freq=0,
            out=str(out), progress_bar=False, tensorboard=False,
        )
    )  # fmt: skip
    gate = json.loads((out / AUTHORITY_FILE).read_text())
    assert gate["grid"]["maneuvers"] == ["lane_change"]
    assert read_authority(out).speeds == tuple(ValidationGrid().speeds)
    for candidates in gate["candidates"].values():
        assert set(candidates["0"]["cells"]) == {"lane_change/as_built"}


def test_residual_run_applies_the_authority_chosen_on_validation_cars(tmp_path: Path) -> None:
    from baselines import make_policy
    from train.training.envs import make_env

    out = tmp_path / "residual"
    run_training(
        TrainConfig(
            timesteps=256, n_envs=2, env_kwargs=dict(TINY_ENV), hyperparams=TINY_PPO,
            residual="dac", residual_scale=0.25, eval_freq=0, checkpoint_freq=0,
            out=str(out), progress_bar=False, tensorboard=False,
        )
    )  # fmt: skip
    record = read_run_config(out)
    assert record["residual"] == {"base": "dac", "scale": 0.25}
    gate = json.loads((out / AUTHORITY_FILE).read_text())
    schedule = read_authority(out)
    assert schedule.speeds == tuple(ValidationGrid().speeds)
    assert set(schedule.gains) <= set(AUTHORITIES)
    for speed, candidates in gate["candidates"].items():
        assert candidates["0"]["safe"]  # the base itself always qualifies
        chosen = candidates[format(schedule.gains[schedule.speeds.index(float(speed))], "g")]
        assert chosen["safe"]
        assert chosen["mean"] == min(c["mean"] for c in candidates.values() if c["safe"])
    gain = float(schedule.gain_at(3.0))  # TINY_ENV runs at the default 3.0 m/s
    run = load_run(out)
    env = make_env("IRS/YawTracking-v1", {**TINY_ENV, "history": 8, "driver": "sine"})
    policy = run.policy_for(env)
    dac = make_policy("dac", env)
    obs, _ = env.reset(seed=0)
    state, dac_state = None, None
    for k in range(20):
        start = np.array([k == 0])
        action, state = policy.predict(obs, state, start)
        base, dac_state = dac.predict(obs, dac_state, start)
        correction = run.model.predict(run.normalizer.normalize_obs(obs[None]), deterministic=True)[
            0
        ]
        expected = np.clip(base + 0.25 * gain * np.clip(correction[0], -1, 1), -1, 1)
        np.testing.assert_allclose(action, expected, rtol=0, atol=1e-6)
        obs, *_ = env.step(action)


def test_bad_env_option_fails_before_training(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="histroy"):
        run_training(TrainConfig(env_kwargs={"histroy": 3}, out=str(tmp_path / "x")))
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize("algo", ["sac", "td3", "a2c", "recurrentppo"])
def test_every_algorithm_trains_and_loads(algo: str, tmp_path: Path) -> None:
    from train.evaluation.grid import EvalSettings, evaluate_grid
    from train.evaluation.policies import resolve_policies

    if algo == "recurrentppo":
        pytest.importorskip("sb3_contrib")
    small = {
        "sac": {"learning_starts": 64, "batch_size": 32},
        "td3": {"learning_starts": 64, "batch_size": 32},
        "a2c": {},
        "recurrentppo": {"n_steps": 32, "batch_size": 64, "n_epochs": 1},
    }[algo]
    out = tmp_path / algo
    run_training(
        TrainConfig(
            algo=algo, timesteps=128, n_envs=2, env_kwargs=dict(TINY_ENV), hyperparams=small,
            eval_freq=0, checkpoint_freq=0, out=str(out), progress_bar=False, tensorboard=False,
        )
    )  # fmt: skip
    result = evaluate_grid(
        resolve_policies([f"{algo}={out}"]),
        EvalSettings(speeds=(3.0,), maneuvers=("step",), conditions=("nominal",), seeds=2,
                     frequency=False),
        progress=False,
    )  # fmt: skip
    assert [r["policy"] for r in result.rows] == [algo]  # the one nominal car
    assert all(np.isfinite(r["nrmse"]) for r in result.rows)
    assert yaml.safe_load((out / "config.yaml").read_text())["irs_train"]["algo"] == algo


def test_resume_refuses_settings_it_would_ignore(tiny_run: Path, capsys) -> None:
    from train.commands.train import main

    sessions = len(read_run_config(tiny_run)["sessions"])
    argv = ["--resume", str(tiny_run), "--timesteps", "64", "--algo", "sac", "--n-envs", "8",
            "--history", "4", "--out", "elsewhere", "--no-progress"]  # fmt: skip
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    for flag in ("--algo", "--n-envs", "--history", "--out"):
        assert flag in err
    assert "--timesteps" not in err.split("cannot change them")[0]
    assert len(read_run_config(tiny_run)["sessions"]) == sessions  # the run untouched
