"""Building IRS envs by id: single envs and native vector envs (no SB3 needed).

:func:`make_env` is importable at module level, so that subprocess vector
envs can pickle it; unpickling it in a fresh process imports this module,
which imports :mod:`irs_gym`, so the ids are registered there.
:func:`make_native_vector_env` builds the batched vector env of an id
(``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")``).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
from gymnasium.vector import AutoresetMode, VectorEnv

import irs_gym
from irs_gym.validation import ParameterError, check_positive_int

__all__ = ["check_env_id", "make_env", "make_native_vector_env"]


def check_env_id(env_id: str) -> str:
    """Return ``env_id`` if it is a registered IRS id, else raise.

    Parameters
    ----------
    env_id : str
        Environment id, e.g. ``"IRS/YawTracking-v1"``.

    Returns
    -------
    str
        The id.

    Raises
    ------
    ParameterError
        For an id that is not one of :data:`irs_gym.ENV_IDS`.
    """
    if env_id not in irs_gym.ENV_IDS:
        raise ParameterError(f"unknown env id {env_id!r}; IRS ids: {list(irs_gym.ENV_IDS)}")
    return env_id


def make_env(env_id: str, env_kwargs: dict[str, Any] | None = None) -> gym.Env:
    """Build one IRS env with :func:`gymnasium.make` (importable, for subprocesses).

    Parameters
    ----------
    env_id : str
        Registered IRS id.
    env_kwargs : dict, optional
        The env's options.

    Returns
    -------
    gymnasium.Env
        The env (with Gymnasium's standard wrappers).
    """
    return gym.make(check_env_id(env_id), **dict(env_kwargs or {}))


def make_native_vector_env(
    env_id: str,
    n_envs: int,
    env_kwargs: dict[str, Any] | None = None,
    *,
    same_step: bool = False,
) -> VectorEnv:
    """Build the native (batched) Gymnasium vector env of an IRS id.

    Parameters
    ----------
    env_id : str
        Registered IRS id.
    n_envs : int
        Number of envs.
    env_kwargs : dict, optional
        The env's options.
    same_step : bool, optional
        Same-step autoreset (``AutoresetMode.SAME_STEP``, what SB3 needs)
        instead of Gymnasium's default next-step autoreset, in which the info
        of an episode's last step is its own (what evaluation records).

    Returns
    -------
    gymnasium.vector.VectorEnv
        ``gymnasium.make_vec(env_id, n_envs, vectorization_mode="vector_entry_point")``.
    """
    check_env_id(env_id)
    kwargs = dict(env_kwargs or {})
    if same_step:
        kwargs["autoreset_mode"] = AutoresetMode.SAME_STEP
    return gym.make_vec(
        env_id,
        num_envs=check_positive_int(n_envs, "n_envs"),
        vectorization_mode="vector_entry_point",
        **kwargs,
    )
