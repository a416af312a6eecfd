"""The DAC design of the testbed paper (Sec. IV): model-reference rear steer, front compensator.

Plant (command volts -> yaw rate, the delay as a Pade factor)::

    y = G_r(s) u + G_f(s) f,     G_r = B / A,   G_f = B_f / A_f

with ``u`` the rear command and ``f`` the driver's front command [V], ``y``
the yaw rate [rad/s]. Reference model ``G_m = B_m / A_m``
(:func:`~irs_gym.dynamics.reference.reference_transfer_function`: it keeps
the front servo and the Pade factor, which no rear-steer controller can remove).

The driver's command is both the MRC's command input ``u_c = f`` and a known
output disturbance ``G_f f``. The paper's law (its eqs. 37-45) is::

    u = (T / R) f - (S / R) y + C(s) f,      C = -G_f / G_r

where ``R, S, T`` come from the polynomial MRC design of
:func:`~baselines.mrc.mrc_design` (``A R' + B- S = A0 A_m``, ``R = B+
R'``, ``T = A0 B_m'``) and ``C`` is the disturbance compensator that cancels
``G_f f`` at the plant output (the paper's eq. 40). Closed loop: ``y = (B T /
(A R + B S)) f = G_m f``; the feedback poles are the roots of ``B+ A0 A_m``.

The same law in 2-DOF form is ``u = F f - (S / R) y`` with::

    F = T / R + C = (G_m - G_f) / G_r + G_m S / R

(use ``T / R = G_m (A R + B S) / (B R)``). Written around the model output
``y_m = G_m f`` it reads ``u = F1 f + (S / R) (y_m - y)`` with ``F1 = (G_m -
G_f) / G_r``: the feedforward ``F1`` alone makes the nominal plant follow the
model, the feedback ``S / R`` acts only on the mismatch ``y_m - y``. ``C`` and
``F1`` are proper and stable because ``G_f``, ``G_m`` and ``G_r`` share the
Pade zero (it cancels) and ``G_r``'s bicycle zero lies in the left half plane;
their poles are that zero and the front servo poles (and ``A_m``'s).

Both forms are discretized by Tustin's method at the env's control period
(:class:`DACDesign` holds both). The paper's controller is the first,
``rst_controller`` (the ``"dac"`` policy); the second with ``y_m`` from the
exact zero-order-hold model of the reference (``feedforward_filter``,
``feedback_filter``, ``reference_model``) is an idealized exact inverse with an
internal copy of the env's scoring reference (the ``"dac_inverse"`` policy).
The design is checked for stability in closed loop with the exact ZOH model of
the design plant and its delay (:func:`~baselines.discrete_lti.sampled_loop_poles`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.signal
from numpy.typing import ArrayLike, NDArray

from baselines.discrete_lti import DiscreteLTI, sampled_loop_poles, tustin
from baselines.errors import CausalityError, UnstableCancellationError, UnstableClosedLoopError
from baselines.mrc import MRCPolynomials, mrc_design, observer_degree, split_zeros
from baselines.polynomial import add_rational, cancel_common_roots, degree, poly_from_roots, trim
from irs_gym.dynamics.actuator import delay_steps, pade_delay
from irs_gym.dynamics.chain import plant_transfer_function
from irs_gym.dynamics.reference import ReferenceConfig, reference_transfer_function
from irs_gym.dynamics.zoh import lift
from irs_gym.validation import (
    ParameterError,
    check_in_range,
    check_nonnegative,
    check_positive,
    check_positive_int,
)
from irs_gym.vehicles import Vehicle

__all__ = [
    "DEFAULT_OBSERVER_BANDWIDTH",
    "DACDesign",
    "DesignModel",
    "SampledModel",
    "design_dac",
    "design_from_model",
    "vehicle_model",
]

Array = NDArray[np.float64]
Polys = tuple[Array, Array]

DEFAULT_OBSERVER_BANDWIDTH = 20.4
"""Default observer pole ``-w0`` of the DAC design [rad/s]: ``A0 = (s + w0)^k``.

