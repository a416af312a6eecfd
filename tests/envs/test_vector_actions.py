"""The native vector env refuses bad action types with the single env's one-line errors."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import irs_gym  # noqa: F401  (registers the envs)
from irs_gym.validation import ParameterError

BAD_ACTIONS = {
    "complex": lambda n: np.full((n, 1), 0.5 + 0.5j),
    "datetime64": lambda n: np.array([["2020-01-01"]] * n, dtype="datetime64[D]"),
    "dict": lambda n: {"rear": [0.0] * n},
}


def _error(env: object, action: object) -> str:
    with pytest.raises(ParameterError) as err:
        env.step(action)  # type: ignore[attr-defined]
    return str(err.value)


@pytest.mark.parametrize("kind", sorted(BAD_ACTIONS))
def test_vector_env_refuses_what_the_single_env_refuses(kind: str) -> None:
    single = gym.make("IRS/YawTracking-v1")
    single.reset(seed=0)
    vec = gym.make_vec("IRS/YawTracking-v1", 2, vectorization_mode="vector_entry_point")
    vec.reset(seed=0)
    one = _error(single, BAD_ACTIONS[kind](1))
    two = _error(vec, BAD_ACTIONS[kind](2))
    assert "\n" not in one
    assert "\n" not in two
    # The same message, up to the action's own text.
    assert one.split(":")[0] == two.split(":")[0]
    assert "real numbers" in two


def test_vector_env_keeps_ignoring_the_actions_of_autoresetting_envs() -> None:
    vec = gym.make_vec(
        "IRS/YawTracking-v1", 2, vectorization_mode="vector_entry_point", episode_length=0.02
    )
    vec.reset(seed=0)
    for _ in range(2):
        vec.step(np.zeros((2, 1), np.float32))
    # Both envs autoreset on this step: their actions may be NaN.
    obs, *_ = vec.step(np.full((2, 1), np.nan, np.float32))
    assert np.isfinite(obs).all()
    with pytest.raises(ParameterError, match="finite"):
        vec.step(np.full((2, 1), np.nan, np.float32))
