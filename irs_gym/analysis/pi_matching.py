"""Ballast and treadmill speed that make a scaled car match a full-size car's Pi groups.

A scaled car is matched to a full-size one by its treadmill speed and by
ballast: point masses along its x axis move the CG, add mass and yaw inertia
(:func:`add_point_masses`). :func:`match_pi_groups` searches the speed and the
ballast masses that bring the five Pi groups
(:func:`~irs_gym.analysis.similitude.pi_groups`) closest to the target's, and
reports the residual mismatch (:class:`PiMatch`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import scipy.optimize
from numpy.typing import ArrayLike, NDArray

from irs_gym.analysis.similitude import (
    PI_GROUPS,
    dimensionless_matrices,
    pi_group_values,
    pi_groups,
)
from irs_gym.validation import (
    ParameterError,
    check_in_range,
    check_nonnegative,
    check_positive,
)
from irs_gym.vehicles import Chassis, Vehicle, chassis_of

__all__ = ["TREADMILL_MAX_SPEED", "PiMatch", "add_point_masses", "match_pi_groups"]

TREADMILL_MAX_SPEED = 6.7
"""Top belt speed of the IRS treadmill, 15 mi/h [m/s]."""


def add_point_masses(
    chassis: Chassis,
    masses: ArrayLike,
    positions: ArrayLike,
    cornering_load_exponent: float = 0.0,
) -> Chassis:
    """Return the chassis with point masses (ballast) added along its x axis.

    The new mass is ``M = m + sum m_i``; the CG moves forward by ``x_c = sum
    m_i x_i / M`` (so ``a' = a - x_c``, ``b' = b + x_c``); the yaw inertia
    about the new CG follows from the parallel-axis theorem, ``Iz' = Iz + m
    x_c^2 + sum m_i (x_i - x_c)^2`` (point masses have no inertia of their own).

    Parameters
    ----------
    chassis : Chassis
        The unballasted car.
    masses : array_like, shape (k,)
        Ballast masses, >= 0 [kg].
    positions : array_like, shape (k,)
        Their x positions, measured forward from the unballasted car's CG [m].
    cornering_load_exponent : float, optional
        How the axle cornering stiffness follows its static normal load:
        ``C' = C (Fz' / Fz) ** exponent``. 0 (default) keeps the identified
        stiffnesses; 1 is a load-proportional tire (``C = C_S Fz``).

    Returns
    -------
    Chassis
        The ballasted chassis.
    """
    if not isinstance(chassis, Chassis):
        raise ParameterError(f"chassis must be a Chassis, got {chassis!r}")
    m_i = np.atleast_1d(np.asarray(masses, dtype=float))
    x_i = np.atleast_1d(np.asarray(positions, dtype=float))
    if m_i.shape != x_i.shape or m_i.ndim != 1:
        raise ParameterError(
            f"masses and positions must be 1-D of one length, got shapes {m_i.shape}, {x_i.shape}"
        )
    if not (np.all(np.isfinite(m_i)) and np.all(m_i >= 0)):
        raise ParameterError(f"masses must be finite numbers >= 0 [kg], got {m_i}")
    if not np.all(np.isfinite(x_i)):
        raise ParameterError(f"positions must be finite [m], got {x_i}")
    k = check_in_range(cornering_load_exponent, "cornering_load_exponent", 0.0, 2.0, "-")
    m0 = chassis.mass
    M = m0 + m_i.sum()
    x_c = float(m_i @ x_i) / M
    a = chassis.cg_to_front - x_c
    b = chassis.cg_to_rear + x_c
    if a <= 0 or b <= 0:
        raise ParameterError(
            f"ballast moves the CG by {x_c:.4g} m, outside the wheelbase (a={a:.4g}, b={b:.4g} m)"
        )
    iz = chassis.yaw_inertia + m0 * x_c * x_c + float(m_i @ (x_i - x_c) ** 2)
    L = chassis.wheelbase
    load_front = (M * b) / (m0 * chassis.cg_to_rear)  # Fz' / Fz, front
    load_rear = (M * a) / (m0 * chassis.cg_to_front)
    return dataclasses.replace(
        chassis,
        mass=M,
        yaw_inertia=iz,
        cg_to_front=a,
        cg_to_rear=L - a,
        cornering_stiffness_front=chassis.cornering_stiffness_front * load_front**k,
        cornering_stiffness_rear=chassis.cornering_stiffness_rear * load_rear**k,
    )


@dataclass(frozen=True)
class PiMatch:
    """Result of :func:`match_pi_groups`.

    Attributes
    ----------
    speed : float
        Treadmill speed of the scaled car [m/s].
    masses : ndarray, shape (k,)
        Ballast mass at each position [kg].
    positions : ndarray, shape (k,)
        The ballast positions, forward of the unballasted CG [m].
    chassis : Chassis
        The ballasted chassis.
    groups : dict of str to float
        Its Pi groups at ``speed``.
    target_groups : dict of str to float
        The target's Pi groups.
    relative_error : dict of str to float
        ``groups / target_groups - 1`` per group [-]: the residual mismatch.
    max_relative_error : float
        Largest absolute relative error [-].
    pole_error : float
        Largest distance between the two cars' normalized poles, relative to
        the target's largest normalized pole magnitude [-].
    success : bool
        Whether the optimizer converged.
    message : str
        The optimizer's message.
    """

    speed: float
    masses: NDArray[np.float64]
    positions: NDArray[np.float64]
    chassis: Chassis
    groups: dict[str, float]
    target_groups: dict[str, float]
    relative_error: dict[str, float]
    max_relative_error: float
    pole_error: float
    success: bool
    message: str

    def vehicle(self, base: Vehicle) -> Vehicle:
        """Return ``base`` with the ballasted chassis and the matched design speed.

        Parameters
        ----------
        base : Vehicle
            The scaled car that was ballasted.

        Returns
        -------
        Vehicle
            A copy named ``<base>_ballasted``.
        """
        return base.replace(
            name=f"{base.name}_ballasted", chassis=self.chassis, design_speed=self.speed
        )


def _pole_distance(groups_a: Mapping[str, float], groups_b: Mapping[str, float]) -> float:
    pa = np.sort_complex(np.linalg.eigvals(dimensionless_matrices(groups_a)[0][:2, :2]))
    pb = np.sort_complex(np.linalg.eigvals(dimensionless_matrices(groups_b)[0][:2, :2]))
    return float(np.max(np.abs(pa - pb)) / np.max(np.abs(pb)))


@dataclass(frozen=True)
class _MatchingProblem:
    # The least-squares problem of match_pi_groups. The unknowns z lie in
    # [0, 1]: the speed (unless fixed) as a fraction of its bounds, then each
    # ballast mass as a fraction of its maximum.
    base: Chassis
    target_groups: dict[str, float]
    positions: NDArray[np.float64]
    max_masses: NDArray[np.float64]
    speed_low: float
    speed_high: float
    fixed_speed: float | None
    sqrt_weights: NDArray[np.float64]
    log_target: NDArray[np.float64]
    load_exponent: float

    def ballasted(self, masses: NDArray[np.float64]) -> Chassis | None:
        try:
            return add_point_masses(self.base, masses, self.positions, self.load_exponent)
        except ParameterError:
            return None  # CG pushed out of the wheelbase

    def best_speed(self, c: Chassis) -> float:
        # Speed that best fits the two stiffness groups in the log sense, clipped.
        if self.fixed_speed is not None:
            return self.fixed_speed
        g = self.target_groups
        u2 = [
            c.cornering_stiffness_front * c.wheelbase / (c.mass * g["front_stiffness"]),
            c.cornering_stiffness_rear * c.wheelbase / (c.mass * g["rear_stiffness"]),
        ]
        return float(np.clip(math.sqrt(math.sqrt(u2[0] * u2[1])), self.speed_low, self.speed_high))

    def unpack(self, z: NDArray[np.float64]) -> tuple[float, NDArray[np.float64]]:
        if self.fixed_speed is None:
            lo, hi = self.speed_low, self.speed_high
            return lo + z[0] * (hi - lo), z[1:] * self.max_masses
        return self.fixed_speed, z * self.max_masses

    def residual(self, z: NDArray[np.float64]) -> NDArray[np.float64]:
        u, masses = self.unpack(z)
        c = self.ballasted(masses)
        if c is None:
            return np.full(len(PI_GROUPS), 1e3)
        g = pi_groups(c, u)
        return self.sqrt_weights * (np.log([g[k] for k in PI_GROUPS]) - self.log_target)

    def start(self, frac: float) -> NDArray[np.float64]:
        # Every mass at frac of its maximum, the speed that best fits that car.
        start_m = np.full(self.positions.shape, frac)
        if self.fixed_speed is not None:
            return start_m
        c0 = self.ballasted(start_m * self.max_masses) or self.base
        lo, hi = self.speed_low, self.speed_high
        return np.concatenate([[(self.best_speed(c0) - lo) / (hi - lo)], start_m])


def _matching_problem(
    base: Chassis,
    target: Vehicle | Chassis | Mapping[str, float],
    target_speed: float | None,
    positions: ArrayLike,
    max_mass: float | ArrayLike,
    speed_bounds: tuple[float, float],
    speed: float | None,
    weights: Mapping[str, float] | None,
    cornering_load_exponent: float,
) -> _MatchingProblem:
    # The arguments of match_pi_groups, checked, as its least-squares problem.
    if isinstance(target, Mapping):
        if target_speed is not None:
            raise ParameterError("target_speed must be None when target is a mapping of groups")
        target_groups = dict(zip(PI_GROUPS, pi_group_values(target), strict=True))
    else:
        if target_speed is None:
            raise ParameterError("target_speed [m/s] is required when target is a car")
        target_groups = pi_groups(target, target_speed)
    x_i = np.atleast_1d(np.asarray(positions, dtype=float))
    if x_i.ndim != 1 or x_i.size < 1 or not np.all(np.isfinite(x_i)):
        raise ParameterError(f"positions must be a non-empty 1-D array of finite [m], got {x_i}")
    m_max = np.broadcast_to(np.asarray(max_mass, dtype=float), x_i.shape).copy()
    if not (np.all(np.isfinite(m_max)) and np.all(m_max > 0)):
        raise ParameterError(f"max_mass must be finite numbers > 0 [kg], got {m_max}")
    lo = check_positive(speed_bounds[0], "speed_bounds[0]", "m/s")
    hi = check_positive(speed_bounds[1], "speed_bounds[1]", "m/s")
    if not lo < hi:
        raise ParameterError(f"speed_bounds must be increasing, got {speed_bounds}")
    fixed_speed = None if speed is None else check_positive(speed, "speed", "m/s")
    w = {k: 1.0 for k in PI_GROUPS}
    if weights is not None:
        unknown = sorted(set(weights) - set(PI_GROUPS))
        if unknown:
            raise ParameterError(f"weights has unknown groups {unknown}; known: {list(PI_GROUPS)}")
        w.update({k: check_nonnegative(v, f"weights[{k!r}]", "-") for k, v in weights.items()})
    return _MatchingProblem(
        base=base,
        target_groups=target_groups,
        positions=x_i,
        max_masses=m_max,
        speed_low=lo,
        speed_high=hi,
        fixed_speed=fixed_speed,
        sqrt_weights=np.sqrt([w[k] for k in PI_GROUPS]),
        log_target=np.log([target_groups[k] for k in PI_GROUPS]),
        load_exponent=check_in_range(
            cornering_load_exponent, "cornering_load_exponent", 0.0, 2.0, "-"
        ),
    )


def match_pi_groups(
    scale: Vehicle | Chassis,
    target: Vehicle | Chassis | Mapping[str, float],
    target_speed: float | None = None,
    *,
    positions: ArrayLike,
    max_mass: float | ArrayLike,
    speed_bounds: tuple[float, float] = (0.5, TREADMILL_MAX_SPEED),
    speed: float | None = None,
    weights: Mapping[str, float] | None = None,
    cornering_load_exponent: float = 0.0,
) -> PiMatch:
    """Find the treadmill speed and ballast that best match a target's Pi groups.

    Minimizes ``sum_i w_i log(pi_i / pi_target_i)^2`` over the speed and the
    ballast masses (bounded least squares, :func:`scipy.optimize.least_squares`,
    from several starts), with the ballast applied by :func:`add_point_masses`.

    Parameters
    ----------
    scale : Vehicle or Chassis
        The scaled car before ballast.
    target : Vehicle, Chassis or mapping of str to float
        The full-size car (with ``target_speed``) or its Pi groups directly.
    target_speed : float, optional
        The target's speed [m/s]; needed unless ``target`` is a mapping of groups.
    positions : array_like, shape (k,)
        Where ballast may be added, forward of the scaled car's CG [m].
    max_mass : float or array_like, shape (k,)
        Largest ballast mass at each position [kg].
    speed_bounds : tuple of float, optional
        Allowed treadmill speeds [m/s]. Default 0.5 to the belt's 6.7.
    speed : float, optional
        Fix the treadmill speed instead of searching for it [m/s].
    weights : mapping of str to float, optional
        Weight per group (default 1 each); a weight 0 ignores a group.
    cornering_load_exponent : float, optional
        See :func:`add_point_masses`. Default 0 (stiffnesses unchanged).

    Returns
    -------
    PiMatch
        The best speed and ballast, the ballasted chassis and the residual
        mismatch per group.

    Examples
    --------
    >>> import irs_gym
    >>> from irs_gym.analysis.pi_matching import match_pi_groups
    >>> match = match_pi_groups(irs_gym.get_vehicle("irs2"),
    ...     irs_gym.get_vehicle("rajamani_sedan"), 25.0,
    ...     positions=[0.12, -0.12], max_mass=2.0)
    >>> bool(match.max_relative_error < 0.5)
    True
    """
    problem = _matching_problem(
        chassis_of(scale),
        target,
        target_speed,
        positions,
        max_mass,
        speed_bounds,
        speed,
        weights,
        cornering_load_exponent,
    )
    best = None
    for frac in (0.0, 0.25, 0.5, 0.75, 1.0):
        sol = scipy.optimize.least_squares(
            problem.residual,
            problem.start(frac),
            bounds=(0.0, 1.0),
            x_scale=1.0,
            xtol=1e-12,
            ftol=1e-12,
            gtol=1e-12,
        )
        if best is None or sol.cost < best.cost:
            best = sol
    assert best is not None
    u, masses = problem.unpack(best.x)
    chassis = problem.ballasted(masses)
    if chassis is None:  # every start diverged out of the wheelbase: report no ballast
        masses = np.zeros_like(problem.positions)
        chassis = problem.base
    groups = pi_groups(chassis, u)
    target_groups = problem.target_groups
    rel = {k: groups[k] / target_groups[k] - 1.0 for k in PI_GROUPS}
    return PiMatch(
        speed=float(u),
        masses=np.asarray(masses, dtype=float),
        positions=problem.positions,
        chassis=chassis,
        groups=groups,
        target_groups=target_groups,
        relative_error=rel,
        max_relative_error=float(max(abs(v) for v in rel.values())),
        pole_error=_pole_distance(groups, target_groups),
        success=bool(best.success),
        message=str(best.message),
    )
