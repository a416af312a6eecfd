"""The car's footprint on the belt: its corners and their distance to the belt's edges.

The footprint is the car body's rectangle (:class:`~irs_gym.vehicles.Body`)
centred on the CG and aligned with the heading, in the belt frame of
:mod:`irs_gym.dynamics.treadmill.belt` (origin at the belt centre, ``x`` along the
belt). The compiled scalar functions (:func:`corner`, :func:`edge_distance`,
:func:`footprint_margin`) are what the treadmill env runs per step; the array
functions loop over them.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from irs_gym.dynamics.compiled import jit
from irs_gym.dynamics.treadmill.params import BeltParams
from irs_gym.validation import ParameterError
from irs_gym.vehicles import Body

__all__ = [
    "body_corners",
    "corner",
    "edge_distance",
    "edge_margin",
    "footprint_margin",
    "off_belt",
]


@jit()
def corner(x: float, y: float, psi: float, along: float, across: float) -> tuple[float, float]:
    """Return a footprint corner in the belt frame (compiled).

    Parameters
    ----------
    x, y, psi : float
        The car's pose [m, m, rad].
    along, across : float
        The corner's offsets from the CG along and across the heading [m].

    Returns
    -------
    tuple of 2 float
        ``x + cos(psi) along - sin(psi) across``, ``y + sin(psi) along + cos(psi) across`` [m].
    """
    c, s = math.cos(psi), math.sin(psi)
    return x + c * along - s * across, y + s * along + c * across


@jit()
def edge_distance(cx: float, cy: float, half_length: float, half_width: float) -> float:
    """Signed distance of a point to the nearest belt edge, ``min(L/2 - |x|, W/2 - |y|)`` [m]."""
    return min(half_length - abs(cx), half_width - abs(cy))


_CORNER_SIGNS = np.array([[1.0, 1.0], [1.0, -1.0], [-1.0, -1.0], [-1.0, 1.0]])
"""Front-left, front-right, rear-right, rear-left corners in half lengths and widths."""


@jit()
def footprint_margin(
    x: float, y: float, psi: float, half_l: float, half_w: float, belt_l: float, belt_w: float
) -> float:
    """Distance of the car's worst corner to the nearest belt edge [m] (compiled).

    Parameters
    ----------
    x, y, psi : float
        The car's pose [m, m, rad].
    half_l, half_w : float
        Half the footprint's length and width [m].
    belt_l, belt_w : float
        Half the belt's length and width [m].

    Returns
    -------
    float
        :func:`edge_margin` of :func:`body_corners` for one car.
    """
    margin = math.inf
    for k in range(4):
        cx, cy = corner(x, y, psi, _CORNER_SIGNS[k, 0] * half_l, _CORNER_SIGNS[k, 1] * half_w)
        margin = min(margin, edge_distance(cx, cy, belt_l, belt_w))
    return margin


@jit()
def _corners(pose: NDArray, half_l: float, half_w: float, out: NDArray) -> None:
    for i in range(pose.shape[0]):
        for k in range(4):
            out[i, k, 0], out[i, k, 1] = corner(
                pose[i, 0], pose[i, 1], pose[i, 2],
                _CORNER_SIGNS[k, 0] * half_l, _CORNER_SIGNS[k, 1] * half_w,
            )  # fmt: skip


@jit()
def _margins(corners: NDArray, half_length: float, half_width: float, out: NDArray) -> None:
    for i in range(corners.shape[0]):
        m = math.inf
        for k in range(corners.shape[1]):
            m = min(m, edge_distance(corners[i, k, 0], corners[i, k, 1], half_length, half_width))
        out[i] = m


def body_corners(body: Body, pose: ArrayLike) -> NDArray[np.float64]:
    """Return the four corners of the car's rectangular footprint in the belt frame.

    The footprint is centred on the pose's point (the CG) and aligned with
    its heading.

    Parameters
    ----------
    body : Body
        Footprint length and width [m] (``Vehicle.body``).
    pose : array_like, shape (n_envs, 3)
        ``[x, y, psi]`` per env [m, m, rad] (see :func:`~irs_gym.dynamics.treadmill.belt.car_pose`).

    Returns
    -------
    ndarray, shape (n_envs, 4, 2)
        ``(x, y)`` of the front-left, front-right, rear-right and rear-left
        corners [m].
    """
    p = np.ascontiguousarray(pose, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ParameterError(f"pose must have shape (n_envs, 3), got {p.shape}")
    out = np.empty((p.shape[0], 4, 2))
    _corners(p, 0.5 * body.length, 0.5 * body.width, out)
    return out


def _check_corners(corners: ArrayLike) -> NDArray[np.float64]:
    c = np.ascontiguousarray(corners, dtype=float)
    if c.ndim != 3 or c.shape[2] != 2:
        raise ParameterError(f"corners must have shape (n_envs, n_corners, 2), got {c.shape}")
    return c


def off_belt(belt: BeltParams, corners: ArrayLike) -> NDArray[np.bool_]:
    """Whether any corner of each car lies outside the belt rectangle.

    A corner exactly on an edge is on the belt.

    Parameters
    ----------
    belt : BeltParams
        Belt size.
    corners : array_like, shape (n_envs, n_corners, 2)
        Corner coordinates [m] (see :func:`body_corners`).

    Returns
    -------
    ndarray of bool, shape (n_envs,)
        ``True`` where some corner has ``|x| > length / 2`` or ``|y| > width / 2``
        (where :func:`edge_margin` is negative).
    """
    return edge_margin(belt, corners) < 0.0


def edge_margin(belt: BeltParams, corners: ArrayLike) -> NDArray[np.float64]:
    """Distance from each car's worst corner to the nearest belt edge [m].

    Positive while every corner is on the belt, negative once one is off
    (then it is minus the worst overshoot along ``x`` or ``y``); useful for
    shaping rewards or warnings before :func:`off_belt` fires.

    Parameters
    ----------
    belt : BeltParams
        Belt size.
    corners : array_like, shape (n_envs, n_corners, 2)
        Corner coordinates [m] (see :func:`body_corners`).

    Returns
    -------
    ndarray, shape (n_envs,)
        ``min over corners of min(length / 2 - |x|, width / 2 - |y|)`` [m].
    """
    c = _check_corners(corners)
    out = np.empty(c.shape[0])
    _margins(c, belt.half_length, belt.half_width, out)
    return out
