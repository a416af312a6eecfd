"""The pieces of a training session: env options, vector envs, callbacks, logger, saving.

:func:`train.training.session.run_training` and
:func:`~train.training.session.resume_training` put them together.
"""

from __future__ import annotations

import inspect
from pathlib import Path
from typing import Any

from irs_gym.validation import ParameterError
from train.common.files import atomic_replace
from train.evaluation.protocol import get_maneuver
from train.training.algos import algo_class
from train.training.config import EVAL_SEED_OFFSET, TrainConfig
from train.training.envs import make_env
from train.training.hyperparams import Hyperparams, load_hyperparams, resolve_hyperparams
from train.training.policy_files import write_safe_files
from train.training.runs import (
    CHECKPOINTS_DIR,
    MODEL_FILE,
    REPLAY_BUFFER_FILE,
    VECNORMALIZE_FILE,
    SessionFiles,
    best_mean_return,
)
from train.training.vec_env import make_vec_env

__all__ = [
    "check_algo_kwargs",
    "eval_env_kwargs",
    "make_callbacks",
    "make_logger",
    "resolved_hyperparams",
    "save_model",
    "set_torch_threads",
    "training_env_kwargs",
    "with_residual",
    "wrap_vec_env",
]


def resolved_hyperparams(config: TrainConfig) -> Hyperparams:
    """Return the run's hyperparameter entry (file entry plus overrides), resolved.

    Parameters
    ----------
    config : TrainConfig
        The run.

    Returns
    -------
    Hyperparams
        The resolved entry.
    """
    entry = load_hyperparams(config.algo, config.env_id, config.hyperparams_file)
    return resolve_hyperparams(entry, n_actions=1, overrides=config.hyperparams)


def training_env_kwargs(config: TrainConfig, hp: Hyperparams) -> dict[str, Any]:
    """Return the training env's options (the file's, the run's on top), checked by building one.

    Parameters
    ----------
    config : TrainConfig
        The run.
    hp : Hyperparams
        Its hyperparameters.

    Returns
    -------
    dict
        The env options.
    """
    kwargs = {**hp.env_kwargs, **config.env_kwargs}
    # Build one env now: a bad option fails here, with the env's own message.
    make_env(config.env_id, kwargs).close()
    return kwargs


def eval_env_kwargs(config: TrainConfig, env_kwargs: dict[str, Any]) -> dict[str, Any] | None:
    """Return the evaluation callback's env options, or None when the run does not evaluate.

    Parameters
    ----------
    config : TrainConfig
        The run.
    env_kwargs : dict
        The training env's options.

    Returns
    -------
    dict or None
        The training options with the evaluation maneuver's on top.
    """
    if config.eval_maneuver is None or config.eval_freq == 0:
        return None
    maneuver = get_maneuver(config.eval_maneuver)
    kwargs = dict(env_kwargs)
    if maneuver.env_id == config.env_id:
        kwargs.update(maneuver.env_kwargs)
    else:
        # A maneuver of another env (e.g. the treadmill lane change for a
        # YawTracking run) keeps the training env's driver.
        kwargs["episode_length"] = maneuver.env_kwargs.get("episode_length", 10.0)
    return kwargs


def with_residual(venv: Any, config: TrainConfig, env_kwargs: dict[str, Any]) -> Any:
    """Wrap a vector env in a residual run's :class:`~train.training.residual.ResidualVecEnv`.

    Parameters
    ----------
    venv : VecEnv
        The monitored vector env.
    config : TrainConfig
        The run (``residual`` None: ``venv`` is returned as is).
    env_kwargs : dict
        The env options the base controller is built for.

    Returns
    -------
    VecEnv
        The wrapped (or the same) vector env.
    """
    if config.residual is None:
        return venv
    from train.training.residual import ResidualVecEnv, make_base_policy

    probe = make_env(config.env_id, env_kwargs)
    base = make_base_policy(config.residual, probe)
    probe.close()
    return ResidualVecEnv(venv, base, config.residual_scale)


def wrap_vec_env(
    venv: Any, config: TrainConfig, hp: Hyperparams, env_kwargs: dict[str, Any], *, training: bool
) -> Any:
    """Add the residual wrapper and ``VecNormalize`` (when the run has them) to a vector env.

    Parameters
    ----------
    venv : VecEnv
        The monitored vector env.
    config : TrainConfig
        The run.
    hp : Hyperparams
        Its hyperparameters (``normalize``).
    env_kwargs : dict
        The env options.
    training : bool
        Statistics updated (training) or frozen, rewards not normalized (evaluation).

    Returns
    -------
    VecEnv
        The wrapped vector env.
    """
    from stable_baselines3.common.vec_env import VecNormalize

    venv = with_residual(venv, config, env_kwargs)
    if hp.normalize is not None:
        kwargs = dict(hp.normalize)
        if "gamma" in hp.algo_kwargs:
            kwargs.setdefault("gamma", hp.algo_kwargs["gamma"])
        if not training:
            kwargs["norm_reward"] = False
        venv = VecNormalize(venv, training=training, **kwargs)
    return venv


def make_logger(run_dir: Path, files: SessionFiles, tensorboard: bool) -> Any:
    """Return the SB3 logger of a session: its progress CSV and TensorBoard events.

    Parameters
    ----------
    run_dir : Path
        The run folder.
    files : SessionFiles
        The session's log files (``progress``).
    tensorboard : bool
        Also write TensorBoard events under ``tensorboard/``.

    Returns
    -------
    stable_baselines3.common.logger.Logger
        The logger.
    """
    from stable_baselines3.common.logger import Logger, TensorBoardOutputFormat

    from train.training.logs import ProgressCSVOutputFormat

    formats: list[Any] = [ProgressCSVOutputFormat(str(run_dir / files.progress))]
    if tensorboard:
        (run_dir / "tensorboard").mkdir(exist_ok=True)
        formats.append(TensorBoardOutputFormat(str(run_dir / "tensorboard")))
    return Logger(folder=str(run_dir), output_formats=formats)


