"""The adaptive DAC's building blocks: known servos, estimated models, per-env controllers.

:class:`ServoModel` simulates the steer angles the estimator needs from the
commands (the angles are not measured); :func:`estimated_model` turns an
estimate of the bicycle part into the models a DAC is designed from;
:func:`effective_parameters` gives the values an estimate should converge to on
an as-built car; :class:`ControllerPack` stores one discrete controller per env
in a flat row so that a batch of envs can run different redesigns;
:func:`multisine` is the known dither.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baselines.dac_design import DesignModel
from baselines.discrete_lti import DiscreteLTI
from baselines.errors import InfeasibleDesignError
from baselines.estimation import bicycle_parameters
from baselines.policy import PolicyContext
from irs_gym.dynamics.actuator import delay_steps, servo_matrices, servo_transfer_function
from irs_gym.dynamics.zoh import lift, substep_sources
from irs_gym.validation import ParameterError
from irs_gym.vehicles import SteerActuator, Vehicle

__all__ = [
    "DITHER_FREQUENCIES",
    "ControllerPack",
    "ServoModel",
    "effective_parameters",
    "estimated_model",
    "multisine",
]

Array = NDArray[np.float64]

DITHER_FREQUENCIES = (0.37, 0.83, 1.31, 2.03, 2.87, 4.13)
"""Frequencies of the rear dither [Hz] (incommensurate, inside the yaw bandwidth)."""


def multisine(clock: Array, dt: float) -> Array:
    """Zero-mean multisine of unit peak bound (amplitudes sum to one), a known function of time.

    Parameters
    ----------
    clock : ndarray
        Sample counts since the episode start.
    dt : float
        Sample period [s].

    Returns
    -------
    ndarray
        The dither, same shape as ``clock`` [-].
    """
    t = clock * dt
    out = np.zeros_like(t)
    for k, f in enumerate(DITHER_FREQUENCIES):
        out += np.sin(2.0 * np.pi * f * t + 1.7 * k * k) / len(DITHER_FREQUENCIES)
    return out


def _servo_polys(servo: SteerActuator, actuator: bool) -> tuple[Array, Array]:
    if not actuator:
        return np.array([servo.gain]), np.ones(1)
    tf = servo_transfer_function(servo)
    return np.asarray(tf.num[0][0], float), np.asarray(tf.den[0][0], float)


def estimated_model(
    theta: ArrayLike,
    vehicle: Vehicle,
    reference: tuple[Array, Array],
    *,
    actuator: bool = True,
    delay: bool = True,
) -> DesignModel:
    """Design models from estimated bicycle parameters, the known servos and a reference.

    Parameters
    ----------
    theta : array_like, shape (6,)
        ``[d1, d0, nf1, nf0, nr1, nr0]`` (see :mod:`baselines.estimation`).
    vehicle : Vehicle
        Nominal vehicle: servos and delay.
    reference : tuple of ndarray
        ``(num, den)`` of the reference model the DAC must follow (delay
        excluded): the env's scoring reference, which belongs to the nominal
        car, whatever the car driven.
    actuator : bool, optional
        Model the servos (else their DC gains).
    delay : bool, optional
        Model the delay.

    Returns
    -------
    DesignModel
        The models.
    """
    values = np.asarray(theta, dtype=float)
    if values.shape != (6,) or not np.all(np.isfinite(values)):
        raise InfeasibleDesignError(f"theta must be 6 finite parameters, got {values}")
    d1, d0, nf1, nf0, nr1, nr0 = values
    front, rear = vehicle.front_steer, vehicle.rear_steer
    assert front is not None
    assert rear is not None
    den = np.array([1.0, d1, d0])
    fn, fd = _servo_polys(front, actuator)
    rn, rd = _servo_polys(rear, actuator)
    return DesignModel(
        rear=(np.convolve(rn, [nr1, nr0]), np.convolve(rd, den)),
        front=(np.convolve(fn, [nf1, nf0]), np.convolve(fd, den)),
        reference=reference,
        delay=vehicle.delay if delay else 0.0,
    )


def effective_parameters(car: Vehicle, nominal: Vehicle, speed: float) -> Array:
    """Bicycle parameters an estimate should reach on ``car``, seen through ``nominal``'s servos.

    The estimator simulates the steer angles with the nominal servo gains, so a
    servo of another gain scales that path's numerator: ``nf *= k_f / k_f0``,
    ``nr *= k_r / k_r0``. (Other servo differences, natural frequency and
    damping, have no exact counterpart in the reduced model.)

    Parameters
    ----------
    car : Vehicle
        The car driven (e.g. ``env.unwrapped.plant_vehicle``).
    nominal : Vehicle
        The design model the estimator assumes.
    speed : float
        Forward speed [m/s].

    Returns
    -------
    ndarray, shape (6,)
        ``[d1, d0, nf1, nf0, nr1, nr0]``.
    """
    theta = bicycle_parameters(car, speed)
    for axle, sl in (("front", slice(2, 4)), ("rear", slice(4, 6))):
        actual, assumed = getattr(car, f"{axle}_steer"), getattr(nominal, f"{axle}_steer")
        if actual is None or assumed is None:
            raise ParameterError(f"both cars need a {axle} steer actuator")
        theta[sl] *= actual.gain / assumed.gain
    return theta


@dataclass(frozen=True)
class ControllerPack:
    """Fixed-size flat storage of one discrete controller per env.

    A controller ``x+ = A x + B w``, ``u = C x + D w`` with ``w`` of ``n_inputs``
    and one output is stored as ``[A, B, C, D]`` raveled, zero-padded to
    ``n_states``, so that a batch of envs can run different controllers.

    Parameters
    ----------
    n_states : int
        Room for states.
    n_inputs : int
        Controller inputs.
    """

    n_states: int
    n_inputs: int

    @property
    def size(self) -> int:
        """Length of one packed row."""
        n, m = self.n_states, self.n_inputs
        return n * n + n * m + n + m

    def pack(self, controller: DiscreteLTI) -> Array:
        """One controller as a row.

        Parameters
        ----------
        controller : DiscreteLTI
            One output, ``n_inputs`` inputs, at most ``n_states`` states.

        Returns
        -------
        ndarray, shape (size,)
            The row.

        Raises
        ------
        InfeasibleDesignError
            If the controller does not fit.
        """
        n, m = self.n_states, self.n_inputs
        k = controller.n_states
        if k > n or controller.n_inputs != m or controller.c.shape[0] != 1:
            raise InfeasibleDesignError(
                f"a controller with {k} states and {controller.n_inputs} inputs does not fit "
                f"the pack ({n} states, {m} inputs)"
            )
        a, b, c = np.zeros((n, n)), np.zeros((n, m)), np.zeros(n)
        a[:k, :k], b[:k], c[:k] = controller.a, controller.b, controller.c[0]
        return np.concatenate([a.ravel(), b.ravel(), c, controller.d[0]])

    def step(self, rows: Array, x: Array, w: Array) -> tuple[Array, Array]:
        """Run every env's controller for one sample.

        Parameters
        ----------
        rows : ndarray, shape (n_envs, size)
            Packed controllers.
        x : ndarray, shape (n_envs, n_states)
            States.
        w : ndarray, shape (n_envs, n_inputs)
            Inputs.

        Returns
        -------
        u : ndarray, shape (n_envs,)
            Outputs.
        x_next : ndarray, shape (n_envs, n_states)
            Next states.
        """
        n, m = self.n_states, self.n_inputs
        e = rows.shape[0]
        a = rows[:, : n * n].reshape(e, n, n)
        b = rows[:, n * n : n * n + n * m].reshape(e, n, m)
        c = rows[:, n * n + n * m : n * n + n * m + n]
        d = rows[:, n * n + n * m + n :]
        u = np.einsum("ni,ni->n", c, x) + np.einsum("ni,ni->n", d, w)
        x_next = np.einsum("nij,nj->ni", a, x) + np.einsum("nij,nj->ni", b, w)
        return u, x_next


class ServoModel:
    """Exact ZOH model of the nominal servos and delay: commands -> steer angles.

    Parameters
    ----------
    context : PolicyContext
        The env's configuration (nominal servos, delay, chain, period).
    """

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
            a_servo = np.zeros((4, 4))
            b_servo = np.zeros((4, 2))
            for k, servo in enumerate((front, rear)):
                a, b = servo_matrices(servo)
                a_servo[2 * k : 2 * k + 2, 2 * k : 2 * k + 2] = a
                b_servo[2 * k : 2 * k + 2, k] = b[:, 0]
            maps = lift(a_servo, b_servo, plant_step, substeps, n_delay)
            self.phi, self.gamma = maps.phi_period, maps.gamma_period
            self.n_states = 4
        else:
            # Ideal steer: the angle at the sample instant is gain times the command
            # that fed the period's last plant step.
            self.source = substep_sources(n_delay, substeps)[-1]
            self.n_states = 0

    def step(self, x: Array, front_delay: Array, rear_delay: Array) -> tuple[Array, Array]:
        """Advance over the period just simulated.

        Parameters
        ----------
        x : ndarray, shape (n_envs, n_states)
            Servo states.
        front_delay, rear_delay : ndarray, shape (n_envs, history + 1)
            Commands ``[k-1, k-2, ..., k-1-history]`` of that period [V].

        Returns
        -------
        x : ndarray
            Next servo states.
        angles : ndarray, shape (n_envs, 2)
            Front and rear steer angles at the sample [rad].
        """
        if not self.dynamic:
            angles = np.stack([front_delay[:, self.source], rear_delay[:, self.source]], axis=1)
            return x, angles * self.gains
        stacked = np.stack([front_delay, rear_delay], axis=2).reshape(x.shape[0], -1)
        x = x @ self.phi.T + stacked @ self.gamma.T
        return x, x[:, [0, 2]]