The paper's text makes no choice (its polynomials are images). This is the
``w0`` that minimizes the worst nominal sensitivity peak of the designs over
the benchmark's speed range 2.0-4.5 m/s (irs2, 10 ms): the criterion is in
:mod:`baselines.observer`."""


def _polys(tf: object) -> Polys:
    num = np.asarray(tf.num[0][0], dtype=float)  # type: ignore[attr-defined]
    den = np.asarray(tf.den[0][0], dtype=float)  # type: ignore[attr-defined]
    return trim(num) / den[0], trim(den) / den[0]


@dataclass(frozen=True)
class DesignModel:
    """The continuous models a DAC is designed from, delay excluded.

    Attributes
    ----------
    rear : tuple of ndarray
        ``(num, den)`` of rear command -> yaw rate [(rad/s)/V], delay excluded.
    front : tuple of ndarray
        ``(num, den)`` of front command -> yaw rate [(rad/s)/V], delay excluded.
    reference : tuple of ndarray
        ``(num, den)`` of the reference model [(rad/s)/V], delay excluded.
    delay : float
        Communication delay of every channel [s] (0 for none).
    """

    rear: Polys
    front: Polys
    reference: Polys
    delay: float


def vehicle_model(
    vehicle: Vehicle,
    speed: float,
    reference: ReferenceConfig | None = None,
    *,
    actuator: bool = True,
    delay: bool = True,
) -> DesignModel:
    """Return the design models of a catalogue vehicle at one speed.

    Parameters
    ----------
    vehicle : Vehicle
        Nominal parameters (needs both servos).
    speed : float
        Design speed [m/s].
    reference : ReferenceConfig, optional
        Reference-model settings. With ``actuator=False`` its servo is
        replaced by its DC gain as well.
    actuator : bool, optional
        Model the servos; ``False`` replaces them by their DC gains.
    delay : bool, optional
        Model the vehicle's delay (``False`` for a chain without delay).

    Returns
    -------
    DesignModel
        The models.
    """
    if not isinstance(vehicle, Vehicle):
        raise ParameterError(f"vehicle must be a Vehicle, got {vehicle!r}")
    vehicle.require_actuators(rear=True)
    reference = reference if reference is not None else ReferenceConfig()
    if not isinstance(reference, ReferenceConfig):
        raise ParameterError(f"reference must be a ReferenceConfig, got {reference!r}")
    if not isinstance(actuator, bool):
        raise ParameterError(f"actuator must be a bool, got {actuator!r}")
    if not actuator and reference.actuator:
        reference = ReferenceConfig(
            damping=reference.damping,
            dc_gain_scale=reference.dc_gain_scale,
            speed=reference.speed,
            actuator=False,
        )
    return DesignModel(
        rear=_polys(plant_transfer_function(vehicle, speed, "rear", actuator, None)),
        front=_polys(plant_transfer_function(vehicle, speed, "front", actuator, None)),
        reference=_polys(reference_transfer_function(vehicle, speed, reference, None)),
        delay=vehicle.delay if delay else 0.0,
    )


@dataclass(frozen=True)
class SampledModel:
    """Exact ZOH model of a linear system over one control period, with its delay.

    ``x[k+1] = phi x[k] + gamma @ [w[k], w[k-1], ..., w[k-H]]`` and ``y[k] =
    output @ x[k]``: the input ``w`` is held over each period and reaches the
    system after the delay, as the env's plant and reference model compute it.

    Attributes
    ----------
    phi : ndarray, shape (n, n)
    gamma : ndarray, shape (n, H + 1)
    output : ndarray, shape (n,)
    """

    phi: Array
    gamma: Array
    output: Array

    @property
    def history(self) -> int:
        """``H``: past inputs still inside the delay."""
        return self.gamma.shape[1] - 1

    def frequency_response(self, omega: ArrayLike, period: float) -> NDArray[np.complex128]:
        """Return the sampled frequency response ``output (zI - phi)^-1 sum_i gamma_i z^-i``.

        Parameters
        ----------
        omega : array_like
            Frequencies [rad/s].
        period : float
            The control period ``h`` the model is lifted to [s]; ``z = exp(j w h)``.

        Returns
        -------
        ndarray of complex, shape (len(omega),)
            Output per held input.
        """
        w = np.atleast_1d(np.asarray(omega, dtype=float))
        z = np.exp(1j * w * check_positive(period, "period", "s"))
        n = self.phi.shape[0]
        powers = z[:, None] ** -np.arange(self.history + 1)[None, :]
        inputs = powers @ self.gamma.T  # (len(w), n)
        systems = z[:, None, None] * np.eye(n)[None] - self.phi[None]
        states = np.linalg.solve(systems, inputs[..., None])[..., 0]
        return states @ self.output

    @classmethod
    def from_transfer_function(
        cls, num: ArrayLike, den: ArrayLike, delay: float, plant_step: float, substeps: int
    ) -> SampledModel:
        """Lift a strictly proper ``num / den`` with an input delay.

        Parameters
        ----------
        num, den : array_like
            Coefficients in ``s``, highest power first; strictly proper.
        delay : float
            Input delay [s], a whole number of plant steps.
        plant_step : float
            Plant step [s].
        substeps : int
            Plant steps per control period.

        Returns
        -------
        SampledModel
            The lifted model.
        """
        A, B, C, D = scipy.signal.tf2ss(trim(num), trim(den))
        if np.any(np.abs(D) > 0):
            raise ParameterError("SampledModel needs a strictly proper transfer function")
        maps = lift(A, B, plant_step, substeps, delay_steps(delay, plant_step) if delay else 0)
        return cls(phi=maps.phi_period, gamma=maps.gamma_period, output=C[0].copy())


@dataclass(frozen=True)
class DACDesign:
    """A DAC design: continuous polynomials, compensator, discrete controllers.

    All polynomials are in ``s``, highest power first; signals in V and rad/s.

    Attributes
    ----------
    model : DesignModel
        The design models (delay excluded).
    control_period : float
        Sample period of the discrete controllers [s].
    plant_rear, plant_front, reference : tuple of ndarray
        ``(num, den)`` of ``G_r``, ``G_f`` and ``G_m`` with the Pade factor
        (monic denominators).
    mrc : MRCPolynomials
        ``R, S, T, R', B+, B-, B_m', A0`` and ``A R + B S``.
    compensator : tuple of ndarray
        ``(num, den)`` of ``C = -G_f / G_r`` after cancelling common factors.
    model_feedforward : tuple of ndarray
        ``(num, den)`` of ``F1 = (G_m - G_f) / G_r`` (cancelled).
    feedforward : tuple of ndarray
        ``(num, den)`` of ``F = T / R + C``, the total front-command filter of
        the ``u = F f - (S / R) y`` form (cancelled).
    closed_loop_poles : ndarray of complex
        Roots of ``B+ A0 A_m`` [1/s].
    rst_controller : DiscreteLTI
        Tustin equivalent of ``u = (T / R + C) f - (S / R) y``: inputs
        ``[front_cmd [V], yaw_rate [rad/s]]``, output the rear command [V].
    feedforward_filter : DiscreteLTI
        Tustin equivalent of ``F1`` (input ``front_cmd`` [V]).
    feedback_filter : DiscreteLTI
        Tustin equivalent of ``S / R`` (input ``y_m - y`` [rad/s]).
    reference_model : SampledModel
        The design's own reference model, exact ZOH with the delay as a
        sample shift (gives ``y_m``).
    discrete_closed_loop_poles : ndarray of complex
        Poles of ``rst_controller`` closed around the exact ZOH model of the
        design plant with its delay (all ``|z| < 1``).
    """

    model: DesignModel
    control_period: float
    plant_rear: Polys
    plant_front: Polys
    reference: Polys
    mrc: MRCPolynomials
    compensator: Polys
    model_feedforward: Polys
    feedforward: Polys
    closed_loop_poles: NDArray[np.complex128]
    rst_controller: DiscreteLTI
    feedforward_filter: DiscreteLTI
    feedback_filter: DiscreteLTI
    reference_model: SampledModel
    discrete_closed_loop_poles: NDArray[np.complex128]

    @property
    def r(self) -> Array:
        """``R`` of ``R u = T f - S y``."""
        return self.mrc.r

    @property
    def s(self) -> Array:
        """``S``: the feedback numerator."""
        return self.mrc.s

    @property
    def t(self) -> Array:
        """``T = A0 B_m'``."""
        return self.mrc.t

    @property
    def a0(self) -> Array:
        """Observer polynomial ``A0``."""
        return self.mrc.a0

    @property
    def am(self) -> Array:
        """Reference denominator ``A_m`` (with the Pade pole)."""
        return self.reference[1]

    @property
    def b_plus(self) -> Array:
        """Cancelled rear-path zeros ``B+`` (monic)."""
        return self.mrc.b_plus

    @property
    def b_minus(self) -> Array:
        """Kept rear-path zeros ``B-`` (the Pade zero), with ``B``'s gain."""
        return self.mrc.b_minus

    @property
    def feedback_dc_gain(self) -> float:
        """DC gain of the feedback term ``S(0) / R(0)`` [V/(rad/s)].

        The law is ``u = ... - (S / R) y``: with the rear path's negative DC
        gain, a negative value is negative feedback at DC.
        """
        return float(self.mrc.s[-1] / self.mrc.r[-1])

    @property
    def rear_dc_gain(self) -> float:
        """DC gain of the rear path ``G_r(0)`` [(rad/s)/V] (negative for a 4WS car)."""
        num, den = self.plant_rear
        return float(num[-1] / den[-1])


