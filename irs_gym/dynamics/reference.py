"""The DAC reference model: the yaw-rate response a driver should feel.

The reference model is the bicycle model's front-steer -> yaw-rate response
with its damping raised (default zeta = 1.0, same natural frequency) and its
DC gain raised (default +20 %), in series with the front steer servo and the
communication delay, which no rear-steer controller can remove::

    G_ref(s) = k_dc * N_f(s) / (s^2 + 2 zeta_ref wn s + wn^2) * servo_f(s) * e^{-s T}

with ``N_f`` and ``wn`` the bicycle model's front numerator and natural
frequency at the reference speed. Units: yaw rate [rad/s] per front command [V].

:class:`ReferenceModel` simulates it batched, compiled (numba): being
linear, its control period is one exact map (the one-plant-step ZOH composed
over the period, the delay an exact sample shift; :func:`advance_env`, which
the envs call in their own compiled step);
:func:`reference_transfer_function` gives the rational model a controller
design uses (delay as a Pade factor).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from irs_gym.dynamics.actuator import (
    delay_steps,
    pade_delay,
    servo_matrices,
    servo_transfer_function,
)
from irs_gym.dynamics.bicycle import BicycleModel, yaw_rate_polynomials
from irs_gym.dynamics.compiled import bind, jit
from irs_gym.dynamics.layout import blocks
from irs_gym.dynamics.parameter_table import BatchedModel, ParameterTable
from irs_gym.dynamics.zoh import history_length, lift
from irs_gym.validation import ParameterError, check_in_range, check_positive, check_positive_int
from irs_gym.vehicles import Vehicle

if TYPE_CHECKING:
    import control

__all__ = [
    "REFERENCE_ROW",
    "ReferenceArrays",
    "ReferenceConfig",
    "ReferenceModel",
    "advance",
    "advance_env",
    "reference_columns",
    "reference_matrices",
    "reference_parameter_rows",
    "reference_transfer_function",
]


@dataclass(frozen=True)
class ReferenceConfig:
    """Settings of the reference model.

    Parameters
    ----------
    damping : float, optional
        Damping ratio of the reference yaw poles [-]. Default 1.0.
    dc_gain_scale : float, optional
        Reference DC gain over the bicycle model's [-]. Default 1.2 (+20 %).
    speed : float or None, optional
        Speed the reference is built at [m/s]; ``None`` (default) uses the
        current forward speed, a number freezes it.
    actuator : bool, optional
        Keep the front servo dynamics in the model (default). ``False``
        replaces the servo by its DC gain (only for the ``dac_no_actuator``
        design study: the env always scores against the full model).
    """

    damping: float = 1.0
    dc_gain_scale: float = 1.2
    speed: float | None = None
    actuator: bool = True

    def __post_init__(self) -> None:
        object.__setattr__(
            self,
            "damping",
            check_in_range(self.damping, "reference damping", 0.0, 10.0, "-", low_inclusive=False),
        )
        object.__setattr__(
            self,
            "dc_gain_scale",
            check_in_range(
                self.dc_gain_scale, "reference dc_gain_scale", 0.0, 10.0, "-", low_inclusive=False
            ),
        )
        if self.speed is not None:
            object.__setattr__(self, "speed", check_positive(self.speed, "reference speed", "m/s"))
        if not isinstance(self.actuator, bool):
            raise ParameterError(f"reference actuator must be a bool, got {self.actuator!r}")


def _yaw_block(vehicle: Vehicle, speed: float, config: ReferenceConfig) -> tuple[float, ...]:
    num, _ = yaw_rate_polynomials(vehicle, speed, "front")
    wn = BicycleModel(vehicle, speed).natural_frequency
    if not math.isfinite(wn):
        raise ParameterError(
            f"the reference model needs a stable car: {vehicle.name!r} is unstable at "
            f"{speed} m/s (above its critical speed)"
        )
    n1, n0 = config.dc_gain_scale * num
    return n1, n0, wn, config.damping


def reference_matrices(
    vehicle: Vehicle, speed: float, config: ReferenceConfig | None = None
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Continuous state space ``(A, B, C)`` of the reference model, delay excluded.

    States ``[delta_f, delta_f_rate, q, q_rate]`` (the front servo, then the
    reference yaw block in controllable canonical form); input the front
    command [V]; output the reference yaw rate [rad/s].

    Parameters
    ----------
    vehicle : Vehicle
        Parameters; needs a front steer actuator.
    speed : float
        Reference speed [m/s] (``config.speed`` overrides it when set).
    config : ReferenceConfig, optional
        Reference settings.

    Returns
    -------
    A : ndarray, shape (4, 4)
    B : ndarray, shape (4, 1)
    C : ndarray, shape (1, 4)
    """
    config = config if config is not None else ReferenceConfig()
    vehicle.require_actuators(rear=False)
    front = vehicle.front_steer
    assert front is not None
    speed = config.speed if config.speed is not None else check_positive(speed, "speed", "m/s")
    n1, n0, wn, zeta = _yaw_block(vehicle, speed, config)
    A = np.zeros((4, 4))
    B = np.zeros((4, 1))
    if config.actuator:
        As, Bs = servo_matrices(front)
        A[:2, :2] = As
        B[:2, 0] = Bs[:, 0]
    # Without actuator dynamics the servo states stay at zero and the command,
    # times the servo gain, drives the yaw block directly.
    A[2, 3] = 1.0
    A[3, 2] = -wn * wn
    A[3, 3] = -2.0 * zeta * wn
    if config.actuator:
        A[3, 0] = 1.0  # the servo angle drives the yaw block
    else:
        B[3, 0] = front.gain
    C = np.array([[0.0, 0.0, n0, n1]])
    return A, B, C


