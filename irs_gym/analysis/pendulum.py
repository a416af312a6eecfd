"""Yaw inertia from a torsional pendulum, as on the testbed.

The paper (Brennan & Alleyne 2000, section III-A) hangs each car on a torsion
spring of known stiffness k; its free oscillation ``Iz theta'' + c theta' + k
theta = 0`` decays as ``exp(-sigma t) cos(omega_d t + phi)`` and ``Iz = k /
(sigma^2 + omega_d^2)`` (eqs. 5-8): :func:`pendulum_inertia` is that formula,
:func:`fit_damped_oscillation` fits sigma and omega_d to a record, and
:func:`identify_pendulum` does both.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.optimize
from numpy.typing import ArrayLike, NDArray

from irs_gym.analysis.records import check_record, check_uniform_step
from irs_gym.validation import check_nonnegative, check_positive

__all__ = [
    "DampedOscillationFit",
    "PendulumIdentification",
    "fit_damped_oscillation",
    "identify_pendulum",
    "pendulum_inertia",
]


def pendulum_inertia(spring_constant: float, decay_rate: float, frequency: float) -> float:
    """Yaw inertia from a torsional pendulum test, ``Iz = k / (sigma^2 + omega_d^2)``.

    The pendulum obeys ``Iz theta'' + c theta' + k theta = 0`` (paper eq. 5);
    its characteristic roots are ``-sigma +- j omega_d`` (eqs. 6-7), whose
    product ``sigma^2 + omega_d^2`` equals ``k / Iz`` (eq. 8).

    Parameters
    ----------
    spring_constant : float
        Torsion spring stiffness k [N m/rad], > 0.
    decay_rate : float
        Exponential decay rate sigma of the free oscillation [1/s], >= 0.
    frequency : float
        Damped oscillation frequency omega_d [rad/s], > 0.

    Returns
    -------
    float
        Yaw inertia about the spring axis Iz [kg m^2].

    Examples
    --------
    The paper's test (sigma = 0.051 1/s, omega_d = 0.965 rad/s, Iz = 0.0730
    kg m^2) implies k = 0.0730 (0.051^2 + 0.965^2) N m/rad:

    >>> from irs_gym.analysis.pendulum import pendulum_inertia
    >>> k = 0.0730 * (0.051**2 + 0.965**2)
    >>> round(pendulum_inertia(k, 0.051, 0.965), 4)
    0.073
    """
    k = check_positive(spring_constant, "spring_constant", "N m/rad")
    sigma = check_nonnegative(decay_rate, "decay_rate", "1/s")
    omega = check_positive(frequency, "frequency", "rad/s")
    return k / (sigma * sigma + omega * omega)


@dataclass(frozen=True)
class DampedOscillationFit:
    """Fit of ``x(t) = A exp(-sigma (t - t0)) cos(omega (t - t0) + phi) + offset``.

    Attributes
    ----------
    decay_rate : float
        sigma [1/s].
    frequency : float
        omega, the damped frequency [rad/s].
    amplitude : float
        A at the record's first sample t0 [unit of x].
    phase : float
        phi [rad].
    offset : float
        Constant offset [unit of x].
    residual_rms : float
        RMS of the fit residual [unit of x].
    decay_rate_std, frequency_std : float
        One-sigma standard errors from the Jacobian at the optimum [1/s, rad/s].
    """

    decay_rate: float
    frequency: float
    amplitude: float
    phase: float
    offset: float
    residual_rms: float
    decay_rate_std: float
    frequency_std: float

    def evaluate(self, t: ArrayLike, t0: float = 0.0) -> NDArray[np.float64]:
        """Evaluate the fitted oscillation at times ``t`` [s] (``t0``: first sample).

        Parameters
        ----------
        t : array_like
            Times [s].
        t0 : float, optional
            The record's first sample time [s].

        Returns
        -------
        ndarray
            The model values.
        """
        tau = np.asarray(t, dtype=float) - t0
        envelope = self.amplitude * np.exp(-self.decay_rate * tau)
        return envelope * np.cos(self.frequency * tau + self.phase) + self.offset


def _oscillation_basis(tau: NDArray, sigma: float, omega: float) -> NDArray:
    e = np.exp(-sigma * tau)
    return np.column_stack([e * np.cos(omega * tau), e * np.sin(omega * tau), np.ones_like(tau)])


def fit_damped_oscillation(t: ArrayLike, angle: ArrayLike) -> DampedOscillationFit:
    """Fit decay rate and frequency to a record of a decaying oscillation.

    Initial frequency from the peak of the zero-padded FFT (parabolic
    interpolation), initial decay from a log-linear fit of the successive
    peak magnitudes (the log decrement); then nonlinear least squares by
    variable projection: for each ``(sigma, omega)`` the amplitude, phase and
    offset enter linearly and are solved exactly.

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times [s], strictly increasing, uniformly sampled, n >= 8.
    angle : array_like, shape (n,)
        The oscillating signal (any unit), noise allowed.

    Returns
    -------
    DampedOscillationFit
        The fitted parameters and their standard errors.
    """
    t, x = check_record(t, angle, "t", "angle")
    dt = check_uniform_step(t, "t")
    tau = t - t[0]
    centred = x - x.mean()
    # Initial frequency: FFT peak (excluding DC), refined by a parabola.
    n_fft = 8 * int(2 ** math.ceil(math.log2(x.size)))
    spec = np.abs(np.fft.rfft(centred * np.hanning(x.size), n_fft))
    k = int(np.argmax(spec[1:])) + 1
    if 1 <= k < spec.size - 1:
        y0, y1, y2 = spec[k - 1], spec[k], spec[k + 1]
        k = k + 0.5 * (y0 - y2) / (y0 - 2 * y1 + y2)
    omega0 = 2 * math.pi * k / (n_fft * dt)
    # Initial decay: log of the local extrema magnitudes against time.
    mag = np.abs(centred)
    peaks = np.flatnonzero((mag[1:-1] >= mag[:-2]) & (mag[1:-1] > mag[2:])) + 1
    period = 2 * math.pi / omega0
    keep = []
    for p in peaks:  # one extremum per half period (noise makes spurious ones)
        if not keep or tau[p] - tau[keep[-1]] > 0.35 * period:
            keep.append(p)
        elif mag[p] > mag[keep[-1]]:
            keep[-1] = p
    sigma0 = 0.0
    if len(keep) >= 3:
        slope = np.polyfit(tau[keep], np.log(mag[keep] + 1e-300), 1)[0]
        sigma0 = max(0.0, -slope)

    def residual(p: NDArray[np.float64]) -> NDArray[np.float64]:
        basis = _oscillation_basis(tau, p[0], p[1])
        coef = np.linalg.lstsq(basis, x, rcond=None)[0]
        return basis @ coef - x

    omega_hi = math.pi / dt
    sol = scipy.optimize.least_squares(
        residual,
        [sigma0, min(omega0, 0.99 * omega_hi)],
        bounds=([-10.0 * omega_hi, 1e-9], [10.0 * omega_hi, omega_hi]),
        x_scale=[max(omega0, 1e-6) * 0.1, max(omega0, 1e-6) * 0.1],
        xtol=1e-14,
        ftol=1e-14,
        gtol=1e-14,
    )
    sigma, omega = float(sol.x[0]), float(sol.x[1])
    basis = _oscillation_basis(tau, sigma, omega)
    c1, c2, offset = np.linalg.lstsq(basis, x, rcond=None)[0]
    res = sol.fun
    dof = max(x.size - 5, 1)
    s2 = float(res @ res) / dof
    try:
        cov = np.linalg.inv(sol.jac.T @ sol.jac) * s2
        std = np.sqrt(np.abs(np.diag(cov)))
    except np.linalg.LinAlgError:
        std = np.array([math.nan, math.nan])
    return DampedOscillationFit(
        decay_rate=sigma,
        frequency=omega,
        amplitude=float(math.hypot(c1, c2)),
        phase=float(math.atan2(-c2, c1)),
        offset=float(offset),
        residual_rms=float(np.sqrt(np.mean(res**2))),
        decay_rate_std=float(std[0]),
        frequency_std=float(std[1]),
    )


@dataclass(frozen=True)
class PendulumIdentification:
    """Yaw inertia identified from a torsional-pendulum record.

    Attributes
    ----------
    inertia : float
        Iz [kg m^2] (:func:`pendulum_inertia`).
    damping : float
        Viscous damping c = 2 sigma Iz [N m s/rad].
    oscillation : DampedOscillationFit
        The fit of the record.
    inertia_std : float
        One-sigma standard error of Iz from those of sigma and omega_d [kg m^2].
    """

    inertia: float
    damping: float
    oscillation: DampedOscillationFit
    inertia_std: float


def identify_pendulum(
    t: ArrayLike, angle: ArrayLike, spring_constant: float, fixture_inertia: float = 0.0
) -> PendulumIdentification:
    """Identify yaw inertia from a free oscillation on a torsion spring.

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times [s], uniformly sampled.
    angle : array_like, shape (n,)
        Yaw angle of the suspended car [rad] (any unit: only its shape is used).
    spring_constant : float
        Torsion spring stiffness k [N m/rad].
    fixture_inertia : float, optional
        Inertia of the suspension fixture, subtracted [kg m^2]. Default 0.

    Returns
    -------
    PendulumIdentification
        Iz, the damping, the oscillation fit and the standard error of Iz.
    """
    k = check_positive(spring_constant, "spring_constant", "N m/rad")
    fixture = check_nonnegative(fixture_inertia, "fixture_inertia", "kg m^2")
    fit = fit_damped_oscillation(t, angle)
    total = pendulum_inertia(k, max(fit.decay_rate, 0.0), fit.frequency)
    sigma, omega = fit.decay_rate, fit.frequency
    # d Iz / d sigma = -2 k sigma / (.)^2, d Iz / d omega = -2 k omega / (.)^2
    d = (sigma * sigma + omega * omega) ** 2
    std = 2 * k / d * math.hypot(sigma * fit.decay_rate_std, omega * fit.frequency_std)
    return PendulumIdentification(
        inertia=total - fixture,
        damping=2.0 * sigma * total,
        oscillation=fit,
        inertia_std=std,
    )
