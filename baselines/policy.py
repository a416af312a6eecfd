"""The policy interface every scripted controller implements, and the registry.

A policy has the shape of a Stable-Baselines3 model::

    action, state = policy.predict(obs, state=None, episode_start=None, deterministic=True)

``obs`` is one observation ``(obs_dim,)`` or a batch ``(n_envs, obs_dim)`` laid
out as :class:`~irs_gym.observation.ObservationLayout` says. Every policy
checks it once, in :meth:`Policy.predict`: anything but a finite real array of
that shape is refused with a :class:`~irs_gym.validation.ParameterError` that
says what is wrong. Entries beyond ``+-OBSERVATION_LIMIT`` (1e150, far outside
every observation space, where any law's action has long saturated) are clipped
to it before a law acts, so that the products of a linear law cannot overflow:
the classic laws give a finite action for any finite observation
(:mod:`baselines.classic`). ``action`` is ``float32`` of shape ``(1,)`` or
``(n_envs, 1)``: the rear command divided by the rear actuator's command limit,
clipped to ``[-1, 1]`` (as SB3 clips to a ``Box``). ``state`` holds the filter
states of a dynamic controller, one row per env: pass back what the last call
returned; ``None`` starts every env at rest, and ``episode_start``
(``(n_envs,)`` bool, SB3's convention: the observation is the first of a new
episode) resets those envs first. Stateless policies return ``state=None``.
``predict`` never changes the arrays it is given.

Policies read only the documented observation. At construction a policy may
read the env's configuration through a :class:`PolicyContext` (nominal
vehicle, speed, control period, reference settings, layout), which
:func:`make_policy` builds from the env.
"""

from __future__ import annotations

import inspect
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baselines.inputs import check_observation, speed_or_range
from irs_gym.dynamics.chain import ChainConfig
from irs_gym.dynamics.reference import ReferenceConfig
from irs_gym.observation import ObservationLayout
from irs_gym.validation import (
    ParameterError,
    check_no_unknown_keys,
    check_positive,
)
from irs_gym.vehicles import Vehicle

__all__ = [
    "OBSERVATION_LIMIT",
    "POLICY_KINDS",
    "Policy",
    "PolicyContext",
    "PolicyState",
    "list_policies",
    "make_policy",
    "policy_kind",
    "register_policy",
]

OBSERVATION_LIMIT = 1e150
"""Magnitude observation entries are clipped to before a law acts [entry's unit].

Far beyond any observation space (yaw rates are bounded by 50 rad/s, speeds by
100 m/s), and far enough below the float64 overflow (1.8e308) that a gain
times an entry, or a sum of such products, stays finite.
"""

PolicyState = dict[str, NDArray[np.float64]]
"""Filter states of a dynamic policy: name -> array with a leading env axis."""


