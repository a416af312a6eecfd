"""PPO with an asymmetric critic: the value network sees the true car, the policy does not.

An env built with ``privileged=True`` observes a ``Dict`` of the usual
observation and the episode's true car and speed as factors of the nominal
(:mod:`irs_gym.envs.privileged`). :class:`AsymmetricActorCriticPolicy` is an
SB3 actor-critic policy for it whose two networks read different inputs:

- the **actor** (action mean, and the state-independent log std) sees only
  ``"observation"``: what a controller on the testbed has, so the trained
  policy can run without the privileged entry;
- the **critic** (value network) sees ``"observation"`` and ``"privileged"``:
  knowing the car makes the return easier to predict, which lowers the variance
  of PPO's advantages (the asymmetric actor-critic of Pinto et al., RSS 2018).

One features extractor (:class:`PrivilegedExtractor`) concatenates the
flattened ``"observation"`` then ``"privileged"``; the actor's MLP reads the
first part only (:class:`AsymmetricMlpExtractor`), so its action does not
depend on the privileged entry at all (``tests/train/training/test_asymmetric.py``
changes that entry and checks the action and its distribution are unchanged).

Use it from a hyperparameter entry (``policy: AsymmetricMultiInputPolicy`` and
``env_kwargs: {privileged: true}``; :data:`~train.training.algos.POLICIES`) or
``irs-train --hyperparams policy=AsymmetricMultiInputPolicy --env-kwargs
privileged=true``. At deployment, :func:`actor_observation` gives the actor a
``Box`` observation (the privileged slot filled with the nominal car's ones,
which the actor never reads).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from numpy.typing import NDArray
from stable_baselines3.common.policies import MultiInputActorCriticPolicy
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor, MlpExtractor
from torch import nn

from irs_gym.envs.privileged import OBSERVATION_KEY, PRIVILEGED_KEY
from irs_gym.validation import ParameterError

__all__ = [
    "AsymmetricActorCriticPolicy",
    "AsymmetricMlpExtractor",
    "PrivilegedExtractor",
    "actor_observation",
]


def _check_space(observation_space: spaces.Space) -> spaces.Dict:
    keys = {OBSERVATION_KEY, PRIVILEGED_KEY}
    if not isinstance(observation_space, spaces.Dict) or set(observation_space.spaces) != keys:
        raise ParameterError(
            "the asymmetric policy needs the Dict observation of an env built with "
            f"privileged=True (keys {sorted(keys)}), got {observation_space!r}"
        )
    for key in keys:
        if not isinstance(observation_space[key], spaces.Box):
            raise ParameterError(
                f"observation[{key!r}] must be a Box, got {observation_space[key]}"
            )
    return observation_space


class PrivilegedExtractor(BaseFeaturesExtractor):
    """Features ``[flatten(observation), flatten(privileged)]``, in that order.

    Parameters
    ----------
    observation_space : gymnasium.spaces.Dict
        ``{"observation": Box, "privileged": Box}``.

    Attributes
    ----------
    actor_dim : int
        Size of the ``"observation"`` part: the first ``actor_dim`` features.
    """

    def __init__(self, observation_space: spaces.Dict) -> None:
        space = _check_space(observation_space)
        actor_dim = spaces.flatdim(space[OBSERVATION_KEY])
        privileged_dim = spaces.flatdim(space[PRIVILEGED_KEY])
        super().__init__(observation_space, actor_dim + privileged_dim)
        self.actor_dim = actor_dim

    def forward(self, observations: dict[str, th.Tensor]) -> th.Tensor:
        """Concatenate the two entries, observation first."""
        return th.cat(
            [
                th.flatten(observations[OBSERVATION_KEY], start_dim=1),
                th.flatten(observations[PRIVILEGED_KEY], start_dim=1),
            ],
            dim=1,
        )


class AsymmetricMlpExtractor(nn.Module):
    """The actor's MLP on the first ``actor_dim`` features, the critic's on all of them.

    Parameters
    ----------
    actor_dim : int
        Features the actor reads (the ``"observation"`` part).
    feature_dim : int
        All features (observation and privileged).
    net_arch : list or dict
        SB3's ``net_arch`` (``dict(pi=[...], vf=[...])`` or a shared list).
    activation_fn : type of nn.Module
        Activation.
    device : torch.device or str
        Device.
    """

    def __init__(
        self,
        actor_dim: int,
        feature_dim: int,
        net_arch: list[int] | dict[str, list[int]],
        activation_fn: type[nn.Module],
        device: th.device | str = "auto",
    ) -> None:
        super().__init__()
        actor = MlpExtractor(actor_dim, net_arch, activation_fn, device)
        critic = MlpExtractor(feature_dim, net_arch, activation_fn, device)
        self.actor_dim = int(actor_dim)
        self.policy_net = actor.policy_net
        self.value_net = critic.value_net
        self.latent_dim_pi = actor.latent_dim_pi
        self.latent_dim_vf = critic.latent_dim_vf

    def forward(self, features: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        """Return the actor's and the critic's latents."""
        return self.forward_actor(features), self.forward_critic(features)

    def forward_actor(self, features: th.Tensor) -> th.Tensor:
        """Return the actor's latent, from the observation part of the features only."""
        return self.policy_net(features[:, : self.actor_dim])

    def forward_critic(self, features: th.Tensor) -> th.Tensor:
        """Return the critic's latent, from every feature."""
        return self.value_net(features)


