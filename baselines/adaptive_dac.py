"""The adaptive DAC (``"adaptive_dac"``): RLS on a reduced-order model, DAC redesigned online.

The testbed paper's second proposed remedy for the DAC's speed sensitivity
(Sec. IV, its ref. [25]): estimate the car online and redesign the DAC from
the estimate. Per control period and env:

1. **Steer estimates.** The steer angles are not measured: the known servo
   models and delay (the nominal vehicle's) are simulated exactly (zero-order
   hold, delay as a sample shift) from the driver's front commands and the
   *applied* rear commands of the observation (``rear_cmd_history``, so the
   env's clipping is accounted for; the rate limit is not modelled).
2. **Regression.** State-variable filters ``[s^2, s, 1] / (s + lam)^2`` on the
   measured yaw rate and the two steer estimates give ``z = phi @ theta`` for
   the bicycle part ``D r = N_f delta_f + N_r delta_r`` (see
   :mod:`baselines.estimation`).
3. **RLS** with exponential forgetting on the parameter-scaled regression,
   covariance trace capped (no windup), then **projection** onto a box around
   the nominal parameters that keeps the model feasible: ``d1, d0 > 0``
   (stable ``D``), ``nf1, nf0 > 0`` and ``nr1, nr0 < 0`` (left-half-plane zeros,
   a positive front and a negative rear gain), each within a factor
   ``bound_factor`` of its nominal magnitude.
4. **Persistence-of-excitation monitor** on the exponentially weighted
   information matrix ``M`` of the scaled regressors (time constant
   ``pe_window``): ``pe_ratio = lambda_min(M) / trace(M)`` (collinearity) and
   ``uncertainty = sqrt(residual power / (window samples * lambda_min(M)))``,
   the relative standard deviation of the estimate along its least-excited
   direction.
5. **Redesign** every ``redesign_interval``, once a full ``pe_window`` has
   passed: with ``pe_ratio >= pe_threshold`` and ``uncertainty <=
   pe_tolerance`` the DAC is redesigned from the estimate (servos and delay
   known; the reference rebuilt from the estimated front path with the env's
   reference settings, or the nominal reference when the env freezes its
   speed). If the estimate is unusable (a parameter on the projection box, or
   no feasible design) the nominal design is restored (the fallback). Without
   enough excitation the current design is kept. A new design's filters are
   started by running them over the last ``warm_start`` seconds of front
   commands and yaw rates, and the command difference between the old and the
   new design at the switch fades out with time constant ``bump_time``
   (bumpless transfer).
6. **Failure detection** (the paper's): when the windowed RMS of the scaled
   tracking error exceeds ``failure_threshold`` (or the command is not
   finite) the rear is locked at zero for the rest of the episode.

Identifiability needs a probing signal. A DAC that follows its reference
model makes the closed-loop data satisfy two relations at once, the plant's
``D r = N_f delta_f + N_r delta_r`` and the model's ``D_m r = k N_f
delta_f``, so the regression has a (near) null direction along the
difference of the two parameter vectors, however rich the driver's input:
the information left in that direction is of the order of the tracking
error. (This is the paper's finding that the estimator needed more excitation
than normal driving gives.) The policy therefore adds a small known
multisine dither to the rear command, of peak ``dither`` times the RMS of the
front command over ``pe_window`` (default 5 %); ``dither=0`` turns it off, and
then the monitor keeps the design from changing.

Diagnostics are in the returned state: ``theta`` (estimates, units of
:data:`~baselines.estimation.PARAMETER_NAMES`), ``covariance``,
``information``, ``pe_ratio``, ``uncertainty``, ``excitation`` (``trace
M``), ``mode`` (see :data:`MODES`), ``redesigns`` (count) and
``error_power``. The controller runs the DAC's model-error realization (see
:mod:`baselines.dac`) with per-env coefficients (``state["controller"]``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baselines.dac import design_for_context
from baselines.dac_design import DACDesign, DesignModel, design_from_model
from baselines.discretize import DiscreteLTI
from baselines.errors import InfeasibleDesignError
from baselines.estimation import (
    PARAMETER_NAMES,
    bicycle_parameters,
    information_update,
    regressor,
    rls_update,
    state_variable_filter,
)
from baselines.policy import Policy, PolicyContext, PolicyState, register_policy
from irs_gym.dynamics.actuator import delay_steps, servo_matrices, servo_transfer_function
from irs_gym.dynamics.discretize import lift, substep_sources
from irs_gym.validation import ParameterError, check_in_range, check_positive
from irs_gym.vehicles import SteerActuator, Vehicle

__all__ = ["MODES", "AdaptiveDACPolicy", "estimated_model"]

Array = NDArray[np.float64]

MODES = {"initial": 0, "adapted": 1, "nominal": 2, "locked": 3}
"""Values of ``state["mode"]``: the initial design (from ``initial_speed``), a design
from the estimate, the nominal design (fallback), the rear locked at zero."""


def _servo_polys(servo: SteerActuator, actuator: bool) -> tuple[Array, Array]:
    if not actuator:
        return np.array([servo.gain]), np.ones(1)
    tf = servo_transfer_function(servo)
    return np.asarray(tf.num[0][0], float), np.asarray(tf.den[0][0], float)


def estimated_model(
    theta: ArrayLike,
    vehicle: Vehicle,
    *,
    damping: float,
    dc_gain_scale: float,
    actuator: bool = True,
    delay: bool = True,
    reference: tuple[Array, Array] | None = None,
) -> DesignModel:
    """Design models from estimated bicycle parameters and the known servos.

    Parameters
    ----------
    theta : array_like, shape (6,)
        ``[d1, d0, nf1, nf0, nr1, nr0]`` (see :mod:`baselines.estimation`).
    vehicle : Vehicle
        Nominal vehicle: servos and delay.
    damping, dc_gain_scale : float
        Reference settings: the reference is ``dc_gain_scale N_f / (s^2 + 2
        damping sqrt(d0) s + d0)`` times the front servo.
    actuator : bool, optional
        Model the servos (else their DC gains).
    delay : bool, optional
        Model the delay.
    reference : tuple of ndarray, optional
        A fixed reference ``(num, den)`` (delay excluded) instead.

    Returns
    -------
    DesignModel
        The models.

    Raises
    ------
    InfeasibleDesignError
        If ``d0 <= 0`` (no natural frequency for the reference).
    """
    d1, d0, nf1, nf0, nr1, nr0 = np.asarray(theta, dtype=float)
    front, rear = vehicle.front_steer, vehicle.rear_steer
    assert front is not None
    assert rear is not None
    den = np.array([1.0, d1, d0])
    fn, fd = _servo_polys(front, actuator)
    rn, rd = _servo_polys(rear, actuator)
    if reference is None:
        if not d0 > 0:
            raise InfeasibleDesignError(f"estimated D(0) = {d0} <= 0: unstable estimated car")
        wn = math.sqrt(d0)
        ref_den = np.convolve(fd, [1.0, 2.0 * damping * wn, d0])
        reference = (np.convolve(fn, dc_gain_scale * np.array([nf1, nf0])), ref_den)
    return DesignModel(
        rear=(np.convolve(rn, [nr1, nr0]), np.convolve(rd, den)),
        front=(np.convolve(fn, [nf1, nf0]), np.convolve(fd, den)),
        reference=reference,
        delay=vehicle.delay if delay else 0.0,
    )


@dataclass(frozen=True)
class _Pack:
    # Fixed-size packing of one env's model-error controller into a flat vector.
    nff: int
    nfb: int
    nref: int
    hist: int

    @property
    def shapes(self) -> dict[str, tuple[int, ...]]:
        return {
            "ff_a": (self.nff, self.nff),
            "ff_b": (self.nff,),
            "ff_c": (self.nff,),
            "ff_d": (),
            "fb_a": (self.nfb, self.nfb),
            "fb_b": (self.nfb,),
            "fb_c": (self.nfb,),
            "fb_d": (),
            "ref_phi": (self.nref, self.nref),
            "ref_gamma": (self.nref, self.hist + 1),
            "ref_out": (self.nref,),
        }

    @property
    def size(self) -> int:
        return sum(int(np.prod(s)) for s in self.shapes.values())

    def pack(self, design: DACDesign) -> Array:
        ff, fb, ref = design.feedforward_filter, design.feedback_filter, design.reference_model
        if ref.history != self.hist:
            raise InfeasibleDesignError("the design's delay differs from the nominal one")
        parts = {
            "ff_a": _pad(ff.a, (self.nff, self.nff)),
            "ff_b": _pad(ff.b[:, 0], (self.nff,)),
            "ff_c": _pad(ff.c[0], (self.nff,)),
            "ff_d": ff.d[0, 0],
            "fb_a": _pad(fb.a, (self.nfb, self.nfb)),
            "fb_b": _pad(fb.b[:, 0], (self.nfb,)),
            "fb_c": _pad(fb.c[0], (self.nfb,)),
            "fb_d": fb.d[0, 0],
            "ref_phi": _pad(ref.phi, (self.nref, self.nref)),
            "ref_gamma": _pad(ref.gamma, (self.nref, self.hist + 1)),
            "ref_out": _pad(ref.output, (self.nref,)),
        }
        return np.concatenate([np.ravel(parts[k]) for k in self.shapes])

    def unpack(self, flat: Array) -> dict[str, Array]:
        out, start = {}, 0
        for key, shape in self.shapes.items():
            size = int(np.prod(shape))
            out[key] = flat[:, start : start + size].reshape((flat.shape[0], *shape))
            start += size
        return out


def _pad(x: ArrayLike, shape: tuple[int, ...]) -> Array:
    arr = np.asarray(x, dtype=float)
    if any(a > b for a, b in zip(arr.shape, shape, strict=True)):
        raise InfeasibleDesignError(f"controller of shape {arr.shape} exceeds {shape}")
    out = np.zeros(shape)
    out[tuple(slice(0, a) for a in arr.shape)] = arr
    return out


def _controller_step(
    c: dict[str, Array],
    x_ff: Array,
    x_fb: Array,
    x_ref: Array,
    front: Array,
    front_history: Array,
    yaw_rate: Array,
) -> tuple[Array, Array, Array, Array]:
    # One step of the model-error DAC with per-env coefficients.
    y_m = np.einsum("ni,ni->n", c["ref_out"], x_ref)
    u_ff = np.einsum("ni,ni->n", c["ff_c"], x_ff) + c["ff_d"] * front
    x_ff = np.einsum("nij,nj->ni", c["ff_a"], x_ff) + c["ff_b"] * front[:, None]
    e = y_m - yaw_rate
    u_fb = np.einsum("ni,ni->n", c["fb_c"], x_fb) + c["fb_d"] * e
    x_fb = np.einsum("nij,nj->ni", c["fb_a"], x_fb) + c["fb_b"] * e[:, None]
    stacked = np.concatenate([front[:, None], front_history], axis=1)
    x_ref = np.einsum("nij,nj->ni", c["ref_phi"], x_ref) + np.einsum(
        "nij,nj->ni", c["ref_gamma"], stacked
    )
    return u_ff + u_fb, x_ff, x_fb, x_ref


class AdaptiveDACPolicy(Policy):
    """RLS-adaptive DAC: projection, PE monitor, fallback (see :mod:`baselines.adaptive_dac`).

    Parameters
    ----------
    context : PolicyContext
        The env's configuration.
    nominal : DACDesign
        The nominal design (fallback).
    initial : DACDesign
        The design the controller starts from (from ``initial_theta``).
    initial_theta : ndarray, shape (6,)
        The estimator's starting point.
    settings : dict
        The validated options of :func:`make_adaptive_dac`.

    Attributes
    ----------
    nominal_design : DACDesign
        The fallback design.
    nominal_theta : ndarray
        Nominal parameters at the design speed (scales and projection box).
    bounds : ndarray, shape (2, 6)
        Projection box (low, high).
    """

    name = "adaptive_dac"

    def __init__(
        self,
        context: PolicyContext,
        nominal: DACDesign,
        initial: DACDesign,
        initial_theta: Array,
        nominal_theta: Array,
        settings: dict[str, float],
    ) -> None:
        super().__init__(context)
        self.settings = dict(settings)
        self.nominal_design = nominal
        self.initial_design = initial
        self.nominal_theta = nominal_theta
        self.initial_theta = initial_theta
        h = context.control_period
        scale = np.abs(nominal_theta)
        self.scale = scale
        f = settings["bound_factor"]
        sign = np.sign(nominal_theta)
        self.bounds = np.sort(np.stack([sign * scale / f, sign * scale * f]), axis=0)
        self._pack = _Pack(
            nff=nominal.feedforward_filter.n_states,
            nfb=nominal.feedback_filter.n_states,
            nref=nominal.reference_model.phi.shape[0],
            hist=nominal.reference_model.history,
        )
        self._nominal_flat = self._pack.pack(nominal)
        self._initial_flat = self._pack.pack(initial)
        self._svf = state_variable_filter(settings["svf_bandwidth"], h)
        self._svf3 = DiscreteLTI.block_diagonal([self._svf] * 3)
        self._servo = _ServoModel(context)
        self._redesign_steps = max(1, round(settings["redesign_interval"] / h))
        self._window = max(1, round(settings["warm_start"] / h))
        self._pe_memory = math.exp(-h / settings["pe_window"])
        self._window_samples = settings["pe_window"] / h
        self._failure_memory = math.exp(-h / settings["failure_window"])
        self._bump_decay = math.exp(-h / settings["bump_time"])
        ref = context.reference
        self._fixed_reference = None
        if ref.speed is not None:
            self._fixed_reference = nominal.model.reference
        self._actuator = bool(context.chain.actuator_dynamics)

    # ------------------------------------------------------------- state
    def _initial_state(self, n_envs: int) -> PolicyState:
        # Estimator, monitor and controller states at the start of an episode.
        n, p = n_envs, len(PARAMETER_NAMES)
        pack = self._pack
        return {
            "theta": np.tile(self.initial_theta, (n, 1)),
            "covariance": np.tile(np.eye(p) * self.settings["initial_covariance"], (n, 1, 1)),
            "information": np.zeros((n, p, p)),
            "pe_ratio": np.zeros(n),
            "excitation": np.zeros(n),
            "residual_power": np.zeros(n),
            "uncertainty": np.full(n, np.inf),
            "elapsed": np.zeros(n),
            "mode": np.zeros(n),
            "redesigns": np.zeros(n),
            "error_power": np.zeros(n),
            "clock": np.zeros(n),
            "dither_clock": np.zeros(n),
            "front_power": np.zeros(n),
            "servo": np.zeros((n, self._servo.n_states)),
            "front_delay": np.zeros((n, self._servo.history + 1)),
            "rear_delay": np.zeros((n, self._servo.history + 1)),
            "svf": np.zeros((n, self._svf3.n_states)),
            "controller": np.tile(self._initial_flat, (n, 1)),
            "x_ff": np.zeros((n, pack.nff)),
            "x_fb": np.zeros((n, pack.nfb)),
            "x_ref": np.zeros((n, pack.nref)),
            "front_history": np.zeros((n, pack.hist)),
            "window_front": np.zeros((n, self._window)),
            "window_yaw": np.zeros((n, self._window)),
            "last_command": np.zeros(n),
            "bump": np.zeros(n),
        }

    # ------------------------------------------------------------ design
    def design_from_estimate(self, theta: ArrayLike) -> DACDesign:
        """Design the DAC for an estimate (what a redesign installs).

        Parameters
        ----------
        theta : array_like, shape (6,)
            Estimated ``[d1, d0, nf1, nf0, nr1, nr0]``.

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
            damping=ctx.reference.damping,
            dc_gain_scale=ctx.reference.dc_gain_scale,
            actuator=self._actuator,
            delay=ctx.chain.delay,
            reference=self._fixed_reference,
        )
        return design_from_model(
            model,
            ctx.control_period,
            observer_poles=self.settings.get("observer_poles"),
            observer_bandwidth=self.settings.get("observer_bandwidth"),
            plant_step=ctx.chain.plant_step,
        )

    def _warm_states(
        self, flat: Array, window_front: Array, window_yaw: Array
    ) -> tuple[Array, Array, Array]:
        # Run one env's new controller over the stored window (oldest first).
        c = self._pack.unpack(flat[None, :])
        pack = self._pack
        x_ff, x_fb, x_ref = (
            np.zeros((1, pack.nff)),
            np.zeros((1, pack.nfb)),
            np.zeros((1, pack.nref)),
        )
        hist = np.zeros((1, pack.hist))
        for f, y in zip(window_front, window_yaw, strict=True):
            fa, ya = np.array([f]), np.array([y])
            _, x_ff, x_fb, x_ref = _controller_step(c, x_ff, x_fb, x_ref, fa, hist, ya)
            hist = np.concatenate([fa[:, None], hist], axis=1)[:, : pack.hist]
        return x_ff[0], x_fb[0], x_ref[0]

    # ------------------------------------------------------------ acting
    def _act(self, obs: Array, state: PolicyState | None) -> tuple[Array, PolicyState]:
        assert state is not None
        s = {k: v.copy() for k, v in state.items()}
        st = self.settings
        front = self.read(obs, "front_cmd")
        yaw = self.read(obs, "yaw_rate")
        n = obs.shape[0]
        # 1. Steer estimates: the servo model over the period just simulated.
        history = self.read(obs, "rear_cmd_history")
        applied = history[:, 0] if history.shape[1] else s["last_command"]
        s["rear_delay"] = np.concatenate([applied[:, None], s["rear_delay"][:, :-1]], axis=1)
        s["servo"], angles = self._servo.step(s["servo"], s["front_delay"], s["rear_delay"])
        # 2. State-variable filters and regression.
        signals = np.stack([yaw, angles[:, 0], angles[:, 1]], axis=1)
        filtered, s["svf"] = self._svf3.step(s["svf"], signals)
        z, phi = regressor(filtered[:, 0:3], filtered[:, 3:6], filtered[:, 6:9])
        scaled_phi = phi * self.scale
        # 3. RLS on scaled parameters, then projection.
        theta_s, s["covariance"], residual = rls_update(
            s["theta"] / self.scale,
            s["covariance"],
            scaled_phi,
            z,
            st["forgetting"],
            st["trace_max"],
        )
        theta = np.clip(theta_s * self.scale, self.bounds[0], self.bounds[1])
        s["theta"] = theta
        # 4. PE monitor.
        s["information"] = information_update(s["information"], scaled_phi, self._pe_memory)
        s["residual_power"] = self._pe_memory * s["residual_power"] + (
            1.0 - self._pe_memory
        ) * np.square(residual)
        trace = np.trace(s["information"], axis1=1, axis2=2)
        lam_min = np.maximum(np.linalg.eigvalsh(s["information"])[:, 0], 0.0)
        s["excitation"] = trace
        s["pe_ratio"] = lam_min / np.where(trace > 0, trace, 1.0)
        # Relative standard deviation of the estimate along the least-excited
        # direction: residual variance over the information of one window.
        info = lam_min * self._window_samples
        s["uncertainty"] = np.sqrt(
            np.where(info > 0, s["residual_power"] / np.where(info > 0, info, 1.0), np.inf)
        )
        # 5. Periodic redesign.
        s["clock"] = s["clock"] + 1
        s["elapsed"] = s["elapsed"] + 1
        due = (s["clock"] >= self._redesign_steps) & (s["mode"] != MODES["locked"])
        before = self._controller_output(s, front, yaw) if due.any() else None
        changed = np.zeros(n, bool)
        for i in np.flatnonzero(due):
            s["clock"][i] = 0
            changed[i] = self._redesign(s, int(i))
        # 6. The controller (model-error DAC, per-env coefficients).
        c = self._pack.unpack(s["controller"])
        u, s["x_ff"], s["x_fb"], s["x_ref"] = _controller_step(
            c, s["x_ff"], s["x_fb"], s["x_ref"], front, s["front_history"], yaw
        )
        # Bumpless transfer: a new design starts from the old one's command and the
        # difference decays with the time constant bump_time.
        if before is not None:
            s["bump"] = np.where(changed, s["bump"] + before - u, s["bump"])
        u = u + s["bump"]
        s["bump"] = s["bump"] * self._bump_decay
        # 7. Failure detection: lock the rear at zero.
        error = self.read(obs, "tracking_error")
        s["error_power"] = self._failure_memory * s["error_power"] + (
            1.0 - self._failure_memory
        ) * np.square(error)
        failed = (np.sqrt(s["error_power"]) > st["failure_threshold"]) | ~np.isfinite(u)
        s["mode"] = np.where(failed, MODES["locked"], s["mode"])
        s["front_power"] = self._pe_memory * s["front_power"] + (1.0 - self._pe_memory) * np.square(
            front
        )
        amplitude = st["dither"] * np.sqrt(s["front_power"])
        u = u + amplitude * _dither(s["dither_clock"], self.context.control_period)
        s["dither_clock"] = s["dither_clock"] + 1
        u = np.where(s["mode"] == MODES["locked"], 0.0, np.nan_to_num(u))
        limit = self.context.rear_command_limit
        s["last_command"] = np.clip(u, -limit, limit)
        # Histories.
        if self._pack.hist:
            s["front_history"] = np.concatenate(
                [front[:, None], s["front_history"][:, :-1]], axis=1
            )
        s["front_delay"] = np.concatenate([front[:, None], s["front_delay"][:, :-1]], axis=1)
        s["window_front"] = np.concatenate([s["window_front"][:, 1:], front[:, None]], axis=1)
        s["window_yaw"] = np.concatenate([s["window_yaw"][:, 1:], yaw[:, None]], axis=1)
        assert u.shape == (n,)
        return u, s

    def _controller_output(self, s: PolicyState, front: Array, yaw: Array) -> Array:
        # This period's command of the installed controllers (states not advanced).
        c = self._pack.unpack(s["controller"])
        u, *_ = _controller_step(
            c, s["x_ff"], s["x_fb"], s["x_ref"], front, s["front_history"], yaw
        )
        return u

    def _redesign(self, s: PolicyState, i: int) -> bool:
        st = self.settings
        pe_ok = (
            s["elapsed"][i] >= self._window_samples
            and s["pe_ratio"][i] >= st["pe_threshold"]
            and s["uncertainty"][i] <= st["pe_tolerance"]
        )
        if not pe_ok:
            return False
        theta = s["theta"][i]
        tol = 1e-9 * np.abs(self.bounds).max(axis=0)
        on_box = np.any((theta <= self.bounds[0] + tol) | (theta >= self.bounds[1] - tol))
        flat, mode = self._nominal_flat, MODES["nominal"]
        if not on_box:
            try:
                flat, mode = self._pack.pack(self.design_from_estimate(theta)), MODES["adapted"]
            except InfeasibleDesignError:
                flat, mode = self._nominal_flat, MODES["nominal"]
        if mode == MODES["nominal"] and s["mode"][i] == MODES["nominal"]:
            return False  # the fallback is already installed
        s["controller"][i] = flat
        s["mode"][i] = mode
        s["redesigns"][i] += 1
        s["x_ff"][i], s["x_fb"][i], s["x_ref"][i] = self._warm_states(
            flat, s["window_front"][i], s["window_yaw"][i]
        )
        return True


