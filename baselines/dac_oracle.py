"""The oracle bound ``"dac_oracle"``: the paper's DAC designed on each episode's true car.

No controller on the testbed knows the car it drives; this one does. At every
episode start it reads the env's ``"privileged"`` entry (the as-built car and
the speed as factors of the nominal, :mod:`irs_gym.envs.privileged`), rebuilds
that car (:func:`~irs_gym.envs.privileged.car_from_factors`) and designs the
paper's DAC (:mod:`baselines.dac_design`, the ``"rst"`` form of ``"dac"``) on it
at the episode's speed: the rear and front paths (servos, delay) are the true
car's, the reference model it follows is the env's, the nominal car's response
at that speed (raised damping and DC gain; the reference's delay factor is the
true car's delay, which no controller can remove). It is the bound a learner
that identifies its car could approach, and the report shows it as kind
``oracle``, never as a classical contender.

It needs an env built with ``privileged=True`` and takes that env's ``Dict``
observation; on the nominal car at its design speed it is ``"dac"`` to the bit.
Designs are cached by (car factors, speed, design settings) for the process,
so the cars of an evaluation grid are designed once each. Should a car admit
no design (an infeasible or unstable one), that episode runs the nominal
design and ``DACOraclePolicy.fallbacks`` counts it (a warning says so).
A treadmill speed profile that changes the speed within an episode is not
followed: the design is made at the episode's first speed.

It designs for an env whenever that env's state is at rest (``state=None``,
or ``episode_start`` true), from the observation of that call: pass
``episode_start`` with the first observation of every episode, SB3's
convention (a vector env with same-step autoreset, or the evaluation
rollouts, which run one episode per env).
"""

from __future__ import annotations

import dataclasses
import functools
import warnings
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baselines.dac_design import DACDesign, design_from_model, vehicle_model
from baselines.errors import InfeasibleDesignError
from baselines.policy import Policy, PolicyContext, PolicyState, register_policy
from irs_gym.envs.privileged import (
    OBSERVATION_KEY,
    PRIVILEGED_FIELDS,
    PRIVILEGED_KEY,
    car_from_factors,
)
from irs_gym.validation import ParameterError, check_positive

__all__ = ["DACOraclePolicy", "make_dac_oracle", "oracle_design"]

Array = NDArray[np.float64]

SPEED_DECIMALS = 6
"""Speeds are rounded to 1e-6 m/s before a design (the float32 factor's rounding)."""

_CARS = len(PRIVILEGED_FIELDS) - 1


@functools.lru_cache(maxsize=4096)
def oracle_design(
    context: PolicyContext,
    factors: tuple[float, ...],
    speed: float,
    observer_bandwidth: float | None = None,
) -> DACDesign:
    """Design the paper's DAC on the car of some factors, following the env's reference model.

    Parameters
    ----------
    context : PolicyContext
        The env's configuration (nominal car, reference, chain, period).
    factors : tuple of float
        The car's 14 factors (:data:`~irs_gym.envs.privileged.PRIVILEGED_FIELDS`
        without the speed).
    speed : float
        The episode's speed [m/s].
    observer_bandwidth : float, optional
        ``w0`` of the observer ``(s + w0)^k`` [rad/s]; default ``"dac"``'s.

    Returns
    -------
    DACDesign
        The design (cached per argument tuple).
    """
    car = car_from_factors(context.vehicle, factors, context.chain.plant_step)
    actuator = context.chain.actuator_dynamics
    delay = context.chain.delay
    model = vehicle_model(car, speed, context.reference, actuator=actuator, delay=delay)
    if car is not context.vehicle:
        nominal = vehicle_model(
            context.vehicle, speed, context.reference, actuator=actuator, delay=delay
        )
        model = dataclasses.replace(model, reference=nominal.reference)
    return design_from_model(
        model,
        context.control_period,
        observer_bandwidth=observer_bandwidth,
        plant_step=context.chain.plant_step,
    )


