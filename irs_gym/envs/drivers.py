"""Driver models: the front-steer command of the IRS envs.

A driver is a frozen dataclass. Per episode the env calls
:meth:`Driver.episode` with a :class:`numpy.random.Generator` derived from its
own ``np_random``; a fixed (evaluation) driver returns itself, a randomized
(training) driver draws its parameters and returns a fixed one. The env
evaluates the fixed driver's :meth:`OpenLoopDriver.command` on blocks of
control-step times, one command per env and step, so a driver is reproducible
from the env seed and costs nothing per step.

==================  ===============================  ==========  =========================
name                class                            randomized  what it does
==================  ===============================  ==========  =========================
``"sine"``          :class:`SineDriver`              no          A sin(2 pi f t), the paper's
                                                                 sinusoidal steer (0.5 Hz)
``"step"``          :class:`StepDriver`              no          a step of A at ``start``
``"chirp"``         :class:`ChirpDriver`             no          linear frequency sweep
``"lane_change"``   :class:`LaneChangeDriver`        no          one-period sine steer out
                                                                 (and back: double change)
``"multisine"``     :class:`MultisineDriver`         yes         random sum of sines
``"random"``        :class:`RandomDriver`            yes         the training default: a random
                                                                 multi-sine, step sequence,
                                                                 sine or chirp, reaching
                                                                 saturation and rate limits
``"lateral"``       :class:`LateralPositionDriver`   path        treadmill: steers to follow a
                                                                 target path across the belt
==================  ===============================  ==========  =========================

Fixed building blocks: :class:`SumOfSinesDriver`, :class:`StepSequenceDriver`;
target paths of the lateral driver: :class:`LaneChangePath`,
:class:`RandomLanePath`. Commands are in volts [V] before the command limit
(the plant saturates them); paths are in metres [m] across the belt.
"""

from __future__ import annotations

import abc
import itertools
import math
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from irs_gym.validation import (
    ParameterError,
    check_finite,
    check_floats,
    check_in_range,
    check_no_unknown_keys,
    check_nonnegative,
    check_positive,
    check_positive_int,
)

__all__ = [
    "DRIVERS",
    "ChirpDriver",
    "Driver",
    "LaneChangeDriver",
    "LaneChangePath",
    "LateralPositionDriver",
    "MultisineDriver",
    "OpenLoopDriver",
    "Path",
    "RandomDriver",
    "RandomLanePath",
    "SineDriver",
    "StepDriver",
    "StepSequenceDriver",
    "SumOfSinesDriver",
    "make_driver",
]

_TWO_PI = 2.0 * math.pi


def _range(value: Any, name: str, unit: str, *, positive: bool = True) -> tuple[float, float]:
    # A (low, high) pair with low <= high; a number gives (x, x).
    if isinstance(value, int | float) and not isinstance(value, bool):
        low = high = value
    else:
        try:
            low, high = value
        except (TypeError, ValueError):
            raise ParameterError(
                f"{name} must be a number or a (low, high) pair [{unit}], got {value!r}"
            ) from None
    check = check_positive if positive else check_nonnegative
    low, high = check(low, f"{name}[0]", unit), check(high, f"{name}[1]", unit)
    if low > high:
        raise ParameterError(f"{name} must have low <= high [{unit}], got {value!r}")
    return low, high


def _time_array(t: NDArray[np.floating]) -> NDArray[np.float64]:
    return np.asarray(t, dtype=float)


def _log_uniform(rng: np.random.Generator, low: float, high: float, size: int | None = None) -> Any:
    return np.exp(rng.uniform(math.log(low), math.log(high), size))


# --------------------------------------------------------------------- base


class Driver(abc.ABC):  # noqa: B024 (abstract by intent, its one method has a default)
    """Base class of the front-steer drivers.

    Subclasses are frozen dataclasses: their fields are the driver's options.
    """

    #: Whether :meth:`episode` draws from the generator.
    randomized: ClassVar[bool] = False

    def episode(self, rng: np.random.Generator) -> Driver:
        """Return the fixed driver of one episode.

        Parameters
        ----------
        rng : numpy.random.Generator
            Generator the env derives from its ``np_random`` for this episode.

        Returns
        -------
        Driver
            ``self`` for a fixed driver; a fixed driver drawn from ``rng`` for
            a randomized one.
        """
        return self