@dataclass(frozen=True)
class PolicyContext:
    """What a scripted policy may know about its env when it is built.

    Parameters
    ----------
    vehicle : Vehicle
        The nominal car (design model).
    speed : float or (float, float)
        The env's forward speed [m/s], or the range it is drawn from, in
        (0, 100] (:func:`~baselines.inputs.speed_or_range`).
    control_period : float
        Time between actions [s].
    reference : ReferenceConfig
        The env's reference-model settings.
    chain : ChainConfig
        The env's steer-chain settings (plant step; whether the servos and
        the delay are simulated).
    layout : ObservationLayout
        The observation layout.
    privileged : bool, optional
        The env observes a ``Dict`` with the true car's factors
        (``privileged=True``, :mod:`irs_gym.envs.privileged`): only an
        ``oracle`` policy reads them. Default False.
    """

    vehicle: Vehicle
    speed: float | tuple[float, float]
    control_period: float
    reference: ReferenceConfig
    chain: ChainConfig
    layout: ObservationLayout
    privileged: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.vehicle, Vehicle):
            raise ParameterError(f"vehicle must be a Vehicle, got {self.vehicle!r}")
        self.vehicle.require_actuators(rear=True)
        for name, cls in (
            ("reference", ReferenceConfig),
            ("chain", ChainConfig),
            ("layout", ObservationLayout),
        ):
            if not isinstance(getattr(self, name), cls):
                value = getattr(self, name)
                raise ParameterError(f"{name} must be a {cls.__name__}, got {value!r}")
        object.__setattr__(
            self, "control_period", check_positive(self.control_period, "control_period", "s")
        )
        object.__setattr__(self, "speed", speed_or_range(self.speed))

    @property
    def speed_range(self) -> tuple[float, float]:
        """Lowest and highest env speed [m/s]."""
        if isinstance(self.speed, tuple):
            return (float(self.speed[0]), float(self.speed[1]))
        return (float(self.speed), float(self.speed))

    @property
    def rear_command_limit(self) -> float:
        """Rear command per unit action [V] (the nominal rear actuator's command limit)."""
        rear = self.vehicle.rear_steer
        assert rear is not None  # validated in __post_init__
        return rear.command_limit

    @classmethod
    def from_env(cls, env: object) -> PolicyContext:
        """Read the context from an IRS env, a vector env, or a wrapper around one.

        Parameters
        ----------
        env : object
            Anything with ``config`` (a ``YawTrackingConfig``) and
            ``observation_layout``, directly or on ``env.unwrapped``; a vector
            env whose ``get_attr`` reads them off its envs (Gymnasium's
            ``SyncVectorEnv``/``AsyncVectorEnv``, SB3's ``DummyVecEnv``/
            ``SubprocVecEnv``), all of one configuration; or a
            :class:`PolicyContext` (returned as is).

        Returns
        -------
        PolicyContext
            The context.
        """
        if isinstance(env, PolicyContext):
            return env
        for candidate in (env, getattr(env, "unwrapped", None)):
            config = getattr(candidate, "config", None)
            layout = getattr(candidate, "observation_layout", None)
            if config is not None and layout is not None:
                return cls._of(config, layout)
        found = cls._of_sub_envs(env)
        if found is not None:
            return found
        raise ParameterError(
            f"cannot build a policy for {env!r}: it needs `config` and `observation_layout` "
            "(an IRS env, a vector env of IRS envs, a wrapper around one, or a PolicyContext)"
        )

    @classmethod
    def _of(cls, config: Any, layout: ObservationLayout) -> PolicyContext:
        low, high = config.speed_range
        return cls(
            vehicle=config.vehicle,
            speed=float(low) if low == high else (float(low), float(high)),
            control_period=config.control_period,
            reference=config.reference,
            chain=config.chain,
            layout=layout,
            privileged=bool(getattr(config, "privileged", False)),
        )

    @classmethod
    def _of_sub_envs(cls, env: object) -> PolicyContext | None:
        # A vector env of single IRS envs (Gymnasium's Sync/AsyncVectorEnv, SB3's
        # DummyVecEnv/SubprocVecEnv and their wrappers): read through get_attr;
        # every sub-env must have the same configuration.
        get_attr = getattr(env, "get_attr", None)
        if not callable(get_attr):
            return None
        try:
            configs, layouts = list(get_attr("config")), list(get_attr("observation_layout"))
        except AttributeError:
            return None
        if not configs or any(c is None for c in configs):
            return None
        if any(c != configs[0] for c in configs) or any(x != layouts[0] for x in layouts):
            raise ParameterError(
                f"cannot build one policy for {env!r}: its {len(configs)} envs have different "
                "configurations (make it of envs with the same options)"
            )
        return cls._of(configs[0], layouts[0])