def _observer_polynomial(
    degree_needed: int, observer_poles: ArrayLike | None, observer_bandwidth: float | None
) -> Array:
    if observer_poles is not None and observer_bandwidth is not None:
        raise ParameterError("give observer_poles or observer_bandwidth, not both")
    if observer_poles is not None:
        try:
            poles = np.atleast_1d(np.asarray(observer_poles, dtype=complex))
        except (TypeError, ValueError):
            raise ParameterError(
                f"observer_poles must be a 1-D array of finite roots, got {observer_poles!r}"
            ) from None
        if poles.ndim != 1 or not np.all(np.isfinite(poles)):
            raise ParameterError(f"observer_poles must be a 1-D array of finite roots, got {poles}")
        try:
            return poly_from_roots(poles)
        except ValueError as err:
            raise ParameterError(f"observer_poles: {err}") from None
    w0 = check_positive(
        DEFAULT_OBSERVER_BANDWIDTH if observer_bandwidth is None else observer_bandwidth,
        "observer_bandwidth",
        "rad/s",
    )
    return poly_from_roots(np.full(degree_needed, -w0))


def _with_pade(polys: Polys, pade: Polys) -> Polys:
    return np.convolve(polys[0], pade[0]), np.convolve(polys[1], pade[1])


def _require_stable_filter(den: Array, what: str) -> None:
    if den.size > 1:
        roots = np.roots(den)
        bad = roots[roots.real >= 0]
        if bad.size:
            raise UnstableCancellationError(
                f"{what} has unstable poles {bad}: it would cancel rear-path zeros that the "
                "front path and the reference model do not share"
            )


