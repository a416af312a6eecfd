"""Episode signals from a counter-based random stream, evaluated inside the compiled period.

A driver's front command, a treadmill target path and the sensor noise are
functions of ``(key, episode, step)``: nothing is drawn or precomputed at a
reset but a few numbers per env, and the compiled step evaluates the signals
of the step it is at.

The stream
----------
:func:`bits` hashes ``(key, episode, stream, index)`` to 64 random bits with
SplitMix64's finalizer (Steele, Lea and Flood, "Fast splittable pseudorandom
number generators", OOPSLA 2014) applied three times; :func:`uniform` maps
them to ``[0, 1)`` and :func:`normal` pairs two uniforms in Box-Muller's
transform. ``key`` is the env's (drawn once from its generator, see
:class:`~irs_gym.envs.core.YawTrackingCore`), ``episode`` counts the env's
resets since, ``stream`` names what is drawn (the ``STREAM_*`` constants:
each quantity has its own, so adding noise does not change a driver's
draws) and ``index`` is the step, or the number of the drawn parameter.

Drivers
-------
:func:`driver_program` turns a :class:`~irs_gym.envs.driver_base.Driver` into
a float row (its *spec*): a fixed driver's row is its parameters, a
randomized driver's (``"multisine"``, ``"random"``) its ranges, drawn into a
per-env parameter row at each reset by :func:`draw_drivers`.
:func:`open_loop_fronts` evaluates the rows at the envs' steps. The random step
sequence and the treadmill's random lane path draw their segments from the
stream as the episode reaches them (a cursor per env), so they have no
length limit and cost nothing at reset. A driver class the compiled code
does not know (a user's) is evaluated by its own
:meth:`~irs_gym.envs.driver_base.OpenLoopDriver.command` into a table: once
for a fixed driver, at each reset for a randomized one (its generator then
seeded from the stream).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numba
import numpy as np
from numpy.typing import NDArray

from irs_gym.envs.driver_base import Driver, OpenLoopDriver

__all__ = [
    "STREAM_CAR",
    "STREAM_NOISE",
    "STREAM_SPEED",
    "DriverProgram",
    "Streams",
    "UniformStream",
    "bits",
    "draw_drivers",
    "driver_program",
    "lane_paths",
    "normal",
    "open_loop_fronts",
    "path_program",
    "path_samples",
    "start_episodes",
    "uniform",
    "uniforms",
]

# ------------------------------------------------------------------ the stream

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


@numba.njit("uint64(uint64)", cache=True)
def _mix(x: np.uint64) -> np.uint64:
    # SplitMix64: the golden-ratio increment and the finalizer.
    z = x + _GOLDEN
    z = (z ^ (z >> _S30)) * _M1
    z = (z ^ (z >> _S27)) * _M2
    return z ^ (z >> _S31)


@numba.njit("uint64(uint64, int64, int64, int64)", cache=True)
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


@numba.njit("float64(uint64, int64, int64, int64)", cache=True)
def uniform(key: np.uint64, episode: int, stream: int, index: int) -> float:
    """Return a uniform draw in ``[0, 1)`` of ``(key, episode, stream, index)`` (53 bits)."""
    return float(bits(key, episode, stream, index) >> _S11) * _UNIT


@numba.njit("float64(uint64, int64, int64, int64)", cache=True)
def normal(key: np.uint64, episode: int, stream: int, index: int) -> float:
    """Return a standard normal draw of ``(key, episode, stream, index)`` (Box-Muller)."""
    u1 = uniform(key, episode, stream, 2 * index)
    u2 = uniform(key, episode, stream, 2 * index + 1)
    return math.sqrt(-2.0 * math.log(1.0 - u1)) * math.cos(2.0 * math.pi * u2)


@numba.njit(cache=True)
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


# ------------------------------------------------------------------ drivers

# Parameter rows: row[0] the kind, then its fields.
SINE, STEP, CHIRP, LANE_CHANGE, SUM_OF_SINES, STEP_SEQUENCE, RANDOM_STEPS, TABLE = range(8)
# Specs: spec[0] how the per-env row is made at reset, then the row or the ranges.
FIXED, DRAW_MULTISINE, DRAW_RANDOM, DRAW_TABLE = range(4)
# Cursor columns: the driver's segment and its end, the path's changes and the next one's time.
CURSOR_SEGMENT, CURSOR_END, CURSOR_CHANGES, CURSOR_NEXT = range(4)
CURSOR_COLUMNS = 4
_RANDOM_KINDS = ("multisine", "steps", "sine", "chirp")
_TWO_PI = 2.0 * math.pi


class Streams(NamedTuple):
    """The per-env random-stream state and the driver's and path's programs (a record).

    Attributes
    ----------
    keys : ndarray of uint64, shape (n_envs,)
        Each env's key.
    episodes : ndarray of int64, shape (n_envs,)
        Each env's episode number.
    spec : ndarray, shape (width,)
        The driver's program (:func:`driver_program`).
    params : ndarray, shape (n_envs, width)
        Each env's parameter row of the episode.
    cursor : ndarray, shape (n_envs, CURSOR_COLUMNS)
        Where each env's segmented signals are.
    path : ndarray, shape (7,)
        The treadmill path's program (:func:`path_program`; zeros without one).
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


