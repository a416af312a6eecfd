"""The treadmill's driver: target paths across the belt and the lateral-position loop.

:class:`LateralPositionDriver` (``driver="lateral"``, the treadmill's) steers
the front wheels so that the car follows a target :class:`Path` across the
belt: :class:`LaneChangePath` (fixed) or :class:`RandomLanePath` (drawn per
episode). Paths are in metres [m] across the belt, positive to the car's left.
"""

from __future__ import annotations

import abc
import math
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from irs_gym.dynamics.compiled import jit
from irs_gym.dynamics.layout import columns, pack, replace
from irs_gym.dynamics.random_stream import (
    CURSOR_CHANGES,
    CURSOR_NEXT,
    STREAM_PATH_GAP,
    STREAM_PATH_LEVEL,
    STREAM_PATH_TIME,
    Streams,
    uniform,
)
from irs_gym.envs.driver_base import Driver, time_array, value_range
from irs_gym.validation import ParameterError, check_in_range, check_nonnegative

__all__ = [
    "PATH_ROW",
    "LaneChangePath",
    "LateralPositionDriver",
    "Path",
    "RandomLanePath",
    "lane_paths",
    "lateral_command",
    "path_program",
    "path_samples",
]


# ---------------------------------------------------------- treadmill paths


class Path(abc.ABC):
    """Target lateral position across the belt, a function of time [m]."""

    #: Whether :meth:`episode` draws from the generator.
    randomized: ClassVar[bool] = False

    def episode(self, rng: np.random.Generator) -> Path:
        """Return the fixed path of one episode (``self`` for a fixed path).

        Parameters
        ----------
        rng : numpy.random.Generator
            The episode's generator.

        Returns
        -------
        Path
            A fixed path.
        """
        return self

    @abc.abstractmethod
    def position(self, t: NDArray[np.floating]) -> tuple[NDArray[np.float64], ...]:
        """Target lateral position, its rate and its acceleration at times ``t``.

        Parameters
        ----------
        t : ndarray
            Times since the episode start [s].

        Returns
        -------
        position : ndarray
            Target ``y`` [m], positive to the car's left.
        rate : ndarray
            Its time derivative [m/s].
        acceleration : ndarray
            Its second derivative [m/s^2].
        """

    @property
    @abc.abstractmethod
    def max_offset(self) -> float:
        """Largest ``|y|`` the path can ask for [m]."""


def _blend(t: NDArray[np.float64], times: NDArray, levels: NDArray, transition: NDArray) -> Any:
    # Smooth (raised-cosine) transitions from level i-1 to level i starting at times[i].
    # Position, rate and acceleration.
    y = np.zeros_like(t)
    rate = np.zeros_like(t)
    accel = np.zeros_like(t)
    prev = 0.0
    for t0, level, d in zip(times, levels, transition, strict=True):
        s = np.clip((t - t0) / d, 0.0, 1.0)
        step = level - prev
        y = y + step * 0.5 * (1.0 - np.cos(math.pi * s))
        inside = (s > 0.0) & (s < 1.0)
        w = math.pi / d
        rate = rate + np.where(inside, step * 0.5 * w * np.sin(math.pi * s), 0.0)
        accel = accel + np.where(inside, step * 0.5 * w * w * np.cos(math.pi * s), 0.0)
        prev = level
    return y, rate, accel


@dataclass(frozen=True)
class LaneChangePath(Path):
    """Fixed lane changes between ``+offset`` and ``-offset`` across the belt.

    The target starts on the centreline, moves to ``+offset`` at ``start``
    and then alternates sides every ``interval`` seconds, each change a
    raised-cosine blend of ``transition`` seconds.

    Parameters
    ----------
    offset : float, optional
        Lane offset from the belt centreline [m]. Default 0.25.
    interval : float, optional
        Time between lane changes [s]. Default 3.0.
    transition : float, optional
        Duration of one change [s]. Default 1.2.
    start : float, optional
        Time of the first change [s]. Default 1.0.
    """

    offset: float = 0.25
    interval: float = 3.0
    transition: float = 1.2
    start: float = 1.0

    def __post_init__(self) -> None:
        # Bounded so that a path holds a bounded number of changes per episode:
        # interval in [0.05, 86400] s, transition in [1e-3, 86400] s, offset <= 10 m.
        object.__setattr__(self, "offset", check_in_range(self.offset, "path offset", 0, 10, "m"))
        object.__setattr__(
            self, "interval", check_in_range(self.interval, "path interval", 0.05, 86400.0, "s")
        )
        object.__setattr__(
            self,
            "transition",
            check_in_range(self.transition, "path transition", 1e-3, 86400.0, "s"),
        )
        object.__setattr__(
            self, "start", check_in_range(self.start, "path start", 0.0, 86400.0, "s")
        )

    @property
    def max_offset(self) -> float:  # noqa: D102
        return self.offset

    def position(self, t: NDArray[np.floating]) -> tuple[NDArray, NDArray]:  # noqa: D102
        t = time_array(t)
        n = max(1, math.ceil((float(t.max(initial=0.0)) - self.start) / self.interval) + 1)
        times = self.start + self.interval * np.arange(n)
        levels = self.offset * np.where(np.arange(n) % 2 == 0, 1.0, -1.0)
        return _blend(t, times, levels, np.full(n, self.transition))


