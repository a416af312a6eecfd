"""The SB3 adapter of the native vector env against SB3's own DummyVecEnv."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv
from stable_baselines3.common.vec_env import VecEnv

import irs_gym  # noqa: F401  (registers the ids)
from train.training.envs import make_env
from train.training.vec_env import GymnasiumVecEnv, make_vec_env

# Episodes of 7 steps, so that 40 steps cross several autoresets.
KWARGS = {"episode_length": 0.07, "history": 2, "speed": (2.0, 4.0), "randomize": 0.1}


def _run(venv: VecEnv, actions: np.ndarray) -> list[tuple]:
    out = []
    obs = venv.reset()
    out.append((obs.copy(),))
    for a in actions:
        obs, reward, done, infos = venv.step(a)
        terminal = [i.get("terminal_observation") for i in infos]
        truncated = [i.get("TimeLimit.truncated") for i in infos]
        out.append((obs.copy(), reward.copy(), done.copy(), terminal, truncated))
    return out


def _assert_same(a: list[tuple], b: list[tuple]) -> None:
    assert len(a) == len(b)
    for k, (x, y) in enumerate(zip(a, b, strict=True)):
        np.testing.assert_array_equal(x[0], y[0], err_msg=f"obs at step {k}")
        if k == 0:
            continue
        np.testing.assert_array_equal(x[1], y[1], err_msg=f"reward at step {k}")
        np.testing.assert_array_equal(x[2], y[2], err_msg=f"done at step {k}")
        for tx, ty in zip(x[3], y[3], strict=True):
            assert (tx is None) == (ty is None)
            if tx is not None:
                np.testing.assert_array_equal(tx, ty)
        # SB3 reads TimeLimit.truncated only where an episode ended.
        done = x[2]
        assert [t for t, d in zip(x[4], done, strict=True) if d] == [
            t for t, d in zip(y[4], done, strict=True) if d
        ]


@pytest.fixture(scope="module")
def actions() -> np.ndarray:
    return np.random.default_rng(0).uniform(-1, 1, (40, 3, 1)).astype(np.float32)


def test_native_adapter_equals_dummy_vec_env_across_autoresets(actions: np.ndarray) -> None:
    native = make_vec_env("IRS/YawTracking-v1", 3, "native", KWARGS, seed=11)
    dummy = make_vec_env("IRS/YawTracking-v1", 3, "dummy", KWARGS, seed=11)
    a, b = _run(native, actions), _run(dummy, actions)
    _assert_same(a, b)
    dones = sum(int(step[2].sum()) for step in a[1:])
    assert dones >= 3 * 5  # 40 steps of 7-step episodes in 3 envs
    ended = [t for step in a[1:] for t, d in zip(step[4], step[2], strict=True) if d]
    assert all(t is True for t in ended)  # time limits


@pytest.mark.parametrize("mode", [AutoresetMode.SAME_STEP, AutoresetMode.DISABLED])
def test_adapter_handles_same_step_and_disabled_vector_envs(
    mode: AutoresetMode, actions: np.ndarray
) -> None:
    fns = [lambda: make_env("IRS/YawTracking-v1", KWARGS) for _ in range(3)]
    sync = GymnasiumVecEnv(SyncVectorEnv(fns, autoreset_mode=mode))
    sync.seed(11)
    dummy = make_vec_env("IRS/YawTracking-v1", 3, "dummy", KWARGS, seed=11)
    _assert_same(_run(sync, actions), _run(dummy.venv, actions))


def test_adapter_refuses_a_next_step_vector_env() -> None:
    fns = [lambda: gym.make("CartPole-v1") for _ in range(2)]
    sync = SyncVectorEnv(fns, autoreset_mode=AutoresetMode.NEXT_STEP)
    with pytest.raises(ValueError, match="same-step"):
        GymnasiumVecEnv(sync)


def test_native_adapter_trains_on_the_treadmill_across_belt_departures() -> None:
    # A +-1 rear command switched every second drives the car off the belt
    # (about 1.9 s): terminations, not truncations.
    kwargs = {"episode_length": 3.0, "speed": 3.0}
    native = make_vec_env("IRS/Treadmill-v1", 2, "native", kwargs, seed=0)
    dummy = make_vec_env("IRS/Treadmill-v1", 2, "dummy", kwargs, seed=0)
    sign = np.where((np.arange(400) // 100) % 2 == 0, 1.0, -1.0)
    push = np.broadcast_to(sign[:, None, None], (400, 2, 1)).astype(np.float32)
    a, b = _run(native, push), _run(dummy, push)
    _assert_same(a, b)
    ended = [t for step in a[1:] for t, d in zip(step[4], step[2], strict=True) if d]
    assert ended
    assert False in ended  # terminated (off the belt), not truncated


def test_subproc_vec_env_children_find_the_ids() -> None:
    venv = make_vec_env("IRS/BicycleYaw-v1", 2, "subproc", {"episode_length": 0.05}, seed=1)
    try:
        obs = venv.reset()
        obs, reward, _, _ = venv.step(np.zeros((2, 1), np.float32))
        assert obs.shape == (2, venv.observation_space.shape[0])
        assert np.all(np.isfinite(reward))
    finally:
        venv.close()


def test_bad_vec_kind_and_env_id_raise() -> None:
    with pytest.raises(ValueError, match="vec"):
        make_vec_env("IRS/YawTracking-v1", 2, "threads")
    with pytest.raises(ValueError, match="IRS ids"):
        make_vec_env("CartPole-v1", 2, "dummy")
