"""The envs reproduce the recorded trajectories (the ``-v1`` streams).

``tests/fixtures/trajectories.npz`` holds eight closed-loop runs (see
``tests/fixtures/trajectory_cases.py``): it pins the random streams (driver
commands, target paths, sensor noise, speeds, as-built cars) and the
dynamics. The runs agree to 1e-9 of each signal's range (room for a
compiler's floating-point order, not for a changed stream).
"""

from __future__ import annotations

import pathlib

import numpy as np
import pytest

import irs_gym  # noqa: F401  (registration)
from tests.fixtures import trajectory_cases as cases

FIXTURE = pathlib.Path(__file__).parents[1] / "fixtures" / "trajectories.npz"
RTOL = 1e-9


@pytest.fixture(scope="module")
def recorded():
    with np.load(FIXTURE) as data:
        return {key: data[key] for key in data.files}


@pytest.mark.parametrize("name", sorted(cases.CASES))
def test_trajectories_match_the_recorded_ones(name, recorded):
    env_id, options, n_envs = cases.CASES[name]
    now = cases.run_case(env_id, options, n_envs)
    assert set(now) == {key.split("/", 1)[1] for key in recorded if key.startswith(name + "/")}
    for key, value in now.items():
        expected = recorded[f"{name}/{key}"]
        assert value.shape == expected.shape, key
        scale = float(np.max(np.abs(expected))) or 1.0
        np.testing.assert_allclose(
            value, expected, rtol=RTOL, atol=RTOL * scale, err_msg=f"{name}: {key}"
        )