def reference_transfer_function(
    vehicle: Vehicle,
    speed: float,
    config: ReferenceConfig | None = None,
    pade_order: int | None = 1,
) -> control.TransferFunction:
    """Front-command -> reference-yaw-rate transfer function [(rad/s)/V].

    Parameters
    ----------
    vehicle : Vehicle
        Parameters.
    speed : float
        Reference speed [m/s] (``config.speed`` overrides it when set).
    config : ReferenceConfig, optional
        Reference settings.
    pade_order : int or None, optional
        Pade order for the delay factor; ``None`` leaves the delay out.

    Returns
    -------
    control.TransferFunction
        ``G_ref(s)`` with the delay as ``pade(s)``.
    """
    import control  # (lazy: python-control imports matplotlib)

    config = config if config is not None else ReferenceConfig()
    vehicle.require_actuators(rear=False)
    front = vehicle.front_steer
    assert front is not None
    speed = config.speed if config.speed is not None else check_positive(speed, "speed", "m/s")
    n1, n0, wn, zeta = _yaw_block(vehicle, speed, config)
    yaw = control.tf([n1, n0], [1.0, 2.0 * zeta * wn, wn * wn])
    servo = servo_transfer_function(front) if config.actuator else control.tf([front.gain], [1.0])
    tf = servo * yaw
    if pade_order is not None and vehicle.delay > 0:
        tf = tf * pade_delay(vehicle.delay, pade_order)
    return tf


# Columns of a parameter row: the period's state map, output row, input maps.
REFERENCE_ROW = blocks(
    "ReferenceRow",
    (
        ("phi", 16),  # the period map phi_P[a, b] at phi + 4 a + b
        ("output", 4),  # r_ref = output . x
        ("gamma", 4),  # gamma_i[a], the map of the command of i periods ago, at gamma + 4 i + a
    ),
)
"""Blocks of a reference parameter row (``gamma`` repeats once per command in the delay)."""
PHI, OUTPUT, GAMMA = REFERENCE_ROW.phi, REFERENCE_ROW.output, REFERENCE_ROW.gamma


def reference_columns(history: int) -> int:
    """Columns of a reference parameter row with ``history`` past commands in the delay."""
    return GAMMA + 4 * (history + 1)


