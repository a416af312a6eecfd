"""Per-env parameter rows of the compiled simulators, cached per (vehicle, speed).

The compiled kernels read each env's parameters (its exact one-step maps,
limits, ...) from one row of a table; envs with the same car and speed share a
row. :class:`ParameterTable` keeps that table for one simulator: it assigns
rows to envs, builds the missing ones (many at once, by the simulator's
builder), and keeps the table small by compacting it to the rows in use when
it grows past a bound (domain randomization draws a new car per episode).
Built rows are also kept in a process-wide cache, so a repeated
(vehicle, speed) never recomputes its matrix exponential.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from irs_gym.dynamics.compiled import BindsKernels
from irs_gym.dynamics.layout import replace
from irs_gym.vehicles import Vehicle

__all__ = ["BatchedModel", "ParameterTable", "RowBuilder"]

RowBuilder = Callable[[Sequence[tuple[Vehicle, float]]], NDArray[np.float64]]
"""Builds the rows of many (vehicle, speed) pairs at once, shape (len(pairs), columns)."""

_CACHE_SIZE = 8192
"""Most rows kept in the process-wide cache (cleared when full)."""

_CACHE: dict[tuple[Hashable, Vehicle, float], NDArray[np.float64]] = {}


class ParameterTable:
    """The parameter rows of one batched simulator and which row each env uses.

    Parameters
    ----------
    n_envs : int
        Number of envs.
    columns : int
        Columns of a row.
    builder : callable
        ``builder(pairs) -> rows`` for a sequence of (vehicle, speed) pairs.
    key : hashable
        What besides the vehicle and speed the rows depend on (the chain or
        reference configuration, the period), for the process-wide cache.

    Attributes
    ----------
    rows : ndarray, shape (m, columns)
        The table; replaced (not resized in place) when it grows or compacts.
    env_rows : ndarray of int64, shape (n_envs,)
        Each env's row of ``rows``; one array for the table's life,
        updated in place.
    """

    def __init__(self, n_envs: int, columns: int, builder: RowBuilder, key: Hashable) -> None:
        self._builder = builder
        self._key = key
        self._columns = columns
        self._limit = 4 * n_envs + 256
        self.rows = np.zeros((max(8, min(n_envs, 64)), columns))
        self.env_rows = np.zeros(n_envs, np.int64)
        self._index: dict[tuple[Vehicle, float], int] = {}

    def assign(self, envs: Sequence[int], pairs: Sequence[tuple[Vehicle, float]]) -> None:
        """Give the listed envs the rows of their (vehicle, speed) pairs.

        Parameters
        ----------
        envs : sequence of int
            Env indices.
        pairs : sequence of (Vehicle, float)
            One (vehicle, speed [m/s]) per env.
        """
        if not envs:
            return
        pairs = [(vehicle, float(speed)) for vehicle, speed in pairs]
        missing = [p for p in dict.fromkeys(pairs) if p not in self._index]
        if len(self._index) + len(missing) > self._limit:
            self._compact(keep=set(pairs))
        if missing:
            self._add(missing)
        self.env_rows[list(envs)] = [self._index[p] for p in pairs]

    def _add(self, pairs: list[tuple[Vehicle, float]]) -> None:
        built = _cached_rows(self._builder, self._key, pairs)
        start = len(self._index)
        if start + len(pairs) > self.rows.shape[0]:
            grown = np.zeros((max(2 * self.rows.shape[0], start + len(pairs)), self._columns))
            grown[:start] = self.rows[:start]
            self.rows = grown
        self.rows[start : start + len(pairs)] = built
        for i, pair in enumerate(pairs, start):
            self._index[pair] = i

    def _compact(self, keep: set[tuple[Vehicle, float]]) -> None:
        # Only the rows some env uses (or is about to use) stay.
        used = set(self.env_rows.tolist())
        old = self.rows
        kept = [(p, i) for p, i in self._index.items() if i in used or p in keep]
        self.rows = np.zeros((max(8, 2 * len(kept)), self._columns))
        self._index = {}
        remap = np.zeros(old.shape[0], np.int64)
        for new, (pair, i) in enumerate(kept):
            self.rows[new] = old[i]
            self._index[pair] = new
            remap[i] = new
        self.env_rows[:] = remap[self.env_rows]


def _cached_rows(
    builder: RowBuilder, key: Hashable, pairs: list[tuple[Vehicle, float]]
) -> NDArray[np.float64]:
    # Rows of the pairs from the process-wide cache; the missing ones built together.
    keys = [(key, vehicle, speed) for vehicle, speed in pairs]
    missing = [k for k in keys if k not in _CACHE]
    if missing:
        if len(_CACHE) + len(missing) > _CACHE_SIZE:
            _CACHE.clear()
        built = builder([(vehicle, speed) for _, vehicle, speed in missing])
        for k, row in zip(missing, built, strict=True):
            _CACHE[k] = row
    return np.array([_CACHE[k] for k in keys])


class BatchedModel(BindsKernels):
    """The skeleton the batched simulators share: per-env vehicles and speeds, rows, arrays.

    :class:`~irs_gym.dynamics.plant.Plant` and
    :class:`~irs_gym.dynamics.reference.ReferenceModel` are both a batch of
    ``n_envs`` envs, each with a vehicle and a speed, whose parameter rows a
    :class:`ParameterTable` holds, and whose storage is one record of arrays
    (a named tuple with a ``table`` field) that their compiled period takes.
    This class keeps the three consistent: :meth:`set_speeds` and
    ``_load`` give the changed envs their rows and put a grown table into
    the record. Subclasses set ``n_envs``, ``_vehicles``, ``_speeds``
    (``nan`` at first), ``_table`` and ``arrays``.

    Attributes
    ----------
    arrays : NamedTuple of ndarray
        The model's storage as its compiled period takes it (updated in
        place; a new record when the table grows: read it again after
        :meth:`set_speeds` or a change of vehicles).
    """

    n_envs: int
    arrays: Any
    _vehicles: list[Vehicle]
    _speeds: NDArray[np.float64]
    _table: ParameterTable

    def _new_speeds(self, speeds: NDArray[np.float64]) -> NDArray[np.float64]:
        # The speeds the rows are built at (a subclass checks them or overrides them).
        return speeds

    def set_speeds(self, speeds: ArrayLike, mask: ArrayLike | None = None) -> None:
        """Set the forward speed of every env, or of the envs in ``mask`` [m/s].

        Parameters
        ----------
        speeds : float or array_like, shape (n_envs,)
            New speeds [m/s]. Envs whose speed is unchanged keep their rows.
        mask : array_like of bool, shape (n_envs,), optional
            Only these envs change.
        """
        new = self._new_speeds(np.broadcast_to(np.asarray(speeds, dtype=float), (self.n_envs,)))
        changed = new != self._speeds
        if mask is not None:
            changed &= np.asarray(mask, bool)
        if changed.any():
            self._speeds[changed] = new[changed]
            self._load(np.flatnonzero(changed).tolist())

    def _rows_moved(self) -> None:
        # Called after rows were assigned (a subclass forgets what it cached of them).
        return

    def _load(self, indices: list[int]) -> None:
        # Parameter rows of the listed envs from their vehicle and speed.
        pairs = [(self._vehicles[i], float(self._speeds[i])) for i in indices]
        self._table.assign(indices, pairs)
        self._rows_moved()
        if self._table.rows is not self.arrays.table:
            self.arrays = replace(self.arrays, table=self._table.rows)