class OpenLoopDriver(Driver):
    """A driver whose command is a fixed function of time."""

    @abc.abstractmethod
    def command(self, t: NDArray[np.floating]) -> NDArray[np.float64]:
        """Front command at times ``t``.

        Parameters
        ----------
        t : ndarray
            Times since the episode start [s].

        Returns
        -------
        ndarray
            Front command [V] (before the command limit), the shape of ``t``.
        """


# -------------------------------------------------------------- fixed drivers


@dataclass(frozen=True)
class SineDriver(OpenLoopDriver):
    """Sinusoidal steer ``A sin(2 pi f (t - start) + phase)`` from ``start`` on.

    Parameters
    ----------
    amplitude : float, optional
        Amplitude A [V]. Default 0.3.
    frequency : float, optional
        Frequency f [Hz]. Default 0.5 (the testbed paper's sinusoidal steer).
    phase : float, optional
        Phase at ``start`` [rad]. Default 0.
    start : float, optional
        Start time [s]; the command is 0 before. Default 0.
    """

    amplitude: float = 0.3
    frequency: float = 0.5
    phase: float = 0.0
    start: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "amplitude", check_finite(self.amplitude, "sine amplitude", "V"))
        object.__setattr__(
            self, "frequency", check_positive(self.frequency, "sine frequency", "Hz")
        )
        object.__setattr__(self, "phase", check_finite(self.phase, "sine phase", "rad"))
        object.__setattr__(self, "start", check_nonnegative(self.start, "sine start", "s"))

    def command(self, t: NDArray[np.floating]) -> NDArray[np.float64]:  # noqa: D102
        tau = _time_array(t) - self.start
        value = self.amplitude * np.sin(_TWO_PI * self.frequency * tau + self.phase)
        return np.where(tau >= 0.0, value, 0.0)


@dataclass(frozen=True)
class StepDriver(OpenLoopDriver):
    """A step of ``amplitude`` at ``start``.

    Parameters
    ----------
    amplitude : float, optional
        Step height [V]. Default 0.3.
    start : float, optional
        Step time [s]. Default 0.5.
    """

    amplitude: float = 0.3
    start: float = 0.5

    def __post_init__(self) -> None:
        object.__setattr__(self, "amplitude", check_finite(self.amplitude, "step amplitude", "V"))
        object.__setattr__(self, "start", check_nonnegative(self.start, "step start", "s"))

    def command(self, t: NDArray[np.floating]) -> NDArray[np.float64]:  # noqa: D102
        return np.where(_time_array(t) >= self.start, self.amplitude, 0.0)


@dataclass(frozen=True)
class ChirpDriver(OpenLoopDriver):
    """Linear frequency sweep from ``start_frequency`` to ``end_frequency``.

    ``A sin(2 pi (f0 tau + (f1 - f0) tau^2 / (2 D)))`` for ``0 <= tau <= D``
    (``tau = t - start``), then a sine at ``f1`` continuing the phase.

    Parameters
    ----------
    amplitude : float, optional
        Amplitude [V]. Default 0.3.
    start_frequency, end_frequency : float, optional
        Sweep range [Hz]. Default 0.1 and 5.0.
    duration : float, optional
        Sweep duration D [s]. Default 10.0.
    start : float, optional
        Start time [s]. Default 0.
    """

    amplitude: float = 0.3
    start_frequency: float = 0.1
    end_frequency: float = 5.0
    duration: float = 10.0
    start: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "amplitude", check_finite(self.amplitude, "chirp amplitude", "V"))
        for name in ("start_frequency", "end_frequency"):
            object.__setattr__(
                self, name, check_positive(getattr(self, name), f"chirp {name}", "Hz")
            )
        object.__setattr__(self, "duration", check_positive(self.duration, "chirp duration", "s"))
        object.__setattr__(self, "start", check_nonnegative(self.start, "chirp start", "s"))

    def command(self, t: NDArray[np.floating]) -> NDArray[np.float64]:  # noqa: D102
        tau = _time_array(t) - self.start
        f0, f1, d = self.start_frequency, self.end_frequency, self.duration
        inside = np.clip(tau, 0.0, d)
        cycles = f0 * inside + 0.5 * (f1 - f0) / d * inside * inside
        cycles = cycles + f1 * np.maximum(tau - d, 0.0)
        return np.where(tau >= 0.0, self.amplitude * np.sin(_TWO_PI * cycles), 0.0)


