"""Domain randomization of the as-built car: the ``randomize`` option of the envs.

At every reset the env draws the as-built car it simulates from
``plant_vehicle``: each randomized parameter is multiplied by a factor drawn
uniformly from its range. The nominal ``vehicle`` (reference model, scripted
baselines) is never perturbed. What a built car can and cannot differ in:

- the wheelbase is fixed by the chassis: ballast and build move the CG
  *along* it, so ``cg_to_front`` is drawn and ``cg_to_rear = L - cg_to_front``;
- mass, yaw inertia, both cornering stiffnesses, and each servo's gain,
  natural frequency, damping and rate limit are drawn independently;
- the communication delay may be drawn too (``delay``), rounded to whole
  plant steps;
- a drawn car must be stable, with a margin, at every speed the env runs at
  (its open loop: the linear bicycle model): a car whose steady-state yaw
  gain ``U / (L + K_us U^2)`` at the top speed ``U`` is negative (unstable) or
  more than :data:`MAX_YAW_GAIN_RATIO` times that of the car it is drawn from
  (an oversteering car near or past its critical speed, whose yaw rate would
  grow without bound) is rejected and drawn again from the same generator, so
  the draw stays reproducible from the seed; after :data:`MAX_DRAWS`
  rejections in a row the reset raises. With it the observations of
  ``randomize=0.9`` stay inside the observation space from 4.5 to 40 m/s
  under zero and bang-bang rear commands. (Near 100 m/s, the top of the
  speed range, a rear command at the yaw resonance drives even the nominal
  irs2 past the 50 rad/s yaw-rate bound of the observation space.)

Factor ranges are bounded: a fraction in ``[0, 0.999]``
(:data:`MAX_FRACTION`), a ``(low, high)`` pair in ``[0.001, 10]``
(:data:`MIN_FACTOR`, :data:`MAX_FACTOR`).

:data:`AS_BUILT` is the identification uncertainty of the paper's procedure,
parameter by parameter; :data:`AS_BUILT_OOD` a wider, held-out set.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from irs_gym.validation import ParameterError, check_in_range, is_real
from irs_gym.vehicles import Chassis, Vehicle

__all__ = [
    "AS_BUILT",
    "AS_BUILT_OOD",
    "MAX_DRAWS",
    "MAX_FACTOR",
    "MAX_FRACTION",
    "MAX_YAW_GAIN_RATIO",
    "MIN_FACTOR",
    "Randomization",
    "is_stable_enough",
]

MAX_FRACTION = 0.999
"""Largest randomization fraction ``f`` (factors ``[1 - f, 1 + f]``) [-]."""

MIN_FACTOR = 1e-3
"""Smallest factor of a ``(low, high)`` randomization range [-]."""

MAX_FACTOR = 10.0
"""Largest factor of a ``(low, high)`` randomization range [-]."""

MAX_YAW_GAIN_RATIO = 4.0
"""Largest steady-state yaw gain of a drawn car over the undrawn car's, at the top speed [-].

