"""Residual policies: a learned correction added to a scripted controller's command.

With ``irs-train --residual dac`` the agent does not command the rear steer
directly: its action ``a`` in ``[-1, 1]`` is scaled and added to the base
controller's normalized action, and the sum is clipped to the action box::

    action = clip(base(obs) + gain(U) * scale * a, -1, 1)

A residual must never make its base worse where it was trained, so:

- it starts as exactly its base: the policy's output layer (the action mean)
  is zero-initialized (:func:`zero_correction`), so the deterministic
  correction is 0 before training;
- its authority is bounded: ``scale`` (default 0.3 of the command range);
- after training, the gain on the correction is chosen per speed on
  validation cars no training or test uses (:mod:`train.training.residual_gate`):
  at each validation speed the gain in ``[0, 1]`` with the lowest validation
  error among those nowhere worse than the base at that speed, linear in
  speed in between (:class:`~train.training.authority.AuthoritySchedule`).
  Gain 0 is the base itself, so the choice can always fall back to it.

The base controller is selectable: any :func:`baselines.list_policies` name
(``--residual dac``, the paper's DAC; ``--residual robust_dac``, the
H-infinity design for the as-built set of cars: the benchmark's
``ppo_residual`` and ``ppo_residual_robust``), built from the
nominal car like every baseline, and runs on the raw observations. Training
wraps the SB3 vector env in :class:`ResidualVecEnv` (an SB3
``VecEnvWrapper``, so the same code serves the native, subprocess and
in-process vector envs; it sits under ``VecNormalize``, which normalizes
only what the agent sees). Evaluation wraps the loaded model in
:class:`ResidualPolicy`, the same sum behind the common ``predict``
interface. A zero correction is exactly the base controller, so training
starts from its performance.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import ArrayLike, NDArray
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper
from stable_baselines3.common.vec_env.base_vec_env import VecEnvStepReturn

import baselines
from irs_gym.observation import ObservationLayout
from irs_gym.validation import ParameterError, check_nonnegative, check_positive
from train.training.authority import AuthoritySchedule

__all__ = [
    "DEFAULT_RESIDUAL_SCALE",
    "ResidualPolicy",
    "ResidualVecEnv",
    "make_base_policy",
    "residual_action",
    "zero_correction",
]

DEFAULT_RESIDUAL_SCALE = 0.3
"""Correction per unit action of a residual policy, in normalized command [-]."""


def zero_correction(model: Any) -> None:
    """Zero the output layer of an SB3 model's actor: its deterministic action becomes 0.

    Parameters
    ----------
    model : stable_baselines3.common.base_class.BaseAlgorithm
        A new model: PPO/A2C (``policy.action_net``), SAC (``actor.mu``) or
        TD3 (the last linear layer of ``actor.mu``).

    Raises
    ------
    ParameterError
        For a model without a known actor output layer.
    """
    import torch

    policy = model.policy
    layer = getattr(policy, "action_net", None)
    actor = getattr(policy, "actor", None)
    if layer is None and actor is not None:
        mu = actor.mu
        linears = [m for m in mu.modules() if isinstance(m, torch.nn.Linear)]
        layer = linears[-1] if linears else None
    if not isinstance(layer, torch.nn.Linear):
        raise ParameterError(
            f"cannot zero the correction of a {type(model).__name__}: no actor output layer"
        )
    with torch.no_grad():
        layer.weight.zero_()
        layer.bias.zero_()


def residual_action(
    base: NDArray[np.floating], correction: NDArray[np.floating], scale: float | NDArray
) -> NDArray[np.float32]:
    """``clip(base + scale * clip(correction, -1, 1), -1, 1)`` as float32.

    Parameters
    ----------
    base : ndarray, shape (n_envs, 1)
        Base controller's normalized action.
    correction : ndarray, shape (n_envs, 1)
        The agent's action.
    scale : float or ndarray, shape (n_envs, 1)
        Correction per unit action [-] (one per env, or one for all).

    Returns
    -------
    ndarray of float32, shape (n_envs, 1)
        The applied action.
    """
    c = np.clip(np.asarray(correction, dtype=np.float64).reshape(np.shape(base)), -1.0, 1.0)
    return np.clip(np.asarray(base, dtype=np.float64) + scale * c, -1.0, 1.0).astype(np.float32)


def make_base_policy(name: str, env: gym.Env | Any) -> baselines.Policy:
    """Build the base controller of a residual policy for an env.

    Parameters
    ----------
    name : str
        A registered baseline (:func:`baselines.list_policies`).
    env : gymnasium.Env or vector env
        An env of the configuration the policy will act in.

    Returns
    -------
    baselines.Policy
        The controller.
    """
    if name not in baselines.list_policies():
        raise ParameterError(
            f"unknown residual base policy {name!r}; baselines: {baselines.list_policies()}"
        )
    return baselines.make_policy(name, env)


class ResidualVecEnv(VecEnvWrapper):
    """SB3 vector-env wrapper that adds the agent's correction to a base controller.

    Parameters
    ----------
    venv : VecEnv
        The (monitored, not normalized) vector env.
    base : baselines.Policy
        The base controller.
    scale : float
        Correction per unit action [-].
    """

    def __init__(self, venv: VecEnv, base: baselines.Policy, scale: float) -> None:
        super().__init__(venv)
        self.base = base
        self.scale = check_positive(scale, "residual_scale")
        self._obs: NDArray[np.float32] | None = None
        self._state: Any = None
        self._start = np.ones(self.num_envs, bool)

    def reset(self) -> NDArray[np.float32]:
        """Reset the envs and the base controller's state."""
        obs = self.venv.reset()
        self._obs = np.asarray(obs)
        self._state = None
        self._start = np.ones(self.num_envs, bool)
        return obs

    def step_async(self, actions: NDArray) -> None:
        """Send ``base + scale * actions`` (clipped) to the envs."""
        if self._obs is None:
            raise ParameterError("ResidualVecEnv: reset() before step()")
        base, self._state = self.base.predict(self._obs, self._state, self._start)
        self._start = np.zeros(self.num_envs, bool)
        self.venv.step_async(residual_action(base, actions, self.scale))

    def step_wait(self) -> VecEnvStepReturn:
        """Step; envs that finished restart the base controller at rest."""
        obs, reward, done, infos = self.venv.step_wait()
        self._obs = np.asarray(obs)
        self._start = np.asarray(done, dtype=bool).copy()
        return obs, reward, done, infos


