"""The early-end penalties count the steps left of ``episode_length``, in every env.

A spin-out (``reward_spin``), a divergence (``reward_diverged``) and leaving
the belt (``reward_off_belt``) each cost a penalty per step left. A single env
cannot see the ``TimeLimit`` that ``gymnasium.make`` wraps it in, so its steps
left are those of ``episode_length``; the native vector env, which is given
``max_episode_steps`` itself, must count them the same way, or it would not
equal N single envs.
"""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
import pytest

import irs_gym  # noqa: F401  (registration)
from irs_gym.catalogue import get_vehicle

LIMIT = 400
"""``max_episode_steps``: shorter than the 1000 steps of ``episode_length``."""

_IRS2 = get_vehicle("irs2")
UNSTABLE = dataclasses.replace(
    _IRS2, chassis=dataclasses.replace(_IRS2.chassis, cornering_stiffness_rear=5.0)
)
"""The IRS car with almost no rear cornering stiffness: oversteer, unstable at 5-6 m/s."""

CASES = {
    "spin": (
        "IRS/YawTracking-v1",
        {
            "tire_model": "pacejka",
            "friction_coefficient": 0.4,
            "sideslip_limit": 0.1,
            "driver": "sine",
            "driver_options": {"amplitude": 1.0, "frequency": 0.5},
        },
        -1.0,
        "reward_spin",
        "sideslip_penalty",
    ),
    "diverged": ("IRS/YawTracking-v1", {"plant_vehicle": UNSTABLE, "speed": 6.0}, 1.0,
                 "reward_diverged", None),
    "off_belt": ("IRS/Treadmill-v1", {"plant_vehicle": UNSTABLE, "speed": 5.0}, 1.0,
                 "reward_off_belt", "off_belt_penalty"),
}  # fmt: skip
"""Per case: env id, options, the constant action, the penalty's info entry, its option."""


def _first_end(env: gym.vector.VectorEnv, action: float, entry: str) -> tuple[int, float, float]:
    # (steps, reward, penalty) of the step env 0's episode terminates.
    env.reset(seed=0)
    for t in range(LIMIT):
        _, reward, terminated, truncated, info = env.step(np.full((1, 1), action, np.float32))
        assert not truncated[0], "the episode must end early for the test to mean anything"
        if terminated[0]:
            return t + 1, float(reward[0]), float(info[entry][0])
    raise AssertionError(f"no early end within {LIMIT} steps")


def _make(env_id: str, mode: str, options: dict) -> gym.vector.VectorEnv:
    if mode == "sync":
        return gym.make_vec(env_id, 1, vectorization_mode=mode, max_episode_steps=LIMIT, **options)
    with pytest.warns(UserWarning, match="truncates episodes before episode_length"):
        return gym.make_vec(env_id, 1, vectorization_mode=mode, max_episode_steps=LIMIT, **options)


@pytest.mark.parametrize("case", sorted(CASES))
def test_the_vector_env_counts_the_steps_left_as_single_envs_do(case):
    env_id, options, action, entry, option = CASES[case]
    runs = {}
    for mode in ("vector_entry_point", "sync"):
        env = _make(env_id, mode, options)
        runs[mode] = _first_end(env, action, entry)
        config = env.get_attr("config")[0] if mode == "sync" else env.unwrapped.config
        env.close()
    assert runs["vector_entry_point"] == runs["sync"]
    steps, _, penalty = runs["sync"]
    settings = config.treadmill if option == "off_belt_penalty" else config
    per_step = 10.0 if option is None else getattr(settings, option)
    assert config.max_episode_steps > LIMIT  # (the steps of episode_length)
    assert penalty == -per_step * (config.max_episode_steps - steps)
