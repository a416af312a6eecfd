"""Per-episode signals of the envs, precomputed in blocks and read by control step.

A driver's command, a treadmill target path and the unit sensor noise are
functions of the episode's control step, drawn at reset. :class:`EpisodeSignals`
holds them for ``n_envs`` episodes as an array ``values[step - start, env,
channel]``: at reset each env computes its first block, and an env that runs
past its block computes the next one (only episodes longer than a block do).
The compiled step reads ``values`` by index; steps are the leading axis, so
the envs of one step, read together, lie together in memory.

The envs reset together (a vector env's autoreset resets every env whose
episode ended in the same step), so a reset computes the first blocks of all
of them at once: sources of one class evaluate together
(:meth:`SignalSource.batch`), and the blocks are written in one pass over
``values`` rather than one strided pass per env.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from irs_gym.envs import kernel
from irs_gym.envs.driver_base import OpenLoopDriver

__all__ = ["MAX_BLOCK", "EpisodeSignals", "OpenLoopSource", "SignalSource"]

MAX_BLOCK = 2048
"""Most control steps of a block (longer episodes refill)."""

_CHUNK = 32
"""Sources evaluated together at most: a batch's arrays stay in the cache (32
open-loop drivers at 1000 steps: 0.25 MB per array; 32 measured faster than 16
or 64)."""


class SignalSource:
    """An episode's signals: ``source(start, count) -> (count, channels)``.

    Blocks are requested in order, at control steps ``start .. start + count
    - 1``. Subclasses implement ``__call__``; :meth:`batch` writes the
    blocks of many sources of one class at once (the default calls each).
    """

    def __call__(self, start: int, count: int) -> NDArray[np.float64]:
        """Return the signals at control steps ``start .. start + count - 1``, (count, channels)."""
        raise NotImplementedError

    @classmethod
    def batch(cls, sources: Sequence[Any], start: int, count: int, out: NDArray) -> None:
        """Write the blocks of several sources of this class into ``out``.

        Parameters
        ----------
        sources : sequence of SignalSource
            Sources of this class.
        start, count : int
            The block's first control step and length.
        out : ndarray, shape (count, len(sources), channels)
            Written in full: ``out[:, j]`` is ``sources[j](start, count)``, to the bit.
        """
        for j, source in enumerate(sources):
            out[:, j] = source(start, count)


class OpenLoopSource(SignalSource):
    """An open-loop episode's signals: the driver's front command and the unit noise.

    (The command is saturated where it is read, as a driver stage's is.)

    Parameters
    ----------
    driver : OpenLoopDriver
        The episode's (fixed) driver.
    dt : float
        Control period [s].
    noise : numpy.random.Generator or None
        The episode's unit sensor noise (blocks continue the generator).
    channels : int
        Signal channels of the core.
    """

    def __init__(
        self, driver: OpenLoopDriver, dt: float, noise: np.random.Generator | None, channels: int
    ) -> None:
        self.driver, self.dt, self.noise, self.channels = driver, dt, noise, channels

    def __call__(self, start: int, count: int) -> NDArray[np.float64]:  # noqa: D102
        out = np.empty((count, 1, self.channels))
        self.batch([self], start, count, out)
        return out[:, 0]

    @classmethod
    def batch(cls, sources: Sequence[Any], start: int, count: int, out: NDArray) -> None:
        """Write the blocks of several open-loop sources, the drivers of one class together."""
        groups: dict[tuple[type, float], list[int]] = {}
        for j, source in enumerate(sources):
            groups.setdefault((type(source.driver), source.dt), []).append(j)
        for (driver_class, dt), group in groups.items():
            t = np.arange(start, start + count) * dt
            commands = driver_class.commands([sources[j].driver for j in group], t)
            if len(group) == len(sources):
                out[:, :, kernel.SIGNAL_FRONT] = commands
            else:
                out[:, group, kernel.SIGNAL_FRONT] = commands
        noisy = [j for j, source in enumerate(sources) if source.noise is not None]
        if len(noisy) < len(sources):
            out[:, :, kernel.SIGNAL_NOISE] = 0.0
        for j in noisy:
            out[:, j, kernel.SIGNAL_NOISE] = sources[j].noise.standard_normal(count)
        if out.shape[2] > kernel.SIGNAL_CHANNELS:
            out[:, :, kernel.SIGNAL_CHANNELS :] = 0.0


class EpisodeSignals:
    """Blocks of the episodes' precomputed signals.

    Parameters
    ----------
    n_envs : int
        Number of envs.
    horizon : int
        Control steps per episode; a block covers ``horizon + 2`` steps (the
        episode, its reset observation and the vector env's autoreset step),
        at most :data:`MAX_BLOCK`.
    channels : int
        Signals per step.

    Attributes
    ----------
    values : ndarray, shape (block, n_envs, channels)
        The current block of each env.
    start : ndarray of int64, shape (n_envs,)
        The control step of each env's first row in ``values``.
    """

    def __init__(self, n_envs: int, horizon: int, channels: int) -> None:
        self.block = min(horizon + 2, MAX_BLOCK)
        self.values = np.zeros((self.block, n_envs, channels))
        self.start = np.zeros(n_envs, np.int64)
        self._sources: list[Any] = [None] * n_envs

    def reset(self, envs: Sequence[int], sources: Sequence[Any]) -> None:
        """Start the listed envs' episodes with the signals of ``sources`` (first blocks computed).

        Parameters
        ----------
        envs : sequence of int
            Env indices, distinct.
        sources : sequence of SignalSource
            One per env (any ``(start, count) -> (count, channels)`` callable;
            :class:`SignalSource` subclasses evaluate a class at a time).
        """
        groups: dict[type, list[int]] = {}
        for j, (i, source) in enumerate(zip(envs, sources, strict=True)):
            self._sources[i] = source
            self.start[i] = 0
            groups.setdefault(type(source), []).append(j)
        for source_class, rows in groups.items():
            batch = source_class.batch if issubclass(source_class, SignalSource) else None
            for first in range(0, len(rows), _CHUNK):
                chunk = [envs[j] for j in rows[first : first + _CHUNK]]
                members = [sources[j] for j in rows[first : first + _CHUNK]]
                a, b = chunk[0], chunk[-1] + 1
                consecutive = b - a == len(chunk) and chunk == list(range(a, b))
                # (Consecutive envs, as an autoreset of every env gives: in place.)
                if consecutive:
                    out = self.values[:, a:b]
                else:
                    out = np.empty((self.block, len(chunk), self.values.shape[2]))
                (batch or SignalSource.batch)(members, 0, self.block, out)
                if not consecutive:
                    self.values[:, chunk] = out

    def refill(self, steps: NDArray[np.int64]) -> None:
        """Compute the next block of every env whose step ``steps[i] + 1`` lies past its block.

        Parameters
        ----------
        steps : ndarray of int64, shape (n_envs,)
            Each env's current control step.
        """
        for i in np.flatnonzero(steps + 1 - self.start >= self.block).tolist():
            source = self._sources[i]
            if source is None:
                raise RuntimeError(f"env {i} has no episode signals (reset it first)")
            self.start[i] = steps[i]
            self.values[:, i] = source(int(steps[i]), self.block)

    def needs_refill(self, steps: NDArray[np.int64]) -> bool:
        """Whether some env's next step lies past its block."""
        return bool(np.any(steps + 1 - self.start >= self.block))