class ResidualPolicy:
    """A learned correction policy plus its base controller, behind ``predict``.

    Parameters
    ----------
    correction : object
        Anything with the SB3 ``predict`` signature (a
        :class:`train.evaluation.learned.LearnedPolicy`).
    base : baselines.Policy
        The base controller.
    scale : float
        Correction per unit action at gain 1 [-], >= 0 (the training scale).
    authority : AuthoritySchedule, optional
        The gain on the correction by the observed speed
        (:mod:`train.training.authority`); default 1 everywhere. A gain of 0
        is the base controller itself, to the bit.
    env_gains : array_like, shape (n_envs,), optional
        A fixed gain per env instead of the schedule (several gains scored
        side by side in one vector env, as :mod:`train.training.residual_gate`
        does).

    Notes
    -----
    ``state`` is the pair ``(base_state, correction_state)``. The speed is read
    from the observation's ``speed`` entry (:class:`~irs_gym.observation.ObservationLayout`).
    """

    def __init__(
        self,
        correction: Any,
        base: baselines.Policy,
        scale: float,
        authority: AuthoritySchedule | None = None,
        env_gains: ArrayLike | None = None,
    ) -> None:
        self.correction = correction
        self.base = base
        self.scale = check_nonnegative(scale, "residual scale")
        self.authority = authority or AuthoritySchedule.constant(1.0)
        self.env_gains = None
        if env_gains is not None:
            gains = np.asarray(env_gains, dtype=np.float64).reshape(-1)
            if not np.all((gains >= 0) & (gains <= 1)):
                raise ParameterError(f"env_gains must lie in [0, 1], got {gains}")
            self.env_gains = gains
        self._speed = ObservationLayout(0).slices["speed"].start  # the same in every layout

    def predict(
        self,
        observation: NDArray,
        state: tuple[Any, Any] | None = None,
        episode_start: NDArray | None = None,
        deterministic: bool = True,
    ) -> tuple[NDArray[np.float32], tuple[Any, Any]]:
        """Return ``clip(base + gain(U) * scale * correction, -1, 1)``; see the module docs."""
        base_state, corr_state = (None, None) if state is None else state
        obs = np.asarray(observation)
        single = obs.ndim == 1
        batch = obs[None] if single else obs
        start = None if episode_start is None else np.asarray(episode_start, dtype=bool).reshape(-1)
        base, base_state = self.base.predict(batch, base_state, start)
        corr, corr_state = self.correction.predict(batch, corr_state, start, deterministic)
        if self.env_gains is not None:
            if len(self.env_gains) != batch.shape[0]:
                raise ParameterError(
                    f"{len(self.env_gains)} env_gains for a batch of {batch.shape[0]} observations"
                )
            gain = self.env_gains[:, None]
        else:
            gain = self.authority.gain_at(batch[:, self._speed])[:, None]
        action = residual_action(base, np.asarray(corr).reshape(base.shape), self.scale * gain)
        return (action[0] if single else action), (base_state, corr_state)