def reference_parameter_rows(
    pairs: Sequence[tuple[Vehicle, float]],
    config: ReferenceConfig,
    plant_step: float,
    substeps: int,
    delay: int,
) -> NDArray[np.float64]:
    """Parameter rows of many (vehicle, speed) pairs, the period maps computed together.

    The reference model is linear: its control period is one exact map, the
    ZOH of one plant step composed over the period with the delayed command
    held per plant step (:func:`~irs_gym.dynamics.zoh.lift`),
    ``x[k+1] = Phi_P x[k] + sum_i Gamma_i f[k-i]``.

    Parameters
    ----------
    pairs : sequence of (Vehicle, float)
        Nominal vehicles and current speeds [m/s] (``config.speed`` overrides).
    config : ReferenceConfig
        Reference settings.
    plant_step : float
        Plant step [s].
    substeps : int
        Plant steps per control period.
    delay : int
        Delay [plant steps].

    Returns
    -------
    ndarray, shape (len(pairs), reference_columns(history))
        ``Phi_P`` (4 x 4), the output row ``C`` (4), then ``Gamma_i`` (4 each);
        read-only.
    """
    systems = [reference_matrices(v, s, config) for v, s in pairs]
    maps = lift(
        np.stack([a for a, _, _ in systems]),
        np.stack([b for _, b, _ in systems]),
        plant_step,
        substeps,
        delay,
    )
    m = len(pairs)
    history = history_length(delay, substeps)
    out = np.zeros((m, reference_columns(history)))
    out[:, PHI : PHI + 16] = maps.phi_period.reshape(m, 16)
    out[:, OUTPUT : OUTPUT + 4] = np.stack([c[0] for _, _, c in systems])
    out[:, GAMMA:] = np.swapaxes(maps.gamma_period, 1, 2).reshape(m, -1)
    out.flags.writeable = False
    return out


@jit(inline="always")
def advance_env(
    e: int,
    state: NDArray,
    history: NDArray,
    front: float,
    table: NDArray,
    ri: int,
) -> float:
    """Advance env ``e``'s reference model by one control period; return ``r_ref`` [rad/s].

    Parameters
    ----------
    e : int
        Env index.
    state : ndarray, shape (n_envs, 4)
        Reference states, advanced in place.
    history : ndarray, shape (n_envs, H + 1)
        Front commands, newest first; shifted and ``front`` written into slot 0 [V].
    front : float
        The period's (saturated) front command [V].
    table : ndarray, shape (m, reference_columns(H))
        Parameter rows.
    ri : int
        The env's row of ``table``.

    Returns
    -------
    float
        The reference yaw rate at the period's end [rad/s].
    """
    x0, x1, x2, x3 = state[e, 0], state[e, 1], state[e, 2], state[e, 3]
    y0 = table[ri, PHI] * x0 + table[ri, PHI + 1] * x1 + table[ri, PHI + 2] * x2
    y1 = table[ri, PHI + 4] * x0 + table[ri, PHI + 5] * x1 + table[ri, PHI + 6] * x2
    y2 = table[ri, PHI + 8] * x0 + table[ri, PHI + 9] * x1 + table[ri, PHI + 10] * x2
    y3 = table[ri, PHI + 12] * x0 + table[ri, PHI + 13] * x1 + table[ri, PHI + 14] * x2
    y0 += table[ri, PHI + 3] * x3
    y1 += table[ri, PHI + 7] * x3
    y2 += table[ri, PHI + 11] * x3
    y3 += table[ri, PHI + 15] * x3
    # The delayed commands, newest first: the period's front command enters
    # slot 0 and each older one moves one slot on, in the pass that applies them.
    f = front
    for i in range(history.shape[1]):
        g = GAMMA + 4 * i
        y0 += table[ri, g] * f
        y1 += table[ri, g + 1] * f
        y2 += table[ri, g + 2] * f
        y3 += table[ri, g + 3] * f
        f, history[e, i] = history[e, i], f
    state[e, 0], state[e, 1], state[e, 2], state[e, 3] = y0, y1, y2, y3
    return output(state, e, table, ri)


@jit(inline="always")
def output(state: NDArray, e: int, table: NDArray, ri: int) -> float:
    """Return env ``e``'s reference yaw rate ``C x`` [rad/s] (compiled).

    Parameters
    ----------
    state : ndarray, shape (n_envs, 4)
        Reference states.
    e : int
        Env index.
    table : ndarray
        Parameter rows.
    ri : int
        The env's row of ``table``.

    Returns
    -------
    float
        ``r_ref`` [rad/s].
    """
    o = OUTPUT
    return (
        table[ri, o] * state[e, 0]
        + table[ri, o + 1] * state[e, 1]
        + (table[ri, o + 2] * state[e, 2])
        + table[ri, o + 3] * state[e, 3]
    )