class Policy(ABC):
    """Base class of the scripted policies (SB3-shaped ``predict``).

    Subclasses implement ``_act`` (and, if dynamic, ``_initial_state``:
    the states of a batch at rest).

    Parameters
    ----------
    context : PolicyContext
        The env's configuration.
    """

    name: str = "policy"

    def __init__(self, context: PolicyContext) -> None:
        self.context = context
        self.layout = context.layout

    def __repr__(self) -> str:
        return f"{type(self).__name__}(name={self.name!r})"

    # ----------------------------------------------------------- state
    def initial_state(self, n_envs: int) -> PolicyState | None:
        """State of ``n_envs`` envs at rest (``None`` for a stateless policy).

        Parameters
        ----------
        n_envs : int
            Batch size.

        Returns
        -------
        dict or None
            Name -> array with a leading axis of ``n_envs``.
        """
        return self._initial_state(int(n_envs))

    def _initial_state(self, n_envs: int) -> PolicyState | None:
        return None

    def _reset_state(self, state: PolicyState, mask: NDArray[np.bool_]) -> PolicyState:
        fresh = self.initial_state(int(mask.size))
        assert fresh is not None
        return {k: np.where(_column(mask, v), fresh[k], v) for k, v in state.items()}

    def _check_state(self, state: PolicyState, n_envs: int) -> PolicyState:
        template = self.initial_state(n_envs)
        assert template is not None
        if not isinstance(state, dict) or set(state) != set(template):
            raise ParameterError(
                f"{self.name} state must be the dict predict returned (keys {sorted(template)}), "
                f"got {type(state).__name__}"
                + (f" with keys {sorted(state)}" if isinstance(state, dict) else "")
            )
        out = {}
        for key, ref in template.items():
            try:
                value = np.asarray(state[key], dtype=float)
            except (TypeError, ValueError):
                raise ParameterError(
                    f"{self.name} state[{key!r}] must be a float array, got {state[key]!r}"
                ) from None
            if value.shape != ref.shape:
                raise ParameterError(
                    f"{self.name} state[{key!r}] has shape {value.shape}, expected {ref.shape} "
                    f"for {n_envs} env(s)"
                )
            out[key] = value
        return out

    # --------------------------------------------------------- predict
    def predict(
        self,
        observation: ArrayLike,
        state: PolicyState | None = None,
        episode_start: ArrayLike | None = None,
        deterministic: bool = True,
    ) -> tuple[NDArray[np.float32], PolicyState | None]:
        """Rear-steer action for one observation or a batch.

        Parameters
        ----------
        observation : array_like, shape (obs_dim,) or (n_envs, obs_dim)
            Env observation(s).
        state : dict, optional
            The state returned by the previous call; ``None`` starts at rest.
        episode_start : array_like of bool, shape (n_envs,), optional
            Envs whose observation is the first of a new episode: their state
            is reset before acting.
        deterministic : bool, optional
            Accepted for SB3 compatibility; scripted policies are deterministic.

        Returns
        -------
        action : ndarray of float32, shape (1,) or (n_envs, 1)
            Rear command / command limit, clipped to ``[-1, 1]``.
        state : dict or None
            The new state (``None`` for a stateless policy).
        """
        obs = self.check_observation(observation)
        single = obs.ndim == 1
        batch = obs[None, :] if single else obs
        n = batch.shape[0]
        current = self.initial_state(n)
        if current is not None:
            if state is not None:
                current = self._check_state(state, n)
            if episode_start is not None:
                mask = _episode_mask(episode_start)
                if mask.size == 1 and n > 1:
                    mask = np.full(n, bool(mask[0]))
                if mask.shape != (n,):
                    raise ParameterError(
                        f"episode_start must have shape ({n},), got {np.shape(episode_start)}"
                    )
                if mask.any():
                    current = self._reset_state(current, mask)
        self._check_domain(batch)
        volts, new_state = self._act(np.clip(batch, -OBSERVATION_LIMIT, OBSERVATION_LIMIT), current)
        action = np.clip(volts / self.context.rear_command_limit, -1.0, 1.0).astype(np.float32)
        action = action.reshape(n, 1)
        return (action[0] if single else action), new_state

    def check_observation(self, observation: ArrayLike) -> NDArray[np.float64]:
        """Validate one observation or a batch against this policy's layout; return float64.

        :func:`baselines.inputs.check_observation` with the policy's layout and name.
        """
        return check_observation(observation, self.layout, self.name)

    def _check_domain(self, obs: NDArray[np.float64]) -> None:
        """Raise if a batch is outside the law's domain (default: every finite observation)."""
        return

    @abstractmethod
    def _act(
        self, obs: NDArray[np.float64], state: PolicyState | None
    ) -> tuple[NDArray[np.float64], PolicyState | None]:
        """Rear commands [V], shape (n_envs,), and the next state, from a batch."""

    # ---------------------------------------------------------- helpers
    def read(self, obs: NDArray[np.float64], name: str) -> NDArray[np.float64]:
        """Entry ``name`` of a batch of observations (see :class:`ObservationLayout`).

        Parameters
        ----------
        obs : ndarray, shape (n_envs, obs_dim)
            Observations.
        name : str
            Entry name.

        Returns
        -------
        ndarray
            ``(n_envs,)`` for scalar entries, else ``(n_envs, length)``.
        """
        return self.layout.read(obs, name)


