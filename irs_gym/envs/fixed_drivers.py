"""The fixed drivers: open-loop maneuvers of given parameters.

Each is a frozen dataclass whose :meth:`~irs_gym.envs.driver_base.OpenLoopDriver.command`
is a function of time: the evaluation drivers (:class:`SineDriver`,
:class:`StepDriver`, :class:`ChirpDriver`, :class:`LaneChangeDriver`) and the
building blocks the randomized drivers of :mod:`irs_gym.envs.random_drivers`
draw (:class:`SumOfSinesDriver`, :class:`StepSequenceDriver`). Their bounds
(:data:`MAX_AMPLITUDE`, ...) bound the randomized drivers' ranges too.
Commands are in volts [V] before the command limit (the plant saturates them).
The catalogue of drivers by name is :mod:`irs_gym.envs.drivers`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from irs_gym.envs.driver_base import (
    TWO_PI,
    OpenLoopDriver,
    field_rows,
    time_array,
)
from irs_gym.validation import (
    ParameterError,
    check_finite,
    check_floats,
    check_floats_in_range,
    check_in_range,
)

__all__ = [
    "MAX_AMPLITUDE",
    "MAX_DRIVER_TIME",
    "MAX_FREQUENCY",
    "MAX_SINES",
    "MAX_SWITCHES",
    "MIN_DURATION",
    "MIN_HOLD",
    "ChirpDriver",
    "LaneChangeDriver",
    "SineDriver",
    "StepDriver",
    "StepSequenceDriver",
    "SumOfSinesDriver",
]

MAX_AMPLITUDE = 10.0
"""Largest driver command [V]: amplitude, level, or a sum of sines' amplitudes.

Ten times the IRS cars' 1 V command limit, the front-command bound of the
observation space on a chain without saturation.
"""

MAX_FREQUENCY = 500.0
"""Highest driver frequency [Hz] (the Nyquist frequency of the 1 ms plant step)."""

MAX_DRIVER_TIME = 86400.0
"""Latest driver time (start, switch, hold, duration) [s]: the longest episode."""

MIN_DURATION = 1e-3
"""Shortest chirp sweep or lane change [s] (one plant step)."""

MIN_HOLD = 0.05
"""Shortest hold of the random driver's step sequence [s] (bounds the switches drawn)."""

MAX_SINES = 1000
"""Most sines of a sum-of-sines or multisine driver."""

MAX_SWITCHES = 100_000
"""Most switches of a step-sequence driver."""


def _amplitude(value: Any, name: str) -> float:
    return check_in_range(value, name, -MAX_AMPLITUDE, MAX_AMPLITUDE, "V")


def _frequency(value: Any, name: str) -> float:
    return check_in_range(value, name, 0.0, MAX_FREQUENCY, "Hz", low_inclusive=False)


def _time(value: Any, name: str, low: float = 0.0) -> float:
    return check_in_range(value, name, low, MAX_DRIVER_TIME, "s")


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
        object.__setattr__(self, "amplitude", _amplitude(self.amplitude, "sine amplitude"))
        object.__setattr__(self, "frequency", _frequency(self.frequency, "sine frequency"))
        object.__setattr__(self, "phase", check_finite(self.phase, "sine phase", "rad"))
        object.__setattr__(self, "start", _time(self.start, "sine start"))

    def command(self, t: NDArray[np.floating]) -> NDArray[np.float64]:  # noqa: D102
        return _sine(self.amplitude, self.frequency, self.phase, self.start, time_array(t))

    @classmethod
    def commands(cls, drivers: Sequence[OpenLoopDriver], t: NDArray[np.float64]) -> NDArray:  # noqa: D102
        fields = field_rows(drivers, "amplitude", "frequency", "phase", "start")
        return _sine(*fields, time_array(t)[:, None])


def _sine(amplitude: Any, frequency: Any, phase: Any, start: Any, t: NDArray) -> NDArray:
    # SineDriver's command; the fields are floats or rows.
    tau = t - start
    value = amplitude * np.sin(TWO_PI * frequency * tau + phase)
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
        object.__setattr__(self, "amplitude", _amplitude(self.amplitude, "step amplitude"))
        object.__setattr__(self, "start", _time(self.start, "step start"))

    def command(self, t: NDArray[np.floating]) -> NDArray[np.float64]:  # noqa: D102
        return np.where(time_array(t) >= self.start, self.amplitude, 0.0)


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
        object.__setattr__(self, "amplitude", _amplitude(self.amplitude, "chirp amplitude"))
        for name in ("start_frequency", "end_frequency"):
            object.__setattr__(self, name, _frequency(getattr(self, name), f"chirp {name}"))
        object.__setattr__(self, "duration", _time(self.duration, "chirp duration", MIN_DURATION))
        object.__setattr__(self, "start", _time(self.start, "chirp start"))

    def command(self, t: NDArray[np.floating]) -> NDArray[np.float64]:  # noqa: D102
        return _chirp(
            self.amplitude, self.start_frequency, self.end_frequency, self.duration, self.start,
            time_array(t),
        )  # fmt: skip

    @classmethod
    def commands(cls, drivers: Sequence[OpenLoopDriver], t: NDArray[np.float64]) -> NDArray:  # noqa: D102
        names = ("amplitude", "start_frequency", "end_frequency", "duration", "start")
        return _chirp(*field_rows(drivers, *names), time_array(t)[:, None])


