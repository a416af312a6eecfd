"""Cornering stiffness from tire-rig data, as on the testbed.

The paper (Brennan & Alleyne 2000, section III-A) measures lateral force
against slip angle on a tire rig at several normal loads; the cornering
stiffness is the slope at zero slip (:func:`fit_cornering_stiffness`), and its
load dependence gives the axle stiffnesses of the bicycle model
(:meth:`CorneringStiffnessFit.axle_stiffness`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from irs_gym.validation import (
    ParameterError,
    check_positive,
    check_positive_int,
    check_size,
)

__all__ = ["CorneringStiffnessFit", "fit_cornering_stiffness"]


@dataclass(frozen=True)
class CorneringStiffnessFit:
    """Cornering stiffness per normal load and its load dependence.

    Attributes
    ----------
    normal_loads : ndarray, shape (k,)
        The rig's normal loads, sorted [N].
    stiffness : ndarray, shape (k,)
        Slope of lateral force vs slip at zero slip, per load [N/rad].
    force_offset : ndarray, shape (k,)
        Lateral force at zero slip (ply steer, conicity, rig offset) [N].
    load_coefficients : ndarray, shape (2,) or (1,)
        ``C(Fz) = p1 Fz + p2 Fz^2`` (or ``p1 Fz`` with a single load): the
        degressive load dependence, through the origin [1/rad, 1/(rad N)].
    """

    normal_loads: NDArray[np.float64]
    stiffness: NDArray[np.float64]
    force_offset: NDArray[np.float64]
    load_coefficients: NDArray[np.float64]

    @property
    def normalized_stiffness(self) -> NDArray[np.float64]:
        """Cornering stiffness per unit load, C / Fz, per load [1/rad]."""
        return self.stiffness / self.normal_loads

    def stiffness_at(self, normal_load: ArrayLike) -> NDArray[np.float64]:
        """Cornering stiffness of one tire at a normal load, from the load fit [N/rad].

        Parameters
        ----------
        normal_load : array_like
            Tire normal load Fz [N].

        Returns
        -------
        ndarray
            ``p1 Fz + p2 Fz^2`` [N/rad].
        """
        fz = np.asarray(normal_load, dtype=float)
        return sum(p * fz ** (i + 1) for i, p in enumerate(self.load_coefficients))

    def axle_stiffness(self, axle_load: float, tires: int = 2) -> float:
        """Cornering stiffness of an axle of ``tires`` equal tires [N/rad].

        Parameters
        ----------
        axle_load : float
            Static axle normal load, e.g. ``Chassis.normal_load_front`` [N].
        tires : int, optional
            Tires on the axle, sharing its load equally. Default 2.

        Returns
        -------
        float
            ``tires * C(axle_load / tires)`` [N/rad], the bicycle model's Cf or Cr.
        """
        load = check_positive(axle_load, "axle_load", "N")
        n = check_positive_int(tires, "tires")
        return float(n * self.stiffness_at(load / n))


def fit_cornering_stiffness(
    slip_angle: ArrayLike,
    lateral_force: ArrayLike,
    normal_load: ArrayLike,
    max_slip: float = math.radians(6.0),
    degree: int = 3,
    saturation_term: bool = True,
) -> CorneringStiffnessFit:
    """Cornering stiffness as the slope at zero slip of tire-rig data, per load.

    For each distinct normal load, a local model is fitted by least squares to
    the points with ``|slip| <= max_slip`` and its derivative at zero slip is
    the cornering stiffness (the tangent at zero slip of the paper's Fig. 7).
    The local model is a polynomial of ``degree`` plus, with
    ``saturation_term``, a term ``alpha |alpha|``: a brush tire starts to
    saturate as ``F = C alpha - C^2 / (3 mu Fz) alpha |alpha| + ...``, which no
    polynomial follows near zero, while a smooth (Pacejka-type) tire gives the
    term a coefficient near zero. The stiffnesses are then fitted against load
    by ``C = p1 Fz + p2 Fz^2``.

    Parameters
    ----------
    slip_angle : array_like, shape (n,)
        Slip angles [rad].
    lateral_force : array_like, shape (n,)
        Measured lateral forces [N], positive for positive slip.
    normal_load : array_like, shape (n,)
        The rig's normal load of each point [N]; points with equal values form
        one load case.
    max_slip : float, optional
        Half width of the slip window of the local fit [rad]; keep it below
        the saturation slip. Default 6 deg.
    degree : int, optional
        Degree of the local polynomial, 1 to 5. Default 3.
    saturation_term : bool, optional
        Add the ``alpha |alpha|`` term to the local model. Default True.

    Returns
    -------
    CorneringStiffnessFit
        Stiffness per load, the zero-slip offsets and the load dependence.
    """
    alpha = np.asarray(slip_angle, dtype=float).ravel()
    force = np.asarray(lateral_force, dtype=float).ravel()
    load = np.asarray(normal_load, dtype=float).ravel()
    if not (alpha.shape == force.shape == load.shape):
        raise ParameterError(
            "slip_angle, lateral_force and normal_load must have one length, got "
            f"{alpha.shape}, {force.shape}, {load.shape}"
        )
    if not (np.all(np.isfinite(alpha)) and np.all(np.isfinite(force)) and np.all(load > 0)):
        raise ParameterError("slip_angle and lateral_force must be finite, normal_load > 0 [N]")
    window = check_positive(max_slip, "max_slip", "rad")
    deg = check_size(degree, "degree", 5)
    loads = np.unique(load)
    stiffness, offset = [], []
    for fz in loads:
        sel = (load == fz) & (np.abs(alpha) <= window)
        x = alpha[sel] / window  # scaled to [-1, 1] for conditioning
        columns = [x**i for i in range(deg + 1)]
        if saturation_term:
            columns.append(x * np.abs(x))
        if x.size < len(columns) + 1:
            raise ParameterError(
                f"normal load {fz:g} N has {x.size} points with |slip| <= {window:g} rad; "
                f"the local fit needs at least {len(columns) + 1}"
            )
        coef = np.linalg.lstsq(np.column_stack(columns), force[sel], rcond=None)[0]
        stiffness.append(coef[1] / window)
        offset.append(coef[0])
    c = np.array(stiffness)
    n_coef = 1 if loads.size == 1 else 2
    basis = np.column_stack([loads ** (i + 1) for i in range(n_coef)])
    p = np.linalg.lstsq(basis, c, rcond=None)[0]
    return CorneringStiffnessFit(
        normal_loads=loads, stiffness=c, force_offset=np.array(offset), load_coefficients=p
    )
