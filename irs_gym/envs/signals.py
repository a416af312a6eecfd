"""Episode signals from the counter-based random stream, evaluated inside the compiled period.

A driver's front command, a treadmill target path and the sensor noise are
functions of ``(key, episode, step)`` (:mod:`irs_gym.dynamics.random_stream`):
nothing is drawn or precomputed at a reset but a few numbers per env, and the
compiled step evaluates the signals of the step it is at. ``key`` is the
env's (drawn once from its generator, see
:class:`~irs_gym.envs.core.YawTrackingCore`) and ``episode`` counts the env's
resets since; each quantity has its own stream, so adding noise does not
change a driver's draws.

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
length limit and cost nothing at reset (the paths are compiled in
:mod:`irs_gym.envs.lateral_driver`). A driver class the compiled code
does not know (a user's) is evaluated by its own
:meth:`~irs_gym.envs.driver_base.OpenLoopDriver.command` into a table: once
for a fixed driver, at each reset for a randomized one (its generator then
seeded from the stream).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from irs_gym.dynamics.compiled import jit
from irs_gym.dynamics.layout import columns, pack
from irs_gym.dynamics.random_stream import (
    CURSOR_CHANGES,
    CURSOR_END,
    CURSOR_LAST,
    CURSOR_LEVEL,
    CURSOR_NEXT,
    CURSOR_SEGMENT,
    CURSOR_SINES,
    STREAM_DRIVER,
    STREAM_HOLD,
    STREAM_LEVEL,
    Streams,
    uniform,
)
from irs_gym.envs.driver_base import Driver, OpenLoopDriver
from irs_gym.envs.lateral_driver import PATH_ROW

__all__ = [
    "DriverProgram",
    "draw_drivers",
    "driver_program",
    "open_loop_fronts",
    "start_episodes",
    "table_commands",
]

# ------------------------------------------------------------------ drivers

# Parameter rows: row[0] the kind, then its fields.
SINE, STEP, CHIRP, LANE_CHANGE, SUM_OF_SINES, STEP_SEQUENCE, RANDOM_STEPS, TABLE = range(8)
# Specs: spec[0] how the per-env row is made at reset, then the row or the ranges.
FIXED, DRAW_MULTISINE, DRAW_RANDOM, DRAW_TABLE = range(4)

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


_TWO_PI = 2.0 * math.pi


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
        row = pack(
            SINE_ROW, kind=SINE, amplitude=driver.amplitude, frequency=driver.frequency,
            phase=driver.phase, start=driver.start,
        )  # fmt: skip
    elif cls is d.StepDriver:
        row = pack(STEP_ROW, kind=STEP, amplitude=driver.amplitude, start=driver.start)
    elif cls is d.ChirpDriver:
        row = pack(
            CHIRP_ROW, kind=CHIRP, amplitude=driver.amplitude,
            start_frequency=driver.start_frequency, end_frequency=driver.end_frequency,
            duration=driver.duration, start=driver.start,
        )  # fmt: skip
    elif cls is d.LaneChangeDriver:
        row = pack(
            LANE_CHANGE_ROW, kind=LANE_CHANGE, amplitude=driver.amplitude,
            duration=driver.duration, start=driver.start, double=driver.double, hold=driver.hold,
        )  # fmt: skip
    elif cls is d.SumOfSinesDriver:
        row = pack(SUM_OF_SINES_ROW, kind=SUM_OF_SINES, count=len(driver.amplitudes))[:-1]
        row += _row(*driver.amplitudes, *driver.frequencies, *driver.phases)
    elif cls is d.StepSequenceDriver:
        row = pack(STEP_SEQUENCE_ROW, kind=STEP_SEQUENCE, count=len(driver.times))[:-1]
        row += _row(*driver.times, *driver.levels)
    if row is not None:
        spec = np.array([FIXED, *row])
        sines = {d.SineDriver: 1, d.SumOfSinesDriver: len(getattr(driver, "amplitudes", ()))}
        return DriverProgram(spec, spec.size - 1, sines=sines.get(cls, 0))
    if cls is d.MultisineDriver:
        n = driver.n_sines
        (a_lo, a_hi), (f_lo, f_hi) = driver.amplitude, driver.frequency
        spec = np.array(
            pack(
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
        spec = pack(
            RANDOM_SPEC, how=DRAW_RANDOM, amplitude_low=a_lo, amplitude_high=a_hi,
            frequency_low=f_lo, frequency_high=f_hi, hold_low=h_lo, hold_high=h_hi,
            sweep_low=s_lo, sweep_high=s_hi, n_kinds=len(kinds),
        )[:-1]  # fmt: skip
        width = max(SUM_OF_SINES_ROW.first + 3 * 4, len(CHIRP_ROW))
        return DriverProgram(np.array(spec + _row(*kinds)), width, sines=4)
    return DriverProgram(np.array([float(DRAW_TABLE)]), 1, driver)


@jit("float64(float64, float64, float64)")
def _log_uniform(u: float, low: float, high: float) -> float:
    return math.exp(math.log(low) + (math.log(high) - math.log(low)) * u)


@jit()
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


@jit()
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
        # (np.int64: a literal 4 would compile a second specialization)
        _draw_sum_of_sines(key, ep, np.int64(4), a_lo, a_hi, f_lo, f_hi, row)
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


def start_episodes(rows: NDArray, streams: Streams) -> None:
    """Start the listed envs' signals: reset their cursors to the episode start.

    Plain numpy (a reset's few assignments; not worth a compiled kernel's
    compile time at start-up).

    Parameters
    ----------
    rows : ndarray of int64
        The envs that reset.
    streams : Streams
        The record; ``cursor`` of ``rows`` is written.
    """
    c = streams.cursor
    c[rows, CURSOR_SEGMENT] = -1.0
    c[rows, CURSOR_END] = 0.0
    c[rows, CURSOR_CHANGES] = 0.0
    c[rows, CURSOR_NEXT] = streams.path[PATH_ROW.first_change]
    c[rows, CURSOR_LAST] = -1.0


@jit()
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


@jit()
def open_loop_fronts(
    rows: NDArray, steps: NDArray, dt: float, streams: Streams, out: NDArray, column: int
) -> None:
    """Write the listed envs' open-loop driver commands at their steps into ``out[:, column]``.

    The command of env ``e`` at control step ``k = steps[e]``, time ``t = k
    dt``, before the command limit [V]. Steps of an episode are evaluated in
    order (the step sequences' cursors move on). The envs' evaluation is
    written out in the one loop.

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
            end = c[e, CURSOR_END]
            if t >= end:  # (a new segment: its level drawn once; an episode starts at end 0)
                j = int(c[e, CURSOR_SEGMENT])
                while t >= end:
                    j += 1
                    end += low + (high - low) * uniform(key, ep, STREAM_HOLD, j)
                c[e, CURSOR_SEGMENT], c[e, CURSOR_END] = j, end
                c[e, CURSOR_LEVEL] = p[e, q.level] * (2.0 * uniform(key, ep, STREAM_LEVEL, j) - 1.0)
            value = c[e, CURSOR_LEVEL]
        else:
            row = e if table.shape[0] > 1 else 0
            value = table[row, min(step, table.shape[1] - 1)]
        out[e, column] = value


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
