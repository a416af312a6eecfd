"""Servo simulation against python-control and fits that recover the design servo."""

import math

import control
import numpy as np
import pytest

import irs_gym
from irs_gym.analysis.servo_fit import fit_servo, simulate_servo
from irs_gym.dynamics import ChainConfig, Plant
from irs_gym.dynamics.actuator import servo_transfer_function
from tests.dynamics.helpers import held_response, hold, shift


def test_simulate_servo_with_fractional_delay_matches_a_continuous_reference():
    T, delay = 0.001, 0.0125  # 12.5 samples: half a sample of fraction
    rng = np.random.default_rng(3)
    u = np.repeat(rng.uniform(-1, 1, 30), 10)  # held commands, 300 samples
    servo = irs_gym.get_vehicle("irs2").front_steer
    y = simulate_servo(u, T, servo.gain, servo.natural_frequency, servo.damping, delay)
    # Reference: python-control on a T/2 grid with an exact shift of 25 half samples.
    fine = shift(hold(u[:, None], 2), 25)
    ref = held_response(control.ss(servo_transfer_function(servo)), fine, T / 2)
    out = control.ss(servo_transfer_function(servo))
    angle_ref = (ref @ out.C.T)[::2, 0][: u.size]
    np.testing.assert_allclose(y, angle_ref, atol=1e-9)


def _plant_step_record(axle: str, amplitude: float, n: int = 300, start: int = 10):
    v = irs_gym.get_vehicle("irs2")
    plant = Plant(v, 3.0, ChainConfig(), substeps=1)
    c = 0 if axle == "front" else 1
    u = np.zeros(n)
    u[start:] = amplitude
    angle = np.zeros(n)
    cmd = np.zeros((1, 2))
    for j in range(n):
        angle[j] = plant.steer_angles[0, c]
        cmd[0, c] = u[j]
        plant.step(cmd)
    return np.arange(n) * 0.001, u, angle


@pytest.mark.parametrize(
    ("axle", "gain", "freq_hz", "zeta"), [("front", 0.35, 8.0, 0.7), ("rear", 0.30, 6.0, 0.8)]
)
def test_servo_fit_recovers_the_design_servo_and_15_ms_delay_from_a_simulated_step(
    axle, gain, freq_hz, zeta
):
    t, u, angle = _plant_step_record(axle, amplitude=0.2)
    fit = fit_servo(t, u, angle)
    assert fit.gain == pytest.approx(gain, rel=1e-8)
    assert fit.natural_frequency == pytest.approx(2 * math.pi * freq_hz, rel=1e-8)
    assert fit.damping == pytest.approx(zeta, rel=1e-8)
    assert fit.delay == pytest.approx(0.015, abs=1e-9)
    assert fit.actuator(rate_limit=6.0).natural_frequency == fit.natural_frequency


def test_servo_fit_with_measurement_noise_stays_close():
    t, u, angle = _plant_step_record("front", amplitude=0.2)
    noisy = angle + np.random.default_rng(1).normal(0.0, 5e-4, angle.size)  # 0.7 % of final
    fit = fit_servo(t, u, noisy)
    assert fit.gain == pytest.approx(0.35, rel=0.01)
    assert fit.natural_frequency == pytest.approx(2 * math.pi * 8, rel=0.02)
    assert fit.damping == pytest.approx(0.7, rel=0.02)
    assert fit.delay == pytest.approx(0.015, abs=5e-4)
    assert fit.residual_rms == pytest.approx(5e-4, rel=0.2)


def test_servo_fit_from_a_chirp_with_a_fractional_delay():
    T = 0.001
    t = np.arange(0.0, 1.5, T)
    u = 0.3 * np.sin(2 * math.pi * (0.5 * t + 4.0 * t**2))  # 0.5 to 12.5 Hz
    y = simulate_servo(u, T, 0.3, 2 * math.pi * 6, 0.8, 0.0173)
    fit = fit_servo(t, u, y)
    assert (fit.gain, fit.natural_frequency, fit.damping, fit.delay) == pytest.approx(
        (0.3, 2 * math.pi * 6, 0.8, 0.0173), rel=1e-6
    )