@dataclass(frozen=True)
class DriverProgram:
    """A driver compiled to a spec row (:func:`driver_program`).

    Attributes
    ----------
    spec : ndarray
        ``spec[0]`` is ``FIXED`` (the rest is the parameter row),
        ``DRAW_MULTISINE``, ``DRAW_RANDOM`` (ranges) or ``DRAW_TABLE``.
    width : int
        Width of a parameter row.
    driver : Driver or None
        The driver evaluated into a table (a class the compiled code does not know).
    """

    spec: NDArray[np.float64]
    width: int
    driver: Driver | None = None


def _row(*values: float) -> list[float]:
    return [float(v) for v in values]


def driver_program(driver: Driver) -> DriverProgram:
    """Compile a driver to its spec (see the module docs).

    Parameters
    ----------
    driver : Driver
        An open-loop driver (the drivers of :mod:`irs_gym.envs.drivers`, or
        any :class:`~irs_gym.envs.driver_base.Driver`: tabulated).

    Returns
    -------
    DriverProgram
    """
    from irs_gym.envs import drivers as d

    cls = type(driver)
    row: list[float] | None = None
    if cls is d.SineDriver:
        row = _row(SINE, driver.amplitude, driver.frequency, driver.phase, driver.start)
    elif cls is d.StepDriver:
        row = _row(STEP, driver.amplitude, driver.start)
    elif cls is d.ChirpDriver:
        row = _row(
            CHIRP, driver.amplitude, driver.start_frequency, driver.end_frequency,
            driver.duration, driver.start,
        )  # fmt: skip
    elif cls is d.LaneChangeDriver:
        row = _row(
            LANE_CHANGE, driver.amplitude, driver.duration, driver.start, driver.double,
            driver.hold,
        )  # fmt: skip
    elif cls is d.SumOfSinesDriver:
        row = _row(SUM_OF_SINES, len(driver.amplitudes), *driver.amplitudes)
        row += _row(*driver.frequencies, *driver.phases)
    elif cls is d.StepSequenceDriver:
        row = _row(STEP_SEQUENCE, len(driver.times), *driver.times, *driver.levels)
    if row is not None:
        spec = np.array([FIXED, *row])
        return DriverProgram(spec, spec.size - 1)
    if cls is d.MultisineDriver:
        n = driver.n_sines
        spec = np.array(_row(DRAW_MULTISINE, n, *driver.amplitude, *driver.frequency))
        return DriverProgram(spec, max(2 + 3 * n, 8))
    if cls is d.RandomDriver:
        kinds = [_RANDOM_KINDS.index(k) for k in driver.kinds]
        ranges = (*driver.amplitude, *driver.frequency, *driver.hold, *driver.sweep)
        spec = np.array(_row(DRAW_RANDOM, *ranges, len(kinds), *kinds))
        return DriverProgram(spec, 2 + 3 * 4)
    return DriverProgram(np.array([float(DRAW_TABLE)]), 1, driver)


@numba.njit("float64(float64, float64, float64)", cache=True)
def _log_uniform(u: float, low: float, high: float) -> float:
    return math.exp(math.log(low) + (math.log(high) - math.log(low)) * u)


@numba.njit(cache=True)
def _draw_sum_of_sines(
    key: np.uint64,
    ep: int,
    n: int,
    a_lo: float,
    a_hi: float,
    f_lo: float,
    f_hi: float,
    row: NDArray,
) -> None:
    # A random sum of sines: total amplitude uniform, Dirichlet(1) weights,
    # log-uniform frequencies, uniform phases.
    total = a_lo + (a_hi - a_lo) * uniform(key, ep, STREAM_DRIVER, 1)
    weight_sum = 0.0
    for i in range(n):
        w = -math.log(1.0 - uniform(key, ep, STREAM_DRIVER, 2 + i))
        row[2 + i] = w
        weight_sum += w
    row[0], row[1] = SUM_OF_SINES, n
    for i in range(n):
        row[2 + i] = total * row[2 + i] / weight_sum
        row[2 + n + i] = _log_uniform(uniform(key, ep, STREAM_DRIVER, 2 + n + i), f_lo, f_hi)
        row[2 + 2 * n + i] = _TWO_PI * uniform(key, ep, STREAM_DRIVER, 2 + 2 * n + i)