_DITHER_FREQUENCIES = (0.37, 0.83, 1.31, 2.03, 2.87, 4.13)
"""Frequencies of the rear dither [Hz] (incommensurate, inside the yaw bandwidth)."""


def _dither(clock: Array, dt: float) -> Array:
    # Zero-mean multisine of unit peak (sum of amplitudes 1), a known function of time.
    t = clock * dt
    out = np.zeros_like(t)
    for k, f in enumerate(_DITHER_FREQUENCIES):
        out += np.sin(2.0 * np.pi * f * t + 1.7 * k * k) / len(_DITHER_FREQUENCIES)
    return out


class _ServoModel:
    """Exact ZOH model of the nominal servos and delay: commands -> steer angles."""

    def __init__(self, context: PolicyContext) -> None:
        vehicle = context.vehicle
        front, rear = vehicle.front_steer, vehicle.rear_steer
        assert front is not None
        assert rear is not None
        chain = context.chain
        plant_step = chain.plant_step
        substeps = round(context.control_period / plant_step)
        n_delay = delay_steps(vehicle.delay, plant_step) if chain.delay else 0
        self.gains = np.array([front.gain, rear.gain])
        self.dynamic = bool(chain.actuator_dynamics)
        self.history = math.ceil(n_delay / substeps)
        if self.dynamic:
            A = np.zeros((4, 4))
            B = np.zeros((4, 2))
            for k, servo in enumerate((front, rear)):
                a, b = servo_matrices(servo)
                A[2 * k : 2 * k + 2, 2 * k : 2 * k + 2] = a
                B[2 * k : 2 * k + 2, k] = b[:, 0]
            maps = lift(A, B, plant_step, substeps, n_delay)
            self.phi, self.gamma = maps.phi_period, maps.gamma_period
            self.n_states = 4
        else:
            # Ideal steer: the angle at the sample instant is gain times the command
            # that fed the period's last plant step.
            self.source = substep_sources(n_delay, substeps)[-1]
            self.n_states = 0

    def step(self, x: Array, front_delay: Array, rear_delay: Array) -> tuple[Array, Array]:
        # front_delay / rear_delay: commands [k-1, k-2, ..., k-1-H] of the period just simulated.
        if not self.dynamic:
            angles = np.stack([front_delay[:, self.source], rear_delay[:, self.source]], axis=1)
            return x, angles * self.gains
        stacked = np.stack([front_delay, rear_delay], axis=2).reshape(x.shape[0], -1)
        x = x @ self.phi.T + stacked @ self.gamma.T
        return x, x[:, [0, 2]]


