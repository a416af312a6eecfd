"""The Stable-Baselines3 algorithms ``irs-train`` offers, by command-line name.

``ppo``, ``sac``, ``td3``, ``a2c`` from Stable-Baselines3, and
``recurrentppo`` (PPO with an LSTM policy) when ``sb3-contrib`` is
installed (the ``contrib`` extra).
"""

from __future__ import annotations

from typing import Any

from stable_baselines3 import A2C, PPO, SAC, TD3

from irs_gym.validation import ParameterError

__all__ = ["ALGOS", "POLICIES", "RECURRENT_ALGOS", "algo_class", "policy_class"]

ALGOS: dict[str, type[Any]] = {"ppo": PPO, "sac": SAC, "td3": TD3, "a2c": A2C}
"""Command-line name -> algorithm class."""

try:  # optional: the contrib extra
    from sb3_contrib import RecurrentPPO
except ImportError:  # pragma: no cover - depends on the installation
    RecurrentPPO = None
else:
    ALGOS["recurrentppo"] = RecurrentPPO

RECURRENT_ALGOS: frozenset[str] = frozenset({"recurrentppo"})
"""Algorithms whose policies keep a hidden state between steps."""

POLICIES: dict[str, str] = {
    "AsymmetricMultiInputPolicy": "train.training.asymmetric:AsymmetricActorCriticPolicy",
}
"""irs-train's own policy names (a hyperparameter file's ``policy``) -> ``module:class``:
``AsymmetricMultiInputPolicy`` is PPO/A2C's asymmetric critic (:mod:`train.training.asymmetric`,
needs ``privileged=True``). Other names are SB3's own (``MlpPolicy``, ...)."""


def policy_class(name: str) -> str | type[Any]:
    """Return the policy an algorithm is built with: irs-train's class, or SB3's name as is.

    Parameters
    ----------
    name : str
        A name of :data:`POLICIES`, or an SB3 policy name.

    Returns
    -------
    str or type
        The class for a name of :data:`POLICIES`, else ``name``.
    """
    if name not in POLICIES:
        return name
    import importlib

    module, _, attr = POLICIES[name].partition(":")
    return getattr(importlib.import_module(module), attr)


def algo_class(name: str) -> type[Any]:
    """Return the algorithm class of a command-line name.

    Parameters
    ----------
    name : str
        ``"ppo"``, ``"sac"``, ``"td3"``, ``"a2c"`` or ``"recurrentppo"``.

    Returns
    -------
    type
        The SB3 (or sb3-contrib) class.

    Raises
    ------
    ParameterError
        For an unknown name, or ``recurrentppo`` without sb3-contrib.
    """
    if name == "recurrentppo" and name not in ALGOS:
        raise ParameterError(
            "algo 'recurrentppo' needs sb3-contrib: pip install 'irs-gym[contrib]'"
        )
    if name not in ALGOS:
        raise ParameterError(f"unknown algo {name!r}; algos: {sorted(ALGOS)}")
    return ALGOS[name]
