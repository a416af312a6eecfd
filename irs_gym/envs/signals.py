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
per-env parameter row at each reset by :func:`draw_drivers`. A sine's value at
step ``k`` is its exact value at its first step of the episode rotated ``k``
times by its phase step (two multiply-adds a step, no ``sin``): it differs from
``sin(2 pi f t + phase)`` by rounding, about ``k`` units in the last place.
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

from irs_gym.dynamics.layout import columns
from irs_gym.envs.driver_base import Driver, OpenLoopDriver

__all__ = [
    "PATH_ROW",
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
CURSOR = columns("Cursor", ("segment", "end", "changes", "next", "last_step", "sines"))
"""Where an env's signals are: the step sequence's segment and its end [s], the path's
changes started and the next one's time [s], the last step the sines were evaluated at,
then four columns per sine (``sin``, ``cos`` of its phase, of its phase step)."""
CURSOR_SEGMENT, CURSOR_END, CURSOR_CHANGES = CURSOR.segment, CURSOR.end, CURSOR.changes
CURSOR_NEXT, CURSOR_LAST, CURSOR_SINES = CURSOR.next, CURSOR.last_step, CURSOR.sines
CURSOR_COLUMNS = CURSOR_SINES
"""Cursor columns without sines (a driver's program adds four per sine)."""
_RANDOM_KINDS = ("multisine", "steps", "sine", "chirp")

# The columns of each kind's parameter row (column 0 is the kind) and of the specs.
SINE_ROW = columns("SineRow", ("kind", "amplitude", "frequency", "phase", "start"))
STEP_ROW = columns("StepRow", ("kind", "amplitude", "start"))
CHIRP_ROW = columns(
    "ChirpRow", ("kind", "amplitude", "start_frequency", "end_frequency", "duration", "start")
)
LANE_CHANGE_ROW = columns(
    "LaneChangeRow", ("kind", "amplitude", "duration", "start", "double", "hold")
)
SUM_OF_SINES_ROW = columns("SumOfSinesRow", ("kind", "count", "first"))
"""``count`` amplitudes from ``first``, then as many frequencies, then as many phases."""
STEP_SEQUENCE_ROW = columns("StepSequenceRow", ("kind", "count", "first"))
"""``count`` switch times from ``first``, then as many levels."""
RANDOM_STEPS_ROW = columns("RandomStepsRow", ("kind", "hold_low", "hold_high", "level"))
MULTISINE_SPEC = columns(
    "MultisineSpec",
    ("how", "count", "amplitude_low", "amplitude_high", "frequency_low", "frequency_high"),
)
RANDOM_SPEC = columns(
    "RandomSpec",
    (
        "how", "amplitude_low", "amplitude_high", "frequency_low", "frequency_high",
        "hold_low", "hold_high", "sweep_low", "sweep_high", "n_kinds", "kinds",
    ),
)  # fmt: skip
"""A random driver's spec: ``n_kinds`` kind numbers (of ``multisine, steps, sine, chirp``)
from ``kinds``."""
PATH_ROW = columns(
    "PathRow",
    ("random", "first_change", "gap_low", "gap_high", "duration_low", "duration_high", "offset"),
)
"""A target path's program (:func:`path_program`)."""


def _pack(layout: Any, **values: float) -> list[float]:
    # A row of a layout from its columns' values (every column named).
    row = [0.0] * len(layout)
    for name, value in values.items():
        row[getattr(layout, name)] = float(value)
    return row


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
    path : ndarray, shape (len(PATH_ROW),)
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
    sines : int
        Most sines of an episode (each has four cursor columns).
    """

    spec: NDArray[np.float64]
    width: int
    driver: Driver | None = None
    sines: int = 0

    @property
    def cursor_columns(self) -> int:
        """Columns of an env's cursor for this driver."""
        return CURSOR_SINES + 4 * self.sines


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
        row = _pack(
            SINE_ROW, kind=SINE, amplitude=driver.amplitude, frequency=driver.frequency,
            phase=driver.phase, start=driver.start,
        )  # fmt: skip
    elif cls is d.StepDriver:
        row = _pack(STEP_ROW, kind=STEP, amplitude=driver.amplitude, start=driver.start)
    elif cls is d.ChirpDriver:
        row = _pack(
            CHIRP_ROW, kind=CHIRP, amplitude=driver.amplitude,
            start_frequency=driver.start_frequency, end_frequency=driver.end_frequency,
            duration=driver.duration, start=driver.start,
        )  # fmt: skip
    elif cls is d.LaneChangeDriver:
        row = _pack(
            LANE_CHANGE_ROW, kind=LANE_CHANGE, amplitude=driver.amplitude,
            duration=driver.duration, start=driver.start, double=driver.double, hold=driver.hold,
        )  # fmt: skip
    elif cls is d.SumOfSinesDriver:
        row = _pack(SUM_OF_SINES_ROW, kind=SUM_OF_SINES, count=len(driver.amplitudes))[:-1]
        row += _row(*driver.amplitudes, *driver.frequencies, *driver.phases)
    elif cls is d.StepSequenceDriver:
        row = _pack(STEP_SEQUENCE_ROW, kind=STEP_SEQUENCE, count=len(driver.times))[:-1]
        row += _row(*driver.times, *driver.levels)
    if row is not None:
        spec = np.array([FIXED, *row])
        sines = {d.SineDriver: 1, d.SumOfSinesDriver: len(getattr(driver, "amplitudes", ()))}
        return DriverProgram(spec, spec.size - 1, sines=sines.get(cls, 0))
    if cls is d.MultisineDriver:
        n = driver.n_sines
        (a_lo, a_hi), (f_lo, f_hi) = driver.amplitude, driver.frequency
        spec = np.array(
            _pack(
                MULTISINE_SPEC,
                how=DRAW_MULTISINE,
                count=n,
                amplitude_low=a_lo,
                amplitude_high=a_hi,
                frequency_low=f_lo,
                frequency_high=f_hi,
            )
        )
        width = max(SUM_OF_SINES_ROW.first + 3 * n, len(CHIRP_ROW))
        return DriverProgram(spec, width, sines=n)
    if cls is d.RandomDriver:
        kinds = [_RANDOM_KINDS.index(k) for k in driver.kinds]
        (a_lo, a_hi), (f_lo, f_hi) = driver.amplitude, driver.frequency
        (h_lo, h_hi), (s_lo, s_hi) = driver.hold, driver.sweep
        spec = _pack(
            RANDOM_SPEC, how=DRAW_RANDOM, amplitude_low=a_lo, amplitude_high=a_hi,
            frequency_low=f_lo, frequency_high=f_hi, hold_low=h_lo, hold_high=h_hi,
            sweep_low=s_lo, sweep_high=s_hi, n_kinds=len(kinds),
        )[:-1]  # fmt: skip
        width = max(SUM_OF_SINES_ROW.first + 3 * 4, len(CHIRP_ROW))
        return DriverProgram(np.array(spec + _row(*kinds)), width, sines=4)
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
    first = SUM_OF_SINES_ROW.first
    total = a_lo + (a_hi - a_lo) * uniform(key, ep, STREAM_DRIVER, 1)
    weight_sum = 0.0
    for i in range(n):
        w = -math.log(1.0 - uniform(key, ep, STREAM_DRIVER, 2 + i))
        row[first + i] = w
        weight_sum += w
    row[SUM_OF_SINES_ROW.kind], row[SUM_OF_SINES_ROW.count] = SUM_OF_SINES, n
    for i in range(n):
        row[first + i] = total * row[first + i] / weight_sum
        u = uniform(key, ep, STREAM_DRIVER, 2 + n + i)
        row[first + n + i] = _log_uniform(u, f_lo, f_hi)
        row[first + 2 * n + i] = _TWO_PI * uniform(key, ep, STREAM_DRIVER, 2 + 2 * n + i)


@numba.njit(cache=True)
def _draw_driver(key: np.uint64, ep: int, spec: NDArray, row: NDArray) -> None:
    # One env's parameter row of the episode from the spec (draw 0 picks a kind).
    if int(spec[0]) == DRAW_MULTISINE:
        m = MULTISINE_SPEC
        _draw_sum_of_sines(
            key, ep, int(spec[m.count]), spec[m.amplitude_low], spec[m.amplitude_high],
            spec[m.frequency_low], spec[m.frequency_high], row,
        )  # fmt: skip
        return
    r = RANDOM_SPEC
    a_lo, a_hi = spec[r.amplitude_low], spec[r.amplitude_high]
    f_lo, f_hi = spec[r.frequency_low], spec[r.frequency_high]
    n_kinds = int(spec[r.n_kinds])
    pick = min(int(uniform(key, ep, STREAM_DRIVER, 0) * n_kinds), n_kinds - 1)
    kind = int(spec[r.kinds + pick])
    amplitude = a_lo + (a_hi - a_lo) * uniform(key, ep, STREAM_DRIVER, 1)
    if kind == 0:  # multisine
        _draw_sum_of_sines(key, ep, 4, a_lo, a_hi, f_lo, f_hi, row)
    elif kind == 1:  # steps
        q = RANDOM_STEPS_ROW
        row[q.kind], row[q.hold_low], row[q.hold_high] = (
            RANDOM_STEPS,
            spec[r.hold_low],
            spec[r.hold_high],
        )
        row[q.level] = a_hi
    elif kind == 2:  # sine
        q = SINE_ROW
        row[q.kind], row[q.amplitude] = SINE, amplitude
        row[q.frequency] = _log_uniform(uniform(key, ep, STREAM_DRIVER, 2), f_lo, f_hi)
        row[q.phase] = _TWO_PI * uniform(key, ep, STREAM_DRIVER, 3)
        row[q.start] = 0.0
    else:  # chirp
        q = CHIRP_ROW
        row[q.kind], row[q.amplitude], row[q.start_frequency] = CHIRP, amplitude, f_lo
        f_end = _log_uniform(uniform(key, ep, STREAM_DRIVER, 2), f_lo, f_hi)
        row[q.end_frequency] = max(f_end, f_lo)
        u = uniform(key, ep, STREAM_DRIVER, 3)
        row[q.duration] = spec[r.sweep_low] + (spec[r.sweep_high] - spec[r.sweep_low]) * u
        row[q.start] = 0.0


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
    c, first_change = streams.cursor, streams.path[PATH_ROW.first_change]
    for i in range(rows.shape[0]):
        e = rows[i]
        c[e, CURSOR_SEGMENT] = -1.0
        c[e, CURSOR_END] = 0.0
        c[e, CURSOR_CHANGES] = 0.0
        c[e, CURSOR_NEXT] = first_change
        c[e, CURSOR_LAST] = -1.0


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
            q = SINE_ROW
            tau = t - p[e, q.start]
            if tau >= 0.0:
                # sin(w tau + phase) by rotation from its first step (see the module docs).
                if c[e, CURSOR_LAST] < 0.0:
                    theta = _TWO_PI * p[e, q.frequency] * tau + p[e, q.phase]
                    delta = _TWO_PI * p[e, q.frequency] * dt
                    c[e, CURSOR_SINES], c[e, CURSOR_SINES + 1] = math.sin(theta), math.cos(theta)
                    c[e, CURSOR_SINES + 2] = math.sin(delta)
                    c[e, CURSOR_SINES + 3] = math.cos(delta)
                else:
                    sn, cs = c[e, CURSOR_SINES], c[e, CURSOR_SINES + 1]
                    sd, cd = c[e, CURSOR_SINES + 2], c[e, CURSOR_SINES + 3]
                    for _ in range(step - int(c[e, CURSOR_LAST])):
                        sn, cs = sn * cd + cs * sd, cs * cd - sn * sd
                    c[e, CURSOR_SINES], c[e, CURSOR_SINES + 1] = sn, cs
                c[e, CURSOR_LAST] = step
                value = p[e, q.amplitude] * c[e, CURSOR_SINES]
        elif kind == STEP:
            value = p[e, STEP_ROW.amplitude] if t >= p[e, STEP_ROW.start] else 0.0
        elif kind == CHIRP:
            q = CHIRP_ROW
            d, f0, f1 = p[e, q.duration], p[e, q.start_frequency], p[e, q.end_frequency]
            tau = t - p[e, q.start]
            if tau >= 0.0:
                inside = min(tau, d)
                cycles = f0 * inside + 0.5 * (f1 - f0) / d * inside * inside
                cycles = cycles + f1 * max(tau - d, 0.0)
                value = p[e, q.amplitude] * math.sin(_TWO_PI * cycles)
        elif kind == LANE_CHANGE:
            q = LANE_CHANGE_ROW
            d, a = p[e, q.duration], p[e, q.amplitude]
            tau = t - p[e, q.start]
            if 0.0 <= tau < d:
                value = a * math.sin(_TWO_PI * tau / d)
            if p[e, q.double] != 0.0:
                tau2 = tau - d - p[e, q.hold]
                if 0.0 <= tau2 < d:
                    value = value - a * math.sin(_TWO_PI * tau2 / d)
        elif kind == SUM_OF_SINES:
            n, f = int(p[e, SUM_OF_SINES_ROW.count]), SUM_OF_SINES_ROW.first
            first_step, moves = c[e, CURSOR_LAST] < 0.0, step - int(c[e, CURSOR_LAST])
            for j in range(n):
                b = CURSOR_SINES + 4 * j
                if first_step:
                    theta = _TWO_PI * p[e, f + n + j] * t + p[e, f + 2 * n + j]
                    delta = _TWO_PI * p[e, f + n + j] * dt
                    c[e, b], c[e, b + 1] = math.sin(theta), math.cos(theta)
                    c[e, b + 2], c[e, b + 3] = math.sin(delta), math.cos(delta)
                else:
                    sn, cs, sd, cd = c[e, b], c[e, b + 1], c[e, b + 2], c[e, b + 3]
                    for _ in range(moves):
                        sn, cs = sn * cd + cs * sd, cs * cd - sn * sd
                    c[e, b], c[e, b + 1] = sn, cs
                value += p[e, f + j] * c[e, b]
            c[e, CURSOR_LAST] = step
        elif kind == STEP_SEQUENCE:
            n, f = int(p[e, STEP_SEQUENCE_ROW.count]), STEP_SEQUENCE_ROW.first
            j = max(int(c[e, CURSOR_SEGMENT]), 0)
            while j < n and p[e, f + j] <= t:
                j += 1
            c[e, CURSOR_SEGMENT] = j
            value = p[e, f + n + j - 1] if j > 0 else 0.0
        elif kind == RANDOM_STEPS:
            q = RANDOM_STEPS_ROW
            low, high = p[e, q.hold_low], p[e, q.hold_high]
            key, ep = streams.keys[e], streams.episodes[e]
            j, end = int(c[e, CURSOR_SEGMENT]), c[e, CURSOR_END]
            while t >= end:
                j += 1
                end += low + (high - low) * uniform(key, ep, STREAM_HOLD, j)
            c[e, CURSOR_SEGMENT], c[e, CURSOR_END] = j, end
            value = p[e, q.level] * (2.0 * uniform(key, ep, STREAM_LEVEL, j) - 1.0)
        else:
            row = e if table.shape[0] > 1 else 0
            value = table[row, min(step, table.shape[1] - 1)]
        out[e, column] = value


# ------------------------------------------------------------------ paths


def path_program(path: Any) -> NDArray[np.float64]:
    """Compile a treadmill target path to its row.

    The columns of :data:`PATH_ROW`:
    :class:`~irs_gym.envs.lateral_driver.LaneChangePath` fixed,
    :class:`~irs_gym.envs.lateral_driver.RandomLanePath` drawn.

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
            _pack(
                PATH_ROW,
                random=0.0,
                first_change=p.start,
                gap_low=p.interval,
                gap_high=p.interval,
                duration_low=p.transition,
                duration_high=p.transition,
                offset=p.offset,
            )
        )
    if isinstance(path, RandomLanePath):
        p = path
        (g_lo, g_hi), (d_lo, d_hi) = p.interval, p.transition
        return np.array(
            _pack(
                PATH_ROW,
                random=1.0,
                first_change=1.0,
                gap_low=g_lo,
                gap_high=g_hi,
                duration_low=d_lo,
                duration_high=d_hi,
                offset=p.max_offset,
            )
        )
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
    path, c, q = streams.path, streams.cursor, PATH_ROW
    random, first = path[q.random] != 0.0, path[q.first_change]
    gap_lo, gap_hi = path[q.gap_low], path[q.gap_high]
    d_lo, d_hi, offset = path[q.duration_low], path[q.duration_high], path[q.offset]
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
    local = streams._replace(cursor=np.zeros((n, streams.cursor.shape[1])))
    local.cursor[e, CURSOR_NEXT] = streams.path[PATH_ROW.first_change]
    rows, at, out = np.array([e], np.int64), np.zeros(n, np.int64), np.zeros((n, 3))
    values = np.empty((len(steps), 3))
    for j, k in enumerate(np.asarray(steps, np.int64).tolist()):
        at[e] = k
        lane_paths(rows, at, float(dt), local, out)
        values[j] = out[e]
    return values
