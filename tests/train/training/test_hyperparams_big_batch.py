"""The shipped big-batch PPO file and the teacher file (massively parallel PPO)."""

from __future__ import annotations

import pytest

from train.training.hyperparams import HYPERPARAMS_DIR, load_hyperparams, resolve_hyperparams


@pytest.mark.parametrize("name", ["ppo_big_batch", "ppo_teacher"])
def test_big_batch_entries_are_rudin_style(name: str) -> None:
    file = HYPERPARAMS_DIR / f"{name}.yml"
    hp = resolve_hyperparams(load_hyperparams("ppo", "IRS/YawTracking-v1", file))
    assert hp.n_envs == 256
    assert hp.algo_kwargs["n_steps"] == 64
    assert hp.algo_kwargs["batch_size"] == 4096
    assert hp.algo_kwargs["n_epochs"] == 5
    assert (hp.n_envs * hp.algo_kwargs["n_steps"]) % hp.algo_kwargs["batch_size"] == 0
    assert hp.algo_kwargs["policy_kwargs"]["log_std_init"] == pytest.approx(-2.0)
    assert hp.n_timesteps == 10_000_000
    assert hp.env_kwargs["history"] >= 8


def test_teacher_sees_the_privileged_entry() -> None:
    file = HYPERPARAMS_DIR / "ppo_teacher.yml"
    hp = resolve_hyperparams(load_hyperparams("ppo", "IRS/YawTracking-v1", file))
    assert hp.env_kwargs["privileged"] is True
    assert hp.policy == "MultiInputPolicy"