class DACOraclePolicy(Policy):
    """The DAC designed on each episode's true car (see :mod:`baselines.dac_oracle`).

    Parameters
    ----------
    context : PolicyContext
        The env's configuration; ``context.privileged`` must be true.
    observer_bandwidth : float, optional
        Observer ``w0`` of every design [rad/s]; default ``"dac"``'s.

    Attributes
    ----------
    designs : list of DACDesign
        The designs this policy's episodes have used; the state's ``"design"``
        entry indexes it.
    fallbacks : int
        Episodes whose car admitted no design (they ran the nominal one).

    Notes
    -----
    ``predict`` takes the env's ``Dict`` observation (``"observation"`` and
    ``"privileged"``, one env or a batch). The state holds, per env, the
    index of its design (-1 at rest: the next call designs) and the design's
    filter state (zero-padded to ``width``).
    """

    name = "dac_oracle"

    def __init__(self, context: PolicyContext, observer_bandwidth: float | None = None) -> None:
        super().__init__(context)
        if not context.privileged:
            raise ParameterError(
                "dac_oracle reads the true car: build its env with privileged=True "
                "(gymnasium.make(id, privileged=True, ...))"
            )
        self.observer_bandwidth = (
            None
            if observer_bandwidth is None
            else check_positive(observer_bandwidth, "observer_bandwidth", "rad/s")
        )
        self.nominal = self._design(np.ones(_CARS), self.context.vehicle.design_speed)
        self.designs: list[DACDesign] = []
        self._index: dict[tuple[tuple[float, ...], float], int] = {}
        self.width = 2 * self.nominal.rst_controller.n_states
        self.fallbacks = 0

    def _design(self, factors: ArrayLike, speed: float) -> DACDesign:
        key = tuple(float(f) for f in np.asarray(factors, dtype=np.float64))
        return oracle_design(self.context, key, round(float(speed), SPEED_DECIMALS),
                             self.observer_bandwidth)  # fmt: skip

    def design_for(self, privileged: ArrayLike) -> int:
        """Return the index in ``designs`` of the design for one ``"privileged"`` row.

        Parameters
        ----------
        privileged : array_like, shape (15,)
            The factors (car, then speed).

        Returns
        -------
        int
            Index into ``designs`` (designed on first use).
        """
        row = np.asarray(privileged, dtype=np.float64)
        factors = tuple(row[:_CARS].tolist())
        speed = round(float(row[_CARS]) * self.context.vehicle.design_speed, SPEED_DECIMALS)
        key = (factors, speed)
        if key not in self._index:
            try:
                design = self._design(factors, speed)
            except (InfeasibleDesignError, ParameterError) as err:
                warnings.warn(
                    f"dac_oracle: no DAC design on the car {factors} at {speed} m/s ({err}); "
                    "the episode runs the nominal design",
                    RuntimeWarning,
                    stacklevel=3,
                )
                self.fallbacks += 1
                design = self.nominal
            if design.rst_controller.n_states > self.width:
                raise ParameterError(
                    f"dac_oracle: a design with {design.rst_controller.n_states} states exceeds "
                    f"the state width {self.width}"
                )
            self._index[key] = len(self.designs)
            self.designs.append(design)
        return self._index[key]

    def _initial_state(self, n_envs: int) -> PolicyState:
        return {"controller": np.zeros((n_envs, self.width)), "design": np.full(n_envs, -1.0)}

    def check_privileged(self, observation: Any) -> tuple[Any, NDArray[np.float64]]:
        """Split a ``Dict`` observation into the usual observation and the privileged rows.

        Parameters
        ----------
        observation : dict
            ``{"observation": ..., "privileged": ...}`` of one env or a batch.

        Returns
        -------
        observation : array_like
            The usual observation (checked by :meth:`predict`).
        privileged : ndarray, shape (n_envs, 15)
            The factors, finite and positive.
        """
        if not isinstance(observation, dict) or set(observation) != {
            OBSERVATION_KEY,
            PRIVILEGED_KEY,
        }:
            raise ParameterError(
                f"{self.name}: observation must be the Dict of an env built with "
                f"privileged=True ({{{OBSERVATION_KEY!r}, {PRIVILEGED_KEY!r}}}), got "
                f"{type(observation).__name__}"
                + (f" with keys {sorted(observation)}" if isinstance(observation, dict) else "")
            )
        try:
            privileged = np.asarray(observation[PRIVILEGED_KEY], dtype=np.float64)
        except (TypeError, ValueError):
            raise ParameterError(
                f"{self.name}: observation[{PRIVILEGED_KEY!r}] must be an array of factors"
            ) from None
        size = len(PRIVILEGED_FIELDS)
        if privileged.ndim not in (1, 2) or privileged.shape[-1] != size:
            raise ParameterError(
                f"{self.name}: observation[{PRIVILEGED_KEY!r}] must have shape ({size},) or "
                f"(n_envs, {size}), got {privileged.shape}"
            )
        if not (np.isfinite(privileged).all() and (privileged > 0).all()):
            raise ParameterError(
                f"{self.name}: observation[{PRIVILEGED_KEY!r}] must hold finite factors > 0"
            )
        return observation[OBSERVATION_KEY], privileged.reshape(-1, size)

    def predict(
        self,
        observation: Any,
        state: PolicyState | None = None,
        episode_start: ArrayLike | None = None,
        deterministic: bool = True,
    ) -> tuple[NDArray[np.float32], PolicyState | None]:
        """Rear-steer action for a ``Dict`` observation (see :meth:`Policy.predict`).

        Parameters
        ----------
        observation : dict
            ``"observation"`` ``(obs_dim,)`` or ``(n_envs, obs_dim)`` and
            ``"privileged"`` ``(15,)`` or ``(n_envs, 15)``.
        state, episode_start, deterministic
            As :meth:`Policy.predict`.

        Returns
        -------
        action : ndarray of float32, shape (1,) or (n_envs, 1)
            Rear command / command limit, clipped to ``[-1, 1]``.
        state : dict
            The new state.
        """
        obs, privileged = self.check_privileged(observation)
        self._privileged = privileged
        try:
            return super().predict(obs, state, episode_start, deterministic)
        finally:
            del self._privileged

    def _act(self, obs: Array, state: PolicyState | None) -> tuple[Array, PolicyState]:
        assert state is not None
        privileged = self._privileged
        n = obs.shape[0]
        if privileged.shape[0] != n:
            raise ParameterError(
                f"{self.name}: {privileged.shape[0]} privileged rows for {n} observations"
            )
        index = state["design"].astype(np.int64)
        for i in np.flatnonzero(index < 0):
            index[i] = self.design_for(privileged[i])
        w = np.stack([self.read(obs, "front_cmd"), self.read(obs, "yaw_rate")], axis=1)
        x = state["controller"]
        u = np.zeros(n)
        x_next = np.zeros_like(x)
        for j in np.unique(index).tolist():
            rows = np.flatnonzero(index == j)
            rst = self.designs[j].rst_controller
            k = rst.n_states
            out, x_next[rows, :k] = rst.step(x[rows, :k], w[rows])
            u[rows] = out[:, 0]
        return u, {"controller": x_next, "design": index.astype(np.float64)}


def make_dac_oracle(
    context: PolicyContext, *, observer_bandwidth: float | None = None
) -> DACOraclePolicy:
    """Build ``"dac_oracle"``: the paper's DAC designed on each episode's true car and speed.

    Parameters
    ----------
    context : PolicyContext
        The env's configuration (an env built with ``privileged=True``).
    observer_bandwidth : float, optional
        Observer ``w0`` of every design [rad/s]; default ``"dac"``'s (20.4).

    Returns
    -------
    DACOraclePolicy
        The policy.
    """
    return DACOraclePolicy(context, observer_bandwidth)


register_policy(
    "dac_oracle",
    make_dac_oracle,
    "oracle bound: the paper's DAC designed at every reset on the episode's true car and "
    "speed (reads the privileged entry; needs privileged=True)",
    kind="oracle",
)
