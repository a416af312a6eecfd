"""The randomized drivers: a new maneuver drawn each episode (the training drivers).

A randomized driver's :meth:`~irs_gym.envs.driver_base.Driver.episode` draws
its parameters from the episode's generator and returns a fixed driver of
:mod:`irs_gym.envs.fixed_drivers`: :class:`MultisineDriver` a random sum of
sines, :class:`RandomDriver` (the training default) a random multi-sine, step
sequence, sine or chirp. Ranges are in volts [V], hertz [Hz] and seconds [s].
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass
from typing import Any, ClassVar, TypeVar

import numpy as np

from irs_gym.envs.driver_base import (
    TWO_PI,
    Driver,
    OpenLoopDriver,
    check_within,
    log_uniform,
    value_range,
)
from irs_gym.envs.fixed_drivers import (
    MAX_AMPLITUDE,
    MAX_DRIVER_TIME,
    MAX_FREQUENCY,
    MAX_SINES,
    MIN_DURATION,
    MIN_HOLD,
    ChirpDriver,
    SineDriver,
    StepSequenceDriver,
    SumOfSinesDriver,
)
from irs_gym.validation import ParameterError, check_size

__all__ = ["MultisineDriver", "RandomDriver"]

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
        object.__setattr__(
            self, "n_sines", check_size(self.n_sines, "multisine n_sines", MAX_SINES)
        )
        object.__setattr__(
            self, "amplitude", value_range(self.amplitude, "multisine amplitude", "V")
        )
        object.__setattr__(
            self, "frequency", value_range(self.frequency, "multisine frequency", "Hz")
        )
        check_within(self.amplitude, "multisine amplitude", 0.0, MAX_AMPLITUDE, "V")
        check_within(self.frequency, "multisine frequency", 0.0, MAX_FREQUENCY, "Hz")

    def episode(self, rng: np.random.Generator) -> SumOfSinesDriver:  # noqa: D102
        return _draw_sum_of_sines(rng, self.n_sines, self.amplitude, self.frequency)


def _draw_sum_of_sines(
    rng: np.random.Generator,
    n_sines: int,
    amplitude: tuple[float, float],
    frequency: tuple[float, float],
) -> SumOfSinesDriver:
    # MultisineDriver's draw (validated ranges in, a validated driver out).
    total = rng.uniform(*amplitude)
    weights = rng.dirichlet(np.ones(n_sines))
    freqs = log_uniform(rng, *frequency, size=n_sines)
    phases = rng.uniform(0.0, TWO_PI, n_sines)
    return _drawn(
        SumOfSinesDriver,
        amplitudes=tuple((total * weights).tolist()),
        frequencies=tuple(freqs.tolist()),
        phases=tuple(phases.tolist()),
    )


_D = TypeVar("_D", bound=Driver)


def _drawn(cls: type[_D], **fields: Any) -> _D:
    # A fixed driver of drawn parameters: each is a Python float (or a tuple of
    # them) drawn inside a range the randomized driver validated, so the class's
    # checks would pass it unchanged; they are skipped (hundreds of values per
    # episode at every reset). Fields not given take their defaults.
    driver = object.__new__(cls)
    for name, default in _field_defaults(cls):
        object.__setattr__(driver, name, fields.get(name, default))
    return driver


@functools.cache
def _field_defaults(cls: type) -> tuple[tuple[str, Any], ...]:
    return tuple((f.name, f.default) for f in dataclasses.fields(cls))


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
        object.__setattr__(self, "amplitude", value_range(self.amplitude, "random amplitude", "V"))
        object.__setattr__(self, "frequency", value_range(self.frequency, "random frequency", "Hz"))
        object.__setattr__(self, "hold", value_range(self.hold, "random hold", "s"))
        object.__setattr__(self, "sweep", value_range(self.sweep, "random sweep", "s"))
        check_within(self.amplitude, "random amplitude", 0.0, MAX_AMPLITUDE, "V")
        check_within(self.frequency, "random frequency", 0.0, MAX_FREQUENCY, "Hz")
        check_within(self.hold, "random hold", MIN_HOLD, MAX_DRIVER_TIME, "s")
        check_within(self.sweep, "random sweep", MIN_DURATION, MAX_DRIVER_TIME, "s")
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
            return _draw_sum_of_sines(rng, 4, self.amplitude, self.frequency)
        if kind == "steps":
            # Enough switches for 60 s; the env evaluates only what it needs.
            holds = rng.uniform(*self.hold, size=max(2, math.ceil(60.0 / self.hold[0])))
            times = np.concatenate([[0.0], np.cumsum(holds[:-1])])
            levels = rng.uniform(-a_high, a_high, size=times.size)
            return _drawn(
                StepSequenceDriver, times=tuple(times.tolist()), levels=tuple(levels.tolist())
            )
        if kind == "sine":
            return _drawn(
                SineDriver,
                amplitude=float(rng.uniform(a_low, a_high)),
                frequency=float(log_uniform(rng, *self.frequency)),
                phase=float(rng.uniform(0.0, TWO_PI)),
            )
        f_end = float(log_uniform(rng, *self.frequency))
        return _drawn(
            ChirpDriver,
            amplitude=float(rng.uniform(a_low, a_high)),
            start_frequency=self.frequency[0],
            end_frequency=max(f_end, self.frequency[0]),
            duration=float(rng.uniform(*self.sweep)),
        )
