"""The pre-flight check of a training run: everything it checks before it touches a file.

:func:`check_training` is step 1 of every session (:mod:`train.training.session`)
and, alone, what ``irs-sweep --dry-run`` runs for each run of a sweep: the
hyperparameter names, the env options, the budget, the env counts, the env
wrappers, ``normalize`` and the evaluation env, each env built once and
closed; nothing that stays is made.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from irs_gym.validation import ParameterError
from train.common.cli import check_count
from train.common.errors import one_line
from train.training.build import (
    check_algo_kwargs,
    eval_env_kwargs,
    resolved_hyperparams,
    training_env_kwargs,
    wrap_vec_env,
)
from train.training.config import TrainConfig
from train.training.hyperparams import Hyperparams
from train.training.vec_env import make_vec_env

__all__ = ["CheckedRun", "check_training"]


@dataclass(frozen=True)
class CheckedRun:
    """What :func:`check_training` resolved for a run.

    Attributes
    ----------
    hp : Hyperparams
        The resolved hyperparameters.
    env_kwargs : dict
        The training env's options.
    timesteps : int
        The budget [env steps].
    n_envs : int
        Training envs.
    eval_kwargs : dict or None
        The evaluation callback's env options (None: no evaluation).
    """

    hp: Hyperparams
    env_kwargs: dict[str, Any]
    timesteps: int
    n_envs: int
    eval_kwargs: dict[str, Any] | None


def check_training(config: TrainConfig) -> CheckedRun:
    """Check everything a run checks before it touches a file, and build nothing that stays.

    The hyperparameters (names the algorithm takes), the env options (one
    env is built), the budget, the number of envs (at most
    :data:`~train.common.cli.MAX_ENVS`, as the evaluation episodes), the env
    wrappers and ``normalize`` (one wrapped env is built), the evaluation
    env's options.

    Parameters
    ----------
    config : TrainConfig
        The run.

    Returns
    -------
    CheckedRun
        What was resolved.

    Raises
    ------
    ParameterError
        One line naming the first problem.
    """
    hp = resolved_hyperparams(config)
    check_algo_kwargs(config, hp)
    env_kwargs = training_env_kwargs(config, hp)
    timesteps = config.timesteps if config.timesteps is not None else hp.n_timesteps
    if timesteps is None:
        raise ParameterError(
            f"no --timesteps given and the {config.algo} entry of {config.env_id} "
            "has no n_timesteps"
        )
    n_envs = config.n_envs if config.n_envs is not None else hp.n_envs
    check_count(n_envs, "n_envs")
    check_count(config.eval_episodes, "eval_episodes")
    eval_kwargs = eval_env_kwargs(config, env_kwargs)
    _check_env_stack(config, hp, env_kwargs, eval_kwargs)
    return CheckedRun(hp, env_kwargs, int(timesteps), int(n_envs), eval_kwargs)


def _check_env_stack(
    config: TrainConfig,
    hp: Hyperparams,
    env_kwargs: dict[str, Any],
    eval_kwargs: dict[str, Any] | None,
) -> None:
    # One env with the run's wrappers, residual and normalization, and one
    # evaluation env: what the session builds, built once and closed.
    try:
        venv = make_vec_env(config.env_id, 1, "dummy", env_kwargs, env_wrappers=hp.make_wrappers())
        try:
            venv = wrap_vec_env(venv, config, hp, env_kwargs, training=True)
        finally:
            venv.close()
        if eval_kwargs is not None:
            make_vec_env(config.env_id, 1, "dummy", eval_kwargs).close()
    except ParameterError:
        raise
    except (AssertionError, AttributeError, TypeError, ValueError, ImportError) as exc:
        raise ParameterError(
            f"the {config.algo} run's env wrappers, normalize or evaluation env fail: "
            f"{one_line(exc)}"
        ) from None
