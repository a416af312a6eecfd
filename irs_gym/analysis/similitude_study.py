"""Similitude in the nonlinear range: a scaled car and its twin as the tires saturate.

:func:`nonlinear_similitude_study` drives a scaled car and a full-size car
(normally its Pi-matched twin, :func:`~irs_gym.analysis.pi_twin.pi_matched_vehicle`)
through front steer steps of increasing amplitude on the batched
:class:`~irs_gym.dynamics.plant.Plant` with a saturating tire model, and
compares their normalized yaw rates ``r L / U`` on the common normalized time
grid (:class:`NonlinearSimilitudeStudy`).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from irs_gym.analysis.pi_twin import ScaleMap
from irs_gym.analysis.similitude import PI_GROUPS, friction_group, pi_groups, time_scale
from irs_gym.dynamics import tires
from irs_gym.dynamics.bicycle import BicycleModel
from irs_gym.dynamics.chain import ChainConfig
from irs_gym.dynamics.plant import Plant
from irs_gym.validation import ParameterError, check_positive
from irs_gym.vehicles import Vehicle

__all__ = ["NonlinearSimilitudeRow", "NonlinearSimilitudeStudy", "nonlinear_similitude_study"]


@dataclass(frozen=True)
class NonlinearSimilitudeRow:
    """Both cars' normalized yaw-rate responses to one front steer step.

    Attributes
    ----------
    amplitude : float
        Front command step [V].
    steer_angle : float
        Its steady front steer angle, gain times amplitude [rad].
    scale_peak, full_peak : float
        Peak normalized yaw rate ``r L / U`` [-].
    scale_final, full_final : float
        Normalized yaw rate at the end of the run [-].
    linear_final : float
        The linear model's steady normalized yaw rate at this amplitude [-].
    difference : float
        ``max |rho_s - rho_f|`` over the run divided by ``max |rho_s|`` [-].
    scale_slip, full_slip : float
        Largest front slip angle over the front saturation slip angle [-]
        (> 1: the front axle slid).
    """

    amplitude: float
    steer_angle: float
    scale_peak: float
    full_peak: float
    scale_final: float
    full_final: float
    linear_final: float
    difference: float
    scale_slip: float
    full_slip: float


@dataclass(frozen=True)
class NonlinearSimilitudeStudy:
    """Result of :func:`nonlinear_similitude_study`.

    Attributes
    ----------
    scale_name, full_name : str
        The cars.
    scale_speed, full_speed : float
        Their speeds [m/s].
    tire_model : str
        Tire law used.
    time_ratio : float
        Full-size seconds per scale second [-].
    pi_mismatch : float
        Largest relative difference of the five Pi groups [-].
    scale_friction_group, full_friction_group : float
        ``mu g L / U^2`` of each car [-].
    duration : float
        Normalized length of each run, in units of ``L / U`` [-].
    rows : tuple of NonlinearSimilitudeRow
        One per amplitude.
    """

    scale_name: str
    full_name: str
    scale_speed: float
    full_speed: float
    tire_model: str
    time_ratio: float
    pi_mismatch: float
    scale_friction_group: float
    full_friction_group: float
    duration: float
    rows: tuple[NonlinearSimilitudeRow, ...]

    def markdown(self) -> str:
        """Render the rows as a Markdown table.

        Returns
        -------
        str
            One line per amplitude.
        """
        head = (
            "| cmd [V] | delta_f [rad] | rho_final scale | rho_final full | rho_final linear "
            "| rho_peak scale | rho_peak full | max diff / peak | slip/slip_sat scale "
            "| slip/slip_sat full |"
        )
        lines = [head, "|" + "---|" * 10]
        for r in self.rows:
            lines.append(
                f"| {r.amplitude:.3f} | {r.steer_angle:.4f} | {r.scale_final:.4f} | "
                f"{r.full_final:.4f} | {r.linear_final:.4f} | {r.scale_peak:.4f} | "
                f"{r.full_peak:.4f} | {r.difference:.2e} | {r.scale_slip:.3f} | "
                f"{r.full_slip:.3f} |"
            )
        return "\n".join(lines) + "\n"


def _normalized_step_runs(
    vehicle: Vehicle,
    speed: float,
    amplitudes: NDArray[np.float64],
    config: ChainConfig,
    substeps: int,
    n_steps: int,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    # One env per amplitude; returns normalized yaw rate (n_steps, k) and the
    # largest front slip / saturation slip per amplitude.
    k = amplitudes.size
    plant = Plant([vehicle] * k, speed, config, substeps=substeps)
    params = np.tile(tires.chassis_parameter_row(vehicle, speed), (k, 1))
    c = vehicle.chassis
    sat = tires.saturation_slip(
        c.cornering_stiffness_front,
        c.friction_coefficient * c.normal_load_front,
        config.tire_model,
        config.tire_shape,
    )
    T = time_scale(vehicle, speed)
    cmd = np.zeros((k, 2))
    cmd[:, 0] = amplitudes
    rho = np.empty((n_steps, k))
    slip = np.zeros(k)
    for j in range(n_steps):
        plant.step(cmd)
        rho[j] = plant.state[:, 1] * T
        alpha = tires.slip_angles(plant.state, plant.steer_angles, params)[:, 0]
        slip = np.maximum(slip, np.abs(alpha))
    return rho, slip / sat


def nonlinear_similitude_study(
    scale: Vehicle,
    full: Vehicle,
    scale_speed: float | None = None,
    full_speed: float | None = None,
    amplitudes: ArrayLike = (0.01, 0.05, 0.1, 0.2, 0.4, 0.7, 1.0),
    tire_model: str = "brush",
    duration: float = 40.0,
    config: ChainConfig | None = None,
    control_period: float = 0.01,
) -> NonlinearSimilitudeStudy:
    """Test whether a scale car and a full-size car stay similar as the tires saturate.

    Both cars get front command steps of increasing amplitude and run for the
    same normalized time with a saturating tire model; their normalized yaw
    rates ``r L / U`` are compared on the common normalized time grid. The
    full-size car is simulated with its plant step and control period scaled
    by the time ratio, so that with equal Pi groups, equal friction groups and
    actuators scaled by :func:`~irs_gym.analysis.pi_twin.pi_matched_vehicle`
    the two discrete simulations are the same in normalized variables.

    Parameters
    ----------
    scale, full : Vehicle
        The cars (both need a front steer actuator; build the full-size one
        with :func:`~irs_gym.analysis.pi_twin.pi_matched_vehicle`).
    scale_speed, full_speed : float, optional
        Their speeds [m/s]; default each car's ``design_speed``.
    amplitudes : array_like, optional
        Front command steps [V].
    tire_model : {"brush", "pacejka", "linear"}, optional
        Tire law. Default ``"brush"``.
    duration : float, optional
        Normalized length of each run (units of ``L / U``). Default 40.
    config : ChainConfig, optional
        Other chain options for the scale car (default: the full chain); the
        full-size car gets the same with its plant step scaled.
    control_period : float, optional
        Scale car's control period [s]; an integer number of plant steps.

    Returns
    -------
    NonlinearSimilitudeStudy
        Per amplitude, both cars' peak and final normalized yaw rates, their
        largest difference and how far the front tires went past saturation.
    """
    for name, car in (("scale", scale), ("full", full)):
        if not isinstance(car, Vehicle):
            raise ParameterError(f"{name} must be a Vehicle, got {car!r}")
        car.require_actuators(rear=False)
    u_s = scale.design_speed if scale_speed is None else scale_speed
    u_f = full.design_speed if full_speed is None else full_speed
    amps = np.atleast_1d(np.asarray(amplitudes, dtype=float))
    if amps.ndim != 1 or amps.size < 1 or not np.all(np.isfinite(amps) & (amps > 0)):
        raise ParameterError(f"amplitudes must be finite numbers > 0 [V], got {amps}")
    tau_end = check_positive(duration, "duration", "-")
    base = config if config is not None else ChainConfig()
    cfg_s = dataclasses.replace(base, tire_model=tire_model)
    smap = ScaleMap.between(scale, u_s, full, u_f)
    cfg_f = dataclasses.replace(cfg_s, plant_step=smap.plant_step(cfg_s.plant_step))
    period = check_positive(control_period, "control_period", "s")
    substeps = round(period / cfg_s.plant_step)
    if substeps < 1 or not math.isclose(substeps * cfg_s.plant_step, period, rel_tol=1e-9):
        raise ParameterError(
            f"control_period ({period} s) must be an integer multiple of the plant step "
            f"({cfg_s.plant_step} s)"
        )
    n_steps = max(1, round(tau_end * time_scale(scale, u_s) / period))
    rho_s, slip_s = _normalized_step_runs(scale, u_s, amps, cfg_s, substeps, n_steps)
    rho_f, slip_f = _normalized_step_runs(full, u_f, amps, cfg_f, substeps, n_steps)
    g_s, g_f = pi_groups(scale, u_s), pi_groups(full, u_f)
    dc = BicycleModel(scale, u_s).steady_state_yaw_gain("front") * time_scale(scale, u_s)
    assert scale.front_steer is not None
    gain = scale.front_steer.gain
    rows = []
    for i, a in enumerate(amps):
        peak_s = float(np.max(np.abs(rho_s[:, i])))
        rows.append(
            NonlinearSimilitudeRow(
                amplitude=float(a),
                steer_angle=float(gain * min(a, scale.front_steer.command_limit)),
                scale_peak=float(rho_s[np.argmax(np.abs(rho_s[:, i])), i]),
                full_peak=float(rho_f[np.argmax(np.abs(rho_f[:, i])), i]),
                scale_final=float(rho_s[-1, i]),
                full_final=float(rho_f[-1, i]),
                linear_final=float(dc * gain * min(a, scale.front_steer.command_limit)),
                difference=float(np.max(np.abs(rho_s[:, i] - rho_f[:, i])) / peak_s),
                scale_slip=float(slip_s[i]),
                full_slip=float(slip_f[i]),
            )
        )
    return NonlinearSimilitudeStudy(
        scale_name=scale.name,
        full_name=full.name,
        scale_speed=float(u_s),
        full_speed=float(u_f),
        tire_model=tire_model,
        time_ratio=smap.time_ratio,
        pi_mismatch=float(max(abs(g_f[k] / g_s[k] - 1) for k in PI_GROUPS)),
        scale_friction_group=friction_group(scale, u_s),
        full_friction_group=friction_group(full, u_f),
        duration=tau_end,
        rows=tuple(rows),
    )
