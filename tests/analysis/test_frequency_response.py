"""Frequency-response estimates of the simulated chain against the model's Bode data."""

import math

import numpy as np
import pytest
import scipy.signal

import irs_gym
from irs_gym.analysis.frequency_response import (
    check_frequencies,
    compare_frequency_responses,
    empirical_frequency_response,
    model_frequency_response,
    plant_frequency_response,
    stepped_sine_response,
    zero_order_hold_response,
)
from irs_gym.dynamics import ChainConfig, Plant
from irs_gym.validation import ParameterError

FREQS = 2 * math.pi * np.array([0.2, 0.5, 1.0, 2.0, 3.0, 5.0, 7.0, 9.0, 10.0])


@pytest.mark.parametrize("axle", ["front", "rear"])
def test_simulated_chain_frequency_response_matches_the_model_within_1_db_5_deg(axle):
    v = irs_gym.get_vehicle("irs2")
    est = plant_frequency_response(v, 3.0, FREQS, axle=axle, amplitude=0.1)
    model = model_frequency_response(v, 3.0, FREQS, axle=axle)
    mag_db, phase_deg = compare_frequency_responses(est, model)
    assert mag_db < 1.0
    assert phase_deg < 5.0
    # The estimate is far tighter than the tolerance (exact ZOH simulation).
    assert mag_db < 1e-2
    assert phase_deg < 0.1


def test_ideal_chain_frequency_response_is_the_bicycle_model_times_the_gain():
    v = irs_gym.get_vehicle("irs2")
    est = plant_frequency_response(v, 3.5, FREQS, config=ChainConfig.ideal(), amplitude=0.1)
    model = model_frequency_response(v, 3.5, FREQS, actuator=False, delay=False)
    mag_db, phase_deg = compare_frequency_responses(est, model)
    assert mag_db < 1e-2
    assert phase_deg < 0.1


def test_frequency_response_differs_from_a_wrong_model():
    # Leaving the delay out of the model must show up as a phase error at 10 Hz:
    # 2 pi 10 * 0.015 rad = 54 deg.
    v = irs_gym.get_vehicle("irs2")
    est = plant_frequency_response(v, 3.0, FREQS[-1:], amplitude=0.1)
    model = model_frequency_response(v, 3.0, FREQS[-1:], delay=False)
    assert compare_frequency_responses(est, model)[1] == pytest.approx(54.0, abs=0.1)


def test_stepped_sine_hold_correction_gives_the_continuous_response():
    # A first-order lag 1 / (s + 1), simulated exactly (ZOH) with held inputs.
    T = 0.01
    freqs = np.array([0.5, 1.0, 30.0])
    pole = math.exp(-T)

    def simulate(u):
        return scipy.signal.lfilter([1 - pole], [1, -pole], u, axis=1)

    est = stepped_sine_response(simulate, freqs, T, settle_time=8.0)
    # The sampled system's exact response, with the output's one-sample shift
    # and the hold divided out as the estimator does:
    z, x = np.exp(1j * freqs * T), freqs * T / 2
    discrete = (1 - pole) / (1 - pole / z) / z / (np.exp(-1j * x) * np.sin(x) / x)
    np.testing.assert_allclose(est.response, discrete, rtol=1e-4)
    # It is the continuous 1 / (s + 1) up to the hold's images aliased back.
    exact = 1 / (1j * freqs + 1)
    np.testing.assert_allclose(est.response[:2], exact[:2], rtol=2e-5)
    np.testing.assert_allclose(est.response[2], exact[2], rtol=1e-2)
    raw = stepped_sine_response(simulate, freqs, T, settle_time=8.0, hold_correction=False)
    # Without the correction the half-sample lag (w T / 2 = 8.6 deg at 30 rad/s) remains.
    lag = np.degrees(np.angle(exact / raw.response))
    assert lag[-1] == pytest.approx(np.degrees(30 * T / 2), rel=0.01)


def _chirp_record(t_sweep: float = 20.0, t_rest: float = 5.0):
    v = irs_gym.get_vehicle("irs2")
    T = 0.001
    t = np.arange(0.0, t_sweep + t_rest, T)
    u = 0.1 * np.sin(2 * math.pi * (0.1 * t + (15.0 - 0.1) / (2 * t_sweep) * t**2))
    u[t >= t_sweep] = 0.0  # then rest, so that the output decays
    plant = Plant(v, 3.0, ChainConfig(), substeps=1)
    y = np.empty_like(u)
    for j, uj in enumerate(u):
        plant.step([[uj, 0.0]])
        y[j] = plant.state[0, 1]
    return v, T, u, y


def test_chirp_fft_estimate_matches_the_model_below_10_hz():
    v, T, u, y = _chirp_record()
    est = empirical_frequency_response(u, y, T, method="fft")
    band = (est.frequencies > 2 * math.pi * 0.2) & (est.frequencies < 2 * math.pi * 10.0)
    model = model_frequency_response(v, 3.0, est.frequencies[band])
    ratio = est.response[band] / model.response
    assert np.max(np.abs(20 * np.log10(np.abs(ratio)))) < 0.05
    assert np.max(np.abs(np.degrees(np.angle(ratio)))) < 0.5


def test_chirp_welch_estimate_is_coherent_and_within_2_db_5_deg():
    v, T, u, y = _chirp_record()
    est = empirical_frequency_response(u, y, T, segment_length=2000)
    band = (est.frequencies > 2 * math.pi * 0.5) & (est.frequencies < 2 * math.pi * 10.0)
    assert np.all(est.coherence[band] > 0.9)
    model = model_frequency_response(v, 3.0, est.frequencies[band])
    ratio = est.response[band] / model.response
    # Welch leaks on a chirp: coarser than the stepped sine, but in the band.
    assert np.max(np.abs(20 * np.log10(np.abs(ratio)))) < 2.0
    assert np.max(np.abs(np.degrees(np.angle(ratio)))) < 5.0


def test_zero_order_hold_response_is_the_mean_of_exp_minus_jwt_over_one_period():
    # (1/T) int_0^T exp(-j w t) dt = (1 - exp(-j w T)) / (j w T): the held sample's spectrum.
    T = 0.01
    w = np.array([0.1, 10.0, 100.0, 300.0])
    np.testing.assert_allclose(
        zero_order_hold_response(w, T), (1 - np.exp(-1j * w * T)) / (1j * w * T), rtol=1e-12
    )
    with pytest.raises(ParameterError, match="sample_time"):
        zero_order_hold_response(w, 0.0)


def test_check_frequencies_accepts_a_scalar_and_rejects_nonpositive_values():
    np.testing.assert_array_equal(check_frequencies(2.0), [2.0])
    with pytest.raises(ParameterError, match="frequencies"):
        check_frequencies([1.0, 0.0])
    with pytest.raises(ParameterError, match="frequencies"):
        check_frequencies([[1.0, 2.0]])


def test_the_empirical_response_refuses_a_non_finite_record_and_names_the_segment_length():
    u = np.sin(np.arange(256) * 0.3)
    y = 0.5 * u
    bad = u.copy()
    bad[10] = np.nan
    for method in ("welch", "fft"):
        with pytest.raises(ParameterError, match="command must be finite, got nan at sample 10"):
            empirical_frequency_response(bad, y, 0.01, method=method)
    with pytest.raises(ParameterError, match="output must be finite"):
        empirical_frequency_response(u, np.where(np.arange(256) == 3, np.inf, y), 0.01)
    for length in (0, 10_000, 2.5):
        with pytest.raises(ParameterError, match="segment_length must be an int"):
            empirical_frequency_response(u, y, 0.01, segment_length=length)
