"""The velocity-scheduled DAC (``"scheduled_dac"``): a bank of DAC designs blended on speed.

The testbed paper's proposed next step (Sec. IV): since the DAC degrades off
its design speed, design one per speed from the (offline-identified) model
and schedule on the measured speed. Here a bank of DAC designs (the paper's
polynomial form, as ``"dac"``) at the speeds ``U_1 < ... < U_M`` (default 1.5
to 5.0 m/s every 0.5 m/s, widened on that grid to cover the env's speed range)
runs side by side: every member filters the same front command and measured
yaw rate and keeps its own states, and each follows the reference model at its
own speed. The applied rear command is the linear interpolation of the two
members that bracket the observed ``speed``::

    u = (1 - w) u_j + w u_{j+1},   w = (U - U_j) / (U_{j+1} - U_j)

Because every member is always running and the weights are continuous in
``U``, the command does not jump when the speed crosses a bank node
(bumpless). At a node the policy equals the DAC designed at that speed.

The bank is the policy's speed range: a policy is refused
(:class:`~irs_gym.validation.ParameterError`, naming the bank's range) for an
env whose speeds leave the bank, and ``predict`` refuses an observed speed
outside it, instead of extrapolating a design to speeds it was not made for.
The default bank's grid starts at 0.5 m/s at the lowest and holds at most
:data:`MAX_BANK_SIZE` designs; give ``speeds`` for anything else (every bank
speed needs a feasible DAC design).
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baselines.dac import REALIZATIONS, BankPolicy, design_for_context
from baselines.dac_design import DACDesign
from baselines.errors import InfeasibleDesignError
from baselines.policy import PolicyContext, PolicyState, register_policy
from irs_gym.validation import ParameterError, check_choice

__all__ = [
    "DEFAULT_BANK",
    "MAX_BANK_SIZE",
    "ScheduledDACPolicy",
    "bank_speeds",
    "interpolation_weights",
]

Array = NDArray[np.float64]

DEFAULT_BANK = (1.5, 5.0, 0.5)
"""Default bank: lowest speed, highest speed, spacing [m/s]."""

MAX_BANK_SIZE = 64
"""Most designs a bank may hold (every member runs at every step)."""

_SPEED_RTOL = 1e-9
"""Relative slack [-] of the bank-range check (float rounding of a node speed)."""


def bank_speeds(speed_range: tuple[float, float]) -> tuple[float, ...]:
    """Default bank speeds covering 1.5-5.0 m/s and ``speed_range`` [m/s].

    Parameters
    ----------
    speed_range : (float, float)
        The env's lowest and highest speed [m/s].

    Returns
    -------
    tuple of float
        Speeds every 0.5 m/s from ``min(1.5, low)`` (rounded down to the grid,
        at least 0.5) to ``max(5.0, high)`` (rounded up).

    Raises
    ------
    ParameterError
        If the range is not finite and positive, or the bank would hold more
        than :data:`MAX_BANK_SIZE` designs.
    """
    low_speed, high_speed = (float(u) for u in speed_range)
    if not (np.isfinite(low_speed) and np.isfinite(high_speed) and 0 < low_speed <= high_speed):
        raise ParameterError(
            f"speed_range must be finite speeds 0 < low <= high [m/s], got {speed_range!r}"
        )
    low, high, step = DEFAULT_BANK
    low = max(min(low, step * np.floor(low_speed / step)), step)
    high = max(high, step * np.ceil(high_speed / step))
    count = round((high - low) / step) + 1
    if count > MAX_BANK_SIZE:
        raise ParameterError(
            f"scheduled_dac: a default bank every {step} m/s from {low} to {high} m/s would hold "
            f"{count} DAC designs (at most {MAX_BANK_SIZE}); give speeds= for an env whose "
            f"speeds reach {high_speed} m/s"
        )
    return tuple(float(u) for u in np.round(low + step * np.arange(count), 10))


def interpolation_weights(nodes: Array, speeds: Array) -> Array:
    """Linear-interpolation weights of ``speeds`` on ``nodes``, clamped at the ends.

    Parameters
    ----------
    nodes : ndarray, shape (M,)
        Increasing bank speeds [m/s].
    speeds : ndarray, shape (n,)
        Scheduling speeds [m/s].

    Returns
    -------
    ndarray, shape (n, M)
        Non-negative weights summing to one, at most two nonzero per row.
    """
    m = nodes.size
    if m == 1:
        return np.ones((speeds.size, 1))
    u = np.clip(speeds, nodes[0], nodes[-1])
    j = np.clip(np.searchsorted(nodes, u, side="right") - 1, 0, m - 2)
    w = (u - nodes[j]) / (nodes[j + 1] - nodes[j])
    out = np.zeros((speeds.size, m))
    rows = np.arange(speeds.size)
    out[rows, j] = 1.0 - w
    out[rows, j + 1] += w
    return out


class ScheduledDACPolicy(BankPolicy):
    """Bank of DAC designs interpolated on the measured speed (see :mod:`baselines.scheduled_dac`).

    Parameters
    ----------
    context : PolicyContext
        The env's configuration.
    designs : sequence of DACDesign
        One design per bank speed, in increasing speed order.
    speeds : sequence of float
        The bank speeds [m/s], strictly increasing.
    realization : {"rst", "model_error"}, optional
        Discrete realization of every member (see :data:`~baselines.dac.REALIZATIONS`).

    Attributes
    ----------
    speeds : ndarray
        Bank speeds [m/s].
    designs : tuple of DACDesign
        The members' designs.
    """

    name = "scheduled_dac"

    def __init__(
        self,
        context: PolicyContext,
        designs: Sequence[DACDesign],
        speeds: Sequence[float],
        realization: str = "rst",
    ) -> None:
        super().__init__(context, designs, realization)
        self.speeds = np.asarray(speeds, dtype=float)
        self.designs = tuple(designs)

    @property
    def speed_range(self) -> tuple[float, float]:
        """Lowest and highest bank speed [m/s]: where the policy may run."""
        return float(self.speeds[0]), float(self.speeds[-1])

    def weights(self, speeds: ArrayLike) -> Array:
        """Blending weights of the bank members at the given speeds.

        Parameters
        ----------
        speeds : array_like, shape (n,)
            Speeds [m/s], inside :attr:`speed_range`.

        Returns
        -------
        ndarray, shape (n, M)
            See :func:`interpolation_weights`.

        Raises
        ------
        ParameterError
            If a speed lies outside the bank.
        """
        values = np.atleast_1d(np.asarray(speeds, dtype=float))
        low, high = self.speed_range
        outside = ~((values >= low * (1 - _SPEED_RTOL)) & (values <= high * (1 + _SPEED_RTOL)))
        if outside.any():
            seen = float(values[outside][0])
            raise ParameterError(
                f"scheduled_dac: observed speed {seen:g} m/s is outside its bank "
                f"{low:g}-{high:g} m/s (it does not extrapolate its designs; build it with speeds= "
                "covering the env's speeds)"
            )
        return interpolation_weights(self.speeds, values)

    def _act(self, obs: Array, state: PolicyState | None) -> tuple[Array, PolicyState]:
        assert state is not None
        u, new = self._member_commands(obs, state)
        return np.sum(self.weights(self.read(obs, "speed")) * u, axis=1), new


def make_scheduled_dac(
    context: PolicyContext,
    *,
    speeds: Sequence[float] | None = None,
    realization: str = "rst",
    observer_poles: ArrayLike | None = None,
    observer_bandwidth: float | None = None,
    min_damping: float = 0.5,
    pade_order: int = 1,
    common_factor_rtol: float = 1e-3,
) -> ScheduledDACPolicy:
    """Build ``"scheduled_dac"``.

    Parameters
    ----------
    context : PolicyContext
        The env's configuration.
    speeds : sequence of float, optional
        Bank speeds [m/s], strictly increasing, at most :data:`MAX_BANK_SIZE`,
        covering the env's speed range; default :func:`bank_speeds`.
    realization : {"rst", "model_error"}, optional
        Discrete realization of every member: ``"rst"`` (default) is the
        paper's form, as ``"dac"``; ``"model_error"`` a bank of the idealized
        ``"dac_inverse"`` (see :mod:`baselines.dac`).
    observer_poles, observer_bandwidth, min_damping, pade_order, common_factor_rtol
        Design options of every member (see
        :func:`~baselines.dac_design.design_from_model`).

    Returns
    -------
    ScheduledDACPolicy
        The policy.

    Raises
    ------
    ParameterError
        Bad ``speeds``, an env speed range outside the bank, or a bank speed
        without a feasible DAC design.
    """
    check_choice(realization, "realization", REALIZATIONS)
    if speeds is None:
        nodes = bank_speeds(context.speed_range)
    else:
        try:
            values = np.atleast_1d(np.asarray(speeds, dtype=float))
        except (TypeError, ValueError):
            raise ParameterError(f"speeds must be a list of speeds [m/s], got {speeds!r}") from None
        nodes = tuple(float(u) for u in values)
        if values.ndim != 1 or not nodes or not all(np.isfinite(nodes)) or min(nodes) <= 0:
            raise ParameterError(f"speeds must be finite speeds > 0 [m/s], got {speeds!r}")
        if any(b <= a for a, b in itertools.pairwise(nodes)):
            raise ParameterError(f"speeds must be strictly increasing [m/s], got {speeds!r}")
        if len(nodes) > MAX_BANK_SIZE:
            raise ParameterError(
                f"speeds holds {len(nodes)} bank speeds; a bank holds at most {MAX_BANK_SIZE}"
            )
    low, high = context.speed_range
    if low < nodes[0] * (1 - _SPEED_RTOL) or high > nodes[-1] * (1 + _SPEED_RTOL):
        raise ParameterError(
            f"scheduled_dac: the env's speeds {low}-{high} m/s leave the bank "
            f"{nodes[0]}-{nodes[-1]} m/s; give speeds= covering them"
        )
    designs = []
    for u in nodes:
        try:
            designs.append(
                design_for_context(
                    context,
                    u,
                    observer_poles=observer_poles,
                    observer_bandwidth=observer_bandwidth,
                    min_damping=min_damping,
                    pade_order=pade_order,
                    common_factor_rtol=common_factor_rtol,
                )
            )
        except InfeasibleDesignError as err:
            raise ParameterError(
                f"scheduled_dac: no DAC design at the bank speed {u} m/s ({err})"
            ) from err
    return ScheduledDACPolicy(context, designs, nodes, realization)


register_policy(
    "scheduled_dac",
    make_scheduled_dac,
    "bank of DAC designs (1.5-5.0 m/s, the paper's form) interpolated on the measured speed",
)