def _episode_mask(episode_start: ArrayLike) -> NDArray[np.bool_]:
    # episode_start as a flat bool array (bools or 0/1 numbers).
    try:
        raw = np.asarray(episode_start)
    except (TypeError, ValueError) as err:
        raise ParameterError(f"episode_start must be an array of bools ({err})") from None
    if raw.dtype.kind not in "biu" and not (
        raw.dtype.kind == "f" and np.all(np.isin(raw, (0.0, 1.0)))
    ):
        raise ParameterError(f"episode_start must be an array of bools, got dtype {raw.dtype}")
    return raw.astype(bool).reshape(-1)


def _column(mask: NDArray[np.bool_], like: NDArray[np.float64]) -> NDArray[np.bool_]:
    return mask.reshape((-1,) + (1,) * (like.ndim - 1))


# --------------------------------------------------------------------------
# Registry
# --------------------------------------------------------------------------

PolicyFactory = Callable[..., Policy]
_REGISTRY: dict[str, tuple[PolicyFactory, str]] = {}
_KINDS: dict[str, str] = {}

POLICY_KINDS = ("classical", "oracle")
"""Kinds of scripted policies: ``"classical"`` controllers could run on the testbed (they
read only the documented observation); an ``"oracle"`` reads the privileged entry (the true
car) and is a bound, never a contender."""


def register_policy(
    name: str, factory: PolicyFactory, summary: str = "", kind: str = "classical"
) -> None:
    """Add a policy to the registry.

    Parameters
    ----------
    name : str
        Registry name.
    factory : callable
        ``factory(context, **options) -> Policy`` (a function or a Policy
        class); its keyword-only parameters are the policy's options.
    summary : str, optional
        One line for :func:`list_policies`.
    kind : {"classical", "oracle"}, optional
        See :data:`POLICY_KINDS`. Default ``"classical"``.
    """
    if not isinstance(name, str) or not name:
        raise ParameterError(f"policy name must be a non-empty str, got {name!r}")
    if name in _REGISTRY:
        raise ParameterError(f"a policy named {name!r} is already registered")
    if kind not in POLICY_KINDS:
        raise ParameterError(f"policy kind must be one of {list(POLICY_KINDS)}, got {kind!r}")
    _REGISTRY[name] = (factory, summary)
    _KINDS[name] = kind


def policy_kind(name: str) -> str:
    """Return a registered policy's kind (see :data:`POLICY_KINDS`).

    Parameters
    ----------
    name : str
        Registry name.

    Returns
    -------
    str
        ``"classical"`` or ``"oracle"``.
    """
    _factory(name)
    return _KINDS[name]


def list_policies(*, summaries: bool = False) -> list[str] | dict[str, str]:
    """Names of the registered policies.

    Parameters
    ----------
    summaries : bool, optional
        Return ``{name: one-line summary}`` instead of the sorted names.

    Returns
    -------
    list of str or dict
        The names (sorted), or names with their summaries.
    """
    if summaries:
        return {k: _REGISTRY[k][1] for k in sorted(_REGISTRY)}
    return sorted(_REGISTRY)


def policy_options(name: str) -> tuple[str, ...]:
    """Option names a registered policy accepts.

    Parameters
    ----------
    name : str
        Registry name.

    Returns
    -------
    tuple of str
        Keyword options of its factory.
    """
    factory = _factory(name)
    params = list(inspect.signature(factory).parameters.values())[1:]
    return tuple(p.name for p in params if p.kind is inspect.Parameter.KEYWORD_ONLY)


def _factory(name: str) -> PolicyFactory:
    if name not in _REGISTRY:
        raise ParameterError(f"unknown policy {name!r}; known policies: {list_policies()}")
    return _REGISTRY[name][0]


def make_policy(name: str, env: Any, **options: Any) -> Policy:
    """Build a registered policy for an env from the env's own configuration.

    Parameters
    ----------
    name : str
        Registry name (see :func:`list_policies`).
    env : gymnasium.Env, gymnasium.vector.VectorEnv or PolicyContext
        The env (or its context) the policy will act in.
    **options
        The policy's options (see its factory); an unknown option raises.

    Returns
    -------
    Policy
        The policy.

    Raises
    ------
    ParameterError
        Unknown name or option, or an invalid option value.
    """
    factory = _factory(name)
    check_no_unknown_keys(options, policy_options(name), f"{name!r} policy option")
    return factory(PolicyContext.from_env(env), **options)