@dataclass(frozen=True)
class LaneChangeDriver(OpenLoopDriver):
    """Open-loop lane change: one period of a sine steer, and back for a double change.

    ``A sin(2 pi (t - start) / duration)`` for one period moves the car one
    lane over with its heading restored; with ``double`` the mirrored period
    follows after ``hold`` seconds and brings it back.

    Parameters
    ----------
    amplitude : float, optional
        Steer amplitude [V]. Default 0.3.
    duration : float, optional
        Duration of one lane change [s]. Default 1.5.
    start : float, optional
        Start of the first change [s]. Default 1.0.
    double : bool, optional
        Return to the first lane (ISO-3888-like double lane change). Default True.
    hold : float, optional
        Time in the other lane before returning [s]. Default 1.5.
    """

    amplitude: float = 0.3
    duration: float = 1.5
    start: float = 1.0
    double: bool = True
    hold: float = 1.5

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "amplitude", check_finite(self.amplitude, "lane_change amplitude", "V")
        )
        object.__setattr__(
            self, "duration", check_positive(self.duration, "lane_change duration", "s")
        )
        object.__setattr__(self, "start", check_nonnegative(self.start, "lane_change start", "s"))
        object.__setattr__(self, "hold", check_nonnegative(self.hold, "lane_change hold", "s"))
        if not isinstance(self.double, bool):
            raise ParameterError(f"lane_change double must be a bool, got {self.double!r}")

    def command(self, t: NDArray[np.floating]) -> NDArray[np.float64]:  # noqa: D102
        t = _time_array(t)
        d = self.duration
        tau = t - self.start
        out = np.where((tau >= 0.0) & (tau < d), self.amplitude * np.sin(_TWO_PI * tau / d), 0.0)
        if self.double:
            tau2 = tau - d - self.hold
            out = out + np.where(
                (tau2 >= 0.0) & (tau2 < d), -self.amplitude * np.sin(_TWO_PI * tau2 / d), 0.0
            )
        return out


@dataclass(frozen=True)
class SumOfSinesDriver(OpenLoopDriver):
    """Fixed sum of sines ``sum_i A_i sin(2 pi f_i t + phi_i)``.

    Parameters
    ----------
    amplitudes : sequence of float
        ``A_i`` [V].
    frequencies : sequence of float
        ``f_i`` [Hz], > 0.
    phases : sequence of float
        ``phi_i`` [rad].
    """

    amplitudes: tuple[float, ...]
    frequencies: tuple[float, ...]
    phases: tuple[float, ...]

    def __post_init__(self) -> None:
        amps = check_floats(self.amplitudes, check_finite, "sum_of_sines amplitudes", "V")
        freqs = check_floats(self.frequencies, check_positive, "sum_of_sines frequencies", "Hz")
        phases = check_floats(self.phases, check_finite, "sum_of_sines phases", "rad")
        if not (len(amps) == len(freqs) == len(phases) >= 1):
            raise ParameterError(
                "sum_of_sines amplitudes, frequencies and phases must have one equal length >= 1, "
                f"got {len(amps)}, {len(freqs)}, {len(phases)}"
            )
        object.__setattr__(self, "amplitudes", amps)
        object.__setattr__(self, "frequencies", freqs)
        object.__setattr__(self, "phases", phases)

    def command(self, t: NDArray[np.floating]) -> NDArray[np.float64]:  # noqa: D102
        t = _time_array(t)
        out = np.zeros_like(t)
        for a, f, p in zip(self.amplitudes, self.frequencies, self.phases, strict=True):
            out = out + a * np.sin(_TWO_PI * f * t + p)
        return out


@dataclass(frozen=True)
class StepSequenceDriver(OpenLoopDriver):
    """Piecewise-constant command: ``levels[i]`` from ``times[i]`` on (0 before ``times[0]``).

    Parameters
    ----------
    times : sequence of float
        Switch times [s], increasing, >= 0.
    levels : sequence of float
        Command after each switch [V].
    """

    times: tuple[float, ...]
    levels: tuple[float, ...]

    def __post_init__(self) -> None:
        times = check_floats(self.times, check_nonnegative, "step_sequence times", "s")
        levels = check_floats(self.levels, check_finite, "step_sequence levels", "V")
        if len(times) != len(levels) or not times:
            raise ParameterError(
                "step_sequence times and levels must have one equal length >= 1, "
                f"got {len(times)} and {len(levels)}"
            )
        if any(b <= a for a, b in itertools.pairwise(times)):
            raise ParameterError(f"step_sequence times must increase, got {times}")
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "levels", levels)

    def command(self, t: NDArray[np.floating]) -> NDArray[np.float64]:  # noqa: D102
        t = _time_array(t)
        idx = np.searchsorted(np.asarray(self.times), t, side="right")
        table = np.concatenate([[0.0], np.asarray(self.levels)])
        return table[idx]


