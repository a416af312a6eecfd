"""Steer servos as second-order systems behind a dead time, fitted to a record.

:func:`simulate_servo` is the exact response of ``gain wn^2 / (s^2 + 2 zeta wn
s + wn^2) exp(-s delay)`` to a held command (the servo of
:mod:`irs_gym.dynamics.actuator`, discretized by
:func:`irs_gym.dynamics.zoh.zoh`); :func:`fit_servo` fits its gain,
natural frequency, damping and delay to a measured step, sweep or noise
record (:class:`ServoFit`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.optimize
import scipy.signal
from numpy.typing import ArrayLike, NDArray

from irs_gym.analysis.records import check_record, check_uniform_step
from irs_gym.dynamics.actuator import servo_matrices
from irs_gym.dynamics.zoh import zoh
from irs_gym.validation import ParameterError, check_nonnegative, check_positive
from irs_gym.vehicles import SteerActuator

__all__ = ["ServoFit", "fit_servo", "simulate_servo"]


@dataclass(frozen=True)
class ServoFit:
    """Second-order-plus-delay servo model fitted to a record.

    ``angle(s) / cmd(s) = gain wn^2 / (s^2 + 2 zeta wn s + wn^2) exp(-s delay)``.

    Attributes
    ----------
    gain : float
        Static gain [rad/V].
    natural_frequency : float
        wn [rad/s].
    damping : float
        zeta [-].
    delay : float
        Dead time [s].
    residual_rms : float
        RMS of the fit residual [rad].
    """

    gain: float
    natural_frequency: float
    damping: float
    delay: float
    residual_rms: float

    def actuator(self, rate_limit: float = math.inf, command_limit: float = 1.0) -> SteerActuator:
        """Return the fitted servo as a :class:`~irs_gym.vehicles.SteerActuator`.

        Parameters
        ----------
        rate_limit : float, optional
            Rate limit to give it [rad/s] (a linear fit cannot see one).
        command_limit : float, optional
            Command saturation [V].

        Returns
        -------
        SteerActuator
            The servo (its delay goes to ``Vehicle.delay``).
        """
        return SteerActuator(
            gain=self.gain,
            natural_frequency=self.natural_frequency,
            damping=self.damping,
            rate_limit=rate_limit,
            command_limit=command_limit,
        )


def _servo_continuous(wn: float, zeta: float) -> tuple[NDArray, NDArray]:
    # The servo of irs_gym.dynamics.actuator with unit gain.
    return servo_matrices(SteerActuator(gain=1.0, natural_frequency=wn, damping=zeta))


def simulate_servo(
    command: ArrayLike,
    sample_time: float,
    gain: float,
    natural_frequency: float,
    damping: float,
    delay: float = 0.0,
) -> NDArray[np.float64]:
    """Exact response of a second-order-plus-delay servo to a held command.

    The command ``command[k]`` is held over ``[k T, (k+1) T)`` and the servo
    starts at rest; the output is the angle at ``t = k T``. A delay that is not
    a whole number of samples is exact too: over each sample interval the
    delayed input switches once, at the fraction ``delay / T mod 1``, and the
    two parts are integrated with their own zero-order-hold maps.

    Parameters
    ----------
    command : array_like, shape (n,)
        Held commands [V].
    sample_time : float
        T [s].
    gain : float
        Static gain [rad/V].
    natural_frequency : float
        wn [rad/s].
    damping : float
        zeta [-].
    delay : float, optional
        Dead time [s], >= 0.

    Returns
    -------
    ndarray, shape (n,)
        Angle at the sample times [rad]; ``angle[0] = 0``.
    """
    u = np.asarray(command, dtype=float)
    T = check_positive(sample_time, "sample_time", "s")
    d = check_nonnegative(delay, "delay", "s")
    whole = math.floor(d / T + 1e-9)
    frac = max(d / T - whole, 0.0) * T  # the delayed input switches at t = k T + frac
    A, B = _servo_continuous(natural_frequency, damping)
    # x[k+1] = Phi x[k] + G_new u[k-whole] + G_old u[k-whole-1]
    phi_tail, gamma_tail = zoh(A, B, T - frac)
    phi_head, gamma_head = zoh(A, B, frac)
    g_new = gamma_tail[:, 0]
    g_old = (phi_tail @ gamma_head)[:, 0]
    phi = phi_tail @ phi_head
    n = u.size
    u_new = np.zeros(n)
    u_old = np.zeros(n)
    if whole < n:
        u_new[whole:] = u[: n - whole]
    if whole + 1 < n:
        u_old[whole + 1 :] = u[: n - whole - 1]
    # Output y[k] = angle(k T) = C x[k], C = [1, 0]: per input a 2-state filter
    # C (zI - Phi)^-1 g, run by lfilter from rest (relative degree one).
    den = np.array([1.0, -np.trace(phi), np.linalg.det(phi)])
    out = np.zeros(n)
    for g, src in ((g_new, u_new), (g_old, u_old)):
        num = np.array([0.0, g[0], phi[0, 1] * g[1] - phi[1, 1] * g[0]])
        out += scipy.signal.lfilter(num, den, src)
    return gain * out


def fit_servo(
    t: ArrayLike,
    command: ArrayLike,
    angle: ArrayLike,
    max_delay: float = 0.1,
) -> ServoFit:
    """Fit gain, natural frequency, damping and delay of a servo to a record.

    Works with any held input (a step, a sine sweep, a chirp, noise) that
    starts from rest. The gain enters linearly and is solved exactly for each
    ``(wn, zeta, delay)`` (variable projection); those three are fitted by
    bounded nonlinear least squares from the best few points of a coarse
    grid (its delays are fractions of the time the response takes to first
    leave 5 % of its largest value).

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times [s], uniform.
    command : array_like, shape (n,)
        Command held from each sample to the next [V].
    angle : array_like, shape (n,)
        Measured steer angle at the sample times [rad].
    max_delay : float, optional
        Largest delay searched [s]. Default 0.1.

    Returns
    -------
    ServoFit
        The fitted parameters and the residual RMS.
    """
    t, u = check_record(t, command, "t", "command")
    _, y = check_record(t, angle, "t", "angle")
    T = check_uniform_step(t, "t")
    d_max = check_positive(max_delay, "max_delay", "s")
    if not np.any(u != 0):
        raise ParameterError("command must not be all zeros")
    wn_max = 0.9 * math.pi / T

    def shape(p: NDArray[np.float64]) -> NDArray[np.float64]:
        return simulate_servo(u, T, 1.0, p[0], p[1], p[2])

    def residual(p: NDArray[np.float64]) -> NDArray[np.float64]:
        s = shape(p)
        g = float(s @ y) / max(float(s @ s), 1e-300)
        return g * s - y

    # Starts: dead time where the response first leaves its noise band.
    scale = np.max(np.abs(y))
    moved = np.flatnonzero(np.abs(y) > 0.05 * scale)
    first_cmd = np.flatnonzero(u != 0)[0]
    dead = float(np.clip((moved[0] - first_cmd) * T, 0.0, d_max)) if moved.size else 0.0
    # Rank a coarse grid by its cost, refine the best few.
    grid = [
        np.array([wn, z, d])
        for wn in np.geomspace(2.0, 0.5 * wn_max, 10)
        for z in (0.3, 0.6, 1.0, 1.6)
        for d in sorted({dead, 0.6 * dead, 0.3 * dead, 0.0})
    ]
    costs = [float(np.sum(residual(p) ** 2)) for p in grid]
    best = None
    for i in np.argsort(costs)[:3]:
        p0 = grid[i]
        sol = scipy.optimize.least_squares(
            residual,
            p0,
            bounds=([1e-3, 0.02, 0.0], [wn_max, 5.0, d_max]),
            x_scale=[p0[0], 0.3, 0.01],
            xtol=1e-12,
            ftol=1e-12,
            gtol=1e-12,
        )
        if best is None or sol.cost < best.cost:
            best = sol
    assert best is not None
    wn, zeta, delay = (float(v) for v in best.x)
    s = shape(best.x)
    gain = float(s @ y) / float(s @ s)
    return ServoFit(
        gain=gain,
        natural_frequency=wn,
        damping=zeta,
        delay=delay,
        residual_rms=float(np.sqrt(np.mean(best.fun**2))),
    )
