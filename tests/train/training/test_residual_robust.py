"""A residual on robust_dac (the best classical controller) beside the residual on dac."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import irs_gym  # noqa: F401  (registers the envs)
from tests.train.conftest import TINY_ENV, TINY_PPO
from train.training.authority import AUTHORITY_FILE
from train.training.config import TrainConfig
from train.training.residual import ResidualPolicy, make_base_policy, zero_correction
from train.training.runs import read_run_config
from train.training.session import run_training


@pytest.mark.parametrize("base_name", ["dac", "robust_dac"])
def test_a_new_residual_is_exactly_its_selected_base(base_name: str) -> None:
    from stable_baselines3 import PPO

    env = gym.make(
        "IRS/YawTracking-v1", episode_length=2.0, driver="sine", history=8, randomize="as_built"
    )
    model = PPO("MlpPolicy", env, seed=0, device="cpu")
    zero_correction(model)
    residual = ResidualPolicy(model, make_base_policy(base_name, env), scale=0.3)
    base = make_base_policy(base_name, env)
    obs, _ = env.reset(seed=1)
    states = [None, None]
    moved = 0.0
    for k in range(150):
        start = np.array([k == 0])
        a_res, states[0] = residual.predict(obs, states[0], start)
        a_base, states[1] = base.predict(obs, states[1], start)
        np.testing.assert_array_equal(a_res, a_base)
        moved = max(moved, float(np.abs(a_base).max()))
        obs, *_ = env.step(a_res)
    assert moved > 0.01  # the base commands something


def test_robust_dac_and_dac_bases_command_differently() -> None:
    env = gym.make("IRS/YawTracking-v1", episode_length=1.0, driver="sine", history=8)
    obs, _ = env.reset(seed=0)
    for _ in range(30):
        obs, *_ = env.step(np.zeros(1, np.float32))
    batch = obs[None]
    a, _ = make_base_policy("dac", env).predict(batch, None, np.array([True]))
    b, _ = make_base_policy("robust_dac", env).predict(batch, None, np.array([True]))
    assert not np.array_equal(a, b)


def test_residual_run_on_robust_dac_records_its_base_and_gate(tmp_path: Path) -> None:
    out = tmp_path / "residual_robust"
    run_training(
        TrainConfig(
            timesteps=256, n_envs=2, env_kwargs=dict(TINY_ENV), hyperparams=TINY_PPO,
            residual="robust_dac", eval_freq=0, checkpoint_freq=0,
            out=str(out), progress_bar=False, tensorboard=False,
        )
    )  # fmt: skip
    record = read_run_config(out)
    assert record["residual"]["base"] == "robust_dac"
    gate = json.loads((out / AUTHORITY_FILE).read_text())
    for candidates in gate["candidates"].values():
        assert candidates["0"]["safe"]  # the base itself always qualifies
