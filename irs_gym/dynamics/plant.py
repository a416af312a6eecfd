"""Batched simulation core: chassis, steer servos, rate limits, saturation, delay.

One :class:`Plant` simulates ``n_envs`` cars side by side (a single env is a
batch of one). Each env has its own vehicle parameters and forward speed.
Per control step the caller gives one front and one rear command per env [V];
the plant holds them for ``substeps`` plant steps of ``config.plant_step``.

How a control step is computed
------------------------------
Per plant step, in the order of the testbed's signal path:

1. saturation: ``cmd = clip(cmd, -command_limit, command_limit)``;
2. delay: the servo sees the command issued ``delay_steps`` plant steps ago
   (an exact sample shift);
3. linear servo + chassis: the exact zero-order-hold map of the joint
   continuous system (:func:`~irs_gym.dynamics.chain.chain_matrices`);
4. rate limit: the servo's rate state is clipped to ``+-rate_limit`` and its
   angle change to ``+-rate_limit * plant_step``
   (:func:`~irs_gym.dynamics.actuator.clamp_rate`).

Because steps 2 and 3 are linear and the command is held over the control
period, the whole period is first computed with one lifted map
(:func:`~irs_gym.dynamics.discretize.lift`), which also yields every
intermediate servo angle and rate. In an env where the rate limit would
engage at some plant step, the plant steps before the first such step are
exact as lifted; from that step on the env is recomputed plant step by plant
step with the clamp (step 4). For the other envs the clamp is a no-op and the
lifted result is exact.

Speed: the lifted map is written in row form, ``z -> z W`` with ``z`` the
env's state and held commands, and ``W`` also shifts the delay line and
yields the lateral acceleration and each servo's deviations from rest, so an
env's whole period is one row of one matrix product
(:class:`~irs_gym.dynamics.batched.RowMaps`: one ``gemm`` for the batch when
all envs share one car and speed, bit-identical to the envs run alone). The
deviations give a cheap bound of the servo checks (see ``_rate_bound``);
only where it does not rule the rate limit out are the exact checks of every
plant step computed. The maps are cached per (vehicle, speed) and built for
many speeds at once (one stacked ``expm``).

In a plant step where the clamp engages, the chassis has integrated the
unclamped servo angle over that one step (the clamp acts at the step's end);
the difference is second order in the plant step.

Nonlinear tires
---------------
With ``config.tire_model`` ``"brush"`` or ``"pacejka"`` the chassis is the
nonlinear single-track model of :mod:`irs_gym.dynamics.tires` (saturating
axle forces, exact slip kinematics). Steps 1 and 2 are unchanged; steps 3 and 4
are then done plant step by plant step: one classical RK4 step of the chassis
and servos with the delayed command held, then the rate clamp
(:func:`~irs_gym.dynamics.tires.simulate_period`).
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from irs_gym.dynamics import tires
from irs_gym.dynamics.actuator import delay_steps
from irs_gym.dynamics.batched import RowMaps, shared_product_is_exact
from irs_gym.dynamics.bicycle import bicycle_matrices_batch
from irs_gym.dynamics.chain import ChainConfig, chain_matrices
from irs_gym.dynamics.discretize import history_length, lift, substep_sources
from irs_gym.validation import ParameterError, check_positive_int
from irs_gym.vehicles import Vehicle

__all__ = ["Plant", "PlantStepFlags"]

# Indices of the servo states in the 8-state chain.
_FRONT_ANGLE, _FRONT_RATE, _REAR_ANGLE, _REAR_RATE = 4, 5, 6, 7
_ANGLES = slice(_FRONT_ANGLE, _REAR_ANGLE + 1, 2)  # front, rear angle
_RATES = slice(_FRONT_RATE, _REAR_RATE + 1, 2)  # front, rear rate

_CACHE_SIZE = 8192
"""Most (vehicle, speed, ...) maps kept in the module cache."""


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


@dataclass(frozen=True)
class _Layout:
    # Columns of an env's row. In: z = [x (ns), u[k] (2), u[k-1] .. u[k-H] (2H)]
    # (k = ns + 2(H+1)). Out: the next z (x', an empty command slot, u[k] ..
    # u[k-H+1]), then a_y, the last plant step's input (2), the servo
    # deviations of the rate-limit bound (2 + H per servo, see _build_maps),
    # zero padding to a multiple of 8 columns.
    ns: int
    history: int
    substeps: int
    checks: bool

    @property
    def k(self) -> int:
        return self.ns + 2 * (self.history + 1)

    @property
    def accel(self) -> int:
        return self.k

    @property
    def last_input(self) -> int:
        return self.k + 1

    @property
    def check(self) -> int:
        return self.k + 3

    @property
    def n_checks(self) -> int:
        # Columns of the rate-limit bound.
        return 2 * (2 + self.history) if self.checks else 0

    @property
    def n_exact(self) -> int:
        # Exact servo checks: angle increment and rate of both servos per plant step.
        return 4 * self.substeps if self.checks else 0

    @property
    def r(self) -> int:
        # Whole tiles of 8 columns: BLAS then computes every column alike.
        return 8 * math.ceil((self.check + self.n_checks) / 8)


@dataclass(frozen=True)
class _EnvMaps:
    # Everything the plant needs for one (vehicle, speed): immutable, cached.
    w: NDArray[np.float64]  # (k, r) the period in row form, see _Layout
    exact: NDArray[np.float64] | None  # (k, 4P): z -> scaled servo checks
    threshold: NDArray[np.float64] | None  # (2,) bound below which no check engages
    samples: NDArray[np.float64] | None  # (P, k, ns): z -> state after j plant steps
    step: NDArray[np.float64]  # (ns + 2, ns): [x, u] -> state after one plant step
    accel_state: NDArray[np.float64]  # (ns,) lateral acceleration row
    accel_input: NDArray[np.float64]  # (2,)
    rate_limit: NDArray[np.float64]  # (2,) [rad/s]
    command_limit: NDArray[np.float64]  # (2,) [V]
    gain: NDArray[np.float64]  # (2,) [rad/V]


_MAPS: dict[tuple, _EnvMaps] = {}


def _steer_arrays(vehicle: Vehicle) -> tuple[NDArray, NDArray, NDArray]:
    front, rear = vehicle.front_steer, vehicle.rear_steer
    assert front is not None
    gain = np.array([front.gain, rear.gain if rear is not None else 0.0])
    rate_limit = np.array([front.rate_limit, rear.rate_limit if rear is not None else np.inf])
    command_limit = np.array(
        [front.command_limit, rear.command_limit if rear is not None else front.command_limit]
    )
    return gain, rate_limit, command_limit


def _chain_matrices_batch(
    vehicle: Vehicle, speeds: NDArray[np.float64], config: ChainConfig
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    # chain_matrices at many speeds, to the bit: the chassis blocks of
    # chain_matrices come from bicycle_matrices_batch, evaluated here for all
    # speeds at once; the servo blocks do not depend on the speed.
    A0, B0 = chain_matrices(vehicle, float(speeds[0]), config)
    c = vehicle.chassis
    ones = np.ones(len(speeds))
    A_c, B_c = bicycle_matrices_batch(
        c.mass * ones,
        c.yaw_inertia * ones,
        c.cg_to_front * ones,
        c.cg_to_rear * ones,
        c.cornering_stiffness_front * ones,
        c.cornering_stiffness_rear * ones,
        speeds,
    )
    A = np.repeat(A0[None], len(speeds), axis=0)
    B = np.repeat(B0[None], len(speeds), axis=0)
    if config.actuator_dynamics:
        A[:, :4, :4] = A_c
        A[:, :4, 4] = B_c[:, :, 0]
        A[:, :4, 6] = B_c[:, :, 1]
    else:
        gain, _, _ = _steer_arrays(vehicle)
        A[:] = A_c
        B[:] = B_c @ np.diag(gain)
    return A, B


def _rate_bound(
    w: NDArray[np.float64],
    exact: NDArray[np.float64],
    gain: NDArray[np.float64],
    command_limit: NDArray[np.float64],
    layout: _Layout,
    reference: int,
) -> NDArray[np.float64]:
    # A cheap conservative test of the servo checks, written into the bound
    # columns of w (in place); returns the thresholds (m, 2).
    #
    # A servo's checks vanish at rest (angle = gain * command, rate 0, all
    # stacked commands equal), so each is a combination of its deviations from
    # the rest point of the command `reference` feeds first: d = (angle - gain
    # u_ref, rate, u_i - u_ref for the other stacked commands i). Then
    # max_j |check_j| <= sum_i beta_i |d_i| + rho |u_ref| with beta_i the largest
    # coefficient of d_i over the checks and rho that of u_ref (zero up to
    # rounding). The bound columns hold beta_i d_i; where their absolute sum is
    # at most the threshold (1 - rho * command limit, less a margin for
    # rounding) no check engages and the exact checks are skipped.
    ns, H, P = layout.ns, layout.history, layout.substeps
    m = w.shape[0]
    threshold = np.zeros((m, 2))
    for c, (ia, ir) in enumerate(((_FRONT_ANGLE, _FRONT_RATE), (_REAR_ANGLE, _REAR_RATE))):
        cols = [4 * j + 2 * c + t for j in range(P) for t in (0, 1)]
        g = exact[:, :, cols]  # (m, k, 2P)
        inputs = [ns + 2 * i + c for i in range(H + 1)]
        others = [i for i in inputs if i != inputs[reference]]
        ref = inputs[reference]
        # Coefficients of the deviations, and of u_ref: gain G_angle + sum_i G_i.
        coef = [g[:, ia], g[:, ir]] + [g[:, i] for i in others]
        rho = gain[:, c, None] * g[:, ia] + g[:, inputs].sum(axis=1)
        beta = [np.abs(x).max(axis=1) for x in coef]  # each (m,)
        base = layout.check + c * (2 + H)
        w[:, :, base : base + 2 + H] = 0.0
        w[:, ia, base] = beta[0]
        w[:, ref, base] = -beta[0] * gain[:, c]
        w[:, ir, base + 1] = beta[1]
        for d, i in enumerate(others, 2):
            w[:, i, base + d] = beta[d]
            w[:, ref, base + d] = -beta[d]
        rest = [i for i in range(layout.k) if i not in (ia, ir, *inputs)]
        exact_other = np.abs(g[:, rest]).max(axis=(1, 2)) if rest else np.zeros(m)
        threshold[:, c] = 1.0 - 1e-9 - np.abs(rho).max(axis=1) * command_limit[:, c]
        # (Checks that also see other states never come from the linear chain;
        # should they, the bound is not used.)
        threshold[exact_other > 0.0, c] = -np.inf
    return threshold


def _build_maps(
    pairs: Sequence[tuple[Vehicle, float]],
    config: ChainConfig,
    layout: _Layout,
    n_delay: int,
) -> list[_EnvMaps]:
    # The maps of many (vehicle, speed) pairs, computed together (one stacked
    # expm and lift); each pair's maps equal those of a batch of one.
    ns, k, r, P, H = layout.ns, layout.k, layout.r, layout.substeps, layout.history
    m = len(pairs)
    by_vehicle: dict[Vehicle, list[int]] = {}
    for i, (vehicle, _) in enumerate(pairs):
        by_vehicle.setdefault(vehicle, []).append(i)
    A = np.zeros((m, ns, ns))
    B = np.zeros((m, ns, 2))
    steer = np.zeros((3, m, 2))  # gain, rate limit, command limit
    for vehicle, rows in by_vehicle.items():
        speeds = np.array([pairs[i][1] for i in rows])
        A[rows], B[rows] = _chain_matrices_batch(vehicle, speeds, config)
        steer[:, rows] = np.array(_steer_arrays(vehicle))[:, None, :]
    speeds = np.array([s for _, s in pairs])
    maps = lift(A, B, config.plant_step, P, n_delay)
    sources = maps.sources
    gain, rate_limit, command_limit = steer
    w = np.zeros((m, k, r))
    w[:, :ns, :ns] = np.swapaxes(maps.phi_period, 1, 2)
    w[:, ns:k, :ns] = np.swapaxes(maps.gamma_period, 1, 2)
    for i in range(2 * H):  # the delay line moves one control step on
        w[:, ns + i, ns + 2 + i] = 1.0
    accel_state = A[:, 0].copy()
    accel_state[:, 1] += speeds
    accel_input = B[:, 0].copy()
    w[:, :, layout.accel] = np.matmul(w[:, :, :ns], accel_state[:, :, None])[:, :, 0]
    last = ns + 2 * sources[-1]
    for c in range(2):
        w[:, last + c, layout.accel] += accel_input[:, c]
        w[:, last + c, layout.last_input + c] = 1.0
    samples = exact = threshold = None
    if layout.checks:
        # Servo checks at every plant step, scaled so that |value| <= 1 means
        # "the rate limit is not engaged": angle increment / (R dt), rate / R.
        inv_rate = np.where(np.isfinite(rate_limit), 1.0 / rate_limit, 0.0)  # (m, 2)
        x_rows = np.swapaxes(maps.phi_samples, 2, 3)  # (m, P, ns, ns): x -> state j
        u_rows = np.swapaxes(maps.gamma_samples, 2, 3)  # (m, P, k - ns, ns)
        samples = np.zeros((m, P, k, ns))
        samples[:, 0, :ns, :ns] = np.eye(ns)
        samples[:, 1:, :ns] = x_rows[:, :-1]
        samples[:, 1:, ns:] = u_rows[:, :-1]
        exact = np.zeros((m, k, 4 * P))
        prev = samples[:, 0]
        for j in range(P):
            cur = np.concatenate([x_rows[:, j], u_rows[:, j]], axis=1)  # (m, k, ns)
            for c, (ia, ir) in enumerate(((_FRONT_ANGLE, _FRONT_RATE), (_REAR_ANGLE, _REAR_RATE))):
                col = 4 * j + 2 * c
                scale_angle = inv_rate[:, c, None] / config.plant_step
                exact[:, :, col] = (cur[:, :, ia] - prev[:, :, ia]) * scale_angle
                exact[:, :, col + 1] = cur[:, :, ir] * inv_rate[:, c, None]
            prev = cur
        threshold = _rate_bound(w, exact, gain, command_limit, layout, sources[0])
    step = np.concatenate(
        [np.swapaxes(maps.phi, 1, 2), np.swapaxes(maps.gamma, 1, 2)], axis=1
    )  # (m, ns + 2, ns)
    for arr in (w, step, accel_state, accel_input, steer, samples, exact, threshold):
        if arr is not None:
            arr.flags.writeable = False
    return [
        _EnvMaps(
            w=w[i],
            exact=exact[i] if exact is not None else None,
            threshold=threshold[i] if threshold is not None else None,
            samples=samples[i] if samples is not None else None,
            step=step[i],
            accel_state=accel_state[i],
            accel_input=accel_input[i],
            rate_limit=rate_limit[i],
            command_limit=command_limit[i],
            gain=gain[i],
        )
        for i in range(m)
    ]


def _env_maps(
    pairs: Sequence[tuple[Vehicle, float]], config: ChainConfig, layout: _Layout, n_delay: int
) -> list[_EnvMaps]:
    # Cached maps of each (vehicle, speed); the missing ones are built together.
    keys = [(v, s, config, layout, n_delay) for v, s in pairs]
    missing = [key for key in dict.fromkeys(keys) if key not in _MAPS]
    if missing:
        if len(_MAPS) + len(missing) > _CACHE_SIZE:
            _MAPS.clear()
        built = _build_maps([key[:2] for key in missing], config, layout, n_delay)
        _MAPS.update(zip(missing, built, strict=True))
    return [_MAPS[key] for key in keys]


class Plant:
    """Batched simulator of the IRS chassis and steer actuator chain.

    Parameters
    ----------
    vehicles : Vehicle or sequence of Vehicle
        One vehicle per env (a single vehicle gives a batch of one). All must
        have the same delay when ``config.delay`` is on.
    speeds : float or array_like, shape (n_envs,)
        Forward speed of each env [m/s].
    config : ChainConfig, optional
        Which parts of the chain to simulate. Default: the full chain.
    substeps : int, optional
        Plant steps per control step (10 gives the default 10 ms control
        period at the 1 ms plant step).

    Attributes
    ----------
    state : ndarray, shape (n_envs, n_states)
        ``[v, r, psi, y]`` then, with actuator dynamics, ``[delta_f,
        delta_f_rate, delta_r, delta_r_rate]`` (SI units). Each step makes a
        new array (an array read before a step keeps its values); assigning
        it replaces the state.
    command_history : ndarray, shape (n_envs, history, 2)
        The saturated commands of the last ``history`` control steps, most
        recent first: those still inside the delay [V]. Assignable.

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
    ) -> None:
        if isinstance(vehicles, Vehicle):
            vehicles = [vehicles]
        self.config = config if config is not None else ChainConfig()
        self.substeps = check_positive_int(substeps, "substeps")
        self.n_envs = len(vehicles)
        if self.n_envs < 1:
            raise ParameterError("vehicles must hold at least one Vehicle")
        for v in vehicles:
            if not isinstance(v, Vehicle):
                raise ParameterError(f"vehicles must hold Vehicle objects, got {v!r}")
            v.require_actuators(rear=False)
        delays = {v.delay for v in vehicles}
        if self.config.delay and len(delays) > 1:
            raise ParameterError(
                f"all vehicles of one Plant must share one delay, got {sorted(delays)} s"
            )
        self.delay_steps = (
            delay_steps(vehicles[0].delay, self.config.plant_step) if self.config.delay else 0
        )
        self.history = history_length(self.delay_steps, self.substeps)
        # Which stacked command feeds each plant step of a period.
        self._sources = tuple(substep_sources(self.delay_steps, self.substeps))
        self.n_states = 8 if self.config.actuator_dynamics else 4
        self._check_rows = self.config.rate_limit and self.config.actuator_dynamics
        self._layout = layout = _Layout(
            self.n_states, self.history, self.substeps, self._check_rows
        )
        n = self.n_envs
        self._rows = RowMaps(n, layout.k, layout.r)
        self._maps: list[_EnvMaps | None] = [None] * n
        self._accel_state = np.zeros((n, self.n_states))
        self._accel_input = np.zeros((n, 2))
        self._rate_limit = np.zeros((n, 2))
        self._command_limit = np.zeros((n, 2))
        self._neg_command_limit = np.zeros((n, 2))
        # The rate clamp's bounds on the servo columns (front angle change,
        # front rate, rear angle change, rear rate) [rad], [rad/s].
        self._clamp_high = np.zeros((n, 4))
        self._clamp_low = np.zeros((n, 4))
        self._gain = np.zeros((n, 2))
        self._threshold = np.zeros((n, 2))
        per = layout.n_checks // 2
        self._bound_sum = np.zeros((layout.n_checks, 2))
        self._bound_sum[:per, 0] = 1.0
        self._bound_sum[per:, 1] = 1.0
        # Nonlinear tire path (config.tire_model != "linear"): RK4 per plant step.
        self._nonlinear = self.config.tire_model != "linear"
        self._tire_params = np.zeros((n, len(tires.CHASSIS_PARAMETERS)))
        self._servo_a = np.zeros((n, 4, 4))
        self._servo_b = np.zeros((n, 4, 2))
        self._vehicles: list[Vehicle] = list(vehicles)
        self._speeds = np.full(n, np.nan)
        # Envs whose lateral acceleration column is out of date (maps changed).
        self._accel_stale = np.zeros(n, bool)
        self._any_stale = False
        self._use_extra_columns(0)
        self._set_out(np.zeros((self._rows.rows, layout.r)))
        self.set_speeds(np.broadcast_to(np.asarray(speeds, dtype=float), (n,)))

    # ------------------------------------------------------------ buffers
    def _set_out(self, out: NDArray[np.float64]) -> None:
        # The latest output rows: they hold the state, the delay line and the
        # readouts, and are the next step's input rows (columns: _Layout; an
        # env core that advances the plant inside a wider joint map moves the
        # readouts right by _use_extra_columns).
        self._out = out

    def _use_extra_columns(self, offset: int) -> None:
        # Readout columns (a_y, last input, checks) `offset` columns right of
        # the plant's own layout (see irs_gym.envs.core).
        lay = self._layout
        self._accel_col = lay.accel + offset
        self._last_col = lay.last_input + offset
        self._check_col = lay.check + offset

    def _detach(self) -> None:
        # Back to the plant's own columns after an env core advanced it inside
        # its joint map (the plant is then stepped on its own).
        lay = self._layout
        out = np.zeros((self._rows.rows, lay.r))
        out[:, : lay.k] = self._out[:, : lay.k]
        out[:, lay.accel : lay.check] = self._out[:, self._accel_col : self._check_col]
        self._use_extra_columns(0)
        self._set_out(out)

    @property
    def state(self) -> NDArray[np.float64]:
        """Chain state of each env, shape (n_envs, n_states) (see the class docs)."""
        return self._out[: self.n_envs, : self.n_states]

    @state.setter
    def state(self, value: ArrayLike) -> None:
        out = np.array(self._out)
        out[: self.n_envs, : self.n_states] = value
        self._set_out(out)
        self._accel_stale[:] = True
        self._any_stale = True

    @property
    def command_history(self) -> NDArray[np.float64]:
        """Saturated commands still inside the delay, shape (n_envs, history, 2) [V]."""
        n, lay = self.n_envs, self._layout
        return self._out[:n, lay.ns + 2 : lay.k].reshape(n, self.history, 2)

    @command_history.setter
    def command_history(self, value: ArrayLike) -> None:
        out = np.array(self._out)
        lay = self._layout
        out[: self.n_envs, lay.ns + 2 : lay.k] = np.reshape(value, (self.n_envs, -1))
        self._set_out(out)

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
            New parameters; must have the plant's delay when the delay is on.
        """
        self.set_vehicles([index], [vehicle])

    def set_vehicles(self, indices: Sequence[int], vehicles: Sequence[Vehicle]) -> None:
        """Give several envs other vehicle parameters at once (maps built together).

        Parameters
        ----------
        indices : sequence of int
            Env indices.
        vehicles : sequence of Vehicle
            New parameters, one per index; each must have the plant's delay
            when the delay is on.
        """
        for vehicle in vehicles:
            if not isinstance(vehicle, Vehicle):
                raise ParameterError(f"vehicle must be a Vehicle, got {vehicle!r}")
            vehicle.require_actuators(rear=False)
            if self.config.delay and (
                delay_steps(vehicle.delay, self.config.plant_step) != self.delay_steps
            ):
                raise ParameterError(
                    f"vehicle.delay must stay {self.delay_steps * self.config.plant_step} s "
                    f"in this Plant, got {vehicle.delay}"
                )
        for i, vehicle in zip(indices, vehicles, strict=True):
            self._vehicles[int(i)] = vehicle
        self._load([int(i) for i in indices])

    def set_speeds(self, speeds: ArrayLike, mask: ArrayLike | None = None) -> None:
        """Set the forward speed of every env, or of the envs in ``mask``.

        Parameters
        ----------
        speeds : float or array_like, shape (n_envs,)
            New speeds [m/s], > 0. Envs whose speed is unchanged keep their maps.
        mask : array_like of bool, shape (n_envs,), optional
            Only these envs change.
        """
        new = np.broadcast_to(np.asarray(speeds, dtype=float), (self.n_envs,))
        if not np.all(np.isfinite(new) & (new > 0)):
            raise ParameterError(f"speed must be a finite number > 0 [m/s], got {new}")
        changed = new != self._speeds
        if mask is not None:
            changed &= np.asarray(mask, bool)
        if changed.any():
            self._speeds[changed] = new[changed]
            self._load(np.flatnonzero(changed).tolist())

    def _load(self, indices: list[int]) -> None:
        # Maps of the listed envs from their vehicle and speed.
        if not indices:
            return
        pairs = [(self._vehicles[i], float(self._speeds[i])) for i in indices]
        all_maps = _env_maps(pairs, self.config, self._layout, self.delay_steps)
        for i, maps in zip(indices, all_maps, strict=True):
            self._maps[i] = maps
            self._rows.set(i, maps.w)
        idx = np.array(indices)
        self._accel_state[idx] = [m.accel_state for m in all_maps]
        self._accel_input[idx] = [m.accel_input for m in all_maps]
        self._rate_limit[idx] = [m.rate_limit for m in all_maps]
        self._command_limit[idx] = [m.command_limit for m in all_maps]
        self._neg_command_limit[idx] = -self._command_limit[idx]
        self._clamp_high[idx, 0::2] = self._rate_limit[idx] * self.config.plant_step
        self._clamp_high[idx, 1::2] = self._rate_limit[idx]
        self._clamp_low[idx] = -self._clamp_high[idx]
        self._gain[idx] = [m.gain for m in all_maps]
        if self._check_rows:
            self._threshold[idx] = [m.threshold for m in all_maps]
            self._quick_threshold = self._threshold.min() / (2 + self.history)
        self._accel_stale[idx] = True
        self._any_stale = True
        if self._nonlinear:
            for i, (vehicle, speed) in zip(indices, pairs, strict=True):
                chain = tires.nonlinear_chain(vehicle, speed)
                self._tire_params[i] = chain.params
                self._servo_a[i] = chain.servo_a
                self._servo_b[i] = chain.servo_b

    def reset(self, mask: ArrayLike | None = None) -> None:
        """Put the envs in ``mask`` (default all) at rest: zero state, empty delay line.

        Parameters
        ----------
        mask : array_like of bool, shape (n_envs,), optional
            Which envs to reset.
        """
        sel = slice(None) if mask is None else np.asarray(mask, bool)
        rows = self._out[: self.n_envs]
        rows[sel, : self._layout.k] = 0.0
        rows[sel, self._accel_col : self._check_col] = 0.0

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
        cmd = np.asarray(commands, dtype=float).reshape(self.n_envs, 2)
        if not np.isfinite(cmd).all():
            raise ParameterError(f"commands must be finite [V], got {cmd}")
        saturated, rate_limited = self._advance(cmd)
        return PlantStepFlags(saturated=saturated, rate_limited=rate_limited)

    def _advance(self, cmd: NDArray[np.float64]) -> tuple[NDArray[np.bool_], NDArray[np.float64]]:
        # One control period from finite commands (n_envs, 2): the step itself,
        # for callers that have validated the commands (the envs).
        lay = self._layout
        if self._accel_col != lay.accel:
            self._detach()
        z = self._out[:, : lay.k]
        slot = self._out[: self.n_envs, lay.ns : lay.ns + 2]
        if self.config.saturation:
            np.maximum(cmd, self._neg_command_limit, out=slot)
            np.minimum(slot, self._command_limit, out=slot)
            saturated = slot != cmd
        else:
            slot[...] = cmd
            saturated = np.zeros((self.n_envs, 2), bool)
        if self._nonlinear:
            out, rate_limited = self._step_nonlinear(z)
        else:
            out = self._rows.apply(z)
            rate_limited, _ = self._rate_checks(z, out)
        self._set_out(out)
        if self._any_stale:
            self._accel_stale[:] = False
            self._any_stale = False
        return saturated, rate_limited

    def _rate_checks(
        self, z: NDArray[np.float64], out: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.intp] | None]:
        # Envs whose rate limit engages are redone from the first plant step
        # that engages (in out); returns the rate-limited fractions and those
        # envs (None: none). The bound columns (see _rate_bound) pick the envs
        # whose exact servo checks are computed.
        n = self.n_envs
        rate_limited = np.zeros((n, 2))
        if not self._check_rows:
            return rate_limited, None
        deviations = np.abs(out[:, self._check_col : self._check_col + self._layout.n_checks])
        # (Quick pass first: no deviation above the lowest threshold over 2 + H
        # means no bound above its threshold.)
        if np.maximum.reduce(deviations, axis=None) <= self._quick_threshold:
            return rate_limited, None
        excess = np.matmul(deviations, self._bound_sum)[:n] - self._threshold
        # (Each env's larger excess, front or rear: reductions along short rows are slow.)
        worst = np.maximum(excess[:, 0], excess[:, 1])
        candidates = np.flatnonzero(worst > 0.0)
        if not candidates.size:
            return rate_limited, None
        zc = z[candidates]
        engaged = np.abs(self._exact_checks(candidates, zc)) > 1.0
        hit = np.flatnonzero(engaged.any(axis=1))
        if not hit.size:
            return rate_limited, None
        idx = candidates[hit]
        self._step_clamped(idx, zc[hit], engaged[hit], out, rate_limited)
        return rate_limited, idx

    def _exact_checks(self, idx: NDArray[np.intp], z: NDArray[np.float64]) -> NDArray[np.float64]:
        # The scaled servo checks of the envs in idx from their input rows, by
        # two-row-or-more gemm as in irs_gym.dynamics.batched.
        m, k = z.shape
        n_exact = self._layout.n_exact
        shared = self._rows.shared
        # (An odd count gets a zero row: gemm is exact on even row counts.)
        even = m + m % 2
        if shared is not None and shared_product_is_exact(even, k, n_exact):
            exact = self._maps[0].exact  # type: ignore[union-attr]
            rows = z if even == m else np.concatenate([z, np.zeros((1, k))])
            return np.matmul(rows, exact)[:m]
        pairs = np.zeros((m, 2, k))
        pairs[:, 0] = z
        stack = np.stack([self._maps[i].exact for i in idx.tolist()])  # type: ignore[union-attr]
        return np.matmul(pairs, stack)[:, 0]

    def _step_clamped(
        self,
        idx: NDArray[np.intp],
        z: NDArray[np.float64],
        engaged: NDArray[np.bool_],
        out: NDArray[np.float64],
        rate_limited: NDArray[np.float64],
    ) -> None:
        # Plant step by plant step with the rate clamp, for the envs in idx,
        # from the first plant step where a check engages (before it the
        # lifted map is exact). Writes their state and a_y into out and their
        # rate-limited fractions into rate_limited.
        m, ns, P = len(idx), self.n_states, self.substeps
        # Each env's first engaging plant step (4 checks per plant step); the
        # envs in that order, so that those already stepping at plant step j
        # are the leading ones and every call below works on a leading block.
        starts = (np.argmax(engaged, axis=1) // 4).tolist()
        ordered = sorted(starts)
        if starts != ordered:
            order = sorted(range(m), key=starts.__getitem__)
            idx, z, starts = idx[order], z[order], ordered
        shared = self._rows.shared is not None
        if shared:
            # (One car: one rate limit, broadcast over the envs.)
            samples = self._maps[0].samples[starts]  # type: ignore[index, union-attr]
            step = self._maps[0].step  # type: ignore[union-attr]
            high, low = self._clamp_high[:1], self._clamp_low[:1]
        else:
            maps = [self._maps[i] for i in idx.tolist()]
            samples = np.stack([mp.samples[j] for mp, j in zip(maps, starts, strict=True)])  # type: ignore[index, union-attr]
            step = np.stack([mp.step for mp in maps])  # type: ignore[union-attr]
            high, low = self._clamp_high[idx], self._clamp_low[idx]
        # The state where each env's clamp first engages (per-env products);
        # y = [x, the plant step's command].
        y = np.empty((m, ns + 2))
        y[:, :ns] = np.matmul(z[:, None, :], samples)[:, 0]
        x = y[:, :ns]
        count = self._clamp_arrays(y, z, step, starts, high, low)
        rate_limited[idx] = count / P
        out[idx, :ns] = x
        out[idx, self._accel_col] = self._accel(
            idx, x, out[idx, self._last_col : self._last_col + 2]
        )

    def _clamp_arrays(
        self,
        y: NDArray[np.float64],
        z: NDArray[np.float64],
        step: NDArray[np.float64],
        starts: list[int],
        high: NDArray[np.float64],
        low: NDArray[np.float64],
    ) -> NDArray[np.intp]:
        # The clamped plant steps of _step_clamped on arrays: y (m, ns + 2)
        # holds each env's state at its first engaging plant step (starts,
        # ascending) and is advanced to the period's end in place; high and low
        # (m or 1, 4) are the clamp's bounds; returns the plant steps in which
        # each servo's clamp engaged (m, 2).
        #
        # Both servos at once, on the servo columns (front angle, front rate,
        # rear angle, rear rate): clamp_rate as one clip of [angle change,
        # rate] to [low, high] = +-[rate_limit * plant_step, rate_limit] (a
        # rate's "before" is 0: its change is the rate itself); where the clip
        # engages, the angle is the angle before plus the clipped change and
        # the rate the clipped rate (0 + a nonzero limit).
        m, ns, P = len(starts), self.n_states, self.substeps
        servo = slice(_FRONT_ANGLE, _REAR_RATE + 1)
        x = y[:, :ns]
        before = np.zeros((m, 4))
        before[:, 0::2] = x[:, _ANGLES]
        change = np.empty((m, 4))
        clipped = np.empty((m, 4))
        nxt = np.empty((m, 1, ns))  # the next state, before the clamp
        start = starts[0]
        engaged_at = np.zeros((P - start, m, 4), bool)  # per plant step from start
        src = s = -1
        for j in range(start, P):
            if self._sources[j] != src:
                src = self._sources[j]
                y[:, ns:] = z[:, ns + 2 * src : ns + 2 * src + 2]
            if s < m and (s < 0 or starts[s] <= j):
                # More envs reach their first engaging step: the leading block grows.
                s = bisect.bisect_right(starts, j)
                rows_s, nxt_s, x_s, new_s = y[:s, None, :], nxt[:s], x[:s], nxt[:s, 0]
                step_s = step if step.ndim == 2 else step[:s]
                after, before_s = nxt[:s, 0, servo], before[:s]
                before_angles, after_angles = before[:s, 0::2], nxt[:s, 0, _ANGLES]
                change_s, clipped_s = change[:s], clipped[:s]
                low_s, high_s = low[:s], high[:s]
            engaged_now = engaged_at[j - start, :s]
            np.matmul(rows_s, step_s, out=nxt_s)
            np.subtract(after, before_s, out=change_s)
            np.maximum(change_s, low_s, out=clipped_s)
            np.minimum(clipped_s, high_s, out=clipped_s)
            np.not_equal(clipped_s, change_s, out=engaged_now)
            np.add(before_s, clipped_s, out=clipped_s)
            np.copyto(after, clipped_s, where=engaged_now)
            np.copyto(x_s, new_s)
            np.copyto(before_angles, after_angles)
        # Plant steps in which a servo's clip engaged (angle or rate).
        return (engaged_at[:, :, 0::2] | engaged_at[:, :, 1::2]).sum(axis=0)

    def _accel(self, idx: NDArray[np.intp] | slice, x: NDArray, last_input: NDArray) -> NDArray:
        # Lateral acceleration a_y = v' + U r of the listed envs from their
        # state and last plant step's input (per-env sums of products).
        return (self._accel_state[idx] * x).sum(axis=1) + (self._accel_input[idx] * last_input).sum(
            axis=1
        )

    def _step_nonlinear(
        self, z: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        # The whole period plant step by plant step: RK4 of the nonlinear chassis
        # with the servos, then the rate clamp (irs_gym.dynamics.tires).
        n, ns, lay = self.n_envs, self.n_states, self._layout
        zn = z[:n]
        new_state, rate_limited = self._nonlinear_period(zn)
        out = np.zeros((self._rows.rows, lay.r))
        out[:n, :ns] = new_state
        out[:n, ns + 2 : lay.k] = zn[:, ns : lay.k - 2]
        last = ns + 2 * self._sources[-1]
        out[:n, lay.last_input : lay.last_input + 2] = zn[:, last : last + 2]
        return out, rate_limited

    def _nonlinear_period(
        self, z: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        # The state at the period's end from the input rows (n_envs, k), and
        # the rate-limited fractions, with the nonlinear tires.
        n, ns = self.n_envs, self.n_states
        servo = self.config.actuator_dynamics
        zn = z[:n]
        return tires.simulate_period(
            zn[:, :ns],
            zn[:, ns:].reshape(n, self.history + 1, 2),
            self.delay_steps,
            self.substeps,
            self.config.plant_step,
            self._tire_params,
            self._gain,
            self.config.tire_model,
            self.config.tire_shape,
            self._servo_a if servo else None,
            self._servo_b if servo else None,
            self._rate_limit if self._check_rows else None,
        )

    # --------------------------------------------------------------- readouts
    @property
    def last_input(self) -> NDArray[np.float64]:
        """Commands applied in the last plant step of the last period [V], shape (n_envs, 2)."""
        return self._out[: self.n_envs, self._last_col : self._last_col + 2]

    @property
    def lateral_velocity(self) -> NDArray[np.float64]:
        """Lateral velocity v in the body frame [m/s], shape (n_envs,)."""
        return self.state[:, 0].copy()

    @property
    def yaw_rate(self) -> NDArray[np.float64]:
        """Yaw rate r [rad/s], positive to the left, shape (n_envs,)."""
        return self.state[:, 1].copy()

    @property
    def yaw_angle(self) -> NDArray[np.float64]:
        """Yaw angle psi [rad], shape (n_envs,)."""
        return self.state[:, 2].copy()

    @property
    def lateral_position(self) -> NDArray[np.float64]:
        """Lateral position y in the road frame [m], shape (n_envs,)."""
        return self.state[:, 3].copy()

    @property
    def steer_angles(self) -> NDArray[np.float64]:
        """Front and rear steer angles [rad], shape (n_envs, 2)."""
        if self.config.actuator_dynamics:
            return self.state[:, _ANGLES].copy()
        return self.last_input * self._gain

    @property
    def steer_rates(self) -> NDArray[np.float64]:
        """Front and rear steer angle rates [rad/s], shape (n_envs, 2).

        Zero with ideal (instantaneous) steer, whose rate is not defined.
        """
        if self.config.actuator_dynamics:
            return self.state[:, _RATES].copy()
        return np.zeros((self.n_envs, 2))

    @property
    def lateral_acceleration(self) -> NDArray[np.float64]:
        """Lateral acceleration ``a_y = v' + U r`` at the end of the step [m/s^2]."""
        if self._nonlinear:
            return tires.lateral_acceleration(
                self.state,
                self.steer_angles,
                self._tire_params,
                self.config.tire_model,
                self.config.tire_shape,
            )
        accel = self._out[: self.n_envs, self._accel_col].copy()
        if self._any_stale:
            idx = np.flatnonzero(self._accel_stale)
            accel[idx] = self._accel(idx, self.state[idx], self.last_input[idx])
        return accel
