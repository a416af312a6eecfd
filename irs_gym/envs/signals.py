"""Per-episode signals of the envs, precomputed in blocks and read by control step.

A driver's command, a treadmill target path and the unit sensor noise are
functions of the episode's control step, drawn at reset. :class:`EpisodeSignals`
holds them for ``n_envs`` episodes as an array ``values[step - start, env,
channel]``: at reset each env computes its first block, and an env that runs
past its block computes the next one (only episodes longer than a block do).
The compiled step reads ``values`` by index; steps are the leading axis, so
the envs of one step, read together, lie together in memory.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

__all__ = ["MAX_BLOCK", "EpisodeSignals", "SignalSource"]

SignalSource = Callable[[int, int], NDArray[np.float64]]
"""``source(start, count) -> (count, channels)``: an episode's signals at control
steps ``start .. start + count - 1``; blocks are requested in order."""

MAX_BLOCK = 2048
"""Most control steps of a block (longer episodes refill)."""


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
        self._sources: list[SignalSource | None] = [None] * n_envs

    def reset(self, i: int, source: SignalSource) -> None:
        """Start env ``i``'s episode with the signals of ``source`` (first block computed)."""
        self._sources[i] = source
        self.start[i] = 0
        self.values[:, i] = source(0, self.block)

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
