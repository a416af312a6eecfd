"""Shared fixtures of the train tests: one tiny PPO run, trained once per session; irs-train
as a process."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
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


ROOT = Path(__file__).resolve().parents[2]

TINY_ARGV = [
    "--n-envs", "2", "--env-kwargs", "{episode_length: 1.0}",
    "--hyperparams", *(f"{k}={v}" for k, v in TINY_PPO.items()),
    "--no-progress", "--no-tensorboard",
]  # fmt: skip
"""irs-train flags of a tiny run (2 envs, 1 s episodes, tiny PPO rollouts)."""


def _default_hangup() -> None:
    # In the child: SIGHUP and SIGINT as a terminal's shell leaves them, even when
    # the tests run under nohup (which ignores SIGHUP, and irs-train keeps it
    # ignored) or as a background job (which ignores SIGINT: Python then installs
    # no KeyboardInterrupt handler).
    signal.signal(signal.SIGHUP, signal.SIG_DFL)
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.fixture(autouse=True)
def python_interrupt_handler() -> Iterator[None]:
    """Python's SIGINT handler (KeyboardInterrupt) for each test, as in a terminal.

    A shell's background job (``pytest &``) starts with SIGINT ignored, and
    Python then installs no handler of its own.
    """
    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, before)


def start_irs_train(argv: list[str]) -> subprocess.Popen:
    """Start ``irs-train argv`` in a new process (output discarded, errors kept)."""
    env = {**os.environ, "PYTHONPATH": str(ROOT), "OMP_NUM_THREADS": "1"}
    return subprocess.Popen(
        [sys.executable, "-m", "train.commands.train", *argv], cwd=ROOT, env=env,
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
        preexec_fn=_default_hangup,
    )  # fmt: skip


def wait_for(condition: Callable[[], bool], proc: subprocess.Popen, timeout: float) -> None:
    """Poll ``condition`` until it holds; fail if ``proc`` ends first or time runs out."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if condition():
            return
        if proc.poll() is not None:
            err = proc.stderr.read() if proc.stderr else ""
            pytest.fail(f"irs-train ended (status {proc.returncode}) before expected: {err}")
        time.sleep(0.05)
    pytest.fail(f"condition not reached in {timeout} s")


def session_records(run: Path) -> list[dict]:
    """The ``sessions`` of a run's config.yaml ([] while it cannot be read)."""
    import yaml

    try:
        return list(yaml.safe_load((run / "config.yaml").read_text())["sessions"])
    except (OSError, TypeError, KeyError, yaml.YAMLError):
        return []
