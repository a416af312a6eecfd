"""Per-env linear maps applied to a batch, with results that do not depend on the batch.

The simulators of :mod:`irs_gym.dynamics` advance every env with one affine
map per control period, written in row form: each env's row ``z`` (state,
held commands) becomes ``z @ W`` with ``W`` the map of that env's car and
speed. :class:`RowMaps` applies those maps to a batch so that an env gets the
same bits whether it runs alone or in a batch of any size and composition
(the envs' own bit-equality guarantee rests on this):

- every product is a BLAS matrix-matrix product (``gemm``) over an even
  number of rows: a single env carries one spare row, because a one-row
  product would go to the matrix-vector kernel (``gemv``), whose rounding
  differs, and so does any odd batch, because OpenBLAS's kernels round the
  last row of an odd block differently from the rows of a pair;
- when all envs share one map (one car, one speed: the common case) the
  batch is one ``gemm`` over all rows; otherwise each env's row is
  multiplied by its own map in a two-row ``gemm`` of its own.

A ``gemm`` kernel computes each output element from its own row and column
only (a fused multiply-add chain over the inner dimension), so the two ways
give the same bits. That is how OpenBLAS's x86-64 kernels work, not a BLAS
guarantee, so :func:`shared_product_is_exact` checks it once per shape on
random data; where it fails, every env takes its own two-row product
(slower, and the same bits by construction).
"""

from __future__ import annotations

import functools

import numpy as np
from numpy.typing import NDArray

__all__ = ["RowMaps", "shared_product_is_exact"]


@functools.cache
def shared_product_is_exact(rows: int, k: int, r: int) -> bool:
    """Whether one ``gemm`` over ``rows`` rows equals per-row two-row products, to the bit.

    Parameters
    ----------
    rows : int
        Batch rows (>= 2).
    k, r : int
        Inner and output dimensions of the map.

    Returns
    -------
    bool
        True when every row of ``Z @ W`` equals the first row of
        ``[z_i; 0] @ W`` for random ``Z`` and ``W`` (rows strided as the
        simulators lay them out).
    """
    rng = np.random.default_rng(12345)
    w = rng.standard_normal((k, r))
    buffer = rng.standard_normal((rows, k + 3))
    z = buffer[:, :k]  # strided rows, as the simulators pass them
    shared = np.matmul(z, w)
    pairs = np.zeros((rows, 2, k))
    pairs[:, 0] = z
    single = np.matmul(pairs, np.broadcast_to(w, (rows, k, r)))[:, 0]
    return bool(np.array_equal(shared, single))


class RowMaps:
    """Per-env maps ``W_i`` of shape ``(k, r)`` applied to rows ``z_i`` of a batch.

    Parameters
    ----------
    n_envs : int
        Number of envs.
    k, r : int
        Row length in and out.

    Attributes
    ----------
    rows : int
        Rows of the arrays :meth:`apply` takes and returns: ``n_envs`` rounded
        up to an even number (an odd batch, a single env included, has one
        spare row, see the module docs).
    """

    def __init__(self, n_envs: int, k: int, r: int) -> None:
        self.n_envs = n_envs
        self.k = k
        self.r = r
        self.rows = n_envs + n_envs % 2
        self._maps: list[NDArray[np.float64] | None] = [None] * n_envs
        self._stack: NDArray[np.float64] | None = None  # (n, k, r) when maps differ
        self._stale: set[int] = set(range(n_envs))  # stack rows to refresh
        self._shared: NDArray[np.float64] | None = None
        self._dirty = True
        self._pairs: NDArray[np.float64] | None = None

    def set(self, i: int, w: NDArray[np.float64]) -> None:
        """Give env ``i`` the map ``w`` (kept by reference: never modify it afterwards)."""
        if self._maps[i] is not w:
            self._maps[i] = w
            self._stale.add(i)
            self._dirty = True

    @property
    def shared(self) -> NDArray[np.float64] | None:
        """The one map every env has, or None when they differ."""
        if self._dirty:
            first = self._maps[0]
            self._shared = first if all(w is first for w in self._maps) else None
            self._dirty = False
        return self._shared

    def apply(self, z: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return ``z_i @ W_i`` for every row.

        Parameters
        ----------
        z : ndarray, shape (rows, k)
            One row per env (then the spare row of an odd batch); rows may
            be strided.

        Returns
        -------
        ndarray, shape (rows, r)
            A new array, or a view of one (rows strided).
        """
        w = self.shared
        if w is not None and (
            self.n_envs == 1 or shared_product_is_exact(self.rows, self.k, self.r)
        ):
            return np.matmul(z, w)
        n = self.n_envs
        if self._pairs is None:
            self._pairs = np.zeros((n, 2, self.k))
        if self._stack is None:
            self._stack = np.empty((n, self.k, self.r))
            self._stale = set(range(n))
        if self._stale:
            for i in self._stale:
                self._stack[i] = self._maps[i]
            self._stale = set()
        pairs = self._pairs
        pairs[:, 0] = z[:n]
        return np.matmul(pairs, self._stack)[:, 0]
