"""H-infinity model-matching design of the robust DAC (``"robust_dac"``).

A two-degree-of-freedom controller ``u = K(s) [f; y_meas]`` (driver's front
command and measured yaw rate in, rear command out) from one H-infinity
synthesis (:func:`control.hinfsyn`, slycot) on the generalized plant

.. code-block:: text

    exogenous   w_f  driver command       f = W_f w_f
                w_d  as-built front path  y = G_r u + G_f f + W_d w_d
                w_n  sensor noise         y_meas = y + W_n w_n
    errors      z_p = W_p (y - G_m f)     model matching (the DAC's goal)
                z_u = W_u u               the rear path's as-built uncertainty
    measured    [f, y_meas]

with ``G_r``, ``G_f`` the nominal rear and front paths (servos, bicycle, the
delay plus half a sample of zero-order hold as a second-order Pade factor) and
``G_m`` the env's reference model. The synthesis minimizes ``gamma = ||T_zw||``
over stabilizing controllers. The weights (:class:`RobustWeights`):

``W_f = f_a (1/(s/w_f + 1) + 0.01)``
    The driver's commands: ``f_a = 0.3`` V (the paper's sine), band ``w_f = 2
    pi 1.5`` rad/s, a 1 % floor above it (the synthesis needs a measured
    channel with a direct term).
``W_d = delta_f |G_f(0)| f_a / (s/w_f + 1)``
    The as-built front path's error, an output disturbance: ``delta_f`` is the
    largest low-frequency relative error ``|G_f'/G_f - 1|`` over sampled cars
    of the uncertainty set, times 1.1 (0.69 for +-15 %).
``W_u = (r_inf s/w_c + r_0) / (s/w_c + 1)``
    A first-order cover of the rear path's relative error ``|G_r'/G_r - 1|``
    over the same cars (times 1.1), ``r_0`` from the low frequencies, ``r_inf``
    from the largest error, ``w_c`` the highest corner that still covers every
    sampled car; flat at ``r_inf`` when no first-order rise covers them. For
    +-15 % the sampled error is 0.51 at low frequency, dips to 0.39 near 6
    rad/s and rises to 0.95 above the servos (their natural frequency and
    damping vary), so the cover is flat: ``W_u = 1.05``. Penalizing ``u`` by it
    bounds the rear command the loop may spend where the rear path is least
    known.
``W_n = sigma_n``
    Sensor noise: 0.003 rad/s, the RMS of the protocol's 0.01 rad/s white
    noise plus the sensor arm's quantization (about 0.012 rad/s at 100 Hz)
    within a 3 Hz band.
``W_p = (s/M + w_b) / (s + w_b A) / r_a``
    Model matching: tracking error below ``A = 4 %`` of the reference's DC
    amplitude ``r_a = |G_m(0)| f_a`` at low frequency, at most ``M = 2``
    times it at high frequency, crossing over at the performance bandwidth
    ``w_b``.

The performance bandwidth is the one free choice: the default
:data:`DEFAULT_BANDWIDTH` = 18 rad/s minimizes the worst NRMSE on 20 *design*
cars (env seeds 1000-1019, every chassis and servo parameter off by up to
15 %; the checks use seeds 0-19) over a grid of bandwidths from 10 to 40 rad/s
(``python benchmarks/classical_competitors.py --robust-bandwidth`` prints the
grid, the synthesis's ``gamma`` and ``||W_u T_i||``). With it the synthesis
reaches ``gamma < 1`` (the weighted closed loop meets its bounds). The input
complementary sensitivity against the rear cover, ``||W_u T_i||``, is above
1, so the unstructured small-gain test does not certify stability for every
rear path inside the cover (a disk around the nominal at every frequency, far
larger than the set of cars, whose parameters move the paths together).
Stability is verified per car instead, on the cars of the checks and on more
random cars of the set (``--robust-stability N``).

The controller (about 21 states) loses its modes faster than ten times the
Nyquist frequency (residualized: an artifact of the near-singular measured
channel) and is discretized by Tustin's method at the env's control period;
the design checks the sampled loop around the exact ZOH model of the nominal
rear path with its delay.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import control
import numpy as np
from numpy.typing import NDArray

from baselines.dac_design import SampledModel
from baselines.discrete_lti import DiscreteLTI, sampled_loop_poles
from baselines.errors import UnstableClosedLoopError
from irs_gym.dynamics.actuator import pade_delay
from irs_gym.dynamics.bicycle import yaw_rate_polynomials
from irs_gym.dynamics.chain import ChainConfig, plant_transfer_function
from irs_gym.dynamics.reference import ReferenceConfig, reference_transfer_function
from irs_gym.envs import Randomization
from irs_gym.validation import ParameterError, check_in_range, check_positive
from irs_gym.vehicles import Vehicle

__all__ = [
    "DEFAULT_BANDWIDTH",
    "RobustDesign",
    "RobustWeights",
    "UncertaintyBounds",
    "robust_design",
    "uncertainty_bounds",
]

Array = NDArray[np.float64]

DEFAULT_BANDWIDTH = 18.0
"""Default performance bandwidth ``w_b`` of :class:`RobustWeights` [rad/s]."""

_COVER_MARGIN = 1.1
"""Factor on the sampled relative errors in the uncertainty weights [-]."""


@dataclass(frozen=True)
class UncertaintyBounds:
    """Relative errors of the steer paths over sampled as-built cars.

    Attributes
    ----------
    frequencies : ndarray
        Frequencies [rad/s].
    front, rear : ndarray
        Largest ``|G'/G - 1|`` over the cars, per frequency [-].
    front_dc : float
        ``delta_f``: the front path's low-frequency bound, with the margin [-].
    rear_cover : (float, float, float)
        ``(r_0, r_inf, w_c)`` of the rear path's first-order cover ([-], [-], [rad/s]);
        ``r_0 = r_inf`` (flat) when no first-order rise covers the samples.
    """

    frequencies: Array
    front: Array
    rear: Array
    front_dc: float
    rear_cover: tuple[float, float, float]


def _cover(r0: float, rinf: float, wc: float, w: Array) -> Array:
    return np.abs((rinf * 1j * w / wc + r0) / (1j * w / wc + 1.0))


@functools.lru_cache(maxsize=16)
def uncertainty_bounds(
    vehicle: Vehicle,
    speed: float,
    fraction: float,
    actuator: bool = True,
    samples: int = 400,
    seed: int = 0,
) -> UncertaintyBounds:
    """Sample the as-built set and bound the relative errors of both steer paths.

    Cars are drawn as the envs' ``randomize=fraction`` draws them
    (:class:`~irs_gym.envs.Randomization`: every chassis and servo parameter
    within +-``fraction``), from a fixed seed.

    Parameters
    ----------
    vehicle : Vehicle
        The nominal car.
    speed : float
        Forward speed [m/s].
    fraction : float
        Parameter spread [-], in [0, 1).
    actuator : bool, optional
        Model the servos (as the env's chain does).
    samples : int, optional
        Cars drawn.
    seed : int, optional
        Seed of the draw.

    Returns
    -------
    UncertaintyBounds
        The bounds.
    """
    randomization = Randomization.parse(fraction)
    rng = np.random.default_rng(seed)
    w = np.logspace(-1.0, 3.0, 120)

    s = 1j * w

    def response(car: Vehicle, axle: str) -> NDArray[np.complex128]:
        # servo(s) * bicycle(s), delay excluded (it is common to every car).
        num, den = yaw_rate_polynomials(car, speed, axle)  # type: ignore[arg-type]
        servo = getattr(car, f"{axle}_steer")
        wn, zeta = servo.natural_frequency, servo.damping
        steer = servo.gain * (wn * wn / (s * s + 2 * zeta * wn * s + wn * wn) if actuator else 1.0)
        return steer * np.polyval(num, s) / np.polyval(den, s)

    nominal = {axle: response(vehicle, axle) for axle in ("front", "rear")}
    worst = {axle: np.zeros(w.size) for axle in nominal}
    for _ in range(samples if randomization.active else 0):
        car = randomization.sample(vehicle, rng)
        for axle in worst:
            error = np.abs(response(car, axle) / nominal[axle] - 1.0)
            worst[axle] = np.maximum(worst[axle], error)
    front_dc = _COVER_MARGIN * float(worst["front"][w <= 1.0].max())
    r0 = _COVER_MARGIN * float(worst["rear"][w <= 1.0].max())
    rinf = max(_COVER_MARGIN * float(worst["rear"].max()), r0)
    target = _COVER_MARGIN * worst["rear"]
    covering = [float(wc) for wc in w if np.all(_cover(r0, rinf, float(wc), w) >= target - 1e-12)]
    if covering:
        corner = max(covering)  # the highest corner that still covers every car
    else:
        r0, corner = rinf, float(w[0])  # no first-order rise covers: a flat cover at r_inf
    return UncertaintyBounds(w, worst["front"], worst["rear"], front_dc, (r0, rinf, corner))


@dataclass(frozen=True)
class RobustWeights:
    """Scalars of the weights (see :mod:`baselines.robust_design`).

    Parameters
    ----------
    bandwidth : float, optional
        ``w_b`` [rad/s].
    low_frequency_error : float, optional
        ``A`` [-].
    high_frequency_error : float, optional
        ``M`` [-].
    command_amplitude : float, optional
        ``f_a`` [V].
    command_band : float, optional
        ``w_f`` [rad/s].
    noise : float, optional
        ``sigma_n`` [rad/s].
    """

    bandwidth: float = DEFAULT_BANDWIDTH
    low_frequency_error: float = 0.04
    high_frequency_error: float = 2.0
    command_amplitude: float = 0.3
    command_band: float = 2 * math.pi * 1.5
    noise: float = 0.003

    def __post_init__(self) -> None:
        for name in ("bandwidth", "command_amplitude", "command_band", "noise"):
            unit = {"command_amplitude": "V", "noise": "rad/s"}.get(name, "rad/s")
            object.__setattr__(self, name, check_positive(getattr(self, name), name, unit))
        object.__setattr__(
            self,
            "low_frequency_error",
            check_in_range(
                self.low_frequency_error, "low_frequency_error", 0.0, 1.0, low_inclusive=False
            ),
        )
        object.__setattr__(
            self,
            "high_frequency_error",
            check_in_range(self.high_frequency_error, "high_frequency_error", 1.0, 100.0),
        )


@dataclass(frozen=True)
class RobustDesign:
    """Result of :func:`robust_design`.

    Attributes
    ----------
    controller : control.StateSpace
        Continuous controller, inputs ``[f [V], y [rad/s]]``, output ``u`` [V].
    discrete : DiscreteLTI
        Its Tustin equivalent at the control period.
    gamma : float
        Achieved H-infinity norm of the weighted closed loop [-].
    rear_margin : float
        ``||W_u T_i||`` of the nominal loop [-]; below 1 certifies robust
        stability for every rear path inside the cover.
    weights : RobustWeights
        The weight scalars.
    bounds : UncertaintyBounds
        The sampled uncertainty and its covers.
    discrete_closed_loop_poles : ndarray of complex
        Poles of the sampled loop with the nominal rear path (all ``|z| < 1``).
    """

    controller: control.StateSpace
    discrete: DiscreteLTI
    gamma: float
    rear_margin: float
    weights: RobustWeights
    bounds: UncertaintyBounds
    discrete_closed_loop_poles: NDArray[np.complex128]


def _labelled(sys: control.StateSpace, inputs: str, outputs: str) -> control.StateSpace:
    sys.input_labels = [inputs]
    sys.output_labels = [outputs]
    return sys


def _paths(
    vehicle: Vehicle,
    speed: float,
    control_period: float,
    reference: ReferenceConfig,
    chain: ChainConfig,
) -> tuple[control.StateSpace, control.StateSpace, control.StateSpace]:
    # Nominal rear and front paths and the reference, delay + half a sample as a Pade(2).
    actuator = bool(chain.actuator_dynamics)
    delay = (vehicle.delay if chain.delay else 0.0) + control_period / 2
    pade = pade_delay(delay, 2)
    rear = control.ss(plant_transfer_function(vehicle, speed, "rear", actuator, None) * pade)
    front = control.ss(plant_transfer_function(vehicle, speed, "front", actuator, None) * pade)
    model = control.ss(reference_transfer_function(vehicle, speed, reference, None) * pade)
    return rear, front, model


def _drop_fast_modes(controller: control.StateSpace, limit: float) -> control.StateSpace:
    # Residualize (DC-matching) the modes faster than `limit` [rad/s].
    if controller.nstates == 0 or np.max(np.abs(np.linalg.eigvals(controller.A))) <= limit:
        return controller
    modal, _ = control.canonical_form(controller, "modal")
    eliminate = [i for i in range(modal.nstates) if abs(modal.A[i, i]) > limit]
    return control.modred(modal, eliminate, method="matchdc")


def robust_design(
    vehicle: Vehicle,
    speed: float,
    control_period: float,
    *,
    reference: ReferenceConfig | None = None,
    chain: ChainConfig | None = None,
    uncertainty: float = 0.15,
    weights: RobustWeights | None = None,
) -> RobustDesign:
    """Synthesize the robust DAC for a car, a speed and an uncertainty set.

    Parameters
    ----------
    vehicle : Vehicle
        Nominal car (design model).
    speed : float
        Design speed [m/s].
    control_period : float
        Controller period [s].
    reference : ReferenceConfig, optional
        The env's reference settings (default :class:`ReferenceConfig`).
    chain : ChainConfig, optional
        The env's steer chain (servos and delay modelled when it simulates them).
    uncertainty : float, optional
        Spread of every chassis and servo parameter of the as-built set [-], in
        [0, 1): the env's ``randomize``. Default 0.15.
    weights : RobustWeights, optional
        Weight scalars (default :class:`RobustWeights`).

    Returns
    -------
    RobustDesign
        The design.

    Raises
    ------
    UnstableClosedLoopError
        If the discretized controller does not stabilize the sampled nominal loop.
    """
    speed = check_positive(speed, "design_speed", "m/s")
    h = check_positive(control_period, "control_period", "s")
    fraction = check_in_range(uncertainty, "uncertainty", 0.0, 1.0, high_inclusive=False)
    reference = ReferenceConfig() if reference is None else reference
    chain = ChainConfig() if chain is None else chain
    weights = RobustWeights() if weights is None else weights
    if not isinstance(weights, RobustWeights):
        raise ParameterError(f"weights must be RobustWeights, got {weights!r}")
    bounds = uncertainty_bounds(vehicle, speed, fraction, actuator=bool(chain.actuator_dynamics))
    rear, front, model = _paths(vehicle, speed, h, reference, chain)
    fa, wf = weights.command_amplitude, weights.command_band
    ref_amp = abs(float(np.real(model.dcgain()))) * fa
    r0, rinf, wc = bounds.rear_cover
    wb, a, m = weights.bandwidth, weights.low_frequency_error, weights.high_frequency_error
    parts = [
        _labelled(rear, "u", "y_rear"),
        _labelled(front, "f", "y_front"),
        _labelled(model, "f", "y_model"),
        _labelled(
            control.ss(control.tf([fa], [1 / wf, 1]) + control.tf([0.01 * fa], [1])), "w_f", "f"
        ),
        _labelled(
            control.ss(
                control.tf(
                    [bounds.front_dc * abs(float(np.real(front.dcgain()))) * fa], [1 / wf, 1]
                )
            ),
            "w_d",
            "d",
        ),
        _labelled(control.ss(control.tf([1 / m, wb], [1, wb * a])) * (1 / ref_amp), "e", "z_p"),
        _labelled(control.ss(control.tf([rinf / wc, r0], [1 / wc, 1])), "u", "z_u"),
        _labelled(control.ss([], [], [], [[weights.noise]]), "w_n", "n"),
        control.summing_junction(inputs=["y_rear", "y_front", "d"], output="y"),
        control.summing_junction(inputs=["y", "-y_model"], output="e"),
        control.summing_junction(inputs=["y", "n"], output="y_meas"),
    ]
    plant = control.interconnect(
        parts, inplist=["w_f", "w_d", "w_n", "u"], outlist=["z_p", "z_u", "f", "y_meas"]
    )
    controller, _, gamma, _ = control.hinfsyn(plant, 2, 1)
    controller = _drop_fast_modes(controller, 10.0 * math.pi / h)
    discrete = control.c2d(controller, h, "tustin")
    lti = DiscreteLTI(
        a=np.asarray(discrete.A, float),
        b=np.asarray(discrete.B, float),
        c=np.asarray(discrete.C, float),
        d=np.asarray(discrete.D, float),
        dt=h,
    )
    # Robust-stability margin of the rear cover: ||W_u T_i||, T_i = -K_y G_r / (1 - K_y G_r).
    w = np.logspace(-2.0, math.log10(math.pi / h), 600)
    k_y = np.asarray(controller[0, 1](1j * w)).reshape(-1)
    g_r = np.asarray(rear(1j * w)).reshape(-1)
    t_i = -k_y * g_r / (1.0 - k_y * g_r)
    rear_margin = float(np.max(_cover(r0, rinf, wc, w) * np.abs(t_i)))
    # The sampled loop around the exact ZOH rear path with its delay.
    rear_polys = plant_transfer_function(
        vehicle, speed, "rear", bool(chain.actuator_dynamics), None
    )
    substeps = round(h / chain.plant_step)
    sampled = SampledModel.from_transfer_function(
        np.asarray(rear_polys.num[0][0], float),
        np.asarray(rear_polys.den[0][0], float),
        vehicle.delay if chain.delay else 0.0,
        chain.plant_step,
        substeps,
    )
    gammas = [sampled.gamma[:, i] for i in range(sampled.gamma.shape[1])]
    poles = sampled_loop_poles(sampled.phi, gammas, sampled.output, lti, measured_input=1)
    if np.max(np.abs(poles)) >= 1.0:
        raise UnstableClosedLoopError(
            f"the robust DAC discretized at {h} s is unstable in the sampled loop "
            f"(largest |z| = {np.max(np.abs(poles)):.4f}); use a shorter control period"
        )
    return RobustDesign(
        controller=controller,
        discrete=lti,
        gamma=float(gamma),
        rear_margin=rear_margin,
        weights=weights,
        bounds=bounds,
        discrete_closed_loop_poles=poles,
    )
