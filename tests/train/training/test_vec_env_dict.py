"""The SB3 adapter with a Dict observation (``privileged=True``) against SB3's DummyVecEnv."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv
from stable_baselines3.common.vec_env import VecEnv

import irs_gym  # noqa: F401  (registers the ids)
from train.training.envs import make_env
from train.training.vec_env import GymnasiumVecEnv, make_vec_env

# Episodes of 7 steps, new cars per episode, so that the privileged entry changes.
KWARGS = {
    "episode_length": 0.07,
    "history": 2,
    "speed": (2.0, 4.0),
    "randomize": 0.1,
    "privileged": True,
}
KEYS = ("observation", "privileged")


def _run(venv: VecEnv, actions: np.ndarray) -> list[tuple]:
    out = []
    obs = venv.reset()
    out.append(({k: obs[k].copy() for k in KEYS}, None, None, None))
    for a in actions:
        obs, _, done, infos = venv.step(a)
        terminal = [i.get("terminal_observation") for i in infos]
        out.append(({k: obs[k].copy() for k in KEYS}, done.copy(), terminal, None))
    return out


def _assert_same(a: list[tuple], b: list[tuple]) -> None:
    ended = 0
    for k, (x, y) in enumerate(zip(a, b, strict=True)):
        for key in KEYS:
            np.testing.assert_array_equal(x[0][key], y[0][key], err_msg=f"{key} at step {k}")
        if k == 0:
            continue
        np.testing.assert_array_equal(x[1], y[1])
        for tx, ty in zip(x[2], y[2], strict=True):
            assert (tx is None) == (ty is None)
            if tx is not None:
                ended += 1
                assert set(tx) == set(KEYS)
                for key in KEYS:
                    np.testing.assert_array_equal(tx[key], ty[key])
    assert ended >= 3 * 4


@pytest.fixture(scope="module")
def actions() -> np.ndarray:
    return np.random.default_rng(0).uniform(-1, 1, (40, 3, 1)).astype(np.float32)


def test_native_adapter_passes_dict_observations(actions: np.ndarray) -> None:
    native = make_vec_env("IRS/YawTracking-v1", 3, "native", KWARGS, seed=11)
    dummy = make_vec_env("IRS/YawTracking-v1", 3, "dummy", KWARGS, seed=11)
    a, b = _run(native, actions), _run(dummy, actions)
    _assert_same(a, b)
    first = a[0][0]["privileged"]
    assert not np.array_equal(first, a[-1][0]["privileged"])  # new cars after resets


def test_disabled_autoreset_adapter_passes_dict_observations(actions: np.ndarray) -> None:
    fns = [lambda: make_env("IRS/YawTracking-v1", KWARGS) for _ in range(3)]
    sync = GymnasiumVecEnv(SyncVectorEnv(fns, autoreset_mode=AutoresetMode.DISABLED))
    sync.seed(11)
    dummy = make_vec_env("IRS/YawTracking-v1", 3, "dummy", KWARGS, seed=11)
    _assert_same(_run(sync, actions), _run(dummy.venv, actions))