class ReferenceArrays(NamedTuple):
    """The reference model's storage, as its compiled period :func:`advance` takes it.

    Attributes
    ----------
    state : ndarray, shape (n_envs, 4)
        Reference states.
    history : ndarray, shape (n_envs, history + 1)
        Front commands, newest first [V].
    table : ndarray, shape (m, reference_columns(history))
        Parameter rows (replaced when the table grows: read
        ``ReferenceModel.arrays`` again after ``set_speeds``).
    rows : ndarray of int64, shape (n_envs,)
        Each env's row of ``table``.
    output : ndarray, shape (n_envs,)
        The reference yaw rate at the last period's end [rad/s].
    """

    state: NDArray[np.float64]
    history: NDArray[np.float64]
    table: NDArray[np.float64]
    rows: NDArray[np.int64]
    output: NDArray[np.float64]


@jit()
def advance(ref: ReferenceArrays, fronts: NDArray) -> None:
    """Advance every env's reference model by one control period (compiled).

    Parameters
    ----------
    ref : ReferenceArrays
        The model's arrays: ``state`` and ``history`` advanced in place,
        ``output`` set to the reference yaw rate at the period's end [rad/s].
    fronts : ndarray, shape (n_envs,)
        The period's (saturated) front commands [V] (any stride).
    """
    state, history, table, rows, out = ref.state, ref.history, ref.table, ref.rows, ref.output
    for e in range(state.shape[0]):
        out[e] = advance_env(e, state, history, fronts[e], table, rows[e])


@jit()
def _outputs(state: NDArray, table: NDArray, rows: NDArray, out: NDArray) -> None:
    for e in range(state.shape[0]):
        out[e] = output(state, e, table, rows[e])


