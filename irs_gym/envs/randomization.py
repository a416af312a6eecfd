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
  plant steps.

:data:`AS_BUILT` is the identification uncertainty of the paper's procedure,
parameter by parameter; :data:`AS_BUILT_OOD` a wider, held-out set.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from irs_gym.validation import ParameterError, check_in_range, check_positive
from irs_gym.vehicles import Vehicle

__all__ = ["AS_BUILT", "AS_BUILT_OOD", "Randomization"]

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
        ``(field, (low, high))`` factor ranges, ``0 < low <= high``, or
        ``(field, f)`` fractions in ``[0, 1)``. Fields: ``FIELDS``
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
            ``None`` or 0: none; a fraction: that fraction for every chassis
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
        if isinstance(value, int | float) and not isinstance(value, bool):
            fraction = check_in_range(value, "randomize", 0.0, 1.0, "-", high_inclusive=False)
            fields = [f for f in cls.FIELDS if f != "delay"]
            return cls(tuple((f, fraction) for f in fields)) if fraction > 0 else cls()
        raise ParameterError(
            "randomize must be None, a fraction in [0, 1), 'as_built', 'as_built_ood' or a dict "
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
        self, vehicle: Vehicle, rng: np.random.Generator, plant_step: float = 0.001
    ) -> Vehicle:
        """Draw one as-built car.

        Parameters
        ----------
        vehicle : Vehicle
            The car to perturb.
        rng : numpy.random.Generator
            The episode's generator.
        plant_step : float, optional
            The plant step [s]: a drawn delay is rounded to whole steps.
            Default 0.001.

        Returns
        -------
        Vehicle
            The perturbed copy (same wheelbase).
        """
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
    # A fraction f -> (1 - f, 1 + f); a (low, high) pair of factors, 0 < low <= high.
    if isinstance(value, int | float) and not isinstance(value, bool):
        f = check_in_range(value, name, 0.0, 1.0, "-", high_inclusive=False)
        return (1.0 - f, 1.0 + f) if f else (1.0, 1.0)
    try:
        low, high = value
    except (TypeError, ValueError):
        raise ParameterError(
            f"{name} must be a fraction in [0, 1) or a (low, high) factor range, got {value!r}"
        ) from None
    low, high = check_positive(low, f"{name}[0]", "-"), check_positive(high, f"{name}[1]", "-")
    if low > high or not math.isfinite(high):
        raise ParameterError(f"{name} must have 0 < low <= high < inf, got {value!r}")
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
