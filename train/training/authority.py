"""A residual policy's authority: the gain on its learned correction, scheduled on speed.

A residual policy applies ``clip(base + gain(U) * scale * correction, -1, 1)``
(:mod:`train.training.residual`). ``gain(U)`` is an :class:`AuthoritySchedule`:
gains in ``[0, 1]`` at a few speeds, linear in between, held at the ends.
:mod:`train.training.residual_gate` chooses one per validation speed after
training and writes it to the run folder (:data:`AUTHORITY_FILE`);
:func:`read_authority` reads it back. The speed is the observation's own
``speed`` entry, the forward speed the policy acts at.

Why a schedule and not one gain: how much a learned correction helps depends
on speed (near the base's design speed the base is close to its best, away from
it the correction removes much of its error), so each validation speed gets the
gain that is best there without being worse than the base on any of its
validation cells.
"""

from __future__ import annotations

import itertools
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from irs_gym.validation import ParameterError

__all__ = ["AUTHORITY_FILE", "AuthoritySchedule", "read_authority"]

AUTHORITY_FILE = "residual_authority.json"
"""The run folder's record of the authority chosen on validation cars."""


@dataclass(frozen=True)
class AuthoritySchedule:
    """Gains on a residual's correction at some speeds; linear in between, held at the ends.

    Parameters
    ----------
    speeds : tuple of float
        Strictly increasing speeds [m/s].
    gains : tuple of float
        The gain at each speed, in ``[0, 1]`` [-].
    """

    speeds: tuple[float, ...]
    gains: tuple[float, ...]

    def __post_init__(self) -> None:
        speeds = tuple(float(u) for u in self.speeds)
        gains = tuple(float(g) for g in self.gains)
        if not speeds or len(speeds) != len(gains):
            raise ParameterError(
                f"AuthoritySchedule needs one gain per speed, got {len(speeds)} speeds "
                f"and {len(gains)} gains"
            )
        if any(not np.isfinite(u) for u in speeds) or any(
            b <= a for a, b in itertools.pairwise(speeds)
        ):
            raise ParameterError(f"AuthoritySchedule.speeds must increase strictly, got {speeds}")
        if any(not 0.0 <= g <= 1.0 for g in gains):
            raise ParameterError(f"AuthoritySchedule.gains must lie in [0, 1], got {gains}")
        object.__setattr__(self, "speeds", speeds)
        object.__setattr__(self, "gains", gains)

    @classmethod
    def constant(cls, gain: float) -> AuthoritySchedule:
        """Return one gain at every speed."""
        return cls((0.0,), (float(gain),))

    def gain_at(self, speed: ArrayLike) -> NDArray[np.float64]:
        """Return the gain at each speed [m/s] (``numpy.interp``: held past the ends)."""
        return np.interp(np.asarray(speed, dtype=np.float64), self.speeds, self.gains)

    def as_dict(self) -> dict[str, list[float]]:
        """Return ``{"speeds": [...], "gains": [...]}`` for JSON."""
        return {"speeds": list(self.speeds), "gains": list(self.gains)}


def read_authority(run_dir: str | Path) -> AuthoritySchedule:
    """Return a residual run's chosen authority (gain 1 everywhere when none was chosen).

    Parameters
    ----------
    run_dir : str or Path
        The run folder.

    Returns
    -------
    AuthoritySchedule
        The schedule of :data:`AUTHORITY_FILE`.

    Raises
    ------
    ParameterError
        When the file does not hold a schedule.
    """
    path = Path(run_dir) / AUTHORITY_FILE
    if not path.is_file():
        return AuthoritySchedule.constant(1.0)
    try:
        schedule = json.loads(path.read_text())["schedule"]
        return AuthoritySchedule(tuple(schedule["speeds"]), tuple(schedule["gains"]))
    except (ValueError, KeyError, TypeError) as err:
        raise ParameterError(f"{path} does not hold an authority schedule: {err}") from None