# --------------------------------------------------------- randomized drivers


@dataclass(frozen=True)
class MultisineDriver(Driver):
    """Random sum of sines, drawn per episode.

    Draws ``n_sines`` frequencies log-uniform in ``frequency``, phases uniform
    in ``[0, 2 pi)``, a total amplitude uniform in ``amplitude`` and splits it
    over the sines with random (Dirichlet) weights, so the sum of the
    amplitudes (the worst-case peak) is the total.

    Parameters
    ----------
    n_sines : int, optional
        Number of sines. Default 4.
    amplitude : float or (float, float), optional
        Range of the total amplitude [V]. Default (0.1, 0.8).
    frequency : float or (float, float), optional
        Frequency range [Hz]. Default (0.1, 3.0).
    """

    randomized: ClassVar[bool] = True

    n_sines: int = 4
    amplitude: tuple[float, float] = (0.1, 0.8)
    frequency: tuple[float, float] = (0.1, 3.0)

    def __post_init__(self) -> None:
        object.__setattr__(self, "n_sines", check_positive_int(self.n_sines, "multisine n_sines"))
        object.__setattr__(self, "amplitude", _range(self.amplitude, "multisine amplitude", "V"))
        object.__setattr__(self, "frequency", _range(self.frequency, "multisine frequency", "Hz"))

    def episode(self, rng: np.random.Generator) -> SumOfSinesDriver:  # noqa: D102
        total = rng.uniform(*self.amplitude)
        weights = rng.dirichlet(np.ones(self.n_sines))
        freqs = _log_uniform(rng, *self.frequency, size=self.n_sines)
        phases = rng.uniform(0.0, _TWO_PI, self.n_sines)
        return SumOfSinesDriver(
            tuple((total * weights).tolist()), tuple(freqs.tolist()), tuple(phases.tolist())
        )