def design_from_model(
    model: DesignModel,
    control_period: float,
    *,
    observer_poles: ArrayLike | None = None,
    observer_bandwidth: float | None = None,
    min_damping: float = 0.5,
    pade_order: int = 1,
    common_factor_rtol: float = 1e-3,
    plant_step: float = 0.001,
) -> DACDesign:
    """Design the DAC from its continuous models.

    Parameters
    ----------
    model : DesignModel
        Rear, front and reference models and the delay.
    control_period : float
        Period of the discrete controller [s]; a whole number of plant steps.
    observer_poles : array_like of complex, optional
        Roots of ``A0``: at least the minimal causal degree (eq. 33) of them.
    observer_bandwidth : float, optional
        ``w0`` of the default ``A0 = (s + w0)^k`` of minimal degree ``k``
        [rad/s]. Default :data:`DEFAULT_OBSERVER_BANDWIDTH`.
    min_damping : float, optional
        Rear-path zeros with a lower damping ratio (and all unstable ones)
        are kept in ``B-`` [-], in [0, 1].
    pade_order : int, optional
        Pade order of the delay in the design.
    common_factor_rtol : float, optional
        Relative root distance below which ``A`` and ``B`` count as sharing a
        factor [-], in [0, 1].
    plant_step : float, optional
        The env's plant simulation step [s] (for the exact sampled models).

    Returns
    -------
    DACDesign
        The design.

    Raises
    ------
    CommonFactorError
        The rear path has a (near) pole-zero cancellation.
    CausalityError
        Too few observer poles (eq. 33), or an improper compensator.
    ModelFollowingError
        The reference model lacks the rear path's kept zeros.
    UnstableCancellationError
        The compensator or feedforward would cancel an unstable zero.
    UnstableClosedLoopError
        An unstable observer or reference, or an unstable sampled-data loop.
    """
    if not isinstance(model, DesignModel):
        raise ParameterError(f"model must be a DesignModel, got {model!r}")
    h = check_positive(control_period, "control_period", "s")
    plant_step = check_positive(plant_step, "plant_step", "s")
    pade_order = check_positive_int(pade_order, "pade_order")
    min_damping = check_in_range(min_damping, "min_damping", 0.0, 1.0, "-")
    common_factor_rtol = check_in_range(common_factor_rtol, "common_factor_rtol", 0.0, 1.0, "-")
    delay = check_nonnegative(model.delay, "model.delay", "s")
    substeps = round(h / plant_step)
    if substeps < 1 or not math.isclose(substeps * plant_step, h, rel_tol=1e-9, abs_tol=1e-12):
        raise ParameterError(
            f"control_period ({h} s) must be a whole number (>= 1) of plant steps ({plant_step} s)"
        )
    pade = _polys(pade_delay(delay, pade_order))
    rear = _with_pade(model.rear, pade)
    front = _with_pade(model.front, pade)
    reference = _with_pade(model.reference, pade)
    b, a = rear
    b_plus, _ = split_zeros(b, min_damping=min_damping)
    a0 = _observer_polynomial(
        observer_degree(a, reference[1], b_plus), observer_poles, observer_bandwidth
    )
    mrc = mrc_design(
        a,
        b,
        reference[1],
        reference[0],
        a0,
        b_plus=b_plus,
        common_factor_rtol=common_factor_rtol,
    )
    # Disturbance compensator C = -G_f / G_r = -(B_f A) / (A_f B), common factors cancelled.
    c_num, c_den = cancel_common_roots(-np.convolve(front[0], a), np.convolve(front[1], b))
    if degree(c_num) > degree(c_den):
        raise CausalityError(
            f"the compensator -G_f/G_r is improper (degrees {degree(c_num)} > {degree(c_den)}): "
            "the front path has a smaller pole excess than the rear path"
        )
    _require_stable_filter(c_den, "the compensator -G_f/G_r")
    # G_m / G_r, and F1 = C + G_m / G_r = (G_m - G_f) / G_r.
    m_num, m_den = cancel_common_roots(np.convolve(reference[0], a), np.convolve(reference[1], b))
    if degree(m_num) > degree(m_den):  # pragma: no cover - excluded by mrc_design's eq. 33 check
        raise CausalityError("G_m / G_r is improper")
    _require_stable_filter(m_den, "the model feedforward G_m/G_r")
    f1 = add_rational(c_num, c_den, m_num, m_den)
    r, s, t = mrc.r, mrc.s, mrc.t
    f_total = add_rational(t, r, c_num, c_den)
    # Discrete controllers (Tustin).
    num_t, den_r = tustin(t, r, h)
    num_s, _ = tustin(s, r, h)
    num_c, den_c = tustin(c_num, c_den, h)
    num_m, den_m = tustin(m_num, m_den, h)
    rst = DiscreteLTI.from_transfer_functions([num_t, -num_s], den_r, h).parallel(
        DiscreteLTI.from_transfer_functions([num_c, np.zeros(1)], den_c, h)
    )
    feedforward = DiscreteLTI.from_transfer_functions([num_c], den_c, h).parallel(
        DiscreteLTI.from_transfer_functions([num_m], den_m, h)
    )
    feedback = DiscreteLTI.from_transfer_functions([num_s], den_r, h)
    ref_model = SampledModel.from_transfer_function(*model.reference, delay, plant_step, substeps)
    plant = SampledModel.from_transfer_function(*model.rear, delay, plant_step, substeps)
    gammas = [plant.gamma[:, i] for i in range(plant.gamma.shape[1])]
    poles_z = sampled_loop_poles(plant.phi, gammas, plant.output, rst, measured_input=1)
    if np.max(np.abs(poles_z)) >= 1.0:
        raise UnstableClosedLoopError(
            f"the DAC discretized at {h} s is unstable in closed loop with the sampled plant "
            f"(largest |z| = {np.max(np.abs(poles_z)):.4f}); use a shorter control period or "
            "other observer poles"
        )
    return DACDesign(
        model=model,
        control_period=h,
        plant_rear=rear,
        plant_front=front,
        reference=reference,
        mrc=mrc,
        compensator=(c_num, c_den),
        model_feedforward=f1,
        feedforward=f_total,
        closed_loop_poles=np.concatenate(
            [np.roots(p) for p in (mrc.b_plus, mrc.a0, reference[1]) if p.size > 1]
        ),
        rst_controller=rst,
        feedforward_filter=feedforward,
        feedback_filter=feedback,
        reference_model=ref_model,
        discrete_closed_loop_poles=poles_z,
    )