def make_callbacks(
    config: TrainConfig,
    hp: Hyperparams,
    run_dir: Path,
    n_envs: int,
    eval_kwargs: dict[str, Any] | None,
    files: SessionFiles,
) -> tuple[list[Any], Any]:
    """Return the checkpoint and evaluation callbacks of a session, and the evaluation env.

    Parameters
    ----------
    config : TrainConfig
        The run (``checkpoint_freq``, ``eval_freq``, ``eval_episodes``, ``seed``).
    hp : Hyperparams
        Its hyperparameters (``normalize``).
    run_dir : Path
        The run folder.
    n_envs : int
        Training envs (the frequencies are in env steps, the callbacks count vector steps).
    eval_kwargs : dict or None
        The evaluation env's options (None: no evaluation callback).
    files : SessionFiles
        The session's log files (``evaluations``).

    Returns
    -------
    callbacks : list
        SB3 callbacks (:mod:`train.training.logs`).
    eval_env : VecEnv or None
        The evaluation env (to close after training).
    """
    from train.training.logs import RunCheckpointCallback, SessionEvalCallback

    callbacks: list[Any] = []
    if config.checkpoint_freq > 0:
        callbacks.append(
            RunCheckpointCallback(
                save_freq=max(config.checkpoint_freq // n_envs, 1),
                save_path=str(run_dir / CHECKPOINTS_DIR),
                name_prefix="model",
                save_vecnormalize=hp.normalize is not None,
            )
        )
    eval_env = None
    if eval_kwargs is not None:
        vec = "native" if config.vec == "native" else "dummy"
        eval_env = make_vec_env(
            config.env_id, config.eval_episodes, vec, eval_kwargs,
            info_keys=("yaw_rate", "yaw_rate_ref"),  # the learning curve's NRMSE
        )  # fmt: skip
        eval_env = wrap_vec_env(eval_env, config, hp, eval_kwargs, training=False)
        callbacks.append(
            SessionEvalCallback(
                eval_env,
                # Absolute: SB3 makes the folder of its log path, and the
                # folder of "evaluations.npz" (a run in ".") is "".
                evaluations=(run_dir / files.evaluations).absolute(),
                best_model=run_dir / "best" / "best_model.zip",
                reseed=config.seed + EVAL_SEED_OFFSET,
                best_so_far=best_mean_return(run_dir),
                n_eval_episodes=config.eval_episodes,
                eval_freq=max(config.eval_freq // n_envs, 1),
                deterministic=True,
                verbose=config.verbose,
            )
        )
    return callbacks, eval_env


def set_torch_threads(n: int) -> None:
    """``torch.set_num_threads(n)``."""
    import torch

    torch.set_num_threads(n)


def save_model(model: Any, venv: Any, run_dir: Path, off_policy: bool) -> None:
    """Save the model, its ``VecNormalize`` statistics and an off-policy replay buffer.

    Each file is written whole or not at all
    (:func:`~train.common.files.atomic_replace`: a temporary file renamed
    over the old one, interrupts held back until it is written), the model
    first, as SB3 and rl-baselines3-zoo do: on a disk too full for all three,
    the model is the one that is kept. The first failure stops the save and
    propagates (the session records it).

    Parameters
    ----------
    model : BaseAlgorithm
        The model.
    venv : VecEnv
        Its training env (statistics saved when it is a ``VecNormalize``).
    run_dir : Path
        The run folder.
    off_policy : bool
        Also save the replay buffer (SAC, TD3).
    """
    from stable_baselines3.common.vec_env import VecNormalize

    atomic_replace(run_dir / MODEL_FILE, lambda tmp: model.save(str(tmp)))
    if isinstance(venv, VecNormalize):
        atomic_replace(run_dir / VECNORMALIZE_FILE, lambda tmp: venv.save(str(tmp)))
    if off_policy and hasattr(model, "save_replay_buffer"):
        atomic_replace(run_dir / REPLAY_BUFFER_FILE, lambda tmp: model.save_replay_buffer(str(tmp)))
    write_safe_files(model, venv, run_dir)  # what evaluation loads with no unpickling


_SET_BY_IRS_TRAIN = {"policy": "the file's policy", "env": "the run", "seed": "--seed",
                     "device": "--device", "verbose": "--verbose"}  # fmt: skip


def check_algo_kwargs(config: TrainConfig, hp: Hyperparams) -> None:
    """Refuse hyperparameters the algorithm's constructor does not take, before any file is made.

    Parameters
    ----------
    config : TrainConfig
        The run (``algo``).
    hp : Hyperparams
        Its resolved hyperparameters (``algo_kwargs``).

    Raises
    ------
    ParameterError
        For a key the constructor has no argument for, or one ``irs-train`` sets.
    """
    cls = algo_class(config.algo)
    params = inspect.signature(cls.__init__).parameters
    takes_any = any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values())
    hidden = {"self", *_SET_BY_IRS_TRAIN}
    accepted = sorted(k for k in params if k not in hidden and not k.startswith("_"))
    for key in hp.algo_kwargs:
        if key in _SET_BY_IRS_TRAIN:
            raise ParameterError(
                f"hyperparameter {key!r} is set by irs-train ({_SET_BY_IRS_TRAIN[key]}), "
                "not by the hyperparameters"
            )
        if key not in params and not takes_any:
            raise ParameterError(
                f"unknown hyperparameter {key!r}: {cls.__name__} takes {', '.join(accepted)}"
            )
