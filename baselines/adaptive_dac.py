"""The adaptive DAC (``"adaptive_dac"``): identify the car driven, then redesign the DAC.

The testbed paper's second proposed remedy for the DAC's sensitivity (Sec.
IV, its ref. [25]): estimate the car online with recursive least squares and
redesign the DAC from the estimate. Per env:

1. **Identification window** (``identification_window``, default 20 s from
   the episode start). The controller is the ``"dac"`` design (the paper's
   form) at ``initial_speed``, plus a small known multisine dither on the rear
   command (peak ``dither`` times the RMS of the driver's front command,
   default 25 %; frequencies :data:`~baselines.adaptive_parts.DITHER_FREQUENCIES`).
   The dither is what makes the car identifiable: a DAC that follows its
   reference makes the closed-loop data satisfy the plant's and the model's
   equations at once, so without it the regression has a near-null direction
   however rich the driver's input (the paper's finding that the estimator
   needed more excitation than normal driving gives).
2. **Steer estimates.** The steer angles are not measured: the nominal servo
   models and delay are simulated exactly (zero-order hold) from the driver's
   front commands and the *applied* rear commands of the observation
   (``rear_cmd_history``, so the env's clipping is accounted for).
3. **Regression and RLS.** State-variable filters ``[s^2, s, 1] / (s +
   lam)^2`` on the measured yaw rate and the two steer estimates give ``z =
   phi @ theta`` for the bicycle part ``D r = N_f delta_f + N_r delta_r``
   (:mod:`baselines.estimation`); recursive least squares on the
   parameter-scaled regression, without forgetting by default (the estimate is
   the least-squares fit over the window), then a box projection around the
   nominal parameters (stable ``D``, left-half-plane zeros, the nominal signs).
   With ``z`` and ``phi`` the window also sums ``M = sum phi phi'``, ``sum phi
   z`` and ``sum z^2`` (scaled), which give the fit's residual exactly.
4. **Redesign at the window's end.** The estimate is accepted when the
   information matrix of the window ``M = sum phi phi'`` (scaled) is not
   collinear (``pe_ratio = lambda_min(M) / trace(M) >= pe_threshold``), the
   relative standard deviation along its least-excited direction
   (``uncertainty = sqrt(residual variance / lambda_min(M))``, the fit's
   standard error there) is at most
   ``pe_tolerance``, and no parameter sits on the projection box. Then the DAC
   is redesigned for the estimated car (known servos and delay) to follow the
   env's reference model at the observed speed (the reference belongs to the
   nominal car: it is what the env scores). Otherwise the initial design stays.
   Either way the dither stops. A new design's filters are started by running
   them over the last ``warm_start`` seconds of front commands and yaw rates,
   and the command difference at the switch fades with time constant
   ``bump_time`` (bumpless transfer). After the window the estimate is frozen.
5. **Failure detection** (the paper's): when the windowed RMS of the scaled
   tracking error exceeds ``failure_threshold`` (or the command is not finite)
   the rear is locked at zero for the rest of the episode.

On cars with every chassis and servo parameter off by up to 15 % (sensor
arm, noise, the 0.5 Hz sine at 3.0 m/s, 30 s episodes) the redesigned DAC
tracks the last 10 s far better than the fixed DAC, in the median and in the
worst car; over the whole episode, window included, the gain is smaller
(``benchmarks/classical_competitors.py`` prints both). Inside the window the
policy is the fixed DAC plus the dither, which costs tracking on the nominal
car: a 10 s episode ends inside the default window. The acceptance test
separates the cases: with the dither the ``uncertainty`` stays below
``pe_tolerance``, without it it does not. The estimate converges to the true
parameters on a car the reduced model describes exactly (servo dynamics as
assumed, ideal yaw sensor); on as-built cars it stays off the bicycle
parameters, because their servos differ in bandwidth and damping from the
assumed ones and the sensor arm and the noise bias the fit, yet the redesign
from it tracks well.
:func:`baselines.adaptive_study.parameter_error_history` records the
parameter error over time.

Diagnostics are in the returned state: ``theta`` (estimates, units of
:data:`~baselines.estimation.PARAMETER_NAMES`), ``covariance``,
``information``, ``pe_ratio``, ``uncertainty``, ``mode`` (see :data:`MODES`),
``redesigns`` and ``error_power``.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baselines.adaptive_parts import ControllerPack, ServoModel, estimated_model, multisine
from baselines.dac import design_for_context
from baselines.dac_design import DACDesign, design_from_model, vehicle_model
from baselines.discrete_lti import DiscreteLTI
from baselines.errors import InfeasibleDesignError
from baselines.estimation import (
    PARAMETER_NAMES,
    bicycle_parameters,
    regressor,
    rls_update,
    state_variable_filter,
)
from baselines.inputs import design_speed_of
from baselines.policy import (
    Policy,
    PolicyContext,
    PolicyState,
    register_policy,
)
from irs_gym.validation import ParameterError, check_in_range, check_positive

__all__ = ["MODES", "AdaptiveDACPolicy", "make_adaptive_dac"]

Array = NDArray[np.float64]

MODES = {"identifying": 0, "adapted": 1, "kept": 2, "locked": 3}
"""Values of ``state["mode"]``: inside the identification window; the design from
the estimate; the initial design kept (estimate rejected); the rear locked at zero."""


class AdaptiveDACPolicy(Policy):
    """Identify-then-redesign DAC (see :mod:`baselines.adaptive_dac`).

    Parameters
    ----------
    context : PolicyContext
        The env's configuration.
    initial : DACDesign
        The design the controller starts from.
    initial_theta : ndarray, shape (6,)
        The estimator's starting point.
    nominal_theta : ndarray, shape (6,)
        Nominal parameters at the design speed (scales and projection box).
    settings : dict
        The validated options of :func:`make_adaptive_dac`.

    Attributes
    ----------
    initial_design : DACDesign
        The design of the identification window.
    bounds : ndarray, shape (2, 6)
        Projection box (low, high).
    """

    name = "adaptive_dac"

    def __init__(
        self,
        context: PolicyContext,
        initial: DACDesign,
        initial_theta: Array,
        nominal_theta: Array,
        settings: dict[str, object],
    ) -> None:
        super().__init__(context)
        self.settings = dict(settings)
        self.initial_design = initial
        self.initial_theta = initial_theta
        self.nominal_theta = nominal_theta
        h = context.control_period
        self.scale = np.abs(nominal_theta)
        f = float(settings["bound_factor"])  # type: ignore[arg-type]
        sign = np.sign(nominal_theta)
        self.bounds = np.sort(np.stack([sign * self.scale / f, sign * self.scale * f]), axis=0)
        self.pack = ControllerPack(n_states=initial.rst_controller.n_states, n_inputs=2)
        self._initial_row = self.pack.pack(initial.rst_controller)
        self._svf3 = DiscreteLTI.block_diagonal(
            [state_variable_filter(self._get("svf_bandwidth"), h)] * 3
        )
        self._servo = ServoModel(context)
        self.window_steps = max(1, round(self._get("identification_window") / h))
        self._warm_steps = max(1, round(self._get("warm_start") / h))
        self._front_memory = math.exp(-h / self._get("front_rms_window"))
        self._failure_memory = math.exp(-h / self._get("failure_window"))
        self._bump_decay = math.exp(-h / self._get("bump_time"))
        self._actuator = bool(context.chain.actuator_dynamics)
        self._references: dict[float, tuple[Array, Array]] = {}

    def _get(self, key: str) -> float:
        return float(self.settings[key])  # type: ignore[arg-type]

    # ------------------------------------------------------------- state
    def _initial_state(self, n_envs: int) -> PolicyState:
        n, p = n_envs, len(PARAMETER_NAMES)
        return {
            "theta": np.tile(self.initial_theta, (n, 1)),
            "covariance": np.tile(np.eye(p) * self._get("initial_covariance"), (n, 1, 1)),
            "information": np.zeros((n, p, p)),
            "cross": np.zeros((n, p)),
            "output_power": np.zeros(n),
            "residual_power": np.zeros(n),
            "pe_ratio": np.zeros(n),
            "uncertainty": np.full(n, np.inf),
            "elapsed": np.zeros(n),
            "mode": np.full(n, float(MODES["identifying"])),
            "redesigns": np.zeros(n),
            "error_power": np.zeros(n),
            "front_power": np.zeros(n),
            "servo": np.zeros((n, self._servo.n_states)),
            "front_delay": np.zeros((n, self._servo.history + 1)),
            "rear_delay": np.zeros((n, self._servo.history + 1)),
            "svf": np.zeros((n, self._svf3.n_states)),
            "controller": np.tile(self._initial_row, (n, 1)),
            "x": np.zeros((n, self.pack.n_states)),
            "window_front": np.zeros((n, self._warm_steps)),
            "window_yaw": np.zeros((n, self._warm_steps)),
            "last_command": np.zeros(n),
            "bump": np.zeros(n),
        }

    # ------------------------------------------------------------ design
    def design_from_estimate(self, theta: ArrayLike, speed: float) -> DACDesign:
        """Design the DAC for an estimate (what the redesign installs).

        Parameters
        ----------
        theta : array_like, shape (6,)
            Estimated ``[d1, d0, nf1, nf0, nr1, nr0]``.
        speed : float
            Speed of the reference model to follow [m/s] (the observed one).

        Returns
        -------
        DACDesign
            The design.

        Raises
        ------
        InfeasibleDesignError
            If the estimate admits no design.
        """
        ctx = self.context
        model = estimated_model(
            theta,
            ctx.vehicle,
            self._reference(float(speed)),
            actuator=self._actuator,
            delay=ctx.chain.delay,
        )
        return design_from_model(
            model,
            ctx.control_period,
            observer_poles=self.settings.get("observer_poles"),  # type: ignore[arg-type]
            observer_bandwidth=self.settings.get("observer_bandwidth"),  # type: ignore[arg-type]
            plant_step=ctx.chain.plant_step,
        )

    def _reference(self, speed: float) -> tuple[Array, Array]:
        # The env's reference model at a speed (nominal car; frozen speed if set).
        if speed not in self._references:
            ctx = self.context
            self._references[speed] = vehicle_model(
                ctx.vehicle, speed, ctx.reference, actuator=self._actuator, delay=ctx.chain.delay
            ).reference
        return self._references[speed]

    # ------------------------------------------------------------ acting
    def _act(self, obs: Array, state: PolicyState | None) -> tuple[Array, PolicyState]:
        assert state is not None
        s = {k: v.copy() for k, v in state.items()}
        n = obs.shape[0]
        front = self.read(obs, "front_cmd")
        yaw = self.read(obs, "yaw_rate")
        identifying = s["elapsed"] < self.window_steps
        # 1. Steer estimates over the period just simulated.
        # (A history of length 1 reads as one column: keep the env axis first.)
        history = self.read(obs, "rear_cmd_history").reshape(n, -1)
        applied = history[:, 0] if history.shape[1] else s["last_command"]
        s["rear_delay"] = np.concatenate([applied[:, None], s["rear_delay"][:, :-1]], axis=1)
        s["servo"], angles = self._servo.step(s["servo"], s["front_delay"], s["rear_delay"])
        # 2. State-variable filters and regression.
        signals = np.stack([yaw, angles[:, 0], angles[:, 1]], axis=1)
        filtered, s["svf"] = self._svf3.step(s["svf"], signals)
        z, phi = regressor(filtered[:, 0:3], filtered[:, 3:6], filtered[:, 6:9])
        self._estimate(s, z, phi * self.scale, identifying)
        # 3. Redesign at the end of the window.
        s["elapsed"] = s["elapsed"] + 1
        due = np.flatnonzero(identifying & (s["elapsed"] >= self.window_steps))
        if due.size:
            before, _ = self.pack.step(s["controller"], s["x"], np.stack([front, yaw], axis=1))
            for i in due:
                self._redesign(s, int(i), float(self.read(obs, "speed")[i]))
            after, _ = self.pack.step(s["controller"], s["x"], np.stack([front, yaw], axis=1))
            s["bump"][due] += (before - after)[due]
        # 4. The controller (the paper's RST form, per-env coefficients) and the bump.
        u, s["x"] = self.pack.step(s["controller"], s["x"], np.stack([front, yaw], axis=1))
        u = u + s["bump"]
        s["bump"] = s["bump"] * self._bump_decay
        # 5. Failure detection: lock the rear at zero.
        error = self.read(obs, "tracking_error")
        memory = self._failure_memory
        s["error_power"] = memory * s["error_power"] + (1.0 - memory) * np.square(error)
        failed = (np.sqrt(s["error_power"]) > self._get("failure_threshold")) | ~np.isfinite(u)
        s["mode"] = np.where(failed, float(MODES["locked"]), s["mode"])
        # 6. The dither, inside the window only.
        memory = self._front_memory
        s["front_power"] = memory * s["front_power"] + (1.0 - memory) * np.square(front)
        amplitude = self._get("dither") * np.sqrt(s["front_power"])
        dither = amplitude * multisine(s["elapsed"] - 1, self.context.control_period)
        u = u + np.where(identifying, dither, 0.0)
        u = np.where(s["mode"] == MODES["locked"], 0.0, np.nan_to_num(u))
        limit = self.context.rear_command_limit
        s["last_command"] = np.clip(u, -limit, limit)
        # Histories.
        s["front_delay"] = np.concatenate([front[:, None], s["front_delay"][:, :-1]], axis=1)
        s["window_front"] = np.concatenate([s["window_front"][:, 1:], front[:, None]], axis=1)
        s["window_yaw"] = np.concatenate([s["window_yaw"][:, 1:], yaw[:, None]], axis=1)
        assert u.shape == (n,)
        return u, s

    def _estimate(self, s: PolicyState, z: Array, scaled_phi: Array, active: Array) -> None:
        # RLS on the scaled parameters and the window's sums, in the window only.
        if not active.any():
            return
        theta_s, covariance, _ = rls_update(
            s["theta"] / self.scale,
            s["covariance"],
            scaled_phi,
            z,
            self._get("forgetting"),
            self._get("trace_max"),
        )
        theta = np.clip(theta_s * self.scale, self.bounds[0], self.bounds[1])
        column = active[:, None]
        s["theta"] = np.where(column, theta, s["theta"])
        s["covariance"] = np.where(column[:, :, None], covariance, s["covariance"])
        outer = np.einsum("ni,nj->nij", scaled_phi, scaled_phi)
        s["information"] = s["information"] + np.where(column[:, :, None], outer, 0.0)
        s["cross"] = s["cross"] + np.where(column, scaled_phi * z[:, None], 0.0)
        s["output_power"] = s["output_power"] + np.where(active, z * z, 0.0)

    def _redesign(self, s: PolicyState, i: int, speed: float) -> None:
        # Accept or reject env i's estimate at the end of its window.
        if s["mode"][i] == MODES["locked"]:
            return
        info = s["information"][i]
        eigenvalues = np.linalg.eigvalsh(0.5 * (info + info.T))
        lam_min, trace = max(float(eigenvalues[0]), 0.0), float(np.trace(info))
        theta = s["theta"][i]
        # Residual of the window's least-squares fit at the final estimate (scaled).
        theta_s = theta / self.scale
        squares = s["output_power"][i] - 2.0 * theta_s @ s["cross"][i] + theta_s @ info @ theta_s
        s["residual_power"][i] = max(float(squares), 0.0) / max(float(s["elapsed"][i]), 1.0)
        s["pe_ratio"][i] = lam_min / trace if trace > 0 else 0.0
        s["uncertainty"][i] = (
            math.sqrt(s["residual_power"][i] / lam_min) if lam_min > 0 else math.inf
        )
        tol = 1e-9 * np.abs(self.bounds).max(axis=0)
        on_box = bool(np.any((theta <= self.bounds[0] + tol) | (theta >= self.bounds[1] - tol)))
        s["mode"][i] = MODES["kept"]
        if (
            on_box
            or s["pe_ratio"][i] < self._get("pe_threshold")
            or s["uncertainty"][i] > self._get("pe_tolerance")
        ):
            return
        try:
            row = self.pack.pack(self.design_from_estimate(theta, speed).rst_controller)
        except InfeasibleDesignError:
            return
        s["controller"][i] = row
        s["mode"][i] = MODES["adapted"]
        s["redesigns"][i] += 1
        s["x"][i] = self._warm_states(row, s["window_front"][i], s["window_yaw"][i])

    def _warm_states(self, row: Array, window_front: Array, window_yaw: Array) -> Array:
        # Run one env's new controller over the stored window (oldest first).
        x = np.zeros((1, self.pack.n_states))
        rows = row[None, :]
        for f, y in zip(window_front, window_yaw, strict=True):
            _, x = self.pack.step(rows, x, np.array([[f, y]]))
        return x[0]


def make_adaptive_dac(
    context: PolicyContext,
    *,
    design_speed: float | None = None,
    initial_speed: float | None = None,
    identification_window: float = 20.0,
    dither: float = 0.25,
    forgetting: float = 1.0,
    initial_covariance: float = 1e3,
    trace_max: float = 1e5,
    svf_bandwidth: float = 10.0,
    bound_factor: float = 4.0,
    pe_threshold: float = 1e-8,
    pe_tolerance: float = 0.3,
    front_rms_window: float = 2.0,
    warm_start: float = 1.5,
    failure_threshold: float = 0.5,
    failure_window: float = 0.5,
    bump_time: float = 0.2,
    observer_poles: ArrayLike | None = None,
    observer_bandwidth: float | None = None,
) -> AdaptiveDACPolicy:
    """Build ``"adaptive_dac"``.

    Parameters
    ----------
    context : PolicyContext
        The env's configuration.
    design_speed : float, optional
        Speed of the projection box's centre [m/s]; default the vehicle's
        design speed.
    initial_speed : float, optional
        Speed whose nominal model starts the estimator and gives the design of
        the identification window [m/s]; default ``design_speed``.
    identification_window : float, optional
        Duration of the identification from the episode start [s]; the
        redesign happens at its end. Default 20.
    dither : float, optional
        Peak of the rear dither relative to the front command's RMS [-], >= 0
        (0 turns it off; then the estimate is rejected for lack of excitation).
    forgetting : float, optional
        RLS forgetting factor per control period, in (0, 1]; default 1 (a
        least-squares fit over the window).
    initial_covariance : float, optional
        Initial RLS covariance of the scaled parameters, > 0.
    trace_max : float, optional
        Cap on the covariance trace (stops windup with forgetting), > 0.
    svf_bandwidth : float, optional
        State-variable filter pole [rad/s].
    bound_factor : float, optional
        Projection box: each parameter within this factor (> 1) of its nominal
        magnitude, with its nominal sign.
    pe_threshold : float, optional
        Smallest ``pe_ratio = lambda_min(M) / trace(M)`` of an accepted estimate.
    pe_tolerance : float, optional
        Largest ``uncertainty`` (relative standard deviation along the
        least-excited direction) of an accepted estimate.
    front_rms_window : float, optional
        Time constant of the front command's RMS that scales the dither [s].
    warm_start : float, optional
        History over which a new design's filters are started [s].
    failure_threshold : float, optional
        RMS scaled tracking error above which the rear is locked at zero [-].
    failure_window : float, optional
        Time constant of that RMS [s].
    bump_time : float, optional
        Time constant over which a new design's command difference fades [s].
    observer_poles, observer_bandwidth : optional
        Observer of every design (see :func:`~baselines.dac_design.design_from_model`).

    Returns
    -------
    AdaptiveDACPolicy
        The policy.
    """
    settings: dict[str, object] = {
        "identification_window": check_positive(
            identification_window, "identification_window", "s"
        ),
        "dither": check_in_range(dither, "dither", 0.0, 10.0),
        "forgetting": check_in_range(forgetting, "forgetting", 0.0, 1.0, low_inclusive=False),
        "initial_covariance": check_positive(initial_covariance, "initial_covariance"),
        "trace_max": check_positive(trace_max, "trace_max"),
        "svf_bandwidth": check_positive(svf_bandwidth, "svf_bandwidth", "rad/s"),
        "bound_factor": check_in_range(bound_factor, "bound_factor", 1.0, 1e6, low_inclusive=False),
        "pe_threshold": check_in_range(pe_threshold, "pe_threshold", 0.0, 1.0),
        "pe_tolerance": check_positive(pe_tolerance, "pe_tolerance"),
        "front_rms_window": check_positive(front_rms_window, "front_rms_window", "s"),
        "warm_start": check_positive(warm_start, "warm_start", "s"),
        "failure_threshold": check_positive(failure_threshold, "failure_threshold"),
        "failure_window": check_positive(failure_window, "failure_window", "s"),
        "bump_time": check_positive(bump_time, "bump_time", "s"),
        "observer_poles": observer_poles,
        "observer_bandwidth": observer_bandwidth,
    }
    if initial_covariance * len(PARAMETER_NAMES) > trace_max:
        raise ParameterError(
            f"trace_max ({trace_max}) must be at least 6 * initial_covariance "
            f"({6 * initial_covariance})"
        )
    vehicle = context.vehicle
    speed = design_speed_of(vehicle, design_speed)
    start = (
        speed if initial_speed is None else check_positive(initial_speed, "initial_speed", "m/s")
    )
    initial = design_for_context(
        context, start, observer_poles=observer_poles, observer_bandwidth=observer_bandwidth
    )
    return AdaptiveDACPolicy(
        context,
        initial,
        bicycle_parameters(vehicle, start),
        bicycle_parameters(vehicle, speed),
        settings,
    )


register_policy(
    "adaptive_dac",
    make_adaptive_dac,
    "RLS identification of the car driven (known dither, 20 s window), then the DAC redesigned",
)