@dataclass(frozen=True)
class RandomDriver(Driver):
    """The randomized training driver: a new maneuver of a random kind each episode.

    Each episode draws one kind, with equal probability, and its parameters:

    * ``"multisine"``: :class:`MultisineDriver` with total amplitude in
      ``amplitude`` and frequencies in ``frequency``;
    * ``"steps"``: :class:`StepSequenceDriver`, levels uniform in
      ``+-amplitude[1]``, each held uniform in ``hold`` seconds;
    * ``"sine"``: :class:`SineDriver`, amplitude uniform in ``amplitude``,
      frequency log-uniform in ``frequency``, random phase;
    * ``"chirp"``: :class:`ChirpDriver` from ``frequency[0]`` to a frequency
      log-uniform in ``frequency``, amplitude uniform in ``amplitude``,
      sweeping over ``sweep`` seconds.

    The defaults reach past the +-1 V command limit (saturation) and give
    steps of up to 2.4 V and sines up to 3 Hz, at which the 6 rad/s steer
    rate limit of the IRS servos engages.

    Parameters
    ----------
    amplitude : (float, float), optional
        Amplitude range [V]. Default (0.1, 1.2).
    frequency : (float, float), optional
        Frequency range [Hz]. Default (0.1, 3.0).
    hold : (float, float), optional
        Hold-time range of the step sequence [s]. Default (0.3, 2.0).
    sweep : (float, float), optional
        Duration range of the chirp's sweep [s]. Default (4.0, 12.0).
    kinds : tuple of str, optional
        Kinds to draw from. Default all four.
    """

    randomized: ClassVar[bool] = True
    KINDS: ClassVar[tuple[str, ...]] = ("multisine", "steps", "sine", "chirp")

    amplitude: tuple[float, float] = (0.1, 1.2)
    frequency: tuple[float, float] = (0.1, 3.0)
    hold: tuple[float, float] = (0.3, 2.0)
    sweep: tuple[float, float] = (4.0, 12.0)
    kinds: tuple[str, ...] = KINDS

    def __post_init__(self) -> None:
        object.__setattr__(self, "amplitude", _range(self.amplitude, "random amplitude", "V"))
        object.__setattr__(self, "frequency", _range(self.frequency, "random frequency", "Hz"))
        object.__setattr__(self, "hold", _range(self.hold, "random hold", "s"))
        object.__setattr__(self, "sweep", _range(self.sweep, "random sweep", "s"))
        kinds = tuple(self.kinds) if not isinstance(self.kinds, str) else (self.kinds,)
        if not kinds or any(k not in self.KINDS for k in kinds):
            raise ParameterError(
                f"random kinds must be a non-empty subset of {list(self.KINDS)}, got {self.kinds!r}"
            )
        object.__setattr__(self, "kinds", kinds)

    def episode(self, rng: np.random.Generator) -> OpenLoopDriver:  # noqa: D102
        kind = self.kinds[int(rng.integers(len(self.kinds)))]
        a_low, a_high = self.amplitude
        if kind == "multisine":
            return MultisineDriver(4, self.amplitude, self.frequency).episode(rng)
        if kind == "steps":
            # Enough switches for 60 s; the env evaluates only what it needs.
            holds = rng.uniform(*self.hold, size=max(2, math.ceil(60.0 / self.hold[0])))
            times = np.concatenate([[0.0], np.cumsum(holds[:-1])])
            levels = rng.uniform(-a_high, a_high, size=times.size)
            return StepSequenceDriver(tuple(times.tolist()), tuple(levels.tolist()))
        if kind == "sine":
            return SineDriver(
                amplitude=float(rng.uniform(a_low, a_high)),
                frequency=float(_log_uniform(rng, *self.frequency)),
                phase=float(rng.uniform(0.0, _TWO_PI)),
            )
        f_end = float(_log_uniform(rng, *self.frequency))
        return ChirpDriver(
            amplitude=float(rng.uniform(a_low, a_high)),
            start_frequency=self.frequency[0],
            end_frequency=max(f_end, self.frequency[0]),
            duration=float(rng.uniform(*self.sweep)),
        )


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
        object.__setattr__(self, "offset", check_nonnegative(self.offset, "path offset", "m"))
        object.__setattr__(self, "interval", check_positive(self.interval, "path interval", "s"))
        object.__setattr__(
            self, "transition", check_positive(self.transition, "path transition", "s")
        )
        object.__setattr__(self, "start", check_nonnegative(self.start, "path start", "s"))

    @property
    def max_offset(self) -> float:  # noqa: D102
        return self.offset

    def position(self, t: NDArray[np.floating]) -> tuple[NDArray, NDArray]:  # noqa: D102
        t = _time_array(t)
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
        object.__setattr__(self, "interval", _range(self.interval, "path interval", "s"))
        object.__setattr__(self, "transition", _range(self.transition, "path transition", "s"))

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
            _time_array(t),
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
            check_positive(self.natural_frequency, "lateral natural_frequency", "rad/s"),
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
        wn = self.natural_frequency
        a_des = (
            target_accel
            + wn * wn * (target - lateral_position)
            + 2.0 * self.damping * wn * (target_rate - speed * heading)
        )
        return a_des / accel_gain


# ------------------------------------------------------------------ factory

DRIVERS: dict[str, type[Driver]] = {
    "sine": SineDriver,
    "step": StepDriver,
    "chirp": ChirpDriver,
    "lane_change": LaneChangeDriver,
    "multisine": MultisineDriver,
    "random": RandomDriver,
    "lateral": LateralPositionDriver,
}
"""Driver names accepted by the envs' ``driver=`` option."""


def make_driver(driver: str | Driver, options: dict[str, Any] | None = None) -> Driver:
    """Build a driver from a name and options, or check a driver object.

    Parameters
    ----------
    driver : str or Driver
        A name in :data:`DRIVERS` or a :class:`Driver`.
    options : dict, optional
        The named driver's options (its dataclass fields); not allowed with a
        driver object.

    Returns
    -------
    Driver
        The driver.

    Raises
    ------
    ParameterError
        For an unknown name or option, or options given with an object.
    """
    if isinstance(driver, Driver):
        if options:
            raise ParameterError(
                "driver_options apply to a driver given by name; got a Driver object "
                f"{driver!r} and driver_options {options!r}"
            )
        return driver
    if not isinstance(driver, str) or driver not in DRIVERS:
        raise ParameterError(f"driver must be a Driver or one of {sorted(DRIVERS)}, got {driver!r}")
    cls = DRIVERS[driver]
    options = dict(options or {})
    known = [f for f in cls.__dataclass_fields__ if not f.startswith("_")]  # type: ignore[attr-defined]
    check_no_unknown_keys(options, known, f"{driver!r} driver option")
    return cls(**options)