@numba.njit(cache=True)
def _draw_driver(key: np.uint64, ep: int, spec: NDArray, row: NDArray) -> None:
    # One env's parameter row of the episode from the spec (draw 0 picks a kind).
    how = int(spec[0])
    if how == DRAW_MULTISINE:
        _draw_sum_of_sines(key, ep, int(spec[1]), spec[2], spec[3], spec[4], spec[5], row)
        return
    a_lo, a_hi, f_lo, f_hi = spec[1], spec[2], spec[3], spec[4]
    n_kinds = int(spec[9])
    pick = min(int(uniform(key, ep, STREAM_DRIVER, 0) * n_kinds), n_kinds - 1)
    kind = int(spec[10 + pick])
    if kind == 0:
        _draw_sum_of_sines(key, ep, 4, a_lo, a_hi, f_lo, f_hi, row)
    elif kind == 1:
        row[0], row[1], row[2], row[3] = RANDOM_STEPS, spec[5], spec[6], a_hi
    elif kind == 2:
        row[0] = SINE
        row[1] = a_lo + (a_hi - a_lo) * uniform(key, ep, STREAM_DRIVER, 1)
        row[2] = _log_uniform(uniform(key, ep, STREAM_DRIVER, 2), f_lo, f_hi)
        row[3] = _TWO_PI * uniform(key, ep, STREAM_DRIVER, 3)
        row[4] = 0.0
    else:
        row[0] = CHIRP
        row[1] = a_lo + (a_hi - a_lo) * uniform(key, ep, STREAM_DRIVER, 1)
        row[2] = f_lo
        row[3] = max(_log_uniform(uniform(key, ep, STREAM_DRIVER, 2), f_lo, f_hi), f_lo)
        row[4] = spec[7] + (spec[8] - spec[7]) * uniform(key, ep, STREAM_DRIVER, 3)
        row[5] = 0.0


@numba.njit(cache=True)
def start_episodes(rows: NDArray, streams: Streams) -> None:
    """Start the listed envs' signals: reset their cursors to the episode start.

    Parameters
    ----------
    rows : ndarray of int64
        The envs that reset.
    streams : Streams
        The record; ``cursor`` of ``rows`` is written.
    """
    c, first_change = streams.cursor, streams.path[1]
    for i in range(rows.shape[0]):
        e = rows[i]
        c[e, CURSOR_SEGMENT] = -1.0
        c[e, CURSOR_END] = 0.0
        c[e, CURSOR_CHANGES] = 0.0
        c[e, CURSOR_NEXT] = first_change


@numba.njit(cache=True)
def draw_drivers(rows: NDArray, streams: Streams) -> None:
    """Draw the listed envs' driver parameters of the episode (a randomized driver's spec).

    Compiled only for envs whose driver is randomized (``"multisine"``,
    ``"random"``); their ``episodes`` must be set.

    Parameters
    ----------
    rows : ndarray of int64
        The envs that reset.
    streams : Streams
        The record; ``params`` of ``rows`` is written.
    """
    for i in range(rows.shape[0]):
        e = rows[i]
        _draw_driver(streams.keys[e], streams.episodes[e], streams.spec, streams.params[e])


