"""Exact zero-order-hold discretization and its lift to the control period.

The plant runs at a fixed plant step ``dt`` (1 ms on the testbed). The
controller holds each command for ``substeps`` plant steps, and the command
reaches the plant ``delay`` plant steps later. Over one control period the
delayed input is therefore piecewise constant, taking the values of the
current and the last few commands. :func:`lift` composes the one-plant-step
ZOH maps into one map per control period::

    x[k+1] = Phi_P x[k] + sum_i G_i u[k-i],   i = 0 .. n_history

and also returns the maps from ``(x[k], u[k-i])`` to the state at every
intermediate plant step, so that per-plant-step nonlinearities can be checked
without stepping (see :mod:`irs_gym.dynamics.plant`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from irs_gym.dynamics.blas import single_threaded

__all__ = ["LiftedMaps", "history_length", "lift", "substep_sources", "zoh"]


def zoh(
    A: NDArray[np.float64], B: NDArray[np.float64], dt: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Exact zero-order-hold discretization of ``x' = A x + B u``.

    Uses the block exponential ``expm([[A, B], [0, 0]] dt) = [[Phi, Gamma], [0, I]]``.

    Parameters
    ----------
    A : ndarray, shape (..., n, n)
        Continuous state matrix (batched over leading axes).
    B : ndarray, shape (..., n, m)
        Continuous input matrix.
    dt : float
        Step [s].

    Returns
    -------
    Phi : ndarray, shape (..., n, n)
    Gamma : ndarray, shape (..., n, m)
    """
    n, m = B.shape[-2], B.shape[-1]
    M = np.zeros((*A.shape[:-2], n + m, n + m))
    M[..., :n, :n] = A * dt
    M[..., :n, n:] = B * dt
    with single_threaded():  # tiny matrices: BLAS threads only wait for each other
        E = scipy.linalg.expm(M)
    return E[..., :n, :n].copy(), E[..., :n, n:].copy()


def history_length(delay_steps: int, substeps: int) -> int:
    """Return how many past commands are still inside the delay, ceil(D / P).

    Parameters
    ----------
    delay_steps : int
        Delay D in plant steps.
    substeps : int
        Plant steps per control period P.

    Returns
    -------
    int
        How many past commands (besides the current one) a control period needs.
    """
    return math.ceil(delay_steps / substeps)


def substep_sources(delay_steps: int, substeps: int) -> list[int]:
    """Which command feeds each plant step of a control period.

    Plant step ``j`` (0-based) of control period ``k`` receives the command
    issued at control step ``k - i`` with ``i = ceil((D - j) / P)`` (0 when the
    delay has already passed, i.e. ``j >= D``).

    Parameters
    ----------
    delay_steps : int
        Delay D in plant steps.
    substeps : int
        Plant steps per control period P.

    Returns
    -------
    list of int
        ``i`` for ``j = 0 .. P-1``.
    """
    return [max(0, math.ceil((delay_steps - j) / substeps)) for j in range(substeps)]


@dataclass(frozen=True)
class LiftedMaps:
    """Per-control-period maps of a ZOH-discretized linear system.

    Attributes
    ----------
    phi : ndarray, shape (..., n, n)
        One plant step state transition.
    gamma : ndarray, shape (..., n, m)
        One plant step input map.
    phi_period : ndarray, shape (..., n, n)
        State transition over the whole control period, ``phi ** P``.
    gamma_period : ndarray, shape (..., n, (H+1) m)
        Input map over the period for the stacked commands
        ``[u[k], u[k-1], ..., u[k-H]]``.
    phi_samples : ndarray, shape (..., P, n, n)
        Maps ``x[k]`` to the state after plant step ``j + 1``.
    gamma_samples : ndarray, shape (..., P, n, (H+1) m)
        Maps the stacked commands to the state after plant step ``j + 1``.
    sources : tuple of int
        Which stacked command feeds each plant step (see :func:`substep_sources`).
    """

    phi: NDArray[np.float64]
    gamma: NDArray[np.float64]
    phi_period: NDArray[np.float64]
    gamma_period: NDArray[np.float64]
    phi_samples: NDArray[np.float64]
    gamma_samples: NDArray[np.float64]
    sources: tuple[int, ...]


def lift(
    A: NDArray[np.float64],
    B: NDArray[np.float64],
    plant_step: float,
    substeps: int,
    delay_steps: int,
) -> LiftedMaps:
    """Discretize exactly and lift to the control period with a delay.

    Parameters
    ----------
    A : ndarray, shape (..., n, n)
        Continuous state matrix.
    B : ndarray, shape (..., n, m)
        Continuous input matrix (inputs are the delayed commands).
    plant_step : float
        Plant step [s].
    substeps : int
        Plant steps per control period.
    delay_steps : int
        Input delay in plant steps.

    Returns
    -------
    LiftedMaps
        The maps; see its attributes.
    """
    phi, gamma = zoh(A, B, plant_step)
    n, m = gamma.shape[-2], gamma.shape[-1]
    hist = history_length(delay_steps, substeps)
    sources = substep_sources(delay_steps, substeps)
    batch = A.shape[:-2]
    phi_s = np.empty((*batch, substeps, n, n))
    gam_s = np.zeros((*batch, substeps, n, (hist + 1) * m))
    x_map = np.broadcast_to(np.eye(n), (*batch, n, n))
    u_map = np.zeros((*batch, n, (hist + 1) * m))
    for j, src in enumerate(sources):
        x_map = phi @ x_map
        u_map = phi @ u_map
        u_map[..., :, src * m : (src + 1) * m] += gamma
        phi_s[..., j, :, :] = x_map
        gam_s[..., j, :, :] = u_map
    return LiftedMaps(
        phi=phi,
        gamma=gamma,
        phi_period=phi_s[..., -1, :, :].copy(),
        gamma_period=gam_s[..., -1, :, :].copy(),
        phi_samples=phi_s,
        gamma_samples=gam_s,
        sources=tuple(sources),
    )