def make_adaptive_dac(
    context: PolicyContext,
    *,
    design_speed: float | None = None,
    initial_speed: float | None = None,
    forgetting: float = 0.998,
    initial_covariance: float = 1e3,
    trace_max: float = 1e5,
    svf_bandwidth: float = 15.0,
    bound_factor: float = 4.0,
    redesign_interval: float = 0.5,
    pe_window: float = 2.0,
    pe_threshold: float = 1e-6,
    pe_tolerance: float = 0.05,
    warm_start: float = 1.5,
    failure_threshold: float = 0.5,
    failure_window: float = 0.5,
    dither: float = 0.05,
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
        Speed of the nominal (fallback) design and of the projection box's
        centre [m/s]; default the vehicle's design speed.
    initial_speed : float, optional
        Speed whose nominal model starts the estimator (and the first
        design) [m/s]; default ``design_speed``.
    forgetting : float, optional
        RLS forgetting factor per control period, in (0, 1].
    initial_covariance : float, optional
        Initial RLS covariance of the scaled parameters, > 0.
    trace_max : float, optional
        Cap on the covariance trace, > 0.
    svf_bandwidth : float, optional
        State-variable filter pole [rad/s].
    bound_factor : float, optional
        Projection box: each parameter within this factor (> 1) of its nominal
        magnitude, with its nominal sign.
    redesign_interval : float, optional
        Time between redesign checks [s].
    pe_window : float, optional
        Time constant of the PE monitor's information matrix [s].
    pe_threshold : float, optional
        Smallest ``pe_ratio = lambda_min(M) / trace(M)`` at which the estimate
        is used (a collinearity guard).
    pe_tolerance : float, optional
        Largest ``uncertainty`` (relative standard deviation of the estimate
        along the least-excited direction) at which the estimate is used.
    warm_start : float, optional
        History over which a new design's filters are started [s].
    failure_threshold : float, optional
        RMS scaled tracking error above which the rear is locked at zero [-].
    failure_window : float, optional
        Time constant of that RMS [s].
    dither : float, optional
        Peak of the rear dither relative to the front command's RMS [-], >= 0.
    bump_time : float, optional
        Time constant over which a new design's command difference fades in [s].
    observer_poles, observer_bandwidth : optional
        Observer of every design (see :func:`~baselines.dac_design.design_from_model`).

    Returns
    -------
    AdaptiveDACPolicy
        The policy.
    """
    settings: dict[str, float] = {
        "forgetting": check_in_range(forgetting, "forgetting", 0.0, 1.0, low_inclusive=False),
        "initial_covariance": check_positive(initial_covariance, "initial_covariance"),
        "trace_max": check_positive(trace_max, "trace_max"),
        "svf_bandwidth": check_positive(svf_bandwidth, "svf_bandwidth", "rad/s"),
        "bound_factor": check_in_range(bound_factor, "bound_factor", 1.0, 1e6, low_inclusive=False),
        "redesign_interval": check_positive(redesign_interval, "redesign_interval", "s"),
        "pe_window": check_positive(pe_window, "pe_window", "s"),
        "pe_threshold": check_in_range(pe_threshold, "pe_threshold", 0.0, 1.0),
        "pe_tolerance": check_positive(pe_tolerance, "pe_tolerance"),
        "warm_start": check_positive(warm_start, "warm_start", "s"),
        "failure_threshold": check_positive(failure_threshold, "failure_threshold"),
        "failure_window": check_positive(failure_window, "failure_window", "s"),
        "dither": check_in_range(dither, "dither", 0.0, 10.0),
        "bump_time": check_positive(bump_time, "bump_time", "s"),
    }
    if initial_covariance * len(PARAMETER_NAMES) > trace_max:
        raise ParameterError(
            f"trace_max ({trace_max}) must be at least 6 * initial_covariance "
            f"({6 * initial_covariance})"
        )
    settings["observer_poles"] = observer_poles  # type: ignore[assignment]
    settings["observer_bandwidth"] = observer_bandwidth  # type: ignore[assignment]
    vehicle = context.vehicle
    speed = vehicle.design_speed if design_speed is None else design_speed
    start = (
        speed if initial_speed is None else check_positive(initial_speed, "initial_speed", "m/s")
    )
    nominal = design_for_context(
        context, speed, observer_poles=observer_poles, observer_bandwidth=observer_bandwidth
    )
    nominal_theta = bicycle_parameters(vehicle, speed)
    initial_theta = bicycle_parameters(vehicle, start)
    initial = (
        nominal
        if start == speed
        else design_for_context(
            context, start, observer_poles=observer_poles, observer_bandwidth=observer_bandwidth
        )
    )
    return AdaptiveDACPolicy(context, nominal, initial, initial_theta, nominal_theta, settings)


register_policy(
    "adaptive_dac",
    make_adaptive_dac,
    "RLS on the reduced-order bicycle model, DAC redesigned online, PE monitor, fallback",
)