def _chirp(amplitude: Any, f0: Any, f1: Any, d: Any, start: Any, t: NDArray) -> NDArray:
    # ChirpDriver's command; the fields are floats or rows.
    tau = t - start
    inside = np.clip(tau, 0.0, d)
    cycles = f0 * inside + 0.5 * (f1 - f0) / d * inside * inside
    cycles = cycles + f1 * np.maximum(tau - d, 0.0)
    return np.where(tau >= 0.0, amplitude * np.sin(TWO_PI * cycles), 0.0)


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
        object.__setattr__(self, "amplitude", _amplitude(self.amplitude, "lane_change amplitude"))
        object.__setattr__(
            self, "duration", _time(self.duration, "lane_change duration", MIN_DURATION)
        )
        object.__setattr__(self, "start", _time(self.start, "lane_change start"))
        object.__setattr__(self, "hold", _time(self.hold, "lane_change hold"))
        if not isinstance(self.double, bool):
            raise ParameterError(f"lane_change double must be a bool, got {self.double!r}")

    def command(self, t: NDArray[np.floating]) -> NDArray[np.float64]:  # noqa: D102
        t = time_array(t)
        d = self.duration
        tau = t - self.start
        out = np.where((tau >= 0.0) & (tau < d), self.amplitude * np.sin(TWO_PI * tau / d), 0.0)
        if self.double:
            tau2 = tau - d - self.hold
            out = out + np.where(
                (tau2 >= 0.0) & (tau2 < d), -self.amplitude * np.sin(TWO_PI * tau2 / d), 0.0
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
        for name in ("amplitudes", "frequencies", "phases"):
            size = len(getattr(self, name))
            if size > MAX_SINES:
                raise ParameterError(
                    f"sum_of_sines {name} must hold at most {MAX_SINES} sines, got {size}"
                )
        amps = check_floats_in_range(
            self.amplitudes, "sum_of_sines amplitudes", -MAX_AMPLITUDE, MAX_AMPLITUDE, "V"
        )
        freqs = check_floats_in_range(
            self.frequencies, "sum_of_sines frequencies", 0.0, MAX_FREQUENCY, "Hz"
        )
        if 0.0 in freqs:
            _frequency(0.0, "sum_of_sines frequencies")
        peak = math.fsum(abs(a) for a in amps)
        if peak > MAX_AMPLITUDE:
            raise ParameterError(
                f"sum_of_sines amplitudes must have |A_1| + ... + |A_n| <= {MAX_AMPLITUDE:g} [V] "
                f"(the peak command), got {peak:g}"
            )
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
        return _sum_of_sines(self.amplitudes, self.frequencies, self.phases, time_array(t))

    @classmethod
    def commands(cls, drivers: Sequence[OpenLoopDriver], t: NDArray[np.float64]) -> NDArray:  # noqa: D102
        # Drivers with the same number of sines together.
        t = time_array(t)
        out = np.zeros((t.shape[0], len(drivers)))
        sizes = [len(d.amplitudes) for d in drivers]  # type: ignore[attr-defined]
        for size in set(sizes):
            group = [j for j, k in enumerate(sizes) if k == size]
            fields = [
                np.array([getattr(drivers[j], name) for j in group], float).T[:, None, :]
                for name in ("amplitudes", "frequencies", "phases")
            ]
            out[:, group] = _sum_of_sines(*fields, t[:, None])
        return out


def _sum_of_sines(amplitudes: Any, frequencies: Any, phases: Any, t: NDArray) -> NDArray:
    # SumOfSinesDriver's command; per sine a float or a row.
    out = np.zeros(np.broadcast_shapes(np.shape(amplitudes[0]), t.shape))
    for a, f, p in zip(amplitudes, frequencies, phases, strict=True):
        out = out + a * np.sin(TWO_PI * f * t + p)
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
        for name in ("times", "levels"):
            size = len(getattr(self, name))
            if size > MAX_SWITCHES:
                raise ParameterError(
                    f"step_sequence {name} must hold at most {MAX_SWITCHES} switches, got {size}"
                )
        times = check_floats_in_range(self.times, "step_sequence times", 0.0, MAX_DRIVER_TIME, "s")
        levels = check_floats_in_range(
            self.levels, "step_sequence levels", -MAX_AMPLITUDE, MAX_AMPLITUDE, "V"
        )
        if len(times) != len(levels) or not times:
            raise ParameterError(
                "step_sequence times and levels must have one equal length >= 1, "
                f"got {len(times)} and {len(levels)}"
            )
        if np.any(np.diff(np.array(times)) <= 0.0):  # (finite: checked)
            raise ParameterError(f"step_sequence times must increase, got {times}")
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "levels", levels)

    def command(self, t: NDArray[np.floating]) -> NDArray[np.float64]:  # noqa: D102
        t = time_array(t)
        idx = np.searchsorted(np.asarray(self.times), t, side="right")
        table = np.concatenate([[0.0], np.asarray(self.levels)])
        return table[idx]

    @classmethod
    def commands(cls, drivers: Sequence[OpenLoopDriver], t: NDArray[np.float64]) -> NDArray:  # noqa: D102
        t = time_array(t)
        if t.size > 1 and not np.all(t[1:] >= t[:-1]):
            return super().commands(drivers, t)
        out = np.empty((t.shape[0], len(drivers)))
        for j, driver in enumerate(drivers):
            # The switches at or before each time, counted from where each
            # switch falls among the (sorted) times: command's index, exactly.
            first = np.searchsorted(t, np.asarray(driver.times), side="left")  # type: ignore[attr-defined]
            idx = np.cumsum(np.bincount(first, minlength=t.shape[0] + 1)[: t.shape[0]])
            out[:, j] = np.concatenate([[0.0], driver.levels])[idx]  # type: ignore[attr-defined]
        return out