@numba.njit(cache=True)
def open_loop_fronts(
    rows: NDArray, steps: NDArray, dt: float, streams: Streams, out: NDArray, column: int
) -> None:
    """Write the listed envs' open-loop driver commands at their steps into ``out[:, column]``.

    The command of env ``e`` at control step ``k = steps[e]``, time ``t = k
    dt``, before the command limit [V]. Steps of an episode are evaluated in
    order (the step sequences' cursors move on). The envs' evaluation is
    written out in the one loop (a compiled helper called per env with the
    record would update the reference counts of its arrays per env).

    Parameters
    ----------
    rows : ndarray of int64
        The envs.
    steps : ndarray of int64, shape (n_envs,)
        Their control steps.
    dt : float
        Control period [s].
    streams : Streams
        The record (``cursor`` moves on).
    out : ndarray, shape (n_envs, columns)
        Written at ``column``.
    column : int
        The column of ``out``.
    """
    p, c, table = streams.params, streams.cursor, streams.table
    for i in range(rows.shape[0]):
        e = rows[i]
        step = steps[e]
        t = step * dt
        kind = int(p[e, 0])
        value = 0.0
        if kind == SINE:
            tau = t - p[e, 4]
            if tau >= 0.0:
                value = p[e, 1] * math.sin(_TWO_PI * p[e, 2] * tau + p[e, 3])
        elif kind == STEP:
            value = p[e, 1] if t >= p[e, 2] else 0.0
        elif kind == CHIRP:
            d = p[e, 4]
            tau = t - p[e, 5]
            if tau >= 0.0:
                inside = min(tau, d)
                cycles = p[e, 2] * inside + 0.5 * (p[e, 3] - p[e, 2]) / d * inside * inside
                cycles = cycles + p[e, 3] * max(tau - d, 0.0)
                value = p[e, 1] * math.sin(_TWO_PI * cycles)
        elif kind == LANE_CHANGE:
            d = p[e, 2]
            tau = t - p[e, 3]
            if 0.0 <= tau < d:
                value = p[e, 1] * math.sin(_TWO_PI * tau / d)
            if p[e, 4] != 0.0:
                tau2 = tau - d - p[e, 5]
                if 0.0 <= tau2 < d:
                    value = value - p[e, 1] * math.sin(_TWO_PI * tau2 / d)
        elif kind == SUM_OF_SINES:
            n = int(p[e, 1])
            for j in range(n):
                value += p[e, 2 + j] * math.sin(_TWO_PI * p[e, 2 + n + j] * t + p[e, 2 + 2 * n + j])
        elif kind == STEP_SEQUENCE:
            n = int(p[e, 1])
            j = max(int(c[e, CURSOR_SEGMENT]), 0)
            while j < n and p[e, 2 + j] <= t:
                j += 1
            c[e, CURSOR_SEGMENT] = j
            value = p[e, 2 + n + j - 1] if j > 0 else 0.0
        elif kind == RANDOM_STEPS:
            key, ep = streams.keys[e], streams.episodes[e]
            j, end = int(c[e, CURSOR_SEGMENT]), c[e, CURSOR_END]
            while t >= end:
                j += 1
                end += p[e, 1] + (p[e, 2] - p[e, 1]) * uniform(key, ep, STREAM_HOLD, j)
            c[e, CURSOR_SEGMENT], c[e, CURSOR_END] = j, end
            value = p[e, 3] * (2.0 * uniform(key, ep, STREAM_LEVEL, j) - 1.0)
        else:
            row = e if table.shape[0] > 1 else 0
            value = table[row, min(step, table.shape[1] - 1)]
        out[e, column] = value


# ------------------------------------------------------------------ paths


def path_program(path: Any) -> NDArray[np.float64]:
    """Compile a treadmill target path to its row.

    ``[random, first change time, gap low, gap high, duration low, duration
    high, offset]``: :class:`~irs_gym.envs.lateral_driver.LaneChangePath`
    fixed, :class:`~irs_gym.envs.lateral_driver.RandomLanePath` drawn.

    Parameters
    ----------
    path : LaneChangePath or RandomLanePath
        The path.

    Returns
    -------
    ndarray, shape (7,)
    """
    from irs_gym.envs.lateral_driver import LaneChangePath, RandomLanePath

    if isinstance(path, LaneChangePath):
        p = path
        return np.array(
            [0.0, p.start, p.interval, p.interval, p.transition, p.transition, p.offset]
        )
    if isinstance(path, RandomLanePath):
        p = path
        return np.array([1.0, 1.0, *p.interval, *p.transition, p.max_offset])
    from irs_gym.validation import ParameterError

    raise ParameterError(f"path must be a LaneChangePath or a RandomLanePath, got {path!r}")


@numba.njit(cache=True)
def _path_level(random: bool, offset: float, key: np.uint64, ep: int, i: int) -> float:
    # The target of change i (0 before the first).
    if i < 0:
        return 0.0
    if not random:
        return offset if i % 2 == 0 else -offset
    return offset * (2.0 * uniform(key, ep, STREAM_PATH_LEVEL, i) - 1.0)


@numba.njit(cache=True)
def _path_gap(low: float, high: float, key: np.uint64, ep: int, i: int) -> float:
    # The time from change i to change i + 1 of a random path.
    return low + (high - low) * uniform(key, ep, STREAM_PATH_GAP, i)


@numba.njit(cache=True)
def _path_time(random: bool, low: float, high: float, key: np.uint64, ep: int, i: int) -> float:
    # The duration of change i.
    if not random:
        return low
    return low + (high - low) * uniform(key, ep, STREAM_PATH_TIME, i)


