"""The batched IRS plant: chassis, steer servos, rate limits, saturation, delay.

One :class:`Plant` simulates ``n_envs`` cars side by side (a single env is a
batch of one). Each env has its own vehicle parameters, forward speed and
delay. Per control period the caller gives one front and one rear command
per env [V]; the plant holds them for ``substeps`` plant steps of
``config.plant_step``. The period itself is the compiled kernel of
:mod:`irs_gym.dynamics.period` (see there for the order of the signal path
and where the period is one lifted map); the envs run the same kernel,
through :meth:`Plant.advance`, and read its arrays (``Plant.arrays``, a
:class:`~irs_gym.dynamics.period.PlantArrays`).

Each (vehicle, speed) pair's parameter row (the exact one-plant-step ZOH
maps, the period maps and the limits, :mod:`irs_gym.dynamics.plant_row`) is
computed once, many pairs in one stacked matrix exponential, and cached for
the process.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from irs_gym.dynamics import period, plant_row, tire_period
from irs_gym.dynamics.actuator import delay_steps
from irs_gym.dynamics.chain import ChainConfig
from irs_gym.dynamics.compiled import bind
from irs_gym.dynamics.layout import PLANT_FLAGS, PLANT_READOUTS, PLANT_STATE
from irs_gym.dynamics.parameter_table import BatchedModel, ParameterTable
from irs_gym.dynamics.period import PlantArrays, PlantOutputs
from irs_gym.dynamics.tires import TIRE_LAW
from irs_gym.dynamics.zoh import history_length
from irs_gym.validation import ParameterError, check_positive_int
from irs_gym.vehicles import Vehicle

__all__ = ["Plant", "PlantArrays", "PlantStepFlags"]

_ANGLES = [PLANT_STATE.front_angle, PLANT_STATE.rear_angle]
_RATES = [PLANT_STATE.front_rate, PLANT_STATE.rear_rate]
_SATURATED = [PLANT_FLAGS.front_saturated, PLANT_FLAGS.rear_saturated]
_RATE_LIMITED = [PLANT_FLAGS.front_rate_limited, PLANT_FLAGS.rear_rate_limited]
_INPUTS = [PLANT_READOUTS.front_input, PLANT_READOUTS.rear_input]


@dataclass(frozen=True)
class PlantStepFlags:
    """What the nonlinear parts of the chain did during one control step.

    Attributes
    ----------
    saturated : ndarray of bool, shape (n_envs, 2)
        Whether the front/rear command was outside its command limit.
    rate_limited : ndarray of float, shape (n_envs, 2)
        Fraction of the period's plant steps in which the front/rear rate
        limit engaged.
    """

    saturated: NDArray[np.bool_]
    rate_limited: NDArray[np.float64]


class Plant(BatchedModel):
    """Batched simulator of the IRS chassis and steer actuator chain.

    Parameters
    ----------
    vehicles : Vehicle or sequence of Vehicle
        One vehicle per env (a single vehicle gives a batch of one).
    speeds : float or array_like, shape (n_envs,)
        Forward speed of each env [m/s].
    config : ChainConfig, optional
        Which parts of the chain to simulate. Default: the full chain.
    substeps : int, optional
        Plant steps per control step (10 gives the default 10 ms control
        period at the 1 ms plant step).
    max_delay : float, optional
        Longest delay [s] any env may get later (:meth:`set_vehicles`);
        default the longest of ``vehicles``. Sets the length of the delay
        line.

    Attributes
    ----------
    state : ndarray, shape (n_envs, n_states)
        ``[v, r, psi, y]`` then, with actuator dynamics, ``[delta_f,
        delta_f_rate, delta_r, delta_r_rate]`` (SI units). A copy; assigning
        it replaces the state.
    command_history : ndarray, shape (n_envs, history, 2)
        The saturated commands of the last ``history`` control steps, most
        recent first: those still inside the delay [V]. A copy; assignable.
    arrays : PlantArrays
        The plant's storage as the compiled period takes it, updated in place
        (a new record when the parameter table grows).
    outputs : PlantOutputs
        Its state, delay line, flags and readouts (the same arrays), as the
        envs' compiled kernels take them.

    Examples
    --------
    >>> import numpy as np, irs_gym
    >>> from irs_gym.dynamics import Plant
    >>> plant = Plant(irs_gym.get_vehicle("irs2"), speeds=3.0)
    >>> for _ in range(100):
    ...     _ = plant.step(np.array([[0.2, 0.0]]))
    >>> bool(plant.yaw_rate[0] > 0)
    True
    """

    def __init__(
        self,
        vehicles: Vehicle | Sequence[Vehicle],
        speeds: float | ArrayLike,
        config: ChainConfig | None = None,
        substeps: int = 10,
        max_delay: float | None = None,
    ) -> None:
        if isinstance(vehicles, Vehicle):
            vehicles = [vehicles]
        self.config = config if config is not None else ChainConfig()
        if not isinstance(self.config, ChainConfig):
            raise ParameterError(f"config must be a ChainConfig, got {self.config!r}")
        self.substeps = check_positive_int(substeps, "substeps")
        vehicles = list(vehicles)
        self.n_envs = n = len(vehicles)
        if n < 1:
            raise ParameterError("vehicles must hold at least one Vehicle")
        for v in vehicles:
            _check_vehicle(v)
        longest = max(v.delay for v in vehicles) if max_delay is None else max_delay
        name = (
            "vehicle.delay" if max_delay is None else "max_delay (the longest delay a car may have)"
        )
        self.max_delay_steps = self._delay_steps(longest, name)
        self.history = history_length(self.max_delay_steps, self.substeps)
        self.n_states = period.N_STATES if self.config.actuator_dynamics else 4
        self._law = getattr(TIRE_LAW, self.config.tire_model)
        self._clamp = self.config.rate_limit and self.config.actuator_dynamics
        self._table = ParameterTable(
            n,
            period.TABLE_COLUMNS,
            functools.partial(
                plant_row.chain_parameter_rows, config=self.config, substeps=self.substeps
            ),
            key=("chain", self.config, self.substeps),
        )
        self._vehicles: list[Vehicle] = vehicles
        self._speeds = np.full(n, np.nan)
        self._lanes = period.Lanes.new(n)  # the linear period's workspace
        self.arrays = PlantArrays(
            state=np.zeros((n, period.N_STATES)),
            history=np.zeros((n, self.history + 1, 2)),
            table=self._table.rows,
            rows=self._table.env_rows,
            delays=np.array([self._delay_steps(v.delay, "vehicle.delay") for v in vehicles]),
            flags=np.zeros((n, 4)),
            readouts=np.zeros((n, 3)),
        )
        a = self.arrays
        self.outputs = PlantOutputs(a.state, a.history, a.flags, a.readouts)
        self.set_speeds(np.broadcast_to(np.asarray(speeds, dtype=float), (n,)))
        c = self.config
        self._stepped: Callable[..., None] | None = None  # (bound when an env first needs it)
        if self._law == TIRE_LAW.linear:
            # The period's first half; its second (stepped_periods) compiles only
            # when an env's rate limit first acts.
            self._period = bind(
                period.lifted_periods, self.arrays, np.zeros((n, 2)), self.substeps,
                c.plant_step, c.saturation, self._clamp, self._lanes,
            )  # fmt: skip
        else:
            self._period = bind(
                tire_period.advance_tires, self.arrays, np.zeros((n, 2)), self.substeps,
                c.plant_step, c.saturation, self._clamp, c.actuator_dynamics, self._law,
                c.tire_shape,
            )  # fmt: skip

    def _delay_steps(self, delay: float, name: str) -> int:
        if not self.config.delay:
            return 0
        try:
            return delay_steps(delay, self.config.plant_step)
        except ValueError:
            raise ParameterError(
                f"{name} ({delay:g} s) must be an integer multiple of ChainConfig.plant_step "
                f"({self.config.plant_step:g} s; the envs' chain={{'plant_step': ...}}), or "
                "the chain without its delay (delay=False)"
            ) from None

    # ---------------------------------------------------------------- arrays
    @property
    def state(self) -> NDArray[np.float64]:
        """Chain state of each env, shape (n_envs, n_states) (a copy; see the class docs)."""
        return self.arrays.state[:, : self.n_states].copy()

    @state.setter
    def state(self, value: ArrayLike) -> None:
        new = np.broadcast_to(np.asarray(value, dtype=float), (self.n_envs, self.n_states))
        if not np.isfinite(new).all():
            raise ParameterError("state must be finite")
        self.arrays.state[:, : self.n_states] = new
        if not self.config.actuator_dynamics:
            # Ideal steer: the steer angles follow the last commands.
            self.arrays.state[:, PLANT_STATE.front_angle :] = 0.0
            self.arrays.state[:, _ANGLES] = self.last_input * self._gains()

    @property
    def command_history(self) -> NDArray[np.float64]:
        """Saturated commands still inside the delay, shape (n_envs, history, 2) [V]."""
        return self.arrays.history[:, : self.history].copy()

    @command_history.setter
    def command_history(self, value: ArrayLike) -> None:
        self.arrays.history[:, : self.history] = np.broadcast_to(
            np.asarray(value, dtype=float), (self.n_envs, self.history, 2)
        )

    # ------------------------------------------------------------------ setup
    @property
    def speeds(self) -> NDArray[np.float64]:
        """Forward speed of each env [m/s] (a copy)."""
        return self._speeds.copy()

    @property
    def vehicles(self) -> tuple[Vehicle, ...]:
        """The vehicle of each env."""
        return tuple(self._vehicles)

    @property
    def delay_steps(self) -> int:
        """The delay [plant steps] when every env has the same one (see :attr:`delays`)."""
        delays = set(self.arrays.delays.tolist())
        if len(delays) > 1:
            raise ParameterError(
                f"the envs of this Plant have different delays {sorted(delays)}: read .delays"
            )
        return delays.pop()

    @property
    def delays(self) -> NDArray[np.int64]:
        """Each env's delay [plant steps] (a copy)."""
        return self.arrays.delays.copy()

    @property
    def control_period(self) -> float:
        """Control period ``substeps * plant_step`` [s]."""
        return self.substeps * self.config.plant_step

    def set_vehicle(self, index: int, vehicle: Vehicle) -> None:
        """Give env ``index`` other vehicle parameters (e.g. domain randomization).

        Parameters
        ----------
        index : int
            Env index.
        vehicle : Vehicle
            New parameters; its delay must fit the delay line (``max_delay``).
        """
        self.set_vehicles([index], [vehicle])

    def set_vehicles(self, indices: Sequence[int], vehicles: Sequence[Vehicle]) -> None:
        """Give several envs other vehicle parameters at once (rows built together).

        Parameters
        ----------
        indices : sequence of int
            Env indices.
        vehicles : sequence of Vehicle
            New parameters, one per index; each delay must fit the delay line
            (``max_delay`` at construction).
        """
        indices = [self._index(i) for i in indices]
        if len(indices) != len(vehicles):
            raise ParameterError(
                f"set_vehicles needs one vehicle per index, got {len(indices)} indices "
                f"and {len(vehicles)} vehicles"
            )
        delays = []
        for vehicle in vehicles:
            _check_vehicle(vehicle)
            steps = self._delay_steps(vehicle.delay, "vehicle.delay")
            if steps > self.max_delay_steps:
                longest = self.max_delay_steps * self.config.plant_step
                raise ParameterError(
                    f"vehicle.delay must be at most {longest:g} s in this Plant (its max_delay), "
                    f"got {vehicle.delay!r}"
                )
            delays.append(steps)
        for i, vehicle, steps in zip(indices, vehicles, delays, strict=True):
            self._vehicles[i] = vehicle
            self.arrays.delays[i] = steps
        self._load(indices)

    def _index(self, i: int) -> int:
        if isinstance(i, bool) or not isinstance(i, int | np.integer) or not 0 <= i < self.n_envs:
            raise ParameterError(f"env index must be an int in [0, {self.n_envs}), got {i!r}")
        return int(i)

    def _new_speeds(self, speeds: NDArray[np.float64]) -> NDArray[np.float64]:
        if not np.all(np.isfinite(speeds) & (speeds > 0)):
            raise ParameterError(f"speed must be a finite number > 0 [m/s], got {speeds}")
        return speeds

    def _rows_moved(self) -> None:
        # The lanes of the linear period forget the rows they hold: rows move.
        self._lanes.rows[:] = period.lane_rows()

    def _gains(self) -> NDArray[np.float64]:
        table, rows = self.arrays.table, self.arrays.rows
        return table[rows, period.GAIN : period.GAIN + 2]

    def reset(self, mask: ArrayLike | None = None) -> None:
        """Put the envs in ``mask`` (default all) at rest: zero state, empty delay line.

        Parameters
        ----------
        mask : array_like of bool, shape (n_envs,), optional
            Which envs to reset.
        """
        sel = slice(None) if mask is None else np.asarray(mask, bool)
        for array in (self.arrays.state, self.arrays.history, self.arrays.readouts):
            array[sel] = 0.0
        self.arrays.flags[sel] = 0.0

    # ------------------------------------------------------------------- step
    def step(self, commands: ArrayLike) -> PlantStepFlags:
        """Advance every env by one control period.

        Parameters
        ----------
        commands : array_like, shape (n_envs, 2)
            Front and rear commands [V], held over the period. Saturated at the
            actuators' command limits when ``config.saturation`` is on.

        Returns
        -------
        PlantStepFlags
            Saturation and rate-limit activity during the period.
        """
        cmd = np.asarray(commands, dtype=float)
        if cmd.size != 2 * self.n_envs:
            raise ParameterError(
                f"commands must have shape ({self.n_envs}, 2) [V], got shape {cmd.shape}"
            )
        cmd = np.ascontiguousarray(cmd.reshape(self.n_envs, 2))
        if not np.isfinite(cmd).all():
            raise ParameterError(f"commands must be finite [V], got {cmd.tolist()}")
        self.advance(cmd)
        a = self.arrays
        return PlantStepFlags(
            saturated=a.flags[:, _SATURATED] != 0.0, rate_limited=a.flags[:, _RATE_LIMITED]
        )

    def advance(self, commands: NDArray[np.float64]) -> None:
        """Advance every env by one control period from checked commands (no copies, no flags).

        :meth:`step` without its checks and its return value, for callers that
        have validated the commands (the envs): the period's flags are in
        ``arrays.flags`` afterwards.

        Parameters
        ----------
        commands : ndarray of float64, shape (n_envs, 2), C-contiguous
            Finite front and rear commands [V].
        """
        c = self.config
        if self._law == TIRE_LAW.linear:
            count = self._period(
                self.arrays, commands, self.substeps, c.plant_step, c.saturation, self._clamp,
                self._lanes,
            )  # fmt: skip
            if count:
                if self._stepped is None:
                    self._stepped = bind(
                        period.stepped_periods, self.arrays, self.substeps, c.plant_step,
                        self._clamp, self._lanes, count,
                    )  # fmt: skip
                self._stepped(
                    self.arrays, self.substeps, c.plant_step, self._clamp, self._lanes, count
                )
        else:
            self._period(
                self.arrays, commands, self.substeps, c.plant_step, c.saturation, self._clamp,
                c.actuator_dynamics, self._law, c.tire_shape,
            )  # fmt: skip

    # --------------------------------------------------------------- readouts
    @property
    def last_input(self) -> NDArray[np.float64]:
        """Commands applied in the last plant step of the last period [V], shape (n_envs, 2)."""
        return self.arrays.readouts[:, _INPUTS]

    @property
    def lateral_velocity(self) -> NDArray[np.float64]:
        """Lateral velocity v in the body frame [m/s], shape (n_envs,)."""
        return self.arrays.state[:, PLANT_STATE.lateral_velocity].copy()

    @property
    def yaw_rate(self) -> NDArray[np.float64]:
        """Yaw rate r [rad/s], positive to the left, shape (n_envs,)."""
        return self.arrays.state[:, PLANT_STATE.yaw_rate].copy()

    @property
    def yaw_angle(self) -> NDArray[np.float64]:
        """Yaw angle psi [rad], shape (n_envs,)."""
        return self.arrays.state[:, PLANT_STATE.yaw_angle].copy()

    @property
    def lateral_position(self) -> NDArray[np.float64]:
        """Lateral position y in the road frame [m], shape (n_envs,)."""
        return self.arrays.state[:, PLANT_STATE.lateral_position].copy()

    @property
    def steer_angles(self) -> NDArray[np.float64]:
        """Front and rear steer angles [rad], shape (n_envs, 2).

        With ideal steer, ``gain * command`` of the last plant step.
        """
        return self.arrays.state[:, _ANGLES].copy()

    @property
    def steer_rates(self) -> NDArray[np.float64]:
        """Front and rear steer angle rates [rad/s], shape (n_envs, 2).

        Zero with ideal (instantaneous) steer, whose rate is not defined.
        """
        return self.arrays.state[:, _RATES].copy()

    @property
    def lateral_acceleration(self) -> NDArray[np.float64]:
        """Lateral acceleration ``a_y = v' + U r`` at the end of the last period [m/s^2]."""
        return self.arrays.readouts[:, PLANT_READOUTS.lateral_acceleration].copy()


def _check_vehicle(vehicle: object) -> None:
    if not isinstance(vehicle, Vehicle):
        raise ParameterError(f"vehicles must hold Vehicle objects, got {vehicle!r}")
    vehicle.require_actuators(rear=False)
    if not math.isfinite(vehicle.delay):
        raise ParameterError(f"vehicle.delay must be finite [s], got {vehicle.delay!r}")
