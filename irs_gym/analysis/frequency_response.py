"""Frequency responses: the model's Bode data and its estimation from data.

The steer chain's frequency response (command volts -> yaw rate), as the
paper compares the identified car with its model:

- :func:`model_frequency_response`: the model (servo times bicycle model
  times the exact delay);
- :func:`stepped_sine_response`: the estimate by stepped sines from any
  simulator, and :func:`plant_frequency_response`, the one of the simulated
  chain (:class:`~irs_gym.dynamics.plant.Plant`);
- :func:`empirical_frequency_response`: the estimate from one broadband
  record (chirp, noise);
- :func:`compare_frequency_responses`: their largest gain and phase
  differences.

The same measurement on the Gymnasium envs themselves is in
:mod:`irs_gym.analysis.env_identification`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.signal
from numpy.typing import ArrayLike, NDArray

from irs_gym.dynamics.bicycle import AXLES, Axle
from irs_gym.dynamics.chain import ChainConfig, plant_transfer_function
from irs_gym.dynamics.plant import Plant
from irs_gym.validation import (
    ParameterError,
    check_choice,
    check_nonnegative,
    check_positive,
    check_positive_int,
    check_size,
)
from irs_gym.vehicles import Vehicle

__all__ = [
    "FrequencyResponse",
    "check_frequencies",
    "compare_frequency_responses",
    "empirical_frequency_response",
    "model_frequency_response",
    "plant_frequency_response",
    "stepped_sine_response",
    "zero_order_hold_response",
]


@dataclass(frozen=True)
class FrequencyResponse:
    """A frequency response: complex gain at a set of frequencies.

    Attributes
    ----------
    frequencies : ndarray, shape (k,)
        Angular frequencies [rad/s].
    response : ndarray of complex, shape (k,)
        Output/input gain (units of the output per unit of the input).
    coherence : ndarray, shape (k,) or None
        Magnitude-squared coherence of an empirical estimate, if known [-].
    """

    frequencies: NDArray[np.float64]
    response: NDArray[np.complex128]
    coherence: NDArray[np.float64] | None = None

    @property
    def magnitude_db(self) -> NDArray[np.float64]:
        """Magnitude ``20 log10 |H|`` [dB]."""
        return 20.0 * np.log10(np.abs(self.response))

    @property
    def phase_deg(self) -> NDArray[np.float64]:
        """Unwrapped phase [deg]."""
        return np.degrees(np.unwrap(np.angle(self.response)))


def compare_frequency_responses(
    estimate: FrequencyResponse, model: FrequencyResponse, max_frequency: float | None = None
) -> tuple[float, float]:
    """Largest magnitude [dB] and phase [deg] differences of two responses.

    Parameters
    ----------
    estimate, model : FrequencyResponse
        Responses at the same frequencies.
    max_frequency : float, optional
        Compare only up to this angular frequency [rad/s].

    Returns
    -------
    magnitude_error_db, phase_error_deg : float
        ``max |20 log10 |H_e / H_m|| `` and ``max |angle(H_e / H_m)|`` (wrapped
        to [-180, 180] deg).
    """
    if estimate.frequencies.shape != model.frequencies.shape or not np.allclose(
        estimate.frequencies, model.frequencies
    ):
        raise ParameterError("estimate and model must be at the same frequencies")
    sel = np.ones(estimate.frequencies.size, bool)
    if max_frequency is not None:
        sel = estimate.frequencies <= check_positive(max_frequency, "max_frequency", "rad/s")
    ratio = estimate.response[sel] / model.response[sel]
    return (
        float(np.max(np.abs(20.0 * np.log10(np.abs(ratio))))),
        float(np.max(np.abs(np.degrees(np.angle(ratio))))),
    )


def model_frequency_response(
    vehicle: Vehicle,
    speed: float,
    frequencies: ArrayLike,
    axle: Axle = "front",
    actuator: bool = True,
    delay: bool = True,
) -> FrequencyResponse:
    """Return the model's Bode data: command-volts -> yaw-rate of one channel.

    Evaluates :func:`~irs_gym.dynamics.chain.plant_transfer_function` (servo
    times bicycle model) at ``j omega`` and multiplies by the exact delay
    factor ``exp(-j omega delay)`` (not its Pade approximation).

    Parameters
    ----------
    vehicle : Vehicle
        Parameters; needs the channel's actuator.
    speed : float
        Forward speed [m/s].
    frequencies : array_like, shape (k,)
        Angular frequencies [rad/s], > 0.
    axle : {"front", "rear"}, optional
        The channel.
    actuator : bool, optional
        Include the servo dynamics (else its DC gain).
    delay : bool, optional
        Include the vehicle's delay.

    Returns
    -------
    FrequencyResponse
        ``G(j omega)`` [(rad/s)/V].
    """
    check_choice(axle, "axle", AXLES)
    w = check_frequencies(frequencies)
    tf = plant_transfer_function(vehicle, speed, axle, actuator=actuator, pade_order=None)
    h = np.asarray(tf(1j * w), dtype=complex).reshape(-1)
    if delay:
        h = h * np.exp(-1j * w * vehicle.delay)
    return FrequencyResponse(frequencies=w, response=h)


def check_frequencies(frequencies: ArrayLike) -> NDArray[np.float64]:
    """Return angular frequencies as a 1-D float array, checked.

    Parameters
    ----------
    frequencies : array_like, shape (k,) or scalar
        Angular frequencies [rad/s], finite and > 0.

    Returns
    -------
    ndarray, shape (k,)
        The frequencies [rad/s].

    Raises
    ------
    ParameterError
        If the array is not 1-D or a value is not finite and > 0.
    """
    w = np.atleast_1d(np.asarray(frequencies, dtype=float))
    if w.ndim != 1 or not (np.all(np.isfinite(w)) and np.all(w > 0)):
        raise ParameterError(f"frequencies must be a 1-D array of finite values > 0 [rad/s]: {w}")
    return w


def zero_order_hold_response(frequencies: ArrayLike, sample_time: float) -> NDArray[np.complex128]:
    """Frequency response of a zero-order hold of period T, normalized to unit DC gain.

    ``H(j w) = exp(-j w T / 2) sin(w T / 2) / (w T / 2)``: a sampled input held
    over each period reaches a continuous system delayed by half a period and
    attenuated by the sinc factor. Dividing an estimate by it gives the
    continuous system's response.

    Parameters
    ----------
    frequencies : array_like, shape (k,)
        Angular frequencies [rad/s], > 0.
    sample_time : float
        The hold period T [s], > 0.

    Returns
    -------
    ndarray of complex, shape (k,)
        ``H(j w)`` [-].
    """
    x = check_frequencies(frequencies) * check_positive(sample_time, "sample_time", "s") / 2
    return np.exp(-1j * x) * np.sin(x) / x


def _sine_amplitude(t: NDArray, x: NDArray, omega: float) -> complex:
    # Complex X with x ~ Re(X exp(j omega t)) + c (least squares).
    basis = np.column_stack([np.cos(omega * t), np.sin(omega * t), np.ones_like(t)])
    c_cos, c_sin, _ = np.linalg.lstsq(basis, x, rcond=None)[0]
    return complex(c_cos, -c_sin)


def stepped_sine_response(
    simulate: Callable[[NDArray[np.float64]], NDArray[np.float64]],
    frequencies: ArrayLike,
    sample_time: float,
    amplitude: float = 0.1,
    settle_time: float = 2.0,
    cycles: int = 4,
    hold_correction: bool = True,
) -> FrequencyResponse:
    """Estimate a frequency response by stepped sines, all frequencies at once.

    Row ``i`` of the input is ``amplitude sin(omega_i k T)`` held over each
    sample; ``simulate`` returns the output sampled at the END of each held
    interval. After ``settle_time`` plus one period, ``cycles`` periods of
    input and output are fitted with a sinusoid (least squares, with a
    constant) and the response is their complex ratio.

    Parameters
    ----------
    simulate : callable
        ``simulate(u) -> y`` with ``u`` and ``y`` of shape ``(k, n)``: row ``i``
        is one experiment; ``y[i, j]`` is the output at ``(j + 1) T`` after
        ``u[i, j]`` was held over ``[j T, (j + 1) T)``, from rest.
    frequencies : array_like, shape (k,)
        Angular frequencies [rad/s], below the Nyquist frequency ``pi / T``.
    sample_time : float
        T [s].
    amplitude : float, optional
        Input amplitude (input unit). Default 0.1.
    settle_time : float, optional
        Time allowed for the transient before measuring [s]. Default 2.
    cycles : int, optional
        Periods measured at each frequency. Default 4.
    hold_correction : bool, optional
        Divide out the zero-order hold ``exp(-j w T / 2) sin(w T / 2) / (w T /
        2)``, so that the estimate is the continuous system's ``G(j w)``.
        Default True.

    Returns
    -------
    FrequencyResponse
        The estimated response.
    """
    w = check_frequencies(frequencies)
    T = check_positive(sample_time, "sample_time", "s")
    if np.any(w >= math.pi / T):
        raise ParameterError(f"frequencies must be below the Nyquist frequency {math.pi / T} rad/s")
    amp = check_positive(amplitude, "amplitude")
    settle = check_nonnegative(settle_time, "settle_time", "s")
    n_cycles = check_positive_int(cycles, "cycles")
    periods = 2 * math.pi / w
    starts = np.ceil((settle + periods) / T).astype(int)
    lengths = np.ceil(n_cycles * periods / T).astype(int)
    n = int(np.max(starts + lengths))
    k = np.arange(n)
    u = amp * np.sin(np.outer(w, k * T))
    y = np.asarray(simulate(u), dtype=float)
    if y.shape != u.shape:
        raise ParameterError(f"simulate must return an array of shape {u.shape}, got {y.shape}")
    h = np.empty(w.size, dtype=complex)
    for i, omega in enumerate(w):
        sl = slice(starts[i], starts[i] + lengths[i])
        U = _sine_amplitude(k[sl] * T, u[i, sl], omega)
        Y = _sine_amplitude((k[sl] + 1) * T, y[i, sl], omega)
        h[i] = Y / U
    if hold_correction:
        h /= zero_order_hold_response(w, T)
    return FrequencyResponse(frequencies=w, response=h)


def plant_frequency_response(
    vehicle: Vehicle,
    speed: float,
    frequencies: ArrayLike,
    axle: Axle = "front",
    config: ChainConfig | None = None,
    amplitude: float = 0.1,
    settle_time: float = 2.0,
    cycles: int = 4,
) -> FrequencyResponse:
    """Stepped-sine frequency response of the simulated chain: volts -> yaw rate.

    Runs one :class:`~irs_gym.dynamics.plant.Plant` env per frequency (a
    batch), one plant step per sample, so that the rate limit, saturation and
    any nonlinear tire model of ``config`` act as they do in the envs.

    Parameters
    ----------
    vehicle : Vehicle
        The car; needs the channel's actuator.
    speed : float
        Forward speed [m/s].
    frequencies : array_like, shape (k,)
        Angular frequencies [rad/s].
    axle : {"front", "rear"}, optional
        Which command is excited (the other stays 0).
    config : ChainConfig, optional
        Chain options (default: the full chain).
    amplitude : float, optional
        Command amplitude [V]. Keep it small enough that the rate limit stays
        idle if a linear estimate is wanted.
    settle_time : float, optional
        Transient allowance [s].
    cycles : int, optional
        Periods measured.

    Returns
    -------
    FrequencyResponse
        Yaw rate per command [(rad/s)/V].
    """
    check_choice(axle, "axle", AXLES)
    vehicle.require_actuators(rear=(axle == "rear"))
    config = config if config is not None else ChainConfig()
    channel = AXLES.index(axle)

    def simulate(u: NDArray[np.float64]) -> NDArray[np.float64]:
        plant = Plant([vehicle] * u.shape[0], speed, config, substeps=1)
        y = np.empty_like(u)
        cmd = np.zeros((u.shape[0], 2))
        for j in range(u.shape[1]):
            cmd[:, channel] = u[:, j]
            plant.step(cmd)
            y[:, j] = plant.state[:, 1]
        return y

    return stepped_sine_response(
        simulate,
        frequencies,
        config.plant_step,
        amplitude=amplitude,
        settle_time=settle_time,
        cycles=cycles,
    )


def empirical_frequency_response(
    command: ArrayLike,
    output: ArrayLike,
    sample_time: float,
    method: str = "welch",
    segment_length: int | None = None,
    hold_correction: bool = True,
) -> FrequencyResponse:
    """Frequency response from a broadband record (chirp, noise).

    ``"welch"``: the H1 estimate ``P_uy / P_uu`` from Welch cross- and
    auto-spectra (:func:`scipy.signal.csd`), with the magnitude-squared
    coherence; robust to output noise, biased by leakage for a chirp.
    ``"fft"``: the ratio of the whole record's DFTs ``Y / U`` (the empirical
    transfer function estimate), exact for a noise-free linear system whose
    record starts and ends at rest (e.g. a chirp followed by enough zeros).

    Parameters
    ----------
    command : array_like, shape (n,)
        Input samples, held over each sample [V].
    output : array_like, shape (n,)
        Output at the end of each held interval (as in
        :func:`stepped_sine_response`).
    sample_time : float
        T [s].
    method : {"welch", "fft"}, optional
        The estimator. Default ``"welch"``.
    segment_length : int, optional
        Welch segment length in samples, in [1, n]. Default: ``n // 4``.
    hold_correction : bool, optional
        Divide out the zero-order hold and the one-sample output shift.

    Returns
    -------
    FrequencyResponse
        The estimate at the positive DFT (or Welch) frequencies, with coherence
        for ``"welch"``.
    """
    u = np.asarray(command, dtype=float).ravel()
    y = np.asarray(output, dtype=float).ravel()
    if u.shape != y.shape or u.size < 16:
        raise ParameterError("command and output must be 1-D of one length >= 16")
    for name, values in (("command", u), ("output", y)):
        if not np.isfinite(values).all():
            first = int(np.flatnonzero(~np.isfinite(values))[0])
            raise ParameterError(f"{name} must be finite, got {values[first]} at sample {first}")
    T = check_positive(sample_time, "sample_time", "s")
    check_choice(method, "method", ("welch", "fft"))
    coh = None
    if method == "welch":
        nper = u.size // 4
        if segment_length is not None:
            nper = check_size(segment_length, "segment_length", u.size, unit="samples")
        f, p_uy = scipy.signal.csd(u, y, fs=1.0 / T, nperseg=nper)
        _, p_uu = scipy.signal.welch(u, fs=1.0 / T, nperseg=nper)
        _, coh = scipy.signal.coherence(u, y, fs=1.0 / T, nperseg=nper)
        keep = f > 0
        h = p_uy[keep] / p_uu[keep]
        coh = coh[keep]
    else:
        f = np.fft.rfftfreq(u.size, T)
        U, Y = np.fft.rfft(u), np.fft.rfft(y)
        keep = f > 0
        h = Y[keep] / U[keep]
    w = 2 * math.pi * f[keep]
    if hold_correction:
        # y[j] is sampled at (j+1) T: undo that advance, then the hold.
        h = h * np.exp(-1j * w * T) / zero_order_hold_response(w, T)
    return FrequencyResponse(frequencies=w, response=h, coherence=coh)