def design_dac(
    vehicle: Vehicle,
    speed: float,
    control_period: float,
    *,
    reference: ReferenceConfig | None = None,
    actuator: bool = True,
    delay: bool = True,
    **options: object,
) -> DACDesign:
    """Design the paper's DAC for a vehicle at one speed.

    Parameters
    ----------
    vehicle : Vehicle
        Design model (a 4WS car with both servos).
    speed : float
        Design speed [m/s].
    control_period : float
        Period of the discrete controller [s].
    reference : ReferenceConfig, optional
        Reference-model settings (default :class:`ReferenceConfig`).
    actuator : bool, optional
        Model the servos (default). ``False`` is the paper's "DAC without
        actuator dynamics": servos replaced by their DC gains in the design
        plant and in the design's reference model.
    delay : bool, optional
        Model the delay (``False`` for an env whose chain has none).
    **options
        Keyword options of :func:`design_from_model` (``observer_poles``,
        ``observer_bandwidth``, ``min_damping``, ``pade_order``,
        ``common_factor_rtol``, ``plant_step``).

    Returns
    -------
    DACDesign
        The design.
    """
    model = vehicle_model(vehicle, speed, reference, actuator=actuator, delay=delay)
    return design_from_model(model, control_period, **options)  # type: ignore[arg-type]