@dataclass(frozen=True)
class RandomLanePath(Path):
    """Random lane changes, drawn per episode.

    Target positions uniform in ``+-max_offset``, held uniform in ``interval``
    seconds, each change a raised-cosine blend of a duration uniform in
    ``transition``. The first change starts at 1 s.

    Parameters
    ----------
    max_offset : float, optional
        Largest target offset from the centreline [m]. Default 0.3.
    interval : (float, float), optional
        Range of the time between changes [s]. Default (2.0, 4.0).
    transition : (float, float), optional
        Range of a change's duration [s]. Default (0.8, 1.6).
    """

    randomized: ClassVar[bool] = True

    max_offset: float = 0.3
    interval: tuple[float, float] = (2.0, 4.0)
    transition: tuple[float, float] = (0.8, 1.6)

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "max_offset", check_nonnegative(self.max_offset, "path max_offset", "m")
        )
        object.__setattr__(self, "interval", value_range(self.interval, "path interval", "s"))
        object.__setattr__(self, "transition", value_range(self.transition, "path transition", "s"))
        # Bounded as LaneChangePath's (ceil(120 s / interval[0]) changes are drawn).
        check_in_range(self.max_offset, "path max_offset", 0.0, 10.0, "m")
        for i in (0, 1):
            check_in_range(self.interval[i], f"path interval[{i}]", 0.05, 86400.0, "s")
            check_in_range(self.transition[i], f"path transition[{i}]", 1e-3, 86400.0, "s")

    def episode(self, rng: np.random.Generator) -> Path:  # noqa: D102
        n = math.ceil(120.0 / self.interval[0]) + 1  # enough changes for 2 minutes
        gaps = rng.uniform(*self.interval, size=n)
        times = 1.0 + np.concatenate([[0.0], np.cumsum(gaps[:-1])])
        levels = rng.uniform(-self.max_offset, self.max_offset, size=n)
        transition = rng.uniform(*self.transition, size=n)
        return _FixedLanePath(
            tuple(times.tolist()), tuple(levels.tolist()), tuple(transition.tolist())
        )

    def position(self, t: NDArray[np.floating]) -> tuple[NDArray, NDArray]:  # noqa: D102
        raise ParameterError("RandomLanePath must be drawn with episode(rng) before use")


@dataclass(frozen=True)
class _FixedLanePath(Path):
    # One episode of RandomLanePath.
    times: tuple[float, ...]
    levels: tuple[float, ...]
    transition: tuple[float, ...]

    @property
    def max_offset(self) -> float:
        return max(abs(x) for x in self.levels)

    def position(self, t: NDArray[np.floating]) -> tuple[NDArray, NDArray]:
        return _blend(
            time_array(t),
            np.asarray(self.times),
            np.asarray(self.levels),
            np.asarray(self.transition),
        )


_PATHS: dict[str, type[Path]] = {"lane_change": LaneChangePath, "random": RandomLanePath}


@dataclass(frozen=True)
class LateralPositionDriver(Driver):
    """Treadmill driver: steers the front wheels to follow a target path across the belt.

    A second-order lateral-position loop on the car's (measured) pose with
    feedforward of the path's lateral acceleration, converted to a front
    command through the nominal car's steady-state lateral-acceleration gain::

        a_des = y_t'' + wn^2 (y_t - y) + 2 zeta wn (y_t' - U psi)
        front_cmd = a_des / k_a(U),   k_a = U^2 / (L + K_us U^2) * front gain  [m/s^2 per V]

    with ``U psi`` the kinematic lateral speed on the belt (the driver sees
    position and heading, not the body's lateral velocity).

    Parameters
    ----------
    path : Path or str, optional
        Target path: a :class:`Path`, ``"random"`` (:class:`RandomLanePath`,
        the default) or ``"lane_change"`` (:class:`LaneChangePath`).
    natural_frequency : float, optional
        ``wn`` of the lateral loop [rad/s]. Default 3.0.
    damping : float, optional
        ``zeta`` of the lateral loop [-]. Default 1.0.
    """

    path: Path = field(default_factory=RandomLanePath)
    natural_frequency: float = 3.0
    damping: float = 1.0

    def __post_init__(self) -> None:
        path = self.path
        if isinstance(path, str):
            if path not in _PATHS:
                raise ParameterError(f"unknown path {path!r}; known paths: {sorted(_PATHS)}")
            path = _PATHS[path]()
        if not isinstance(path, Path):
            raise ParameterError(f"path must be a Path or one of {sorted(_PATHS)}, got {path!r}")
        object.__setattr__(self, "path", path)
        object.__setattr__(
            self,
            "natural_frequency",
            check_in_range(
                self.natural_frequency,
                "lateral natural_frequency",
                0.0,
                1000.0,
                "rad/s",
                low_inclusive=False,
            ),
        )
        object.__setattr__(
            self, "damping", check_in_range(self.damping, "lateral damping", 0.0, 10.0, "-")
        )

    @property
    def randomized(self) -> bool:  # type: ignore[override]
        """Whether the path is drawn per episode."""
        return self.path.randomized

    def command(
        self,
        target: NDArray[np.float64],
        target_rate: NDArray[np.float64],
        target_accel: NDArray[np.float64],
        lateral_position: NDArray[np.float64],
        heading: NDArray[np.float64],
        speed: NDArray[np.float64],
        accel_gain: NDArray[np.float64],
    ) -> NDArray[np.float64]:
        """Front command for the current pose, batched.

        Parameters
        ----------
        target, target_rate, target_accel : ndarray, shape (n_envs,)
            Target lateral position [m], its rate [m/s] and acceleration [m/s^2].
        lateral_position, heading : ndarray, shape (n_envs,)
            Car's (measured) ``y`` [m] and heading [rad] on the belt.
        speed : ndarray, shape (n_envs,)
            Forward speed [m/s].
        accel_gain : ndarray, shape (n_envs,)
            Nominal steady-state lateral acceleration per front volt [m/s^2/V].

        Returns
        -------
        ndarray, shape (n_envs,)
            Front command [V] (before the command limit).
        """
        inputs = np.broadcast_arrays(
            target, target_rate, target_accel, lateral_position, heading, speed, accel_gain
        )
        shape = inputs[0].shape
        flat = [np.ascontiguousarray(a, dtype=float).ravel() for a in inputs]
        out = np.empty(flat[0].shape[0])
        _lateral_commands(*flat, self.natural_frequency, self.damping, out)
        return out.reshape(shape) if shape else out[0]


