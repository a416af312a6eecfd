import numpy as np
import pytest

import irs_gym
from baselines.dac_design import DEFAULT_OBSERVER_BANDWIDTH, SampledModel, design_dac
from baselines.observer import (
    NOMINAL_SPEEDS,
    best_observer_bandwidth,
    sensitivity_peak,
    worst_sensitivity_peak,
)
from irs_gym.dynamics.chain import plant_transfer_function

IRS2 = irs_gym.get_vehicle("irs2")


def test_nominal_speeds_are_the_benchmark_grid():
    assert NOMINAL_SPEEDS == (2.0, 2.25, 2.5, 2.75, 3.0, 3.25, 3.5, 3.75, 4.0, 4.25, 4.5)


def test_sensitivity_peak_is_one_over_the_nyquist_distance_to_the_critical_point():
    # Independent evaluation: the loop gain L = -K H on a fine grid, M_s = 1 / min |1 + L|.
    design = design_dac(IRS2, 3.0, 0.01)
    tf = plant_transfer_function(IRS2, 3.0, "rear", True, None)
    plant = SampledModel.from_transfer_function(
        np.asarray(tf.num[0][0]), np.asarray(tf.den[0][0]), IRS2.delay, 0.001, 10
    )
    w = np.linspace(0.05, np.pi / 0.01, 20000)
    loop = -design.rst_controller.frequency_response(w)[:, 0, 1] * plant.frequency_response(w, 0.01)
    assert sensitivity_peak(design) == pytest.approx(1.0 / np.min(np.abs(1.0 + loop)), rel=2e-3)


def test_default_observer_minimizes_the_worst_sensitivity_peak_over_the_speed_range():
    grid = [19.0, 20.0, DEFAULT_OBSERVER_BANDWIDTH - 0.1, DEFAULT_OBSERVER_BANDWIDTH, 20.5, 21.0]
    grid += [DEFAULT_OBSERVER_BANDWIDTH + 0.1, 23.0, 40.0, 80.0]
    best, worst = best_observer_bandwidth(IRS2, 0.01, grid)
    assert best == DEFAULT_OBSERVER_BANDWIDTH
    assert worst.min() == pytest.approx(1.152, abs=1e-3)


def test_observers_with_an_unstable_controller_are_no_candidates():
    worst, peaks = worst_sensitivity_peak(IRS2, 0.01, 16.0)
    assert np.isinf(worst)
    assert np.isinf(peaks).any()
