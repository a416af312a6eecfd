"""The closed-loop frequency score against the model's own frequency responses."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import baselines
import irs_gym
from irs_gym.analysis.frequency_response import model_frequency_response
from irs_gym.dynamics.reference import reference_transfer_function
from train.evaluation.frequency import (
    FREQUENCIES_HZ,
    SETTLE_TIME,
    WINDOW,
    bandwidth,
    fit_sines,
    frequency_score,
    measure_closed_loop,
    multisine_driver,
)


def _venv(speed: float) -> gym.vector.VectorEnv:
    return gym.make_vec(
        "IRS/YawTracking-v1",
        num_envs=1,
        vectorization_mode="vector_entry_point",
        driver=multisine_driver(),
        speed=speed,
        episode_length=SETTLE_TIME + WINDOW,
    )


def test_fit_sines_recovers_amplitudes_and_phases() -> None:
    t = np.arange(800) * 0.01
    f = np.array([0.5, 1.25, 3.0])
    x = 0.3 * np.cos(2 * np.pi * 0.5 * t + 0.4) + 0.1 * np.sin(2 * np.pi * 3.0 * t) + 0.7
    amp = fit_sines(t, x, f)
    np.testing.assert_allclose(
        amp, [0.3 * np.exp(0.4j), 0.0, 0.1 * np.exp(-0.5j * np.pi)], atol=1e-12
    )


def test_bandwidth_of_a_first_order_lag() -> None:
    f = np.logspace(-2, 1, 400)
    fc = 1.3
    h = 1 / (1 + 1j * f / fc)
    # |H| is 3 dB below its low-frequency value at f = fc sqrt(10^0.3 - 1) (relative to f -> 0).
    expected = fc * math.sqrt((10**0.3) * (1 + (f[0] / fc) ** 2) - 1)
    assert bandwidth(f, h) == pytest.approx(expected, rel=1e-3)
    assert math.isnan(bandwidth(f[:10], h[:10]))


@pytest.mark.parametrize("speed", [3.0, 4.0])
def test_open_loop_response_is_the_models_front_channel(speed: float) -> None:
    venv = _venv(speed)
    vehicle = irs_gym.get_vehicle("irs2")
    h, h_ref = measure_closed_loop(baselines.make_policy("open_loop", venv), venv, 0)
    w = 2 * np.pi * np.asarray(FREQUENCIES_HZ)
    model = model_frequency_response(vehicle, speed, w).response
    np.testing.assert_allclose(h[:, 0], model, rtol=1e-3)
    ref = np.asarray(reference_transfer_function(vehicle, speed, pade_order=None)(1j * w))
    np.testing.assert_allclose(
        h_ref[:, 0], ref.ravel() * np.exp(-1j * w * vehicle.delay), rtol=1e-3
    )


def test_the_exact_inverse_dac_matches_the_reference_at_its_design_speed() -> None:
    venv = _venv(3.0)
    h, h_ref = measure_closed_loop(baselines.make_policy("dac_inverse", venv), venv, 0)
    score = frequency_score(h[:, 0], h_ref[:, 0])
    for f in ("0.5", "1", "2"):
        assert abs(score[f"gain_error_db_{f}hz"]) < 0.01
        assert abs(score[f"phase_error_deg_{f}hz"]) < 0.1
    assert score["bandwidth_hz"] == pytest.approx(score["reference_bandwidth_hz"], rel=1e-3)
    # The reference's bandwidth from its transfer function.
    vehicle = irs_gym.get_vehicle("irs2")
    tf = reference_transfer_function(vehicle, 3.0, pade_order=None)
    fine = np.linspace(0.125, 6.0, 20000)
    mag = np.abs(np.asarray(tf(2j * np.pi * fine)).ravel())
    crossing = fine[np.argmax(20 * np.log10(mag[0] / mag) >= 3.0)]
    assert score["reference_bandwidth_hz"] == pytest.approx(crossing, rel=0.02)
