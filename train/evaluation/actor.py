"""A trained model's deterministic action, without SB3's per-call ``predict`` overhead.

``model.predict`` costs about a millisecond a call on a 2-core CPU, most of it
not the network: it switches the policy to evaluation mode (a walk over every
module), converts and checks the observation, and for PPO and A2C builds a
``torch.distributions.Normal`` only to return its mean. An evaluation grid calls
it once per control period, tens of thousands of times per policy.
:func:`deterministic_actor` returns the same computation, made of the
policy's public parts, for the policies where it is the same to the bit:

- an actor-critic policy (PPO, A2C) with a diagonal Gaussian and no
  squashing: the action net on the actor's latent (the Gaussian's mean),
  clipped to the action box as ``predict`` clips it;
- SAC and TD3: the policy's own ``forward(obs, deterministic=True)``, the
  squashed action unscaled to the box as ``predict`` does.

Anything else (recurrent policies, state-dependent exploration, other
distributions) gets None, and its caller keeps ``model.predict``. The tests
compare the two on random observations for every algorithm.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["deterministic_actor"]

Actor = Callable[[NDArray[np.float32]], NDArray[np.float32]]


def deterministic_actor(model: Any) -> Actor | None:
    """Return ``obs batch -> action batch``, equal to ``model.predict(obs, deterministic=True)[0]``.

    Parameters
    ----------
    model : stable_baselines3.common.base_class.BaseAlgorithm
        A trained model (its policy is put in evaluation mode).

    Returns
    -------
    callable or None
        ``(n, obs_dim) float32 -> (n, *action_shape) float32``; None where
        only ``model.predict`` computes the action exactly.
    """
    import torch
    from gymnasium import spaces
    from stable_baselines3.common.distributions import DiagGaussianDistribution
    from stable_baselines3.common.policies import ActorCriticPolicy
    from stable_baselines3.common.preprocessing import preprocess_obs
    from stable_baselines3.sac.policies import SACPolicy
    from stable_baselines3.td3.policies import TD3Policy

    policy = model.policy
    space = policy.action_space
    if not isinstance(space, spaces.Box) or not isinstance(policy.observation_space, spaces.Box):
        return None
    policy.set_training_mode(False)
    if type(policy).__name__.startswith("Recurrent"):
        return None
    if isinstance(policy, ActorCriticPolicy):
        if not isinstance(policy.action_dist, DiagGaussianDistribution) or policy.squash_output:
            return None

        def forward(obs: Any) -> Any:
            x = preprocess_obs(obs, policy.observation_space, policy.normalize_images)
            latent = policy.mlp_extractor.forward_actor(policy.pi_features_extractor(x))
            return policy.action_net(latent)

    elif isinstance(policy, SACPolicy | TD3Policy):
        if getattr(policy.actor, "use_sde", False):
            return None

        def forward(obs: Any) -> Any:
            return policy(obs, deterministic=True)

    else:
        return None
    low, high, device = space.low, space.high, policy.device

    def act(obs: NDArray[np.float32]) -> NDArray[np.float32]:
        with torch.no_grad():
            actions = forward(torch.as_tensor(obs, device=device)).cpu().numpy()
        actions = actions.reshape((-1, *space.shape))
        if policy.squash_output:
            return policy.unscale_action(actions)
        return np.clip(actions, low, high)

    return act
