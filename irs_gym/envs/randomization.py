"""Domain randomization of the as-built car: the ``randomize`` option of the envs."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from irs_gym.validation import ParameterError, check_in_range
from irs_gym.vehicles import Vehicle

__all__ = ["Randomization"]


@dataclass(frozen=True)
class Randomization:
    """Domain randomization of the as-built car, drawn per episode.

    Each field ``p`` listed in ``fractions`` is multiplied by a factor drawn
    uniformly from ``[1 - f, 1 + f]`` (``f`` its fraction) at every reset;
    the reset builds the perturbed plant vehicle from ``plant_vehicle``. The
    nominal ``vehicle`` (reference model, baselines) is never perturbed. The
    delay is not randomized.

    Parameters
    ----------
    fractions : tuple of (str, float)
        ``(field, fraction)`` pairs, fraction in ``[0, 1)``. Fields: the
        :class:`~irs_gym.vehicles.Chassis` fields in :attr:`CHASSIS_FIELDS`
        and ``front_``/``rear_`` plus a :class:`~irs_gym.vehicles.SteerActuator`
        field in :attr:`ACTUATOR_FIELDS`.
    """

    CHASSIS_FIELDS: ClassVar[tuple[str, ...]] = (
        "mass",
        "yaw_inertia",
        "cg_to_front",
        "cg_to_rear",
        "cornering_stiffness_front",
        "cornering_stiffness_rear",
    )
    ACTUATOR_FIELDS: ClassVar[tuple[str, ...]] = (
        "gain",
        "natural_frequency",
        "damping",
        "rate_limit",
    )
    FIELDS: ClassVar[tuple[str, ...]] = (
        *CHASSIS_FIELDS,
        "front_gain",
        "front_natural_frequency",
        "front_damping",
        "front_rate_limit",
        "rear_gain",
        "rear_natural_frequency",
        "rear_damping",
        "rear_rate_limit",
    )

    fractions: tuple[tuple[str, float], ...] = ()

    def __post_init__(self) -> None:
        out = {}
        for item in self.fractions:
            try:
                key, value = item
            except (TypeError, ValueError):
                raise ParameterError(
                    f"randomize entries must be (field, fraction) pairs, got {item!r}"
                ) from None
            if key not in self.FIELDS:
                raise ParameterError(f"unknown randomize field {key!r}; known: {list(self.FIELDS)}")
            out[key] = check_in_range(
                value, f"randomize[{key!r}]", 0.0, 1.0, "-", high_inclusive=False
            )
        object.__setattr__(self, "fractions", tuple(sorted(out.items())))

    @classmethod
    def parse(cls, value: Any) -> Randomization:
        """Build from the ``randomize=`` option.

        Parameters
        ----------
        value : None, float, dict or Randomization
            ``None`` or 0: none; a float: that fraction for every field; a
            dict: field -> fraction.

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
        if isinstance(value, int | float) and not isinstance(value, bool):
            fraction = check_in_range(value, "randomize", 0.0, 1.0, "-", high_inclusive=False)
            return cls(tuple((f, fraction) for f in cls.FIELDS)) if fraction > 0 else cls()
        raise ParameterError(
            f"randomize must be None, a fraction in [0, 1), or a dict field -> fraction; "
            f"got {value!r}"
        )

    @property
    def active(self) -> bool:
        """Whether any field is randomized."""
        return any(f > 0 for _, f in self.fractions)

    def sample(self, vehicle: Vehicle, rng: np.random.Generator) -> Vehicle:
        """Draw one perturbed vehicle.

        Always draws one uniform number per field of :attr:`FIELDS`, in that
        order, so the stream does not depend on which fields are randomized.

        Parameters
        ----------
        vehicle : Vehicle
            The as-built car to perturb.
        rng : numpy.random.Generator
            The episode's generator.

        Returns
        -------
        Vehicle
            The perturbed copy.
        """
        fractions = dict(self.fractions)
        draws = rng.uniform(-1.0, 1.0, size=len(self.FIELDS))
        factors = {
            name: 1.0 + fractions.get(name, 0.0) * u
            for name, u in zip(self.FIELDS, draws.tolist(), strict=True)
        }
        chassis = vehicle.chassis.scaled(**{f: factors[f] for f in self.CHASSIS_FIELDS})
        steer = {}
        for axle in ("front", "rear"):
            actuator = getattr(vehicle, f"{axle}_steer")
            steer[axle] = (
                None
                if actuator is None
                else actuator.scaled(**{f: factors[f"{axle}_{f}"] for f in self.ACTUATOR_FIELDS})
            )
        return vehicle.replace(
            chassis=chassis, front_steer=steer["front"], rear_steer=steer["rear"]
        )
