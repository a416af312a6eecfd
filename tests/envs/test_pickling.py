"""Envs pickle mid-episode, and the copy runs on as the original does, in another process too.

numba's compiled entry points cannot be pickled; the objects that keep them
(:class:`irs_gym.dynamics.compiled.BindsKernels`) pickle them as their
kernels' names and signatures and bind them again when unpickled.
"""

from __future__ import annotations

import copy
import pickle
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import irs_gym  # noqa: F401  (registration)

CASES = {
    "default": ("IRS/YawTracking-v1", {}),
    "as_built_privileged": (
        "IRS/YawTracking-v1",
        {"randomize": "as_built", "sensor_arm": True, "yaw_rate_noise": 0.01, "privileged": True},
    ),
    "pacejka_sideslip": ("IRS/YawTracking-v1", {"tire_model": "pacejka", "sideslip_limit": 0.5}),
    "bicycle": ("IRS/BicycleYaw-v1", {}),
    "treadmill": ("IRS/Treadmill-v1", {}),
}
STEPS = 1200
"""Steps after the copy: past the episode's end, through a reset."""

_RUN = """
import pickle, sys
import numpy as np
import irs_gym  # noqa: F401
env, actions = pickle.loads(open(sys.argv[1], "rb").read())
open(sys.argv[2], "wb").write(pickle.dumps(run(env, actions)))
"""


def run(env, actions):
    # Observations and rewards of the steps; a single env resets where its episode ends.
    out = []
    for action in actions:
        obs, reward, terminated, truncated, _ = env.step(action)
        obs = {k: v.copy() for k, v in obs.items()} if isinstance(obs, dict) else obs.copy()
        out.append((obs, np.asarray(reward).copy()))
        if not hasattr(env, "num_envs") and (terminated or truncated):
            env.reset()
    return out


def _assert_same(a, b) -> None:
    assert len(a) == len(b)
    for (obs_a, r_a), (obs_b, r_b) in zip(a, b, strict=True):
        if isinstance(obs_a, dict):
            for key in obs_a:
                np.testing.assert_array_equal(obs_a[key], obs_b[key])
        else:
            np.testing.assert_array_equal(obs_a, obs_b)
        np.testing.assert_array_equal(r_a, r_b)


def _started(env_id: str, options: dict, n: int | None):
    if n is None:
        env = gym.make(env_id, **options)
    else:
        env = gym.make_vec(env_id, n, vectorization_mode="vector_entry_point", **options)
    env.reset(seed=1)
    for _ in range(37):
        env.step(env.action_space.sample())
    shape = (1,) if n is None else (n, 1)
    rng = np.random.default_rng(0)
    actions = [rng.uniform(-1.0, 1.0, shape).astype(np.float32) for _ in range(STEPS)]
    return env, actions


@pytest.mark.parametrize("n", [None, 3], ids=["single", "vector"])
@pytest.mark.parametrize("case", sorted(CASES))
def test_a_pickled_or_deep_copied_env_runs_on_as_the_original(case, n):
    env, actions = _started(*CASES[case], n)
    twins = [pickle.loads(pickle.dumps(env)), copy.deepcopy(env)]
    expected = run(env, actions)
    for twin in twins:
        _assert_same(run(twin, actions), expected)


def test_an_env_unpickled_in_another_process_runs_on_as_the_original(tmp_path: Path):
    env, actions = _started("IRS/Treadmill-v1", {}, None)
    (tmp_path / "env.pkl").write_bytes(pickle.dumps((env, actions)))
    script = "from tests.envs.test_pickling import run\n" + _RUN
    root = Path(__file__).resolve().parents[2]
    subprocess.run(
        [sys.executable, "-c", script, str(tmp_path / "env.pkl"), str(tmp_path / "out.pkl")],
        check=True, cwd=root, capture_output=True,
    )  # fmt: skip
    _assert_same(pickle.loads((tmp_path / "out.pkl").read_bytes()), run(env, actions))
