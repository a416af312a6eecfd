"""Named columns of the packed arrays the compiled simulators share.

The compiled kernels keep per-env quantities in float arrays, one column (or
block of columns) per quantity. This module names them: :func:`columns` and
:func:`blocks` generate the indices from the names, as an immutable named
tuple of ints (``PLANT_STATE.yaw_rate`` is 1). Numba reads a module-level
named tuple as a compile-time constant, so a kernel that writes
``state[e, PLANT_STATE.yaw_rate]`` costs what ``state[e, 1]`` costs.

The plant's layouts are here (they are the contract between
:mod:`irs_gym.dynamics` and the envs that read the plant after its period);
the parameter rows' layouts are beside the code that builds them
(:data:`irs_gym.dynamics.plant_row.PLANT_ROW`,
:data:`irs_gym.dynamics.reference.REFERENCE_ROW`) and the envs' own in
:mod:`irs_gym.envs.kernel`.
"""

from __future__ import annotations

from collections import namedtuple
from collections.abc import Sequence
from typing import Any

__all__ = [
    "COMMAND",
    "PLANT_FLAGS",
    "PLANT_READOUTS",
    "PLANT_STATE",
    "blocks",
    "columns",
    "names",
    "pack",
    "replace",
    "size",
]


def columns(name: str, names: Sequence[str]) -> Any:
    """Return the named tuple ``(names[0]=0, names[1]=1, ...)`` of type ``name``.

    Parameters
    ----------
    name : str
        The layout's type name.
    names : sequence of str
        Column names, valid identifiers, distinct.

    Returns
    -------
    NamedTuple of int
        Each column's index; ``len()`` is the number of columns and
        :func:`names` the names.
    """
    return namedtuple(name, tuple(names))(*range(len(names)))


def blocks(name: str, widths: Sequence[tuple[str, int]]) -> Any:
    """Return the first column of each named block of ``widths``, and ``end``, the total.

    Parameters
    ----------
    name : str
        The layout's type name.
    widths : sequence of (str, int)
        Block names and widths, in order.

    Returns
    -------
    NamedTuple of int
        Each block's first column, then ``end``: the number of columns.
    """
    starts, at = [], 0
    for _, width in widths:
        starts.append(at)
        at += int(width)
    return namedtuple(name, (*(n for n, _ in widths), "end"))(*starts, at)


def pack(layout: Any, **values: float) -> list[float]:
    """Return a row of a :func:`columns` layout from its columns' values, by name (others 0).

    Parameters
    ----------
    layout : NamedTuple of int
        The layout.
    **values : float
        Values of named columns.

    Returns
    -------
    list of float
        ``len(layout)`` values.
    """
    row = [0.0] * len(layout)
    for name, value in values.items():
        row[getattr(layout, name)] = float(value)
    return row


def names(record: Any) -> tuple[str, ...]:
    """Return the field names of a layout (or of any named-tuple record), in order."""
    return tuple(type(record).__match_args__)


def replace(record: Any, **changes: Any) -> Any:
    """Return a copy of a named-tuple record with the named fields replaced."""
    fields = dict(zip(names(record), record, strict=True))
    fields.update(changes)
    return type(record)(**fields)


def size(layout: Any) -> int:
    """Return the number of columns of a layout of :func:`columns` or :func:`blocks`."""
    return int(layout.end) if "end" in names(layout) else len(layout)


PLANT_STATE = columns(
    "PlantState",
    (
        "lateral_velocity",  # v [m/s]
        "yaw_rate",  # r [rad/s]
        "yaw_angle",  # psi [rad]
        "lateral_position",  # y [m]
        "front_angle",  # delta_f [rad]
        "front_rate",  # delta_f' [rad/s]
        "rear_angle",  # delta_r [rad]
        "rear_rate",  # delta_r' [rad/s]
    ),
)
"""Columns of an env's chain state (8: with ideal steer the servo rows hold ``gain * cmd``)."""

PLANT_FLAGS = columns(
    "PlantFlags",
    (
        "front_saturated",  # 1.0 where the period's front command was saturated
        "rear_saturated",
        "front_rate_limited",  # fraction of the period's plant steps rate-limited
        "rear_rate_limited",
    ),
)
"""Columns of the plant's per-period flags."""

PLANT_READOUTS = columns(
    "PlantReadouts",
    (
        "lateral_acceleration",  # at the period's end [m/s^2]
        "front_input",  # the command of the period's last plant step [V]
        "rear_input",
    ),
)
"""Columns of the plant's per-period readouts."""

COMMAND = columns("Command", ("front", "rear"))
"""The two command channels [V] (of the plant's commands and its delay line)."""
