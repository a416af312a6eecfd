"""Training sessions: a fresh run (:func:`run_training`), a resumed one (:func:`resume_training`).

Hyperparameters come from ``train/hyperparams/<algo>.yml`` (the
rl-baselines3-zoo format, one entry per env id; see
:mod:`train.training.hyperparams`); the run's hyperparameter overrides
replace entries and its env options go on top of the file's ``env_kwargs``.
The run folder is described in :mod:`train.training.runs`; the command line
is :mod:`train.commands.train` (``irs-train``).
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import re
import time
import warnings
from pathlib import Path
from typing import Any

import yaml
from tqdm import TqdmExperimentalWarning

from irs_gym.validation import ParameterError, check_positive_int
from train.common.cli import status
from train.common.files import write_json, write_yaml
from train.common.versions import versions
from train.training.algos import algo_class
from train.training.build import (
    eval_env_kwargs,
    make_callbacks,
    make_logger,
    resolved_hyperparams,
    save_model,
    set_torch_threads,
    training_env_kwargs,
    with_residual,
    wrap_vec_env,
)
from train.training.config import TrainConfig
from train.training.env_options import env_kwargs_from_mapping, resolved_env_options
from train.training.hyperparams import Hyperparams, resolve_hyperparams
from train.training.runs import (
    CONFIG_FILE,
    MODEL_FILE,
    REPLAY_BUFFER_FILE,
    VECNORMALIZE_FILE,
    VERSIONS_FILE,
    run_name,
)
from train.training.vec_env import make_vec_env

__all__ = ["resume_training", "run_training"]


def _session_record(start: int, end: int, started: _dt.datetime, wall: float) -> dict[str, Any]:
    return {
        "start_timesteps": int(start),
        "end_timesteps": int(end),
        "started": started.isoformat(timespec="seconds"),
        "wall_s": round(wall, 2),
    }


def run_training(config: TrainConfig) -> Path:
    """Train a policy and write its run folder.

    Parameters
    ----------
    config : TrainConfig
        The run's configuration.

    Returns
    -------
    Path
        The run folder (see :mod:`train.training.runs`).

    Raises
    ------
    ParameterError
        For a bad argument, hyperparameter or env option, or an ``out``
        folder that already holds a run (use :func:`resume_training`).
    """
    hp = resolved_hyperparams(config)
    env_kwargs = training_env_kwargs(config, hp)
    timesteps = config.timesteps if config.timesteps is not None else hp.n_timesteps
    if timesteps is None:
        raise ParameterError(
            f"no --timesteps given and the {config.algo} entry of {config.env_id} "
            "has no n_timesteps"
        )
    n_envs = config.n_envs if config.n_envs is not None else hp.n_envs
    started = _dt.datetime.now()
    run_dir = (
        Path(config.out)
        if config.out
        else Path(config.runs_dir) / run_name(config.env_id, config.algo, config.seed, started)
    )
    if (run_dir / CONFIG_FILE).exists():
        raise ParameterError(
            f"run folder {str(run_dir)!r} already holds a run; "
            f"use --resume {run_dir} or another --out"
        )
    run_dir.mkdir(parents=True, exist_ok=True)
    eval_kwargs = eval_env_kwargs(config, env_kwargs)
    record: dict[str, Any] = {
        "irs_train": config.to_dict(),
        "resolved": {"timesteps": timesteps, "n_envs": n_envs, "run_dir": str(run_dir)},
        "hyperparams": hp.raw,
        "env_id": config.env_id,
        "env_kwargs": env_kwargs,
        "env_options": resolved_env_options(config.env_id, env_kwargs),
        "eval_env_kwargs": eval_kwargs,
        "residual": None
        if config.residual is None
        else {"base": config.residual, "scale": config.residual_scale},
        "normalize": hp.normalize,
        "sessions": [],
    }
    write_yaml(run_dir / CONFIG_FILE, record)
    write_json(run_dir / VERSIONS_FILE, versions())
    set_torch_threads(config.torch_threads)
    return _learn(config, hp, record, run_dir, n_envs, timesteps, session=0, started=started)


def _learn(
    config: TrainConfig,
    hp: Hyperparams,
    record: dict[str, Any],
    run_dir: Path,
    n_envs: int,
    timesteps: int,
    *,
    session: int,
    started: _dt.datetime,
    model_path: Path | None = None,
    vecnormalize_path: Path | None = None,
) -> Path:
    from stable_baselines3.common.vec_env import VecNormalize

    # (As a resumed session reads them back from config.yaml: lists as tuples.)
    env_kwargs = env_kwargs_from_mapping(record["env_kwargs"])
    eval_kwargs = record.get("eval_env_kwargs")
    if eval_kwargs:
        eval_kwargs = env_kwargs_from_mapping(eval_kwargs, "eval_env_kwargs")
    venv = make_vec_env(
        config.env_id,
        n_envs,
        config.vec,
        env_kwargs,
        seed=config.seed + 7919 * session,
        monitor_path=str(run_dir / ("monitor.csv" if session == 0 else f"monitor_{session}.csv")),
        env_wrappers=hp.make_wrappers(),
    )
    if vecnormalize_path is not None and hp.normalize is not None:
        venv = VecNormalize.load(str(vecnormalize_path), with_residual(venv, config, env_kwargs))
        venv.training = True
    else:
        venv = wrap_vec_env(venv, config, hp, env_kwargs, training=True)
    cls = algo_class(config.algo)
    off_policy = config.algo in ("sac", "td3")
    try:
        if model_path is None:
            model = cls(
                hp.policy,
                venv,
                seed=config.seed,
                device=config.device,
                verbose=config.verbose,
                **hp.algo_kwargs,
            )
        else:
            model = cls.load(str(model_path), env=venv, device=config.device)
            buffer = run_dir / REPLAY_BUFFER_FILE
            if off_policy and buffer.is_file():
                model.load_replay_buffer(str(buffer))
    except BaseException:
        venv.close()  # e.g. a hyperparameter the algorithm does not take: close monitor.csv
        raise
    model.set_logger(make_logger(run_dir, session, config.tensorboard))
    callbacks, eval_env = make_callbacks(config, hp, run_dir, n_envs, eval_kwargs)
    if eval_env is not None and isinstance(venv, VecNormalize):
        eval_env.obs_rms = venv.obs_rms
    start_steps = int(model.num_timesteps)
    status(
        f"irs-train: {config.algo} on {config.env_id}, {n_envs} {config.vec} envs, "
        f"{timesteps} steps from {start_steps}, run folder {run_dir}",
        quiet=not config.progress_bar and config.verbose == 0,
    )
    t0 = time.perf_counter()
    try:
        with warnings.catch_warnings():
            # SB3's progress bar is tqdm's rich bar, which announces itself as
            # experimental on every use; that notice is not ours to act on.
            warnings.filterwarnings("ignore", category=TqdmExperimentalWarning)
            model.learn(
                total_timesteps=timesteps,
                callback=callbacks,
                progress_bar=config.progress_bar,
                reset_num_timesteps=session == 0 and model_path is None,
            )
    finally:
        wall = time.perf_counter() - t0
        save_model(model, venv, run_dir, off_policy)
        record["sessions"].append(_session_record(start_steps, model.num_timesteps, started, wall))
        record["resolved"]["num_timesteps"] = int(model.num_timesteps)
        write_yaml(run_dir / CONFIG_FILE, record)
        model.logger.close()
        venv.close()
        if eval_env is not None:
            eval_env.close()
    status(
        f"irs-train: {model.num_timesteps - start_steps} steps in {wall:.1f} s "
        f"({(model.num_timesteps - start_steps) / max(wall, 1e-9):.0f} steps/s); saved {run_dir}",
        quiet=not config.progress_bar and config.verbose == 0,
    )
    return run_dir


def _latest_checkpoint(run_dir: Path) -> tuple[Path | None, Path | None]:
    folder = run_dir / "checkpoints"
    best: tuple[int, Path] | None = None
    for path in folder.glob("model_*_steps.zip") if folder.is_dir() else ():
        match = re.fullmatch(r"model_(\d+)_steps\.zip", path.name)
        if match and (best is None or int(match.group(1)) > best[0]):
            best = (int(match.group(1)), path)
    if best is None:
        return None, None
    stats = folder / f"model_vecnormalize_{best[0]}_steps.pkl"
    return best[1], stats if stats.is_file() else None


def resume_training(
    run_dir: str | Path,
    timesteps: int | None = None,
    *,
    progress_bar: bool = True,
    torch_threads: int | None = None,
) -> Path:
    """Continue a run for more steps (the step count continues).

    Parameters
    ----------
    run_dir : str or Path
        The run folder.
    timesteps : int, optional
        Additional env steps; default the run's original budget.
    progress_bar : bool, optional
        Show SB3's progress bar.
    torch_threads : int, optional
        ``torch.set_num_threads``; default the run's.

    Returns
    -------
    Path
        The run folder (model, statistics and ``config.yaml`` updated).
    """
    run_dir = Path(run_dir)
    if not run_dir.is_dir() or not (run_dir / CONFIG_FILE).is_file():
        raise ParameterError(f"cannot resume {str(run_dir)!r}: no {CONFIG_FILE} in it")
    record = yaml.safe_load((run_dir / CONFIG_FILE).read_text())
    fields_ = {f.name for f in dataclasses.fields(TrainConfig)}
    args = {k: v for k, v in record["irs_train"].items() if k in fields_}
    args["env_kwargs"] = env_kwargs_from_mapping(args.get("env_kwargs"))
    args["progress_bar"] = progress_bar
    if torch_threads is not None:
        args["torch_threads"] = torch_threads
    config = TrainConfig(**args)
    hp = resolve_hyperparams(record["hyperparams"], n_actions=1)
    model_path: Path | None = run_dir / MODEL_FILE
    stats_path: Path | None = run_dir / VECNORMALIZE_FILE
    if not model_path.is_file():
        model_path, stats_path = _latest_checkpoint(run_dir)
        if model_path is None:
            raise ParameterError(
                f"cannot resume {str(run_dir)!r}: no {MODEL_FILE} and no checkpoint"
            )
    if stats_path is not None and not stats_path.is_file():
        stats_path = None
    if hp.normalize is not None and stats_path is None:
        raise ParameterError(
            f"cannot resume {str(run_dir)!r}: its VecNormalize statistics are missing"
        )
    steps = timesteps if timesteps is not None else int(record["resolved"]["timesteps"])
    check_positive_int(steps, "timesteps")
    set_torch_threads(config.torch_threads)
    return _learn(
        config,
        hp,
        record,
        run_dir,
        int(record["resolved"]["n_envs"]),
        steps,
        session=len(record["sessions"]),
        started=_dt.datetime.now(),
        model_path=model_path,
        vecnormalize_path=stats_path,
    )
