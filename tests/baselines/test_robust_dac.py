import control
import numpy as np
import pytest

import baselines
import irs_gym
from baselines.robust_design import (
    DEFAULT_BANDWIDTH,
    RobustWeights,
    robust_design,
    uncertainty_bounds,
)

from .helpers import (
    as_built_cars,
    as_built_nrmse,
    episode_nrmse,
    make_env,
    rear_path_state_space,
    sampled_loop_eigenvalues,
)

IRS2 = irs_gym.get_vehicle("irs2")


@pytest.fixture(scope="module")
def policy():
    return baselines.make_policy("robust_dac", make_env(speed=3.0))


def _discrete(policy):
    f = policy.design.discrete
    return control.ss(f.a, f.b, f.c, f.d, f.dt)


def test_robust_dac_stabilizes_every_as_built_car(policy):
    # Independent of the env and of the design code: each car's rear path written out by
    # hand, discretized by python-control, the delay as a shift register, the controller's
    # yaw-rate channel closed around it.
    controller = _discrete(policy)
    radii = [
        np.max(np.abs(sampled_loop_eigenvalues(car, 3.0, controller))) for car in as_built_cars()
    ]
    assert max(radii) < 1.0
    assert np.max(np.abs(sampled_loop_eigenvalues(IRS2, 3.0, controller))) < 1.0


def test_robust_dac_worst_case_beats_the_fixed_dacs_worst_case():
    # The check: the 20 as-built cars (sensor arm, noise, 0.5 Hz sine, 30 s, last 10 s).
    robust = as_built_nrmse("robust_dac")
    fixed = as_built_nrmse("dac")
    open_loop = as_built_nrmse("open_loop")
    assert robust.max() < fixed.max()
    assert robust.max() < open_loop.max()
    assert np.median(robust) < np.median(fixed)


def test_robust_dac_on_the_nominal_car_follows_the_reference_to_about_a_percent():
    error = episode_nrmse("robust_dac", speed=3.0, driver="sine")
    assert error < 0.02
    assert error > episode_nrmse("dac", speed=3.0, driver="sine")  # a compromise, not an inverse


def test_design_reports_gamma_weights_and_a_stable_sampled_loop(policy):
    design = policy.design
    assert 0.0 < design.gamma < 1.0  # the weighted closed loop meets its bounds
    assert design.weights == RobustWeights()
    assert design.weights.bandwidth == DEFAULT_BANDWIDTH
    assert np.max(np.abs(design.discrete_closed_loop_poles)) < 1.0
    assert 0.0 < design.rear_margin < 2.0
    # The discrete controller is the Tustin map of the continuous one.
    w = np.array([0.3, 3.0, 30.0])
    continuous = np.array([np.asarray(design.controller(1j * x)) for x in w])[:, 0, :]
    discrete = design.discrete.frequency_response(w)[:, 0, :]
    np.testing.assert_allclose(discrete, continuous, rtol=0.02)


def test_uncertainty_bounds_cover_the_as_built_cars():
    bounds = uncertainty_bounds(IRS2, 3.0, 0.15)
    w = bounds.frequencies
    r0, rinf, wc = bounds.rear_cover
    cover = np.abs((rinf * 1j * w / wc + r0) / (1j * w / wc + 1.0))
    nominal = np.array([complex(rear_path_state_space(IRS2, 3.0)(1j * x)) for x in w])
    for car in as_built_cars():
        rear = np.array([complex(rear_path_state_space(car, 3.0)(1j * x)) for x in w])
        assert np.all(np.abs(rear / nominal - 1.0) <= cover)
    assert 0.5 < bounds.front_dc < 1.0
    no_spread = uncertainty_bounds(IRS2, 3.0, 0.0)
    assert no_spread.front_dc == 0.0


def test_robust_dac_options_are_validated():
    env = make_env()
    with pytest.raises(ValueError, match="uncertainty"):
        baselines.make_policy("robust_dac", env, uncertainty=1.5)
    with pytest.raises(ValueError, match="bandwidth"):
        baselines.make_policy("robust_dac", env, bandwidth=-1.0)
    with pytest.raises(ValueError, match="weights"):
        robust_design(IRS2, 3.0, 0.01, weights={"bandwidth": 3.0})
