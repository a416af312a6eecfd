"""Frequency response measured on the envs against the model's Bode data (issue 6).

The check of the issue: the env's estimated frequency response matches the
model (``plant_transfer_function``, with the exact delay) within 1 dB and 5
degrees below 10 Hz.
"""

from __future__ import annotations

import dataclasses
import math

import gymnasium as gym
import numpy as np
import pytest

import irs_gym
from irs_gym.analysis.env_identification import (
    env_frequency_response,
    env_model_frequency_response,
)
from irs_gym.analysis.frequency_response import (
    compare_frequency_responses,
    model_frequency_response,
)

BELOW_10_HZ = 2 * math.pi * np.geomspace(0.2, 9.9, 8)  # [rad/s]


@pytest.mark.parametrize("axle", ["front", "rear"])
def test_env_frequency_response_matches_the_model_within_1_db_and_5_deg_below_10_hz(axle):
    est = env_frequency_response("IRS/YawTracking-v1", BELOW_10_HZ, axle, cycles=3)
    model = env_model_frequency_response("IRS/YawTracking-v1", BELOW_10_HZ, axle)
    gain_db, phase_deg = compare_frequency_responses(est, model)
    assert gain_db < 1.0
    assert phase_deg < 5.0
    # With the hold corrected the estimate is far closer than the issue asks.
    assert gain_db < 0.01
    assert phase_deg < 0.1
    # The model it matches is the full chain: servo, bicycle model, 15 ms delay.
    irs2 = irs_gym.get_vehicle("irs2")
    full = model_frequency_response(irs2, 3.0, BELOW_10_HZ, axle)
    np.testing.assert_allclose(model.response, full.response)
    no_delay = model_frequency_response(irs2, 3.0, BELOW_10_HZ, axle, delay=False)
    assert compare_frequency_responses(est, no_delay)[1] > 20.0  # 15 ms at 9.9 Hz: 53 deg


def test_env_frequency_response_of_the_ideal_steer_env_matches_the_ideal_chain():
    options = {"speed": 3.5}
    est = env_frequency_response(
        "IRS/BicycleYaw-v1", BELOW_10_HZ, "rear", env_options=options, cycles=3
    )
    model = env_model_frequency_response(
        "IRS/BicycleYaw-v1", BELOW_10_HZ, "rear", env_options=options
    )
    irs2 = irs_gym.get_vehicle("irs2")
    ideal = model_frequency_response(irs2, 3.5, BELOW_10_HZ, "rear", actuator=False, delay=False)
    np.testing.assert_allclose(model.response, ideal.response)
    gain_db, phase_deg = compare_frequency_responses(est, model)
    assert gain_db < 1.0
    assert phase_deg < 5.0
    # Without the servo the chain rolls off as 1/s only, so the response
    # aliased from beyond the 50 Hz Nyquist frequency shows near 10 Hz (a few
    # tenths of a dB); below 2 Hz the estimate is exact to 0.01 dB.
    low = est.frequencies < 2 * math.pi * 2.0
    ratio = est.response[low] / model.response[low]
    assert np.abs(20 * np.log10(np.abs(ratio))).max() < 0.01
    # The rear path's yaw gain is negative: its phase starts near -180 deg.
    assert abs(abs(np.angle(est.response[0], deg=True)) - 180.0) < 10.0


def test_env_frequency_response_follows_the_as_built_car_not_the_nominal_one():
    irs2 = irs_gym.get_vehicle("irs2")
    weak_servo = dataclasses.replace(irs2.front_steer, gain=0.25)  # nominal 0.35 rad/V
    options = {"plant_vehicle": irs2.replace(front_steer=weak_servo)}
    est = env_frequency_response(
        "IRS/YawTracking-v1", BELOW_10_HZ[:4], "front", env_options=options, cycles=2
    )
    model = env_model_frequency_response(
        "IRS/YawTracking-v1", BELOW_10_HZ[:4], "front", env_options=options
    )
    nominal = env_model_frequency_response("IRS/YawTracking-v1", BELOW_10_HZ[:4], "front")
    assert compare_frequency_responses(est, model)[0] < 0.01
    assert compare_frequency_responses(est, nominal)[0] > 2.0  # 20 log10(0.35 / 0.25) = 2.9


def test_env_frequency_response_takes_a_ready_config():
    config = gym.make("IRS/YawTracking-v1", speed=2.5, yaw_rate_noise=0.05).unwrapped.config
    w = BELOW_10_HZ[[1, 5]]
    est = env_frequency_response(config, w, "rear", cycles=2)
    model = env_model_frequency_response(config, w, "rear")
    # The sensor noise is switched off for the measurement.
    gain_db, phase_deg = compare_frequency_responses(est, model)
    assert gain_db < 0.01
    assert phase_deg < 0.1


@pytest.mark.parametrize(
    ("env", "options", "match"),
    [
        ("IRS/Treadmill-v1", None, "treadmill"),
        ("IRS/YawTracking-v1", {"speed": (2.0, 3.0)}, "one speed"),
        ("IRS/YawTracking-v1", {"randomize": 0.1}, "randomize"),
        ("IRS/Nope-v0", None, "env must be one of"),
    ],
)
def test_env_frequency_response_rejects_envs_it_cannot_measure(env, options, match):
    with pytest.raises(ValueError, match=match):
        env_frequency_response(env, [1.0], env_options=options)


def test_env_frequency_response_rejects_bad_arguments():
    with pytest.raises(ValueError, match="amplitude"):
        env_frequency_response("IRS/YawTracking-v1", [1.0], "rear", amplitude=1.5)
    with pytest.raises(ValueError, match="axle"):
        env_frequency_response("IRS/YawTracking-v1", [1.0], "middle")
    with pytest.raises(ValueError, match="Nyquist"):
        env_frequency_response("IRS/YawTracking-v1", [400.0], "rear")
    config = gym.make("IRS/YawTracking-v1").unwrapped.config
    with pytest.raises(ValueError, match="not both"):
        env_frequency_response(config, [1.0], env_options={"speed": 3.0})