class ReferenceModel(BatchedModel):
    """Batched simulation of the reference model from the driver's front command.

    Parameters
    ----------
    vehicles : Vehicle or sequence of Vehicle
        The *nominal* vehicle of each env (the reference is built from the
        nominal parameters, not from a randomized as-built car).
    speeds : float or array_like
        Current forward speed of each env [m/s] (ignored when
        ``config.speed`` freezes the reference).
    config : ReferenceConfig, optional
        Reference settings.
    plant_step : float, optional
        Simulation step [s].
    substeps : int, optional
        Plant steps per control step.
    delay : bool, optional
        Include the vehicle's delay (as an exact sample shift).

    Attributes
    ----------
    state : ndarray, shape (n_envs, 4)
        Servo and reference yaw-block states (see :func:`reference_matrices`);
        a copy; assigning it replaces the state.
    command_history : ndarray, shape (n_envs, history)
        Front commands still inside the delay, most recent first [V].

    Notes
    -----
    One control period is :func:`advance_env` per env: the exact period map
    of :func:`reference_parameter_rows`.
    """

    def __init__(
        self,
        vehicles: Vehicle | Sequence[Vehicle],
        speeds: float | ArrayLike,
        config: ReferenceConfig | None = None,
        plant_step: float = 0.001,
        substeps: int = 10,
        delay: bool = True,
    ) -> None:
        if isinstance(vehicles, Vehicle):
            vehicles = [vehicles]
        self.config = config if config is not None else ReferenceConfig()
        if not isinstance(self.config, ReferenceConfig):
            raise ParameterError(f"config must be a ReferenceConfig, got {self.config!r}")
        self.plant_step = check_positive(plant_step, "plant_step", "s")
        self.substeps = check_positive_int(substeps, "substeps")
        self._vehicles = list(vehicles)
        self.n_envs = n = len(self._vehicles)
        if n < 1 or not all(isinstance(v, Vehicle) for v in self._vehicles):
            raise ParameterError(f"vehicles must hold at least one Vehicle, got {vehicles!r}")
        delays = {v.delay for v in self._vehicles}
        if delay and len(delays) > 1:
            raise ParameterError(
                f"all vehicles of one ReferenceModel must share one delay, got {sorted(delays)} s"
            )
        self._delay = bool(delay)
        self.delay_steps = delay_steps(self._vehicles[0].delay, plant_step) if delay else 0
        self.history = history_length(self.delay_steps, self.substeps)
        self._table = ParameterTable(
            n,
            reference_columns(self.history),
            functools.partial(
                reference_parameter_rows,
                config=self.config,
                plant_step=plant_step,
                substeps=self.substeps,
                delay=self.delay_steps,
            ),
            key=("reference", self.config, self.plant_step, self.substeps, self.delay_steps),
        )
        self.arrays = ReferenceArrays(
            state=np.zeros((n, 4)),
            history=np.zeros((n, self.history + 1)),
            table=self._table.rows,
            rows=self._table.env_rows,
            output=np.zeros(n),
        )
        self._speeds = np.full(n, np.nan)
        self.set_speeds(np.broadcast_to(np.asarray(speeds, dtype=float), (n,)))
        self._period = bind(advance, self.arrays, np.zeros(n))

    @property
    def state(self) -> NDArray[np.float64]:
        """Reference states of each env, shape (n_envs, 4) (a copy; see the class docs)."""
        return self.arrays.state.copy()

    @state.setter
    def state(self, value: ArrayLike) -> None:
        self.arrays.state[:] = np.broadcast_to(np.asarray(value, dtype=float), (self.n_envs, 4))

    @property
    def command_history(self) -> NDArray[np.float64]:
        """Front commands still inside the delay, shape (n_envs, history) [V]."""
        return self.arrays.history[:, : self.history].copy()

    @command_history.setter
    def command_history(self, value: ArrayLike) -> None:
        self.arrays.history[:, : self.history] = np.broadcast_to(
            np.asarray(value, dtype=float), (self.n_envs, self.history)
        )

    def set_vehicle(self, index: int, vehicle: Vehicle) -> None:
        """Use other nominal parameters for env ``index``.

        Parameters
        ----------
        index : int
            Env index.
        vehicle : Vehicle
            New nominal vehicle; must have the model's delay when the delay is on.
        """
        if not isinstance(vehicle, Vehicle):
            raise ParameterError(f"vehicle must be a Vehicle, got {vehicle!r}")
        if self._delay and delay_steps(vehicle.delay, self.plant_step) != self.delay_steps:
            raise ParameterError(
                f"vehicle.delay must stay {self.delay_steps * self.plant_step} s in this "
                f"ReferenceModel, got {vehicle.delay}"
            )
        self._vehicles[index] = vehicle
        self._load([index])

    def _new_speeds(self, speeds: NDArray[np.float64]) -> NDArray[np.float64]:
        # A frozen reference keeps its speed.
        if self.config.speed is not None:
            return np.full(self.n_envs, self.config.speed)
        return speeds

    def reset(self, mask: ArrayLike | None = None) -> None:
        """Zero the state and delay line of the envs in ``mask`` (default all).

        Parameters
        ----------
        mask : array_like of bool, optional
            Which envs to reset.
        """
        sel = slice(None) if mask is None else np.asarray(mask, bool)
        self.arrays.state[sel] = 0.0
        self.arrays.history[sel] = 0.0
        self.arrays.output[sel] = 0.0

    def step(self, front_command: ArrayLike) -> NDArray[np.float64]:
        """Advance one control period and return the reference yaw rate [rad/s].

        Parameters
        ----------
        front_command : array_like, shape (n_envs,)
            Front command [V] held over the period (already saturated).

        Returns
        -------
        ndarray, shape (n_envs,)
            Reference yaw rate at the end of the period [rad/s] (a new array).
        """
        fronts = np.ascontiguousarray(
            np.broadcast_to(np.asarray(front_command, dtype=float), (self.n_envs,))
        )
        if not np.isfinite(fronts).all():
            raise ParameterError(f"front_command must be finite [V], got {fronts.tolist()}")
        self.advance(fronts)
        return self.arrays.output.copy()

    def advance(self, fronts: NDArray[np.float64]) -> None:
        """Advance every env by one period from checked front commands (:meth:`step` unchecked).

        The reference yaw rates are in ``arrays.output`` afterwards, as the
        plant's flags are in its ``arrays`` after
        :meth:`~irs_gym.dynamics.plant.Plant.advance`.

        Parameters
        ----------
        fronts : ndarray of float64, shape (n_envs,)
            Finite, saturated front commands [V] (any stride).
        """
        self._period(self.arrays, fronts)

    @property
    def yaw_rate(self) -> NDArray[np.float64]:
        """Current reference yaw rate [rad/s], shape (n_envs,)."""
        a = self.arrays
        out = np.empty(self.n_envs)
        _outputs(a.state, a.table, a.rows, out)
        return out
