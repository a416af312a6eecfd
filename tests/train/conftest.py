"""Shared fixtures of the train tests: one tiny PPO run, trained once per session."""

from __future__ import annotations

from pathlib import Path

import pytest

# A few thousand steps at most: the hyperparameters shrink PPO's rollout so
# that a 1024-step run makes several updates in about a second.
TINY_PPO = {"n_steps": 64, "batch_size": 64, "n_epochs": 2}
TINY_ENV = {"episode_length": 1.0}


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A PPO run of 1024 steps on 4 native envs (1 s episodes, as-built randomization)."""
    from train.training.config import TrainConfig
    from train.training.session import run_training

    out = tmp_path_factory.mktemp("runs") / "ppo_tiny"
    return run_training(
        TrainConfig(
            algo="ppo",
            timesteps=1024,
            n_envs=4,
            seed=3,
            env_kwargs={**TINY_ENV, "speed": (2.5, 3.5), "randomize": 0.1},
            hyperparams=TINY_PPO,
            eval_freq=512,
            eval_episodes=1,
            checkpoint_freq=512,
            out=str(out),
            progress_bar=False,
        )
    )
