"""irs_gym.envs.warm_up: after it, a new process runs the envs without compiling anything."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from irs_gym.envs.warm_up import main, warm_up
from irs_gym.validation import ParameterError

# Runs each env as training does, after the warm-up filled the cache: whole
# episodes with their autoresets, actions at random and at the bounds, a
# single env and a vector env; prints how many kernels compiled (none should).
_RUN_AFTER = """
import gymnasium as gym, numpy as np, irs_gym
from numba.core import event

compiled = []
class Compiles(event.Listener):
    def on_start(self, e):
        pass
    def on_end(self, e):
        compiled.append(e.data["dispatcher"].py_func.__qualname__)

event.register("numba:compile", Compiles())
for env_id, options in [*((i, {}) for i in irs_gym.ENV_IDS), ("IRS/YawTracking-v1", OPTIONS)]:
    env = gym.make(env_id, **options)
    env.reset(seed=1)
    env.action_space.seed(1)
    for k in range(1100):
        action = env.action_space.sample() if k % 50 else env.action_space.high
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
    vec = gym.make_vec(env_id, num_envs=3, vectorization_mode="vector_entry_point", **options)
    vec.reset(seed=1)
    vec.action_space.seed(1)
    for _ in range(1100):
        vec.step(vec.action_space.sample())
print(compiled)
"""

OPTIONS = {"tire_model": "pacejka"}  # (the tire period: its own kernels)


def test_a_new_process_compiles_nothing_after_the_warm_up(tmp_path):
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}  # (empty: the warm-up compiles)
    first = subprocess.run(
        [sys.executable, "-c",
         f"from irs_gym.envs.warm_up import main, warm_up; main(); "
         f"print('options', warm_up('IRS/YawTracking-v1', **{OPTIONS!r}))"],
        capture_output=True, text=True, timeout=600, env=env,
    )  # fmt: skip
    assert first.returncode == 0, first.stderr
    lines = first.stdout.strip().splitlines()
    assert [line.split(":")[0] for line in lines[:-1]] == [
        "IRS/YawTracking-v1", "IRS/BicycleYaw-v1", "IRS/Treadmill-v1",
    ]  # fmt: skip
    assert float(lines[0].split()[-2]) > 0.5  # (the default id compiled its kernels)
    after = subprocess.run(
        [sys.executable, "-c", f"OPTIONS = {OPTIONS!r}\n{_RUN_AFTER}"],
        capture_output=True, text=True, timeout=600, env=env,
    )  # fmt: skip
    assert after.returncode == 0, after.stderr
    assert after.stdout.strip().splitlines()[-1] == "[]"


def test_unknown_ids_and_options_are_named():
    with pytest.raises(ParameterError, match=r"env_id must be one of.*CartPole-v1"):
        warm_up("CartPole-v1")
    with pytest.raises(ParameterError, match="no_such_option"):
        warm_up("IRS/YawTracking-v1", no_such_option=1)


def test_the_command_line_names_an_unknown_id(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["IRS/Nope-v1"])
    assert exit_.value.code == 2
    assert "unknown ids ['IRS/Nope-v1']" in capsys.readouterr().err
