"""The envs reproduce the trajectories recorded before the compiled control period.

``tests/fixtures/trajectories.npz`` holds eight closed-loop runs recorded on
the lifted-map core (see ``tests/fixtures/trajectory_cases.py``). The compiled
core computes each plant step instead of lifting the period, a different
floating-point order, so the runs agree to 1e-9 of each signal's range, not
to the bit.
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
def test_trajectories_match_the_recorded_lifted_map_core(name, recorded):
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