@jit()
def lateral_command(
    target: float,
    target_rate: float,
    target_accel: float,
    lateral_position: float,
    heading: float,
    speed: float,
    accel_gain: float,
    natural_frequency: float,
    damping: float,
) -> float:
    """Return the lateral driver's front command for one car (compiled; the class's law).

    Parameters
    ----------
    target, target_rate, target_accel : float
        Target lateral position [m], its rate [m/s] and acceleration [m/s^2].
    lateral_position, heading : float
        The car's (measured) ``y`` [m] and heading [rad] on the belt.
    speed : float
        Forward speed [m/s].
    accel_gain : float
        Nominal steady-state lateral acceleration per front volt [m/s^2/V].
    natural_frequency, damping : float
        The loop's ``wn`` [rad/s] and ``zeta`` [-].

    Returns
    -------
    float
        Front command [V] (before the command limit).
    """
    wn = natural_frequency
    a_des = (
        target_accel
        + wn * wn * (target - lateral_position)
        + 2.0 * damping * wn * (target_rate - speed * heading)
    )
    return a_des / accel_gain


@jit()
def _lateral_commands(
    target: NDArray,
    target_rate: NDArray,
    target_accel: NDArray,
    lateral_position: NDArray,
    heading: NDArray,
    speed: NDArray,
    accel_gain: NDArray,
    natural_frequency: float,
    damping: float,
    out: NDArray,
) -> None:
    for i in range(out.shape[0]):
        out[i] = lateral_command(
            target[i], target_rate[i], target_accel[i], lateral_position[i], heading[i],
            speed[i], accel_gain[i], natural_frequency, damping,
        )  # fmt: skip


# ------------------------------------------------------ compiled target paths

PATH_ROW = columns(
    "PathRow",
    ("random", "first_change", "gap_low", "gap_high", "duration_low", "duration_high", "offset"),
)
"""A target path's program (:func:`path_program`)."""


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
    if isinstance(path, LaneChangePath):
        p = path
        return np.array(
            pack(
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
            pack(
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
    raise ParameterError(f"path must be a LaneChangePath or a RandomLanePath, got {path!r}")


@jit()
def _path_level(random: bool, offset: float, key: np.uint64, ep: int, i: int) -> float:
    # The target of change i (0 before the first).
    if i < 0:
        return 0.0
    if not random:
        return offset if i % 2 == 0 else -offset
    return offset * (2.0 * uniform(key, ep, STREAM_PATH_LEVEL, i) - 1.0)


@jit()
def _path_gap(low: float, high: float, key: np.uint64, ep: int, i: int) -> float:
    # The time from change i to change i + 1 of a random path.
    return low + (high - low) * uniform(key, ep, STREAM_PATH_GAP, i)


@jit()
def _path_time(random: bool, low: float, high: float, key: np.uint64, ep: int, i: int) -> float:
    # The duration of change i.
    if not random:
        return low
    return low + (high - low) * uniform(key, ep, STREAM_PATH_TIME, i)


@jit()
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
    local = replace(streams, cursor=np.zeros((n, streams.cursor.shape[1])))
    local.cursor[e, CURSOR_NEXT] = streams.path[PATH_ROW.first_change]
    rows, at, out = np.array([e], np.int64), np.zeros(n, np.int64), np.zeros((n, 3))
    values = np.empty((len(steps), 3))
    for j, k in enumerate(np.asarray(steps, np.int64).tolist()):
        at[e] = k
        lane_paths(rows, at, float(dt), local, out)
        values[j] = out[e]
    return values
