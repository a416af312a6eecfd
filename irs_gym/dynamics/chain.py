"""The command-volts -> yaw-rate chain: bicycle model plus steer actuators.

:func:`chain_matrices` builds the continuous state space the simulator
discretizes; :func:`plant_transfer_function` gives the same chain as a
python-control transfer function, with the delay as a Pade factor.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from irs_gym.dynamics.actuator import pade_delay, servo_matrices, servo_transfer_function
from irs_gym.dynamics.bicycle import AXLES, Axle, BicycleModel, bicycle_matrices
from irs_gym.dynamics.tires import DEFAULT_SHAPE, TIRE_MODELS
from irs_gym.validation import (
    ParameterError,
    check_choice,
    check_in_range,
    check_nonnegative,
)
from irs_gym.vehicles import SteerActuator, Vehicle

if TYPE_CHECKING:
    import control

__all__ = [
    "CHASSIS_STATES",
    "ChainConfig",
    "chain_matrices",
    "chain_state_names",
    "plant_transfer_function",
]

CHASSIS_STATES = ("v", "r", "psi", "y")
SERVO_STATES = ("delta_f", "delta_f_rate", "delta_r", "delta_r_rate")


@dataclass(frozen=True)
class ChainConfig:
    """Which parts of the steer chain are simulated, and at what step.

    Parameters
    ----------
    plant_step : float, optional
        Plant simulation step [s], in (0, 1]. Default 0.001 (the testbed's 1 kHz loop).
    actuator_dynamics : bool, optional
        Simulate the second-order servos. ``False`` gives ideal, instantaneous
        steer: angle = gain * command. Default True.
    delay : bool, optional
        Apply the vehicle's communication delay. Default True.
    rate_limit : bool, optional
        Apply the servos' rate limits (needs ``actuator_dynamics``). Default True.
    saturation : bool, optional
        Saturate commands at the actuators' command limits. Default True.
    tire_model : {"linear", "brush", "pacejka"}, optional
        Tire law of the chassis (:mod:`irs_gym.dynamics.tires`). ``"linear"``
        (default) is the linear bicycle model, discretized exactly; the
        saturating laws (force limit ``mu`` times the axle load) integrate the
        nonlinear chassis with the servos by RK4 at ``plant_step``. All laws
        have the same slope at zero slip, so :func:`chain_matrices` and
        :func:`plant_transfer_function` are their small-signal model.
    tire_shape : float, optional
        Pacejka shape factor S in [1, 2) (``"pacejka"`` only). Default 1.3.
    """

    plant_step: float = 0.001
    actuator_dynamics: bool = True
    delay: bool = True
    rate_limit: bool = True
    saturation: bool = True
    tire_model: str = "linear"
    tire_shape: float = DEFAULT_SHAPE

    def __post_init__(self) -> None:
        step = check_in_range(self.plant_step, "ChainConfig.plant_step", 0.0, 1.0, "s",
                              low_inclusive=False)  # fmt: skip
        object.__setattr__(self, "plant_step", step)
        for name in ("actuator_dynamics", "delay", "rate_limit", "saturation"):
            if not isinstance(getattr(self, name), bool):
                raise ParameterError(
                    f"ChainConfig.{name} must be a bool, got {getattr(self, name)!r}"
                )
        check_choice(self.tire_model, "ChainConfig.tire_model", TIRE_MODELS)
        object.__setattr__(
            self,
            "tire_shape",
            check_in_range(
                self.tire_shape, "ChainConfig.tire_shape", 1.0, 2.0, "-", high_inclusive=False
            ),
        )

    @classmethod
    def ideal(cls, plant_step: float = 0.001) -> ChainConfig:
        """Ideal steer: no servo dynamics, no delay, no rate limit, with saturation.

        Parameters
        ----------
        plant_step : float, optional
            Plant simulation step [s].

        Returns
        -------
        ChainConfig
        """
        return cls(plant_step, actuator_dynamics=False, delay=False, rate_limit=False)

    @classmethod
    def linear(cls, plant_step: float = 0.001) -> ChainConfig:
        """Full linear chain: servos and delay, no rate limit, no saturation.

        Parameters
        ----------
        plant_step : float, optional
            Plant simulation step [s].

        Returns
        -------
        ChainConfig
        """
        return cls(plant_step, rate_limit=False, saturation=False)


def chain_state_names(config: ChainConfig) -> tuple[str, ...]:
    """State names of :func:`chain_matrices` for ``config``.

    Parameters
    ----------
    config : ChainConfig
        Chain configuration.

    Returns
    -------
    tuple of str
        ``v, r, psi, y`` then, with actuator dynamics, ``delta_f, delta_f_rate,
        delta_r, delta_r_rate``.
    """
    return CHASSIS_STATES + (SERVO_STATES if config.actuator_dynamics else ())


def _actuator_or_null(actuator: SteerActuator | None, like: SteerActuator) -> SteerActuator:
    # A missing (rear) actuator is simulated as one with zero authority: its
    # states stay at zero. The null servo borrows the other one's dynamics.
    if actuator is not None:
        return actuator
    return like


def chain_matrices(
    vehicle: Vehicle, speed: float, config: ChainConfig
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Continuous state space of the chassis with the steer servos in series.

    Parameters
    ----------
    vehicle : Vehicle
        Parameters; needs a front steer actuator.
    speed : float
        Forward speed [m/s].
    config : ChainConfig
        Chain configuration (``actuator_dynamics`` decides the state set).

    Returns
    -------
    A : ndarray, shape (n, n)
        With ``n = 8`` (servo states included) or ``n = 4``.
    B : ndarray, shape (n, 2)
        Inputs: front and rear commands [V] (after delay and saturation).
    """
    vehicle.require_actuators(rear=False)
    front = vehicle.front_steer
    assert front is not None  # for type checkers; require_actuators raised otherwise
    rear_gain = vehicle.rear_steer.gain if vehicle.rear_steer is not None else 0.0
    A_c, B_c = bicycle_matrices(vehicle.chassis, speed)
    if not config.actuator_dynamics:
        return A_c, B_c @ np.diag([front.gain, rear_gain])
    rear = _actuator_or_null(vehicle.rear_steer, front)
    A = np.zeros((8, 8))
    B = np.zeros((8, 2))
    A[:4, :4] = A_c
    A[:4, 4] = B_c[:, 0]  # the front angle drives the chassis
    A[:4, 6] = B_c[:, 1]  # the rear angle drives the chassis
    Af, Bf = servo_matrices(front)
    Ar, Br = servo_matrices(rear)
    A[4:6, 4:6] = Af
    A[6:8, 6:8] = Ar
    B[4:6, 0] = Bf[:, 0]
    B[6:8, 1] = Br[:, 0] * (rear_gain / rear.gain)
    return A, B


def plant_transfer_function(
    vehicle: Vehicle,
    speed: float,
    axle: Axle,
    actuator: bool = True,
    pade_order: int | None = 1,
) -> control.TransferFunction:
    """Command-volts -> yaw-rate transfer function of one steer channel.

    ``G(s) = servo(s) * bicycle(s) * pade(s)`` [(rad/s)/V].

    Parameters
    ----------
    vehicle : Vehicle
        Parameters; needs the requested axle's actuator.
    speed : float
        Forward speed [m/s].
    axle : {"front", "rear"}
        Which channel.
    actuator : bool, optional
        Include the servo dynamics; ``False`` replaces the servo by its DC gain.
    pade_order : int or None, optional
        Order of the Pade factor for the delay; ``None`` (or a zero-delay
        vehicle) leaves the delay out.

    Returns
    -------
    control.TransferFunction
        The chain's transfer function.
    """
    import control  # (lazy: python-control imports matplotlib)

    check_choice(axle, "axle", AXLES)
    vehicle.require_actuators(rear=(axle == "rear"))
    servo = vehicle.front_steer if axle == "front" else vehicle.rear_steer
    assert servo is not None
    bicycle = BicycleModel(vehicle, speed).transfer_function(axle)
    actuator_tf = servo_transfer_function(servo) if actuator else control.tf([servo.gain], [1.0])
    chain = actuator_tf * bicycle
    if pade_order is not None and vehicle.delay > 0:
        chain = chain * pade_delay(
            check_nonnegative(vehicle.delay, "vehicle.delay", "s"), pade_order
        )
    return chain
