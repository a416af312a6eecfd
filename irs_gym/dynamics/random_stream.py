"""Counter-based random streams: the random numbers of the envs' episodes, compiled.

:func:`bits` hashes ``(key, episode, stream, index)`` to 64 random bits with
SplitMix64's finalizer (Steele, Lea and Flood, "Fast splittable pseudorandom
number generators", OOPSLA 2014) applied three times; :func:`uniform` maps
them to ``[0, 1)`` and :func:`normal` pairs two uniforms in Box-Muller's
transform. ``key`` is an env's, ``episode`` counts its episodes, ``stream``
names what is drawn (the ``STREAM_*`` constants: each quantity has its own)
and ``index`` is the step, or the number of the drawn parameter. A draw needs
no state: any step's number is computed where it is needed.

:class:`Streams` is the per-env record the env kernels take: the keys and
episode numbers, the driver's and the target path's programs and where each
env's segmented signals are (:data:`CURSOR`). The drivers are compiled in
:mod:`irs_gym.envs.signals`, the treadmill's paths in
:mod:`irs_gym.envs.lateral_driver`.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from irs_gym.dynamics.compiled import jit
from irs_gym.dynamics.layout import columns

__all__ = [
    "CURSOR",
    "STREAM_CAR",
    "STREAM_NOISE",
    "STREAM_SPEED",
    "Streams",
    "UniformStream",
    "bits",
    "normal",
    "uniform",
    "uniforms",
]

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_S30, _S27, _S31, _S56, _S11 = (np.uint64(s) for s in (30, 27, 31, 56, 11))
_UNIT = 2.0**-53

# Streams: one per drawn quantity.
STREAM_NOISE = 1  # unit sensor noise, index: control step
STREAM_SPEED = 2  # the episode's speed, index 0
STREAM_CAR = 3  # the as-built car's draws, index: draw number
STREAM_DRIVER = 4  # a randomized driver's parameters, index: draw number
STREAM_LEVEL = 5  # random step sequence: level of segment j
STREAM_HOLD = 6  # random step sequence: duration of segment j
STREAM_PATH_GAP = 7  # random lane path: time from change i to change i + 1
STREAM_PATH_LEVEL = 8  # random lane path: target of change i
STREAM_PATH_TIME = 9  # random lane path: duration of change i
STREAM_TABLE = 10  # a user's randomized driver: the seed of its generator


# The stream's functions have one signature each (compiled once, not once per
# combination of integer types at their call sites).


@jit("uint64(uint64)")
def _mix(x: np.uint64) -> np.uint64:
    # SplitMix64: the golden-ratio increment and the finalizer.
    z = x + _GOLDEN
    z = (z ^ (z >> _S30)) * _M1
    z = (z ^ (z >> _S27)) * _M2
    return z ^ (z >> _S31)


@jit("uint64(uint64, int64, int64, int64)")
def bits(key: np.uint64, episode: int, stream: int, index: int) -> np.uint64:
    """Return 64 random bits of ``(key, episode, stream, index)`` (compiled).

    Parameters
    ----------
    key : numpy.uint64
        The env's key.
    episode : int
        The env's episode number (>= 0).
    stream : int
        What is drawn (``0 .. 255``).
    index : int
        The step or draw number (``0 .. 2**56 - 1``).

    Returns
    -------
    numpy.uint64
    """
    x = _mix(key ^ _mix(np.uint64(episode)))
    return _mix(x ^ (np.uint64(stream) << _S56) ^ np.uint64(index))


@jit("float64(uint64, int64, int64, int64)")
def uniform(key: np.uint64, episode: int, stream: int, index: int) -> float:
    """Return a uniform draw in ``[0, 1)`` of ``(key, episode, stream, index)`` (53 bits)."""
    return float(bits(key, episode, stream, index) >> _S11) * _UNIT


@jit("float64(uint64, int64, int64, int64)")
def normal(key: np.uint64, episode: int, stream: int, index: int) -> float:
    """Return a standard normal draw of ``(key, episode, stream, index)`` (Box-Muller)."""
    u1 = uniform(key, episode, stream, 2 * index)
    u2 = uniform(key, episode, stream, 2 * index + 1)
    return math.sqrt(-2.0 * math.log(1.0 - u1)) * math.cos(2.0 * math.pi * u2)


@jit()
def uniforms(
    keys: NDArray, episodes: NDArray, rows: NDArray, stream: int, first: int, out: NDArray
) -> None:
    """Write ``uniform(keys[e], episodes[e], stream, first + j)`` into ``out[i, j]``; e = rows[i].

    Parameters
    ----------
    keys, episodes : ndarray, shape (n_envs,)
        The envs' keys (uint64) and episode numbers (int64).
    rows : ndarray of int64, shape (m,)
        The envs to draw for.
    stream, first : int
        The stream and the first draw number.
    out : ndarray, shape (m, count)
        Written.
    """
    for i in range(rows.shape[0]):
        e = rows[i]
        for j in range(out.shape[1]):
            out[i, j] = uniform(keys[e], episodes[e], stream, first + j)


class UniformStream:
    """A generator-like view of one env's stream: ``uniform`` and ``random`` only.

    Counter-based: the ``n``-th value drawn is ``uniform(key, episode, stream,
    n)``. It serves :meth:`irs_gym.envs.randomization.Randomization.sample`
    (which draws uniforms) without a numpy generator per episode.

    Parameters
    ----------
    keys, episodes : ndarray, shape (n_envs,)
        The envs' keys and episode numbers.
    env : int
        The env.
    stream : int
        The stream (default ``STREAM_CAR``).
    """

    def __init__(self, keys: NDArray, episodes: NDArray, env: int, stream: int = STREAM_CAR):
        self._keys, self._episodes = keys, episodes
        self._row = np.array([env], np.int64)
        self._stream, self._drawn = stream, 0

    def uniform(self, low: float = 0.0, high: float = 1.0, size: int | None = None) -> Any:
        """Draw ``low + (high - low) * u``: a float, or an array of ``size``."""
        values = low + (high - low) * self.random(1 if size is None else size)
        return float(values[0]) if size is None else values

    def random(self, size: int | None = None) -> Any:
        """Draw uniforms in ``[0, 1)``: a float, or an array of ``size``."""
        count = 1 if size is None else int(size)
        out = np.empty((1, count))
        uniforms(self._keys, self._episodes, self._row, self._stream, self._drawn, out)
        self._drawn += count
        return float(out[0, 0]) if size is None else out[0]


# Cursor columns: the driver's segment and its end, the path's changes and the next one's time.
CURSOR = columns("Cursor", ("segment", "end", "changes", "next", "last_step", "level", "sines"))
"""Where an env's signals are: the step sequence's segment and its end [s], the path's
changes started and the next one's time [s], the last step the sines were evaluated at,
the random steps' level of their segment [V], then four columns per sine (``sin``,
``cos`` of its phase, of its phase step)."""
CURSOR_SEGMENT, CURSOR_END, CURSOR_CHANGES = CURSOR.segment, CURSOR.end, CURSOR.changes
CURSOR_NEXT, CURSOR_LAST, CURSOR_SINES = CURSOR.next, CURSOR.last_step, CURSOR.sines
CURSOR_LEVEL = CURSOR.level
CURSOR_COLUMNS = CURSOR_SINES
"""Cursor columns without sines (a driver's program adds four per sine)."""


class Streams(NamedTuple):
    """The per-env random-stream state and the driver's and path's programs (a record).

    Attributes
    ----------
    keys : ndarray of uint64, shape (n_envs,)
        Each env's key.
    episodes : ndarray of int64, shape (n_envs,)
        Each env's episode number.
    spec : ndarray, shape (width,)
        The driver's program (:func:`irs_gym.envs.signals.driver_program`).
    params : ndarray, shape (n_envs, width)
        Each env's parameter row of the episode.
    cursor : ndarray, shape (n_envs, columns)
        Where each env's segmented signals are (:data:`CURSOR`).
    path : ndarray, shape (7,)
        The treadmill path's program
        (:func:`irs_gym.envs.lateral_driver.path_program`; zeros without one).
    table : ndarray, shape (rows, steps)
        A user driver's commands by control step (one row shared, or one per
        env); shape (1, 1) when unused.
    """

    keys: NDArray[np.uint64]
    episodes: NDArray[np.int64]
    spec: NDArray[np.float64]
    params: NDArray[np.float64]
    cursor: NDArray[np.float64]
    path: NDArray[np.float64]
    table: NDArray[np.float64]