The gain is ``U / (L + K_us U^2)``, and ``L + K_us U^2`` is, up to a positive
factor, the constant term ``D(0)`` of the bicycle model's characteristic
polynomial (its other coefficient is always positive): the car is stable
exactly when it is positive, and the ratio bounds how close to its critical
speed a drawn car may be.
"""

MAX_DRAWS = 100
"""Draws of an as-built car at one reset before an unstable draw raises."""


def is_stable_enough(chassis: Chassis, speed: float, nominal: Chassis) -> bool:
    """Whether a drawn chassis is stable at a speed, with the margin :data:`MAX_YAW_GAIN_RATIO`.

    Parameters
    ----------
    chassis : Chassis
        The drawn car's chassis.
    speed : float
        Forward speed U [m/s].
    nominal : Chassis
        The chassis it was drawn from (same wheelbase ``L``).

    Returns
    -------
    bool
        ``L + K_us U^2 > 0`` (stable) and, where the nominal chassis is stable
        at ``speed``, ``L + K_us U^2 >= (L + K_us0 U^2) / MAX_YAW_GAIN_RATIO``
        (a steady-state yaw gain at most that many times the nominal's).
    """
    u2 = speed * speed
    d = chassis.wheelbase + chassis.understeer_gradient * u2
    d0 = nominal.wheelbase + nominal.understeer_gradient * u2
    return d > 0.0 and d >= d0 / MAX_YAW_GAIN_RATIO


_DRAW_ORDER = (
    "mass",
    "yaw_inertia",
    "cg_to_front",
    "cornering_stiffness_front",
    "cornering_stiffness_rear",
    "front_gain",
    "front_natural_frequency",
    "front_damping",
    "front_rate_limit",
    "rear_gain",
    "rear_natural_frequency",
    "rear_damping",
    "rear_rate_limit",
    "delay",
)
"""One uniform number per slot, in this order, at every draw."""


@dataclass(frozen=True)
class Randomization:
    """Domain randomization of the as-built car, drawn per episode.

    Each listed field is multiplied by a factor ``low + (high - low) u`` with
    ``u`` uniform in ``[0, 1)``: a fraction ``f`` is the range ``[1 - f, 1 +
    f]``, a pair ``(low, high)`` the range ``[low, high]``.

    Parameters
    ----------
    ranges : tuple of (str, (float, float))
        ``(field, (low, high))`` factor ranges, ``0.001 <= low <= high <=
        10``, or ``(field, f)`` fractions in ``[0, 0.999]``. Fields: ``FIELDS``
        (chassis fields, ``front_``/``rear_`` plus a servo field, ``delay``).
        ``cg_to_front`` moves the CG along the fixed wheelbase.

    Notes
    -----
    A draw always takes one uniform number per field of ``FIELDS``, in
    that order, so the stream does not depend on which fields are randomized.
    """

    CHASSIS_FIELDS: ClassVar[tuple[str, ...]] = (
        "mass",
        "yaw_inertia",
        "cg_to_front",
        "cornering_stiffness_front",
        "cornering_stiffness_rear",
    )
    ACTUATOR_FIELDS: ClassVar[tuple[str, ...]] = (
        "gain",
        "natural_frequency",
        "damping",
        "rate_limit",
    )
    FIELDS: ClassVar[tuple[str, ...]] = _DRAW_ORDER

    ranges: tuple[tuple[str, tuple[float, float]], ...] = ()

    def __post_init__(self) -> None:
        out = {}
        for item in self.ranges:
            try:
                key, value = item
            except (TypeError, ValueError):
                raise ParameterError(
                    "randomize entries must be (field, fraction or (low, high)) pairs, "
                    f"got {item!r}"
                ) from None
            if key == "cg_to_rear":
                raise ParameterError(
                    "randomize field 'cg_to_rear' is gone: the CG moves along the fixed wheelbase; "
                    "randomize 'cg_to_front' (cg_to_rear = wheelbase - cg_to_front)"
                )
            if key not in self.FIELDS:
                raise ParameterError(f"unknown randomize field {key!r}; known: {list(self.FIELDS)}")
            out[key] = _factor_range(value, f"randomize[{key!r}]")
        object.__setattr__(self, "ranges", tuple(sorted(out.items())))

    @classmethod
    def parse(cls, value: Any) -> Randomization:
        """Build from the ``randomize=`` option.

        Parameters
        ----------
        value : None, float, str, dict or Randomization
            ``None`` or 0: none; a fraction in ``[0, 0.999]``: that fraction for every chassis
            and servo field (not the delay); ``"as_built"`` or
            ``"as_built_ood"``: :data:`AS_BUILT`, :data:`AS_BUILT_OOD`; a dict:
            field -> fraction or ``(low, high)``.

        Returns
        -------
        Randomization
            The settings.
        """
        if value is None:
            return cls()
        if isinstance(value, cls):
            return value
        if isinstance(value, dict):
            return cls(tuple(value.items()))
        if isinstance(value, str):
            presets = {"as_built": AS_BUILT, "as_built_ood": AS_BUILT_OOD}
            if value not in presets:
                raise ParameterError(
                    f"randomize must be one of {sorted(presets)} as a name, got {value!r}"
                )
            return presets[value]
        if is_real(value):
            fraction = check_in_range(value, "randomize", 0.0, MAX_FRACTION, "-")
            fields = [f for f in cls.FIELDS if f != "delay"]
            return cls(tuple((f, fraction) for f in fields)) if fraction > 0 else cls()
        raise ParameterError(
            f"randomize must be None, a fraction in [0, {MAX_FRACTION:g}], 'as_built', "
            "'as_built_ood' or a dict "
            f"field -> fraction or (low, high); got {value!r}"
        )

    @property
    def active(self) -> bool:
        """Whether any field is randomized."""
        return any(low != 1.0 or high != 1.0 for _, (low, high) in self.ranges)

    def factor_range(self, field: str) -> tuple[float, float]:
        """Return the ``(low, high)`` factor range of ``field`` (``(1, 1)``: not randomized)."""
        return dict(self.ranges).get(field, (1.0, 1.0))

    def longest_delay(self, vehicle: Vehicle) -> float:
        """Return the longest delay a draw can give ``vehicle`` [s]."""
        return vehicle.delay * self.factor_range("delay")[1]

    @classmethod
    def factors_of(cls, car: Vehicle, nominal: Vehicle) -> dict[str, float]:
        """Return the factor of every field of ``FIELDS`` that turns ``nominal`` into ``car``.

        Parameters
        ----------
        car : Vehicle
            A drawn as-built car.
        nominal : Vehicle
            The car it was drawn from.

        Returns
        -------
        dict of str to float
            ``car's value / nominal's value`` per field (1 for a field the
            nominal car does not have, such as a missing rear servo or a zero
            delay).
        """
        out: dict[str, float] = {}
        for name in cls.CHASSIS_FIELDS:
            out[name] = getattr(car.chassis, name) / getattr(nominal.chassis, name)
        for axle in ("front", "rear"):
            built, base = getattr(car, f"{axle}_steer"), getattr(nominal, f"{axle}_steer")
            for name in cls.ACTUATOR_FIELDS:
                ok = built is not None and base is not None
                out[f"{axle}_{name}"] = getattr(built, name) / getattr(base, name) if ok else 1.0
        out["delay"] = car.delay / nominal.delay if nominal.delay > 0 else 1.0
        return out

    def sample(
        self,
        vehicle: Vehicle,
        rng: np.random.Generator,
        plant_step: float = 0.001,
        *,
        max_speed: float | None = None,
    ) -> Vehicle:
        """Draw one as-built car (stable at ``max_speed``: drawn again until it is).

        Parameters
        ----------
        vehicle : Vehicle
            The car to perturb.
        rng : numpy.random.Generator
            The episode's generator.
        plant_step : float, optional
            The plant step [s]: a drawn delay is rounded to whole steps.
            Default 0.001.
        max_speed : float, optional
            The env's top speed [m/s]: a car that fails
            :func:`is_stable_enough` there is drawn again from ``rng`` (the
            first draw that passes is returned, so the result is reproducible
            from the generator's state). ``None`` (default): no check.

        Returns
        -------
        Vehicle
            The perturbed copy (same wheelbase).

        Raises
        ------
        ParameterError
            If :data:`MAX_DRAWS` draws in a row fail the stability check.
        """
        for _ in range(MAX_DRAWS):
            car = self._draw(vehicle, rng, plant_step)
            if max_speed is None or is_stable_enough(car.chassis, max_speed, vehicle.chassis):
                return car
        raise ParameterError(
            f"randomize: {MAX_DRAWS} as-built cars drawn in a row from {vehicle.name!r} were "
            f"unstable at {max_speed:g} m/s, or had more than {MAX_YAW_GAIN_RATIO:g} times its "
            "steady-state yaw gain there; narrow the randomization of the chassis or lower the "
            "speed"
        )

    def _draw(self, vehicle: Vehicle, rng: np.random.Generator, plant_step: float) -> Vehicle:
        # One draw of sample(), unchecked.
        draws = rng.uniform(0.0, 1.0, size=len(_DRAW_ORDER)).tolist()
        ranges = dict(self.ranges)
        factors = {}
        for name, u in zip(_DRAW_ORDER, draws, strict=True):
            if name in ranges:
                low, high = ranges[name]
                factors[name] = low + (high - low) * u
        c = vehicle.chassis
        chassis = c.scaled(**{f: factors.get(f, 1.0) for f in self.CHASSIS_FIELDS if f in factors})
        if "cg_to_front" in factors:
            chassis = dataclasses.replace(chassis, cg_to_rear=c.wheelbase - chassis.cg_to_front)
        steer = {}
        for axle in ("front", "rear"):
            actuator = getattr(vehicle, f"{axle}_steer")
            scale = {
                f: factors[f"{axle}_{f}"] for f in self.ACTUATOR_FIELDS if f"{axle}_{f}" in factors
            }
            steer[axle] = actuator if actuator is None or not scale else actuator.scaled(**scale)
        delay = vehicle.delay
        if "delay" in factors:
            delay = round(vehicle.delay * factors["delay"] / plant_step) * plant_step
        return vehicle.replace(
            chassis=chassis, front_steer=steer["front"], rear_steer=steer["rear"], delay=delay
        )


def _factor_range(value: Any, name: str) -> tuple[float, float]:
    # A fraction f -> (1 - f, 1 + f); a (low, high) pair of factors, low <= high.
    if is_real(value):
        f = check_in_range(value, name, 0.0, MAX_FRACTION, "-")
        return (1.0 - f, 1.0 + f) if f else (1.0, 1.0)
    try:
        low, high = value
    except (TypeError, ValueError):
        raise ParameterError(
            f"{name} must be a fraction in [0, {MAX_FRACTION:g}] or a (low, high) factor range, "
            f"got {value!r}"
        ) from None
    low = check_in_range(low, f"{name}[0]", MIN_FACTOR, MAX_FACTOR, "-")
    high = check_in_range(high, f"{name}[1]", MIN_FACTOR, MAX_FACTOR, "-")
    if low > high:
        raise ParameterError(f"{name} must have low <= high, got {value!r}")
    return (low, high)


AS_BUILT = Randomization(
    (
        # Mass on a scale, ballast included: +-1 % (a kitchen or postal scale
        # reads 4 kg to +-10 g; the battery and wiring are weighed with the car).
        ("mass", 0.01),
        # Yaw inertia from the torsional pendulum (the paper's 0.0730 kg m^2 from
        # its decay rate and frequency): +-5 % (the fixture's own inertia and the
        # wire's stiffness enter the result).
        ("yaw_inertia", 0.05),
        # CG by balancing on an edge: +-3 % of a (+-3.5 mm of 115 mm).
        ("cg_to_front", 0.03),
        # Cornering stiffness from the tire rig at three normal loads: +-15 %
        # (the slope at zero slip of noisy force data, on the rig's surface, not
        # the belt's: the least certain number).
        ("cornering_stiffness_front", 0.15),
        ("cornering_stiffness_rear", 0.15),
        # Servo gain from a static steer-angle calibration: +-5 %; natural
        # frequency and damping from a step or sweep: +-10 %, +-15 %; the
        # gearing's rate limit from a large step: +-10 %.
        ("front_gain", 0.05),
        ("front_natural_frequency", 0.10),
        ("front_damping", 0.15),
        ("front_rate_limit", 0.10),
        ("rear_gain", 0.05),
        ("rear_natural_frequency", 0.10),
        ("rear_damping", 0.15),
        ("rear_rate_limit", 0.10),
    )
)
"""The identification uncertainty of the paper's procedure, per parameter (see the source)."""

AS_BUILT_OOD = Randomization(
    (
        *((name, 0.25) for name in Randomization.FIELDS if name != "delay"),
        # A longer and uncertain delay: 15 ms nominal, 15 to 25 ms.
        ("delay", (1.0, 25.0 / 15.0)),
    )
)
"""A wider set held out from training: +-25 % on every parameter, the delay 1 to 5/3 times."""
