"""Online estimation for the adaptive DAC: state-variable filters, batched RLS, projection.

Reduced-order model: the bicycle part of both steer paths,

    D(s) r = N_f(s) delta_f + N_r(s) delta_r,
    D = s^2 + d1 s + d0,  N_f = nf1 s + nf0,  N_r = nr1 s + nr0,

with parameters ``theta = [d1, d0, nf1, nf0, nr1, nr0]`` (the polynomials of
:func:`~irs_gym.dynamics.bicycle.yaw_rate_polynomials`). The steer angles
are not measured; the adaptive DAC simulates them from the commands with the
known servo models and delay.

State-variable filters (continuous-time identification, as the estimator of
the paper's ref. [25]): filtering both sides by ``1 / L(s)``, ``L = (s +
lam)^2``, gives the linear regression ``z = phi @ theta`` with::

    z   = s^2 / L r
    phi = [-s / L r, -1 / L r, s / L delta_f, 1 / L delta_f, s / L delta_r, 1 / L delta_r]

The filters run on the samples at the control period, discretized with a
first-order hold (the same filter on every signal, so that the regression's
discretization error is common to both sides).

Recursive least squares with exponential forgetting on the parameter-scaled
regression (each parameter divided by a nominal magnitude, so that the
covariance is well conditioned), with the covariance's trace capped to stop
windup when the input does not excite; a box projection keeps the estimate
feasible (stable ``D``, left-half-plane zeros, a positive front and a
negative rear gain).
"""

from __future__ import annotations

import numpy as np
import scipy.signal
from numpy.typing import NDArray

from baselines.discrete_lti import DiscreteLTI
from irs_gym.dynamics.bicycle import yaw_rate_polynomials
from irs_gym.validation import check_in_range, check_positive
from irs_gym.vehicles import Vehicle

__all__ = [
    "PARAMETER_NAMES",
    "bicycle_parameters",
    "regressor",
    "rls_update",
    "state_variable_filter",
]

Array = NDArray[np.float64]

PARAMETER_NAMES = ("d1", "d0", "nf1", "nf0", "nr1", "nr0")
"""Names of the entries of ``theta`` (units 1/s, 1/s^2, 1/s, 1/s^2, 1/s, 1/s^2)."""


def bicycle_parameters(vehicle: Vehicle, speed: float) -> Array:
    """Return the reduced-order model's parameters of a vehicle at one speed.

    Parameters
    ----------
    vehicle : Vehicle
        Parameters (chassis).
    speed : float
        Forward speed [m/s].

    Returns
    -------
    ndarray, shape (6,)
        ``[d1, d0, nf1, nf0, nr1, nr0]``.
    """
    nf, den = yaw_rate_polynomials(vehicle, speed, "front")
    nr, _ = yaw_rate_polynomials(vehicle, speed, "rear")
    return np.array([den[1], den[2], nf[0], nf[1], nr[0], nr[1]])


def state_variable_filter(lam: float, dt: float) -> DiscreteLTI:
    """Discrete state-variable filter with outputs ``[s^2, s, 1] / (s + lam)^2``.

    First-order-hold equivalent of the continuous filter.

    Parameters
    ----------
    lam : float
        Filter pole [rad/s], > 0.
    dt : float
        Sample period [s].

    Returns
    -------
    DiscreteLTI
        One input, three outputs, two states.
    """
    lam = check_positive(lam, "svf_bandwidth", "rad/s")
    dt = check_positive(dt, "dt", "s")
    A = np.array([[0.0, 1.0], [-lam * lam, -2.0 * lam]])
    B = np.array([[0.0], [1.0]])
    C = np.array([[-lam * lam, -2.0 * lam], [0.0, 1.0], [1.0, 0.0]])
    D = np.array([[1.0], [0.0], [0.0]])
    ad, bd, cd, dd, _ = scipy.signal.cont2discrete((A, B, C, D), dt, method="foh")
    return DiscreteLTI(a=ad, b=bd, c=cd, d=dd, dt=dt)


def regressor(
    filtered_yaw: Array, filtered_front: Array, filtered_rear: Array
) -> tuple[Array, Array]:
    """Regression ``z = phi @ theta`` from the three filtered signals.

    Parameters
    ----------
    filtered_yaw, filtered_front, filtered_rear : ndarray, shape (n, 3)
        ``[s^2, s, 1] / L`` of the yaw rate, front and rear steer angles.

    Returns
    -------
    z : ndarray, shape (n,)
        ``s^2 / L r``.
    phi : ndarray, shape (n, 6)
        The regressors.
    """
    z = filtered_yaw[:, 0]
    phi = np.stack(
        [
            -filtered_yaw[:, 1],
            -filtered_yaw[:, 2],
            filtered_front[:, 1],
            filtered_front[:, 2],
            filtered_rear[:, 1],
            filtered_rear[:, 2],
        ],
        axis=1,
    )
    return z, phi


def rls_update(
    theta: Array,
    covariance: Array,
    phi: Array,
    z: Array,
    forgetting: float,
    trace_max: float,
) -> tuple[Array, Array, Array]:
    """One batched RLS step with exponential forgetting and a covariance-trace cap.

    ``K = P phi / (lambda + phi' P phi)``, ``theta += K (z - phi' theta)``,
    ``P = (P - K phi' P) / lambda``; the division by ``lambda`` is skipped
    in envs where it would lift ``trace P`` above ``trace_max`` (no
    forgetting without excitation: no covariance windup).

    Parameters
    ----------
    theta : ndarray, shape (n, p)
        Estimates.
    covariance : ndarray, shape (n, p, p)
        Covariances ``P``.
    phi : ndarray, shape (n, p)
        Regressors.
    z : ndarray, shape (n,)
        Measurements.
    forgetting : float
        Forgetting factor ``lambda`` in (0, 1].
    trace_max : float
        Cap on ``trace P``.

    Returns
    -------
    theta, covariance : ndarray
        Updated estimates and covariances.
    error : ndarray, shape (n,)
        Prior prediction errors ``z - phi' theta``.
    """
    lam = check_in_range(forgetting, "forgetting", 0.0, 1.0, low_inclusive=False)
    error = z - np.einsum("ni,ni->n", phi, theta)
    p_phi = np.einsum("nij,nj->ni", covariance, phi)
    denom = lam + np.einsum("ni,ni->n", phi, p_phi)
    gain = p_phi / denom[:, None]
    theta = theta + gain * error[:, None]
    cov = covariance - np.einsum("ni,nj->nij", gain, p_phi)
    cov = 0.5 * (cov + np.transpose(cov, (0, 2, 1)))
    trace = np.trace(cov, axis1=1, axis2=2)
    forget = trace / lam <= trace_max
    cov = np.where(forget[:, None, None], cov / lam, cov)
    return theta, cov, error