@numba.njit(cache=True)
def lane_paths(rows: NDArray, steps: NDArray, dt: float, streams: Streams, out: NDArray) -> None:
    """Write the listed envs' target lateral position, rate and acceleration at their steps.

    Raised-cosine changes between the path's levels (the
    :class:`~irs_gym.envs.lateral_driver.Path` laws); change ``i`` starts at
    ``t_i`` (a fixed path: ``start + i interval``; a random one: 1 s plus the
    drawn gaps) and lasts ``d_i``. An env's steps are evaluated in order (its
    cursor moves on); its time is ``steps[e] dt``.

    Parameters
    ----------
    rows : ndarray of int64
        The envs.
    steps : ndarray of int64, shape (n_envs,)
        Their control steps.
    dt : float
        Control period [s].
    streams : Streams
        The record (``path``, ``cursor``).
    out : ndarray, shape (n_envs, 3)
        Written: target [m], rate [m/s], acceleration [m/s^2].
    """
    path, c = streams.path, streams.cursor
    random, first, gap_lo, gap_hi = path[0] != 0.0, path[1], path[2], path[3]
    d_lo, d_hi, offset = path[4], path[5], path[6]
    for r in range(rows.shape[0]):
        e = rows[r]
        t = steps[e] * dt
        key, ep = streams.keys[e], streams.episodes[e]
        m, t_next = int(c[e, CURSOR_CHANGES]), c[e, CURSOR_NEXT]
        while t > t_next:  # change m has started
            m += 1
            if random:
                t_next = t_next + _path_gap(gap_lo, gap_hi, key, ep, m - 1)
            else:
                t_next = first + m * gap_lo
        c[e, CURSOR_CHANGES], c[e, CURSOR_NEXT] = m, t_next
        y = _path_level(random, offset, key, ep, m - 1)
        rate = accel = 0.0
        i = m - 1
        t_i = 0.0
        if i >= 0:
            t_i = t_next - _path_gap(gap_lo, gap_hi, key, ep, i) if random else first + i * gap_lo
        while i >= 0 and t - t_i < d_hi:
            d = _path_time(random, d_lo, d_hi, key, ep, i)
            s = (t - t_i) / d
            if s < 1.0:
                step = _path_level(random, offset, key, ep, i)
                step -= _path_level(random, offset, key, ep, i - 1)
                w = math.pi / d
                y += step * (0.5 * (1.0 - math.cos(math.pi * s)) - 1.0)
                rate += step * 0.5 * w * math.sin(math.pi * s)
                accel += step * 0.5 * w * w * math.cos(math.pi * s)
            i -= 1
            if i >= 0:
                t_i = t_i - _path_gap(gap_lo, gap_hi, key, ep, i) if random else first + i * gap_lo
        out[e, 0], out[e, 1], out[e, 2] = y, rate, accel


def table_commands(driver: Driver, rng: np.random.Generator | None, steps: int, dt: float) -> Any:
    """Evaluate a user driver's episode by control step: ``command(k dt)``, ``k < steps``.

    Parameters
    ----------
    driver : Driver
        The driver (randomized ones draw their episode from ``rng``).
    rng : numpy.random.Generator or None
        The episode's generator.
    steps : int
        Control steps.
    dt : float
        Control period [s].

    Returns
    -------
    ndarray, shape (steps,)
    """
    episode = driver.episode(rng) if driver.randomized else driver
    if not isinstance(episode, OpenLoopDriver):
        from irs_gym.validation import ParameterError

        raise ParameterError(f"driver {driver!r} is not open loop; it cannot drive this env")
    return np.asarray(episode.command(np.arange(steps) * dt), dtype=float)


def path_samples(streams: Streams, e: int, steps: NDArray[np.int64], dt: float) -> NDArray:
    """Return env ``e``'s target path at increasing control ``steps`` (for plots).

    Evaluated on a fresh cursor from the episode start, so the env's own
    cursor is untouched.

    Parameters
    ----------
    streams : Streams
        The record.
    e : int
        The env.
    steps : ndarray of int, shape (m,)
        Control steps, increasing.
    dt : float
        Control period [s].

    Returns
    -------
    ndarray, shape (m, 3)
        Target [m], rate [m/s], acceleration [m/s^2].
    """
    n = e + 1
    local = streams._replace(cursor=np.zeros((n, CURSOR_COLUMNS)))
    local.cursor[e, CURSOR_NEXT] = streams.path[1]
    rows, at, out = np.array([e], np.int64), np.zeros(n, np.int64), np.zeros((n, 3))
    values = np.empty((len(steps), 3))
    for j, k in enumerate(np.asarray(steps, np.int64).tolist()):
        at[e] = k
        lane_paths(rows, at, float(dt), local, out)
        values[j] = out[e]
    return values
