"""One way through a step: the Python functions of the project that one env.step runs."""

from __future__ import annotations

import pathlib
import sys

import gymnasium as gym
import numba
import numpy as np
import pytest

import irs_gym

PACKAGE = str(pathlib.Path(irs_gym.__file__).parent)
MOST_FUNCTIONS = 10


def _compiled_codes() -> set:
    # The code objects of the project's numba dispatchers (their calls are
    # reported to the profiler too; they are compiled, not Python).
    codes = set()
    for name, module in list(sys.modules.items()):
        if name.startswith("irs_gym"):
            for value in vars(module).values():
                if isinstance(value, numba.core.dispatcher.Dispatcher):
                    code = value.py_func.__code__
                    codes.add((code.co_filename, code.co_firstlineno))
    return codes


def _project_calls(env: gym.Env) -> list[str]:
    # The distinct Python functions of the project (not the compiled ones) one step calls.
    calls: list[str] = []
    compiled = _compiled_codes()

    def profile(frame, event, arg):
        code = frame.f_code
        where = (code.co_filename, code.co_firstlineno)
        if event == "call" and code.co_filename.startswith(PACKAGE) and where not in compiled:
            name = f"{pathlib.Path(code.co_filename).name}:{code.co_name}"
            if name not in calls:
                calls.append(name)

    action = np.zeros(1, np.float32)
    sys.setprofile(profile)
    try:
        env.step(action)
    finally:
        sys.setprofile(None)
    return calls


@pytest.mark.parametrize("env_id", ["IRS/YawTracking-v1", "IRS/BicycleYaw-v1"])
def test_the_default_step_runs_at_most_ten_project_functions(env_id):
    env = gym.make(env_id)
    env.reset(seed=0)
    env.step(np.zeros(1, np.float32))  # (compiled, warm)
    calls = _project_calls(env)
    assert len(calls) <= MOST_FUNCTIONS, calls
    assert "core.py:_observe" in calls  # the observation's one place
    assert {"plant.py:advance", "reference.py:advance"} <= set(calls)  # advanced alike
