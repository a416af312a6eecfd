"""Registration: on ``import irs_gym``, and by ``irs_gym:`` ids without an import."""

from __future__ import annotations

import subprocess
import sys

import gymnasium as gym
import pytest

import irs_gym
from irs_gym.envs import (
    BicycleYawEnv,
    BicycleYawVectorEnv,
    TreadmillEnv,
    TreadmillVectorEnv,
    YawTrackingEnv,
    YawTrackingVectorEnv,
)

EXPECTED = {
    "IRS/YawTracking-v1": (YawTrackingEnv, YawTrackingVectorEnv),
    "IRS/BicycleYaw-v1": (BicycleYawEnv, BicycleYawVectorEnv),
    "IRS/Treadmill-v1": (TreadmillEnv, TreadmillVectorEnv),
}


@pytest.mark.parametrize("env_id", irs_gym.ENV_IDS)
def test_each_id_is_registered_with_entry_points_and_the_episode_limit(env_id):
    spec = gym.spec(env_id)
    assert spec.max_episode_steps == 1000  # 10 s at 10 ms
    single, vector = EXPECTED[env_id]
    env = gym.make(env_id)
    wrapper = env
    while not isinstance(wrapper, single) and hasattr(wrapper, "env"):
        wrapper = wrapper.env
    assert isinstance(wrapper, single)
    vec = gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point")
    assert type(vec) is vector


def test_ids_resolve_in_a_fresh_interpreter_without_importing_irs_gym():
    code = (
        "import gymnasium as gym\n"
        "for i in ('YawTracking', 'BicycleYaw', 'Treadmill'):\n"
        "    env = gym.make(f'irs_gym:IRS/{i}-v1')\n"
        "    env.reset(seed=0)\n"
        "print('ok')\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"


def test_reimporting_does_not_register_twice():
    import importlib

    importlib.reload(irs_gym)  # would warn (an error under pytest) if registered again
    ids = tuple(k for k in gym.registry if k.startswith("IRS/"))
    assert ids == irs_gym.ENV_IDS + irs_gym.REMOVED_IDS


@pytest.mark.parametrize("env_id", irs_gym.REMOVED_IDS)
def test_v0_ids_raise_naming_v1_and_why(env_id):
    new = env_id.replace("-v0", "-v1")
    # (Gymnasium warns that a newer version exists; the entry point says why.)
    with (
        pytest.warns(DeprecationWarning, match="out of date"),
        pytest.raises(gym.error.DeprecatedEnv, match=f"use {new}.*random stream"),
    ):
        gym.make(env_id)
    with (
        pytest.warns(DeprecationWarning, match="out of date"),
        pytest.raises(gym.error.DeprecatedEnv, match=f"use {new}"),
    ):
        gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point")