class AsymmetricActorCriticPolicy(MultiInputActorCriticPolicy):
    """SB3 actor-critic policy whose critic alone sees the privileged entry.

    Takes :class:`~stable_baselines3.common.policies.MultiInputActorCriticPolicy`'s
    arguments; the features extractor is always :class:`PrivilegedExtractor`,
    shared by the two networks (the actor reads its observation part only).

    Parameters
    ----------
    observation_space : gymnasium.spaces.Dict
        The ``privileged=True`` env's observation space.
    action_space : gymnasium.spaces.Box
        Action space.
    lr_schedule : callable
        Learning-rate schedule.
    **kwargs
        ``net_arch``, ``activation_fn``, ``log_std_init``, ``ortho_init``, ...
    """

    def __init__(
        self,
        observation_space: spaces.Dict,
        action_space: spaces.Space,
        lr_schedule: Any,
        **kwargs: Any,
    ) -> None:
        _check_space(observation_space)
        extractor = kwargs.pop("features_extractor_class", PrivilegedExtractor)
        if extractor is not PrivilegedExtractor:
            raise ParameterError(
                "the asymmetric policy's features extractor is PrivilegedExtractor, "
                f"got {extractor!r}"
            )
        if kwargs.pop("share_features_extractor", True) is not True:
            raise ParameterError("the asymmetric policy shares one features extractor")
        if kwargs.get("use_sde"):
            raise ParameterError("the asymmetric policy does not support use_sde")
        super().__init__(
            observation_space,
            action_space,
            lr_schedule,
            features_extractor_class=PrivilegedExtractor,
            share_features_extractor=True,
            **kwargs,
        )

    def _build_mlp_extractor(self) -> None:
        extractor = self.features_extractor
        assert isinstance(extractor, PrivilegedExtractor)
        self.mlp_extractor = AsymmetricMlpExtractor(  # type: ignore[assignment]
            extractor.actor_dim,
            self.features_dim,
            net_arch=self.net_arch,
            activation_fn=self.activation_fn,
            device=self.device,
        )


def actor_observation(
    observation: NDArray[np.floating], observation_space: spaces.Dict
) -> dict[str, NDArray[np.float32]]:
    """Wrap a ``Box`` observation for the actor of an asymmetric policy.

    The ``"privileged"`` slot gets the nominal car at its design speed (all
    ones); the actor never reads it, so the action is the one the policy would
    take with the true entry.

    Parameters
    ----------
    observation : ndarray, shape (size,) or (n_envs, size)
        Usual observation(s).
    observation_space : gymnasium.spaces.Dict
        The policy's observation space.

    Returns
    -------
    dict
        ``{"observation": observation, "privileged": ones}`` (float32).
    """
    space = _check_space(observation_space)
    obs = np.asarray(observation, dtype=np.float32)
    size = space[PRIVILEGED_KEY].shape[0]
    privileged = np.ones((*obs.shape[:-1], size), np.float32)
    return {OBSERVATION_KEY: obs, PRIVILEGED_KEY: privileged}
