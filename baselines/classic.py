"""Classic rear-steer laws: open loop, P-control, 4WS feedforward, yaw-rate feedback.

The 4WS laws the paper surveys (its eqs. 22-24) and its P-control comparison
(eq. 60). Commands are volts; steer angles follow from the servos' DC gains
``k_f``, ``k_r`` [rad/V] (the servo dynamics are ignored by these laws, and
both channels share the delay).

``"open_loop"``
    Rear command 0: the car as the driver steers it.
``"p"``
    ``u = K_s (r_ref - r)`` on the env's reference yaw rate (the paper's eq.
    60). The sign of ``K_s`` is that of the rear path's DC yaw gain ``G_r(0)``
    (negative for a 4WS car: a positive rear angle yaws the car right), so the
    loop is negative feedback whatever the magnitude rule gives. ``|K_s|`` is
    by default the paper's rule, the magnitude of the DC gain ``S(0) / R(0)``
    of the feedback term of the ``"dac"`` design (with the same observer
    options): 0.092 V/(rad/s) for irs2 at 3.0 m/s with the default observer
    (the paper's car, with other parameters, had 0.05 V/(rad/s)). A design
    whose feedback has (almost) no DC gain gives no P gain, and is refused
    (pass ``gain``): so it is on the ideal chain (``IRS/BicycleYaw-v1``,
    ``chain="ideal"``), where ``S(0) = 0`` exactly because the reference keeps
    the car's natural frequency.
``"p_tuned"``
    The same law with the ``|K_s|`` that minimizes the NRMSE on the nominal
    car at the design speed among the gains with a 6 dB gain margin (a 1-D
    search, :mod:`baselines.p_tuning`; for irs2 at 3.0 m/s the NRMSE falls
    with the gain right up to the stability limit, so the search returns the
    margin's edge, half that limit). So that "DAC beats P" is measured against
    the best fieldable P, not only the paper's rule.
``"feedforward"``
    ``delta_r = k(U) delta_f`` with ``k(U)`` the zero steady-state sideslip
    ratio (:meth:`~irs_gym.dynamics.BicycleModel.steady_state_sideslip_rear_ratio`)
    at the measured speed, so ``u = k(U) (k_f / k_r) f``.
``"feedforward_filtered"``
    ``delta_r = H(s) delta_f`` with the first-order lead/lag ``H(s) = h_inf +
    (k(U) - h_inf) / (1 + tau s)``: by default the filter that keeps the
    bicycle model's sideslip at zero in transients too,
    :func:`zero_sideslip_filter` (``h_inf = -Cf / Cr``: the rear first steers
    against the front, then settles at ``k(U)``); ``time_constant`` and
    ``high_frequency_ratio`` override ``tau`` and ``h_inf``.
``"yaw_feedback"``
    ``delta_r = K_r(U) r`` with ``K_r`` from :func:`zero_sideslip_yaw_gain`:
    the yaw-rate feedback that zeroes the steady-state sideslip without any
    feedforward; ``gain`` overrides it [V/(rad/s)].

Any finite observation gives a finite action. The laws are linear in every
entry but the measured speed (the policy base clips entries to
``+-OBSERVATION_LIMIT`` so that no product overflows, see
:mod:`baselines.policy`); the speed-dependent ones (``"feedforward"``,
``"feedforward_filtered"``, ``"yaw_feedback"``) refuse a speed outside the
envs' ``(0, 100]`` m/s (:data:`~irs_gym.envs.config.MAX_SPEED`), where their
constants are computed, with a one-line error.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baselines.dac import design_for_context
from baselines.dac_design import DACDesign
from baselines.inputs import design_speed_of
from baselines.p_tuning import tune_p_gain
from baselines.policy import (
    Policy,
    PolicyContext,
    PolicyState,
    register_policy,
)
from irs_gym.dynamics.bicycle import BicycleModel
from irs_gym.envs.config import MAX_SPEED
from irs_gym.validation import ParameterError, check_finite, check_nonnegative, check_positive
from irs_gym.vehicles import Vehicle

__all__ = [
    "FeedforwardFilteredPolicy",
    "FeedforwardPolicy",
    "OpenLoopPolicy",
    "ProportionalPolicy",
    "YawFeedbackPolicy",
    "zero_sideslip_filter",
    "zero_sideslip_yaw_gain",
]

Array = NDArray[np.float64]


def zero_sideslip_filter(vehicle: Vehicle, speed: float) -> tuple[float, float, float]:
    """Return the rear/front steer filter that keeps the bicycle model's sideslip at zero.

    With ``v = 0`` at all times the bicycle equations give ``r = (Cf delta_f
    + Cr delta_r) / M`` with ``M = m U + (a Cf - b Cr) / U`` and ``(Iz s +
    c2) r = a Cf delta_f - b Cr delta_r`` with ``c2 = (a^2 Cf + b^2 Cr) / U``,
    so::

        delta_r / delta_f = -(Cf / Cr) (Iz s + c2 - a M) / (Iz s + c2 + b M)
                          = h_inf + (k - h_inf) / (1 + tau s)

    with ``h_inf = -Cf / Cr``, ``tau = Iz / (c2 + b M)`` and ``k`` the steady
    ratio of :meth:`~irs_gym.dynamics.BicycleModel.steady_state_sideslip_rear_ratio`.

    Parameters
    ----------
    vehicle : Vehicle
        Parameters (chassis).
    speed : float
        Forward speed U [m/s].

    Returns
    -------
    k : float
        DC ratio k(U) [-].
    h_inf : float
        High-frequency ratio [-].
    tau : float
        Lag time constant [s].
    """
    c = vehicle.chassis
    U = check_positive(speed, "speed", "m/s")
    a, b, m, iz = c.cg_to_front, c.cg_to_rear, c.mass, c.yaw_inertia
    cf, cr = c.cornering_stiffness_front, c.cornering_stiffness_rear
    big_m = m * U + (a * cf - b * cr) / U
    c2 = (a * a * cf + b * b * cr) / U
    tau = iz / (c2 + b * big_m)
    if not tau > 0:
        raise ParameterError(
            f"the zero-sideslip filter of {vehicle.name!r} at {U} m/s has no stable lag "
            f"(tau = {tau})"
        )
    k = BicycleModel(vehicle, U).steady_state_sideslip_rear_ratio()
    return float(k), -cf / cr, float(tau)


def zero_sideslip_yaw_gain(vehicle: Vehicle, speed: float) -> float:
    """Yaw-rate feedback gain to the rear that zeroes steady-state sideslip.

    From the steady bicycle equations with ``v = 0`` and ``delta_r = K_r r``::

        K_r(U) = (a m U^2 - b Cr L) / (Cr L U)    [rad/(rad/s)]

    positive (negative feedback: a positive rear angle yaws the car right)
    above ``sqrt(b Cr L / (a m))``, where the steady ratio ``k(U)`` turns
    in-phase, negative below it.

    Parameters
    ----------
    vehicle : Vehicle
        Parameters (chassis).
    speed : float
        Forward speed U [m/s].

    Returns
    -------
    float
        ``K_r`` [rad per rad/s].
    """
    c = vehicle.chassis
    U = check_positive(speed, "speed", "m/s")
    L = c.wheelbase
    num = c.cg_to_front * c.mass * U * U - c.cg_to_rear * c.cornering_stiffness_rear * L
    return num / (c.cornering_stiffness_rear * L * U)


def _servo_gains(vehicle: Vehicle) -> tuple[float, float]:
    front, rear = vehicle.front_steer, vehicle.rear_steer
    assert front is not None  # PolicyContext validated both
    assert rear is not None
    return front.gain, rear.gain


class _SpeedCache:
    # Per-speed constants (a float or a tuple of floats), computed once per
    # distinct speed value; called on a batch of speeds -> (n,) or (n, k).
    def __init__(self, fn: object) -> None:
        self._fn = functools.lru_cache(maxsize=256)(fn)  # type: ignore[arg-type]

    def __call__(self, speeds: Array) -> Array:
        return np.array([self._fn(float(u)) for u in speeds], dtype=float)


def _positive_speeds(speeds: Array) -> Array:
    # The domain of the speed-dependent laws: the env's speeds, (0, MAX_SPEED]
    # (their constants overflow far above it: a NaN action at 1e154 m/s).
    ok = (speeds > 0) & (speeds <= MAX_SPEED)
    if not ok.all():
        i = int(np.flatnonzero(~ok)[0])
        raise ParameterError(
            f"observation speed must be in (0, {MAX_SPEED:g}] [m/s] (the env's speeds), "
            f"got {float(speeds[i])!r}" + (f" in env {i}" if speeds.size > 1 else "")
        )
    return speeds


class OpenLoopPolicy(Policy):
    """Rear command 0 (see :mod:`baselines.classic`).

    Parameters
    ----------
    context : PolicyContext
        The env's configuration.
    """

    name = "open_loop"

    def _act(self, obs: Array, state: PolicyState | None) -> tuple[Array, None]:
        return np.zeros(obs.shape[0]), None


class ProportionalPolicy(Policy):
    """``u = K_s (r_ref - r)`` (the paper's eq. 60; see :mod:`baselines.classic`).

    Parameters
    ----------
    context : PolicyContext
        The env's configuration.
    gain : float
        ``|K_s|`` [V/(rad/s)], >= 0.
    sign : float
        Sign of ``K_s`` (that of the rear path's DC yaw gain).

    Attributes
    ----------
    gain : float
        ``|K_s|`` [V/(rad/s)].
    signed_gain : float
        ``K_s`` [V/(rad/s)].
    rule_design : DACDesign or None
        The DAC design whose feedback DC gain set ``gain`` (None if given).
    tuning : tuple of float or None
        ``p_tuned``'s search result ``(gain, nrmse, stability limit)``.
    """

    name = "p"

    def __init__(self, context: PolicyContext, gain: float, sign: float) -> None:
        super().__init__(context)
        self.gain = check_nonnegative(gain, "gain", "V/(rad/s)")
        self.signed_gain = math.copysign(self.gain, sign)
        self.rule_design: DACDesign | None = None
        self.tuning: tuple[float, float, float] | None = None

    def _act(self, obs: Array, state: PolicyState | None) -> tuple[Array, None]:
        error = self.read(obs, "yaw_rate_ref") - self.read(obs, "yaw_rate")
        return self.signed_gain * error, None


class FeedforwardPolicy(Policy):
    """``delta_r = k(U) delta_f``, zero steady-state sideslip (see :mod:`baselines.classic`).

    Parameters
    ----------
    context : PolicyContext
        The env's configuration.
    """

    name = "feedforward"

    def __init__(self, context: PolicyContext) -> None:
        super().__init__(context)
        vehicle = context.vehicle
        kf, kr = _servo_gains(vehicle)
        self._ratio = _SpeedCache(
            lambda u: BicycleModel(vehicle, u).steady_state_sideslip_rear_ratio() * kf / kr
        )

    def _check_domain(self, obs: Array) -> None:
        _positive_speeds(self.read(obs, "speed"))

    def _act(self, obs: Array, state: PolicyState | None) -> tuple[Array, None]:
        speeds = self.read(obs, "speed")
        return self._ratio(speeds) * self.read(obs, "front_cmd"), None


class FeedforwardFilteredPolicy(Policy):
    """``delta_r = (h_inf + (k(U) - h_inf) / (1 + tau s)) delta_f`` (see :mod:`baselines.classic`).

    The lag acts on the held front command and is discretized exactly (zero-
    order hold): its state is the lag-filtered front command [V], so a speed
    change alters the constants without a jump of the state.

    Parameters
    ----------
    context : PolicyContext
        The env's configuration.
    time_constant : float, optional
        ``tau`` [s]; default the zero-sideslip value at the measured speed.
    high_frequency_ratio : float, optional
        ``h_inf`` [-] (rear/front angle ratio); default ``-Cf / Cr``.
    """

    name = "feedforward_filtered"

    def __init__(
        self,
        context: PolicyContext,
        *,
        time_constant: float | None = None,
        high_frequency_ratio: float | None = None,
    ) -> None:
        super().__init__(context)
        vehicle = context.vehicle
        kf, kr = _servo_gains(vehicle)
        h = context.control_period
        tau = None if time_constant is None else check_positive(time_constant, "time_constant", "s")
        h_inf = (
            None
            if high_frequency_ratio is None
            else check_finite(high_frequency_ratio, "high_frequency_ratio", "-")
        )

        def constants(u: float) -> tuple[float, float, float]:
            # (high-frequency gain [V/V], lag gain [V/V], ZOH pole of the lag [-]) at speed u.
            k, h0, t0 = zero_sideslip_filter(vehicle, u)
            hi = h0 if h_inf is None else h_inf
            t = t0 if tau is None else tau
            return kf / kr * hi, kf / kr * (k - hi), math.exp(-h / t)

        self._constants = _SpeedCache(constants)

    def _initial_state(self, n_envs: int) -> PolicyState:
        # The lag-filtered front command [V], at rest.
        return {"lag": np.zeros((n_envs, 1))}

    def _check_domain(self, obs: Array) -> None:
        _positive_speeds(self.read(obs, "speed"))

    def _act(self, obs: Array, state: PolicyState | None) -> tuple[Array, PolicyState]:
        assert state is not None
        speeds = self.read(obs, "speed")
        front = self.read(obs, "front_cmd")
        lag = state["lag"][:, 0]
        high, low, pole = self._constants(speeds).T
        u = high * front + low * lag
        return u, {"lag": (pole * lag + (1.0 - pole) * front)[:, None]}


class YawFeedbackPolicy(Policy):
    """``delta_r = K_r r`` on the measured yaw rate (see :mod:`baselines.classic`).

    Parameters
    ----------
    context : PolicyContext
        The env's configuration.
    gain : float, optional
        ``u / r`` [V/(rad/s)]; default ``K_r(U) / k_r`` at the measured speed
        (:func:`zero_sideslip_yaw_gain`).
    """

    name = "yaw_feedback"

    def __init__(self, context: PolicyContext, *, gain: float | None = None) -> None:
        super().__init__(context)
        vehicle = context.vehicle
        _, kr = _servo_gains(vehicle)
        if gain is None:
            self._gain = _SpeedCache(lambda u: zero_sideslip_yaw_gain(vehicle, u) / kr)
        else:
            value = check_finite(gain, "gain", "V/(rad/s)")
            self._gain = lambda speeds: np.full(speeds.shape, value)

    def gain_at(self, speed: float) -> float:
        """Return the feedback gain ``u / r`` at a speed [V/(rad/s)].

        Parameters
        ----------
        speed : float
            Forward speed [m/s].

        Returns
        -------
        float
            The gain.
        """
        return float(self._gain(np.array([check_positive(speed, "speed", "m/s")]))[0])

    def _check_domain(self, obs: Array) -> None:
        _positive_speeds(self.read(obs, "speed"))

    def _act(self, obs: Array, state: PolicyState | None) -> tuple[Array, None]:
        speeds = self.read(obs, "speed")
        return self._gain(speeds) * self.read(obs, "yaw_rate"), None


# --------------------------------------------------------------------------
# Factories
# --------------------------------------------------------------------------


_MIN_DC_LOOP_GAIN = 1e-3
"""Smallest DC loop gain ``|K_s G_r(0)|`` [-] the paper's P rule may give."""


def make_p(
    context: PolicyContext,
    *,
    gain: float | None = None,
    design_speed: float | None = None,
    observer_poles: ArrayLike | None = None,
    observer_bandwidth: float | None = None,
) -> ProportionalPolicy:
    """Build ``"p"``.

    Parameters
    ----------
    context : PolicyContext
        The env's configuration.
    gain : float, optional
        ``|K_s|`` [V/(rad/s)]; default ``|S(0) / R(0)|`` of the DAC designed
        with the other options (the paper's rule).
    design_speed : float, optional
        Speed of that DAC design [m/s]; default the vehicle's design speed.
    observer_poles, observer_bandwidth : optional
        Observer of that DAC design (see :func:`~baselines.dac_design.design_from_model`).

    Returns
    -------
    ProportionalPolicy
        The policy (``policy.rule_design`` holds the DAC design of the rule).

    Raises
    ------
    ParameterError
        If the rule's DAC design has (almost) no DC feedback (``|S(0)/R(0)
        G_r(0)| < 1e-3``): then the paper's rule gives no P gain; pass ``gain``.
    """
    speed = design_speed_of(context.vehicle, design_speed)
    design = design_for_context(
        context, speed, observer_poles=observer_poles, observer_bandwidth=observer_bandwidth
    )
    sign = math.copysign(1.0, design.rear_dc_gain)
    rule_gain = abs(design.feedback_dc_gain)
    if gain is None and rule_gain * abs(design.rear_dc_gain) < _MIN_DC_LOOP_GAIN:
        raise ParameterError(
            f"p: the DAC designed with this observer has almost no DC feedback (S(0)/R(0) = "
            f"{design.feedback_dc_gain:.3g} V/(rad/s)), so the paper's rule gives no P gain; "
            "pass gain= [V/(rad/s)] or another observer"
        )
    policy = ProportionalPolicy(context, rule_gain if gain is None else gain, sign)
    if gain is None:
        policy.rule_design = design
    return policy


def make_p_tuned(
    context: PolicyContext, *, design_speed: float | None = None, gain_margin: float = 2.0
) -> ProportionalPolicy:
    """Build ``"p_tuned"``: the P gain with the least nominal NRMSE (see :mod:`baselines.p_tuning`).

    Parameters
    ----------
    context : PolicyContext
        The env's configuration.
    design_speed : float, optional
        Speed of the nominal car of the search [m/s]; default the vehicle's
        design speed.
    gain_margin : float, optional
        Gain margin the tuned loop keeps on the nominal car [-], >= 1; default
        2 (6 dB). 1 admits gains up to the stability limit.

    Returns
    -------
    ProportionalPolicy
        The policy; ``policy.tuning`` holds ``(gain, nrmse, stability limit)``.
    """
    speed = design_speed_of(context.vehicle, design_speed)
    gain, score, limit = tune_p_gain(context, speed, gain_margin)
    design = design_for_context(context, speed)
    policy = ProportionalPolicy(context, gain, math.copysign(1.0, design.rear_dc_gain))
    policy.name = "p_tuned"
    policy.tuning = (gain, score, limit)
    return policy


register_policy("open_loop", OpenLoopPolicy, "rear command 0")
register_policy("p", make_p, "P-control on the reference yaw-rate error (paper's gain rule)")
register_policy(
    "p_tuned", make_p_tuned, "P-control with the gain of least nominal NRMSE (1-D search)"
)
register_policy("feedforward", FeedforwardPolicy, "rear = k(U) front, zero steady sideslip")
register_policy(
    "feedforward_filtered",
    FeedforwardFilteredPolicy,
    "first-order lead/lag of k(U) front, zero transient sideslip by default",
)
register_policy(
    "yaw_feedback", YawFeedbackPolicy, "rear from measured yaw rate, zero steady sideslip"
)
