"""Discrete controllers: Tustin equivalents, batched LTI filters, sampled-data loop checks.

A scripted controller is designed in continuous time and run at the env's
control period ``h``. :func:`tustin` maps a transfer function ``N(s) / D(s)``
to its bilinear (Tustin) equivalent, substituting ``s = (2 / h) (z - 1) / (z +
1)``; :class:`DiscreteLTI` realizes several such transfer functions with a
common denominator as one state-space filter and runs it on a batch of envs.
:func:`sampled_loop_poles` closes a discrete controller around the exact
zero-order-hold model of the plant (delay included) to check stability the way
the env will run it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baselines.polynomial import trim
from irs_gym.validation import ParameterError, check_positive

__all__ = ["DiscreteLTI", "sampled_loop_poles", "tustin"]

Array = NDArray[np.float64]


def tustin(num: ArrayLike, den: ArrayLike, dt: float) -> tuple[Array, Array]:
    """Tustin (bilinear) equivalent of ``N(s) / D(s)`` at step ``dt``.

    ``H_d(z) = H((2 / dt) (z - 1) / (z + 1))``. The result has numerator and
    denominator of the same degree ``max(deg N, deg D)``, the denominator monic.

    Parameters
    ----------
    num, den : array_like
        Coefficients in ``s``, highest power first; ``deg num <= deg den``.
    dt : float
        Sample period [s].

    Returns
    -------
    num_z, den_z : ndarray
        Coefficients in ``z``, highest power first.

    Raises
    ------
    ParameterError
        If the transfer function is improper.
    """
    dt = check_positive(dt, "dt", "s")
    n, d = trim(num), trim(den)
    if n.size > d.size:
        raise ParameterError(f"tustin needs a proper transfer function, got N = {n}, D = {d}")
    order = d.size - 1
    c = 2.0 / dt
    # basis[p] = (z - 1)^p (z + 1)^(order - p): the image of s^p, times (z + 1)^order.
    basis = [
        np.convolve(_binomial_power(-1.0, p), _binomial_power(1.0, order - p))
        for p in range(order + 1)
    ]

    def substitute(p: Array) -> Array:
        out = np.zeros(order + 1)
        deg = p.size - 1
        for i, coeff in enumerate(p):
            power = deg - i
            out += coeff * c**power * basis[power]
        return out

    nz, dz = substitute(n), substitute(d)
    return nz / dz[0], dz / dz[0]


def _binomial_power(root_sign: float, power: int) -> Array:
    # Coefficients of (z + root_sign)^power, highest power first.
    out = np.ones(1)
    for _ in range(power):
        out = np.convolve(out, [1.0, root_sign])
    return out


@dataclass(frozen=True)
class DiscreteLTI:
    """A discrete state-space filter ``x+ = A x + B w``, ``u = C x + D w``.

    Parameters
    ----------
    a : ndarray, shape (nx, nx)
    b : ndarray, shape (nx, ni)
    c : ndarray, shape (no, nx)
    d : ndarray, shape (no, ni)
    dt : float
        Sample period [s].
    """

    a: Array
    b: Array
    c: Array
    d: Array
    dt: float

    @property
    def n_states(self) -> int:
        """Number of states."""
        return self.a.shape[0]

    @property
    def n_inputs(self) -> int:
        """Number of inputs."""
        return self.b.shape[1]

    @classmethod
    def from_transfer_functions(
        cls, numerators: Sequence[ArrayLike], denominator: ArrayLike, dt: float
    ) -> DiscreteLTI:
        """Realize ``u = sum_i (N_i(z) / D(z)) w_i`` (one output, common denominator).

        Observable canonical form; the numerators may not exceed the
        denominator's degree.

        Parameters
        ----------
        numerators : sequence of array_like
            One numerator in ``z`` per input, highest power first.
        denominator : array_like
            Common denominator in ``z``, highest power first.
        dt : float
            Sample period [s].

        Returns
        -------
        DiscreteLTI
            The realization (``nx = deg D``).
        """
        den = trim(denominator)
        den = den / den[0]
        n = den.size - 1
        nums = []
        for k, num in enumerate(numerators):
            p = trim(num) / 1.0
            if p.size > n + 1:
                raise ParameterError(f"numerator {k} has a higher degree than the denominator")
            nums.append(np.concatenate([np.zeros(n + 1 - p.size), p]))
        ni = len(nums)
        a = np.zeros((n, n))
        b = np.zeros((n, ni))
        c = np.zeros((1, n))
        d = np.array([[p[0] for p in nums]])
        if n:
            # Observable canonical form: x1+ = -a1 x1 + x2 + (b1 - a1 d) w, ..., u = x1 + d w.
            a[:, 0] = -den[1:]
            a[: n - 1, 1:] = np.eye(n - 1)
            for k, p in enumerate(nums):
                b[:, k] = p[1:] - den[1:] * p[0]
            c[0, 0] = 1.0
        return cls(a=a, b=b, c=c, d=d, dt=float(dt))

    @classmethod
    def block_diagonal(cls, filters: Sequence[DiscreteLTI]) -> DiscreteLTI:
        """Independent filters side by side: inputs and outputs concatenated.

        Parameters
        ----------
        filters : sequence of DiscreteLTI
            Filters with the same sample period.

        Returns
        -------
        DiscreteLTI
            The combination (``nx``, ``ni`` and ``no`` are the sums).
        """
        if not filters:
            raise ParameterError("block_diagonal needs at least one filter")
        dt = filters[0].dt
        if any(not math.isclose(f.dt, dt) for f in filters):
            raise ParameterError("block_diagonal filters need the same sample period")
        nx = [f.n_states for f in filters]
        ni = [f.n_inputs for f in filters]
        no = [f.c.shape[0] for f in filters]
        a = np.zeros((sum(nx), sum(nx)))
        b = np.zeros((sum(nx), sum(ni)))
        c = np.zeros((sum(no), sum(nx)))
        d = np.zeros((sum(no), sum(ni)))
        x0 = i0 = o0 = 0
        for f, x, i, o in zip(filters, nx, ni, no, strict=True):
            a[x0 : x0 + x, x0 : x0 + x] = f.a
            b[x0 : x0 + x, i0 : i0 + i] = f.b
            c[o0 : o0 + o, x0 : x0 + x] = f.c
            d[o0 : o0 + o, i0 : i0 + i] = f.d
            x0, i0, o0 = x0 + x, i0 + i, o0 + o
        return cls(a=a, b=b, c=c, d=d, dt=dt)

    def parallel(self, other: DiscreteLTI) -> DiscreteLTI:
        """Sum of the outputs of two filters with the same inputs.

        Parameters
        ----------
        other : DiscreteLTI
            Filter with the same inputs, outputs and sample period.

        Returns
        -------
        DiscreteLTI
            The block-diagonal combination.
        """
        if other.n_inputs != self.n_inputs or not math.isclose(other.dt, self.dt):
            raise ParameterError("parallel filters need the same inputs and sample period")
        n1, n2 = self.n_states, other.n_states
        a = np.zeros((n1 + n2, n1 + n2))
        a[:n1, :n1], a[n1:, n1:] = self.a, other.a
        return DiscreteLTI(
            a=a,
            b=np.vstack([self.b, other.b]),
            c=np.hstack([self.c, other.c]),
            d=self.d + other.d,
            dt=self.dt,
        )

    def step(self, x: Array, w: Array) -> tuple[Array, Array]:
        """Advance a batch of filters by one sample.

        Parameters
        ----------
        x : ndarray, shape (n_envs, nx)
            States.
        w : ndarray, shape (n_envs, ni)
            Inputs of this sample.

        Returns
        -------
        u : ndarray, shape (n_envs, no)
            Outputs of this sample.
        x_next : ndarray, shape (n_envs, nx)
            Next states.
        """
        u = x @ self.c.T + w @ self.d.T
        return u, x @ self.a.T + w @ self.b.T

    def frequency_response(self, omega: ArrayLike) -> NDArray[np.complex128]:
        """Frequency response ``C (e^{j w dt} I - A)^-1 B + D``.

        Parameters
        ----------
        omega : array_like
            Frequencies [rad/s].

        Returns
        -------
        ndarray, shape (len(omega), no, ni)
            Complex gains.
        """
        w = np.atleast_1d(np.asarray(omega, dtype=float))
        eye = np.eye(self.n_states)
        out = np.empty((w.size, self.c.shape[0], self.b.shape[1]), complex)
        for i, wi in enumerate(w):
            z = np.exp(1j * wi * self.dt)
            out[i] = self.c @ np.linalg.solve(z * eye - self.a, self.b) + self.d
        return out


def sampled_loop_poles(
    phi: Array,
    gammas: Sequence[Array],
    output: Array,
    controller: DiscreteLTI,
    measured_input: int,
) -> NDArray[np.complex128]:
    """Poles of a discrete controller closed around a lifted ZOH plant.

    The plant over one control period is ``x[k+1] = phi x[k] + sum_i gammas[i]
    u[k-i]`` (``gammas[0]`` for the command of the coming period, the others
    for the commands still inside the delay), with measurement ``y[k] =
    output @ x[k]``. The controller's input ``measured_input`` is ``y`` and its
    output is ``u``; its other inputs are set to zero.

    Parameters
    ----------
    phi : ndarray, shape (n, n)
        Plant transition over one control period.
    gammas : sequence of ndarray, shape (n,)
        Input maps of ``u[k], u[k-1], ...`` (one column each).
    output : ndarray, shape (n,)
        Measurement row.
    controller : DiscreteLTI
        One-output controller.
    measured_input : int
        Index of the controller input that receives ``y``.

    Returns
    -------
    ndarray of complex
        Eigenvalues of the closed-loop map (stable when all ``|z| < 1``).
    """
    n = phi.shape[0]
    hist = len(gammas) - 1
    nc = controller.n_states
    size = n + hist + nc
    # Augmented state [x, u[k-1], ..., u[k-hist], xc].
    M = np.zeros((size, size))
    c_row = controller.c[0]
    d_y = controller.d[0, measured_input]
    b_y = controller.b[:, measured_input]
    # u[k] = c xc + d_y y = c xc + d_y output @ x
    u_row = np.zeros(size)
    u_row[:n] = d_y * output
    u_row[n + hist :] = c_row
    M[:n, :n] = phi
    M[:n] += np.outer(gammas[0], u_row)
    for i in range(1, hist + 1):
        M[:n, n + i - 1] += gammas[i]
    if hist:
        M[n, :] = u_row
        for i in range(1, hist):
            M[n + i, n + i - 1] = 1.0
    M[n + hist :, :n] = np.outer(b_y, output)
    M[n + hist :, n + hist :] = controller.a
    return np.linalg.eigvals(M)
