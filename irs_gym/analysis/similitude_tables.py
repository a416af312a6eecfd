"""The similitude table of the catalogue: the paper's Table II.

:func:`similitude_table` lists the Pi groups, the friction group and the
normalized poles of several cars (by default every catalogue car, each at its
design speed); :func:`similitude_table_markdown` renders the rows as a
Markdown table. The algebra is :mod:`irs_gym.analysis.similitude`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from irs_gym.analysis.similitude import (
    PI_GROUP_FORMULAS,
    PI_GROUPS,
    friction_group,
    normalized_poles,
    pi_groups,
)
from irs_gym.catalogue import get_vehicle, list_vehicles
from irs_gym.validation import ParameterError, check_positive
from irs_gym.vehicles import Vehicle

__all__ = [
    "SCALE_WHEELBASE_LIMIT",
    "SimilitudeRow",
    "similitude_table",
    "similitude_table_markdown",
]

SCALE_WHEELBASE_LIMIT = 1.0
"""Wheelbase below which :func:`similitude_table` calls a car a scale car [m]."""


@dataclass(frozen=True)
class SimilitudeRow:
    """One car at one speed in a similitude table.

    Attributes
    ----------
    name : str
        Vehicle name.
    kind : str
        ``"scale"`` (wheelbase below 1 m) or ``"full-size"``.
    speed : float
        Forward speed U [m/s].
    wheelbase : float
        L [m].
    mass : float
        m [kg].
    groups : dict of str to float
        The five Pi groups (:func:`pi_groups`).
    friction_group : float
        ``mu g L / U^2`` (:func:`friction_group`).
    poles : ndarray of complex, shape (2,)
        Normalized poles ``s L / U`` (:func:`normalized_poles`).
    """

    name: str
    kind: str
    speed: float
    wheelbase: float
    mass: float
    groups: dict[str, float]
    friction_group: float
    poles: NDArray[np.complex128]


def similitude_table(
    vehicles: Sequence[Vehicle | str] | None = None,
    speeds: Mapping[str, float] | None = None,
) -> list[SimilitudeRow]:
    """Pi groups and normalized poles of several cars: the paper's Table II.

    Parameters
    ----------
    vehicles : sequence of Vehicle or str, optional
        The cars (catalogue names or vehicles). Default: every catalogue car
        (:func:`~irs_gym.catalogue.list_vehicles`).
    speeds : mapping of str to float, optional
        Speed per vehicle name [m/s]; a car not in it runs at its
        ``design_speed`` (IRS cars at their treadmill design speed, full-size
        cars at highway speed in the catalogue).

    Returns
    -------
    list of SimilitudeRow
        Scale cars first, then full-size cars, each group in the given order.
    """
    if vehicles is None:
        vehicles = list_vehicles()
    speeds = dict(speeds or {})
    rows = []
    for item in vehicles:
        vehicle = get_vehicle(item) if isinstance(item, str) else item
        if not isinstance(vehicle, Vehicle):
            raise ParameterError(f"vehicles must hold Vehicle objects or names, got {item!r}")
        speed = check_positive(
            speeds.pop(vehicle.name, vehicle.design_speed), f"speeds[{vehicle.name!r}]", "m/s"
        )
        c = vehicle.chassis
        rows.append(
            SimilitudeRow(
                name=vehicle.name,
                kind="scale" if c.wheelbase < SCALE_WHEELBASE_LIMIT else "full-size",
                speed=speed,
                wheelbase=c.wheelbase,
                mass=c.mass,
                groups=pi_groups(c, speed),
                friction_group=friction_group(c, speed),
                poles=normalized_poles(c, speed),
            )
        )
    if speeds:
        raise ParameterError(f"speeds names vehicles not in the table: {sorted(speeds)}")
    return sorted(rows, key=lambda r: r.kind != "scale")


def _format_poles(poles: NDArray[np.complex128]) -> str:
    p = np.sort_complex(poles)
    if abs(p[0].imag) > 1e-12 * max(1.0, abs(p[0])):
        return f"{p[1].real:.3f} ± {abs(p[1].imag):.3f}j"
    return f"{p[0].real:.3f}, {p[1].real:.3f}"


def similitude_table_markdown(rows: Sequence[SimilitudeRow]) -> str:
    """Render :func:`similitude_table` rows as a Markdown table.

    Parameters
    ----------
    rows : sequence of SimilitudeRow
        The rows.

    Returns
    -------
    str
        A GitHub-flavoured Markdown table, one line per car, ending in a newline.
    """
    head = (
        ["vehicle", "kind", "U [m/s]", "L [m]", "m [kg]"]
        + [PI_GROUP_FORMULAS[k] for k in PI_GROUPS]
        + ["mu g L/U^2", "poles s L/U"]
    )
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        cells = [r.name, r.kind, f"{r.speed:.2f}", f"{r.wheelbase:.3f}", f"{r.mass:.4g}"]
        cells += [f"{r.groups[k]:.4f}" for k in PI_GROUPS]
        cells += [f"{r.friction_group:.4f}", _format_poles(r.poles)]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
