"""The DAC's observer polynomial: the sensitivity criterion that picks its default.

The paper's text says only that ``A0`` is "what is called the observer
polynomial ... for causality conditions" (its polynomials, eqs. 49-52, are
images), so the project chooses ``A0 = (s + w0)^k`` (``k`` the minimal causal
degree, 3 for irs2) by a stated criterion: the ``w0`` that **minimizes the
worst nominal sensitivity peak over the nominal speed range**::

    w0* = argmin_w0  max_{U in speeds}  max_w |S_U(e^{j w h})|,
    S_U = 1 / (1 - K_U(z) H_U(z)),

where ``K_U`` is the yaw-rate channel (``-S/R``, Tustin) of the DAC designed at
``U`` and ``H_U`` the exact zero-order-hold model of the nominal rear path at
``U`` with its delay (what the env simulates between two samples). The
sensitivity peak ``M_s`` is the classical robustness measure of a feedback
loop (``1 / M_s`` is the distance of the Nyquist curve from the critical
point); taking the worst over the speeds makes the rule one observer for every
design speed of the benchmark (the DAC at 3.0 m/s, the scheduled DAC's bank,
the adaptive DAC's redesigns). The nominal speed range is the benchmark's
speed grid, 2.0-4.5 m/s (:data:`NOMINAL_SPEED_RANGE`).

For irs2 at the 10 ms period (speeds every 0.25 m/s) the worst peak is
smallest at ``w0 = 20.4`` rad/s on a 0.05 rad/s grid, and at 17 rad/s and
below some design of the range has an unstable ``R`` (``python
benchmarks/classical_competitors.py --observer`` prints the peak per ``w0``).
So :data:`~baselines.dac_design.DEFAULT_OBSERVER_BANDWIDTH` is 20.4 rad/s. At
3.0 m/s that design's feedback has a negative DC gain ``S(0)/R(0)`` (the P
rule of :mod:`baselines.classic` takes its size); the sign is the design's,
not imposed, and it turns positive for design speeds above about 3.7 m/s,
where the loops stay stable.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baselines.dac_design import DACDesign, SampledModel, design_dac
from irs_gym.dynamics.reference import ReferenceConfig
from irs_gym.validation import ParameterError, check_positive
from irs_gym.vehicles import Vehicle

__all__ = [
    "NOMINAL_SPEEDS",
    "NOMINAL_SPEED_RANGE",
    "best_observer_bandwidth",
    "sensitivity_peak",
    "worst_sensitivity_peak",
]

Array = NDArray[np.float64]

NOMINAL_SPEED_RANGE = (2.0, 4.5)
"""The benchmark's speed range [m/s] (``irs-eval``'s default grid)."""

NOMINAL_SPEEDS = tuple(float(u) for u in np.arange(2.0, 4.5 + 1e-9, 0.25))
"""The speeds of :data:`NOMINAL_SPEED_RANGE` every 0.25 m/s, as the benchmark's grid."""


def _frequencies(control_period: float, count: int = 800) -> Array:
    # Log-spaced up to the Nyquist frequency [rad/s].
    return np.logspace(-1.0, np.log10(np.pi / control_period), count)


def sensitivity_peak(design: DACDesign, plant_step: float = 0.001) -> float:
    """Peak of the sampled-data sensitivity of a DAC's feedback loop, nominal plant.

    ``S = 1 / (1 - K(z) H(z))`` with ``K`` the controller's yaw-rate channel
    and ``H`` the exact ZOH model (delay included) of the design's own rear path
    at the control period, evaluated on 800 frequencies up to Nyquist.

    Parameters
    ----------
    design : DACDesign
        The design (its ``model`` is the nominal plant of the loop).
    plant_step : float, optional
        Plant simulation step [s] (for the exact sampled model).

    Returns
    -------
    float
        ``max |S(e^{j w h})|`` [-].
    """
    h = design.control_period
    substeps = round(h / check_positive(plant_step, "plant_step", "s"))
    plant = SampledModel.from_transfer_function(
        *design.model.rear, design.model.delay, plant_step, substeps
    )
    w = _frequencies(h)
    k = design.rst_controller.frequency_response(w)[:, 0, 1]
    return float(np.max(np.abs(1.0 / (1.0 - k * plant.frequency_response(w, h)))))


def worst_sensitivity_peak(
    vehicle: Vehicle,
    control_period: float,
    observer_bandwidth: float,
    *,
    speeds: Sequence[float] = NOMINAL_SPEEDS,
    reference: ReferenceConfig | None = None,
    plant_step: float = 0.001,
) -> tuple[float, Array]:
    """Worst nominal sensitivity peak over design speeds for one observer bandwidth.

    Parameters
    ----------
    vehicle : Vehicle
        Nominal car.
    control_period : float
        Controller period [s].
    observer_bandwidth : float
        ``w0`` of ``A0 = (s + w0)^k`` [rad/s].
    speeds : sequence of float, optional
        Design speeds [m/s]; default :data:`NOMINAL_SPEEDS`.
    reference : ReferenceConfig, optional
        Reference settings (default :class:`ReferenceConfig`).
    plant_step : float, optional
        Plant step [s].

    Returns
    -------
    worst : float
        ``max_U M_s(U)`` [-].
    peaks : ndarray
        ``M_s(U)`` per speed; ``inf`` where the design's ``R`` has a root with
        ``Re >= 0`` (an unstable controller is not a candidate).
    """
    values = np.atleast_1d(np.asarray(speeds, dtype=float))
    if values.ndim != 1 or values.size == 0 or not np.all(np.isfinite(values) & (values > 0)):
        raise ParameterError(f"speeds must be a non-empty list of speeds > 0 [m/s], got {speeds!r}")
    peaks = np.empty(values.size)
    for i, u in enumerate(values):
        design = design_dac(
            vehicle,
            float(u),
            control_period,
            reference=reference,
            observer_bandwidth=observer_bandwidth,
            plant_step=plant_step,
        )
        unstable_controller = bool(np.any(np.roots(design.r).real >= 0))
        peaks[i] = np.inf if unstable_controller else sensitivity_peak(design, plant_step)
    return float(peaks.max()), peaks


def best_observer_bandwidth(
    vehicle: Vehicle,
    control_period: float,
    bandwidths: ArrayLike,
    **options: object,
) -> tuple[float, Array]:
    """Return the ``w0`` of a grid with the smallest :func:`worst_sensitivity_peak`.

    Parameters
    ----------
    vehicle : Vehicle
        Nominal car.
    control_period : float
        Controller period [s].
    bandwidths : array_like
        Candidate ``w0`` [rad/s]; candidates that admit no design are skipped.
    **options
        Keyword options of :func:`worst_sensitivity_peak`.

    Returns
    -------
    best : float
        The minimizer [rad/s].
    worst : ndarray
        The worst peak per candidate (``inf`` where no design exists).
    """
    grid = np.atleast_1d(np.asarray(bandwidths, dtype=float))
    worst = np.full(grid.size, np.inf)
    for i, w0 in enumerate(grid):
        try:
            worst[i] = worst_sensitivity_peak(vehicle, control_period, float(w0), **options)[0]
        except ValueError:
            continue  # no design with this observer (an InfeasibleDesignError)
    if not np.isfinite(worst).any():
        raise ParameterError("no candidate observer bandwidth admits a DAC design")
    return float(grid[int(np.argmin(worst))]), worst
