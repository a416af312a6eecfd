"""Training sessions: a fresh run, a resumed one (``run_training``, ``resume_training``).

Hyperparameters come from ``train/hyperparams/<algo>.yml`` (the
rl-baselines3-zoo format, one entry per env id; see
:mod:`train.training.hyperparams`); the run's hyperparameter overrides
replace entries and its env options go on top of the file's ``env_kwargs``.
The run folder is described in :mod:`train.training.runs`; the command line
is :mod:`train.commands.train` (``irs-train``).

Every session, fresh or resumed, CLI or Python:

1. checks everything it can before it touches a file (arguments,
   hyperparameter names, env options, the ``--out`` path; for a resume the
   run's ``config.yaml`` and the model it starts from, :mod:`train.training.loading`);
2. holds the run folder's lock (:func:`~train.training.runs.lock_run_folder`)
   until it ends: a second process writing the folder is refused, naming
   the owner's pid;
3. records itself in ``config.yaml`` (status ``running``) before it trains,
   and writes its own log files; no earlier session's file is rewritten;
4. if it fails before training starts (a hyperparameter value the algorithm
   rejects, an unreadable replay buffer), removes what it made, so the next
   good command works;
5. once training has started, saves the model and completes its record
   however it ends (``finished``, ``interrupted`` by Ctrl-C, SIGTERM or
   SIGHUP, ``failed``); a SIGKILL leaves the record ``running`` and every
   file whole (:mod:`train.training.logs`). An interrupt that arrives while
   a file is being written waits until it is complete
   (:func:`~train.common.signals.deferred_interrupts`). A final save that
   fails (a full disk) keeps the files it did not get to as they were, and
   records the session ``failed`` with an ``error`` entry: the folder
   resumes from its last checkpoint.

Step 1 is :func:`train.training.preflight.check_training` alone: ``irs-sweep --dry-run``
checks every run of a sweep with it.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import os
import shutil
import socket
import sys
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tqdm import TqdmExperimentalWarning

from irs_gym.validation import ParameterError, check_positive_int
from train.common.cli import status
from train.common.errors import one_line
from train.common.files import atomic_write_text, write_json
from train.common.lock import LOCK_FILE
from train.common.signals import deferred_interrupts
from train.common.versions import versions
from train.training.algos import algo_class, policy_class
from train.training.build import (
    make_callbacks,
    make_logger,
    save_model,
    set_torch_threads,
    with_residual,
    wrap_vec_env,
)
from train.training.config import TrainConfig
from train.training.env_options import env_kwargs_from_mapping, resolved_env_options
from train.training.hyperparams import Hyperparams, resolve_hyperparams
from train.training.loading import ResumePoint, resume_point, trust_warning
from train.training.preflight import check_training
from train.training.residual import zero_correction
from train.training.runs import (
    CONFIG_FILE,
    REPLAY_BUFFER_FILE,
    VERSIONS_FILE,
    check_run_path,
    check_run_record,
    lock_run_folder,
    next_session,
    read_run_config,
    run_name,
    session_files,
    write_run_config,
)
from train.training.vec_env import make_vec_env

__all__ = ["SESSION_SEED_STEP", "resume_training", "run_training"]

SESSION_SEED_STEP = 7919
"""Session ``k`` seeds its envs (and, resumed, the model) with the run's seed + ``k`` x this."""


class _StartGuard:
    # What a session start made, removed again if the start fails: the run
    # folder if the start created it, else every new file and folder, and
    # config.yaml restored as it was.
    def __init__(self, run_dir: Path, *, created: bool) -> None:
        self.run_dir = run_dir
        self.created = created
        self.before = self._entries()
        config = run_dir / CONFIG_FILE
        self.config_text = config.read_text() if config.is_file() else None

    def _entries(self) -> set[str]:
        out = set()
        for root, dirs, files in os.walk(self.run_dir):
            for name in [*dirs, *files]:
                out.add(os.path.relpath(os.path.join(root, name), self.run_dir))
        return out

    def rollback(self) -> None:
        if self.created:
            shutil.rmtree(self.run_dir, ignore_errors=True)
            return
        for rel in sorted(self._entries() - self.before - {LOCK_FILE}, reverse=True):
            path = self.run_dir / rel
            if path.is_dir() and not path.is_symlink():
                shutil.rmtree(path, ignore_errors=True)
            else:
                path.unlink(missing_ok=True)
        if self.config_text is not None:
            atomic_write_text(self.run_dir / CONFIG_FILE, self.config_text)


@dataclass
class _Session:
    # One session, built and recorded, ready to learn.
    config: TrainConfig
    run_dir: Path
    record: dict[str, Any]
    entry: dict[str, Any]
    timesteps: int
    n_envs: int
    venv: Any
    model: Any
    callbacks: list[Any]
    eval_env: Any
    resumed: bool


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
        For a bad argument, hyperparameter or env option (before any file is
        made), an ``out`` folder that already holds a run (use
        :func:`resume_training`) or that another process is writing.
    """
    checked = check_training(config)
    hp, env_kwargs, eval_kwargs = checked.hp, checked.env_kwargs, checked.eval_kwargs
    timesteps, n_envs = checked.timesteps, checked.n_envs
    started = _dt.datetime.now()
    run_dir = (
        Path(config.out)
        if config.out
        else Path(config.runs_dir) / run_name(config.env_id, config.algo, config.seed, started)
    )
    check_run_path(run_dir)
    _refuse_existing_run(run_dir)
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
    created = not run_dir.exists()
    run_dir.mkdir(parents=True, exist_ok=True)
    with lock_run_folder(run_dir):
        # Another process may have started a run here meanwhile.
        _refuse_existing_run(run_dir, holding_lock=True)
        guard = _StartGuard(run_dir, created=created)
        set_torch_threads(config.torch_threads)
        session = _start(config, hp, record, run_dir, n_envs, timesteps, 0, started, None, guard)
        _learn(session)
        _choose_authority(config, run_dir)
    return run_dir


def _choose_authority(config: TrainConfig, run_dir: Path) -> None:
    # A residual run's authority, on the validation cars (residual_gate).
    if config.residual is None:
        return
    from train.training.residual_gate import select_authority

    quiet = not config.progress_bar and config.verbose == 0
    schedule = select_authority(run_dir)["schedule"]
    gains = ", ".join(
        f"{g:g} at {u:g}" for u, g in zip(schedule["speeds"], schedule["gains"], strict=True)
    )
    status(f"irs-train: residual gain chosen on the validation cars: {gains} m/s", quiet=quiet)


def _refuse_existing_run(run_dir: Path, *, holding_lock: bool = False) -> None:
    if (run_dir / CONFIG_FILE).exists():
        if not holding_lock:
            with lock_run_folder(run_dir):  # a run in progress: name its process
                pass
        raise ParameterError(
            f"run folder {str(run_dir)!r} already holds a run; "
            f"use --resume {run_dir} or another --out"
        )


def resume_training(
    run_dir: str | Path,
    timesteps: int | None = None,
    *,
    progress_bar: bool = True,
    torch_threads: int | None = None,
) -> Path:
    """Continue a run for more steps (the step count continues) in a new session.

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

    Raises
    ------
    ParameterError
        For a bad argument, a folder that is not a run or that another
        process is writing, a malformed ``config.yaml``, or no loadable model
        (``model.zip`` and every checkpoint corrupt): refused before any file
        is touched.
    """
    run_dir = Path(run_dir)
    if timesteps is not None:
        check_positive_int(timesteps, "timesteps")
    if torch_threads is not None:
        check_positive_int(torch_threads, "torch_threads")
    if not run_dir.is_dir() or not (run_dir / CONFIG_FILE).is_file():
        raise ParameterError(f"cannot resume {str(run_dir)!r}: no {CONFIG_FILE} in it")
    read_run_config(run_dir, require_model=False)  # a malformed file fails before the lock
    with lock_run_folder(run_dir):
        record = read_run_config(run_dir, require_model=False)
        config, hp = _resumed_config(record, run_dir, progress_bar, torch_threads)
        trust_warning(run_dir, "a resume needs SB3's full load", "irs-train")
        point = resume_point(
            run_dir, algo_class(config.algo), normalize=hp.normalize is not None,
            device=config.device,
        )  # fmt: skip
        for skipped in point.skipped:
            where = point.model.relative_to(run_dir)
            print(f"irs-train: warning: {skipped}; resuming from {where}", file=sys.stderr)
        steps = timesteps if timesteps is not None else int(record["resolved"]["timesteps"])
        session = next_session(run_dir, record)
        guard = _StartGuard(run_dir, created=False)
        set_torch_threads(config.torch_threads)
        n_envs = int(record["resolved"]["n_envs"])
        started = _dt.datetime.now()
        parts = _start(config, hp, record, run_dir, n_envs, steps, session, started, point, guard)
        _learn(parts)
        _choose_authority(config, run_dir)
    return run_dir


def _resumed_config(
    record: dict[str, Any], run_dir: Path, progress_bar: bool, torch_threads: int | None
) -> tuple[TrainConfig, Hyperparams]:
    # The run's TrainConfig and hyperparameters, read back from config.yaml;
    # anything wrong there is one line naming the file.
    path = run_dir / CONFIG_FILE
    check_run_record(record, path)
    if not isinstance(record.get("sessions"), list):
        raise ParameterError(
            f"{str(path)!r} is not a valid irs-train config: it has no 'sessions' list"
        )
    fields_ = {f.name for f in dataclasses.fields(TrainConfig)}
    try:
        args = {k: v for k, v in record["irs_train"].items() if k in fields_}
        args["env_kwargs"] = env_kwargs_from_mapping(args.get("env_kwargs"))
        args["progress_bar"] = progress_bar
        if torch_threads is not None:
            args["torch_threads"] = torch_threads
        config = TrainConfig(**args)
        hp = resolve_hyperparams(record["hyperparams"], n_actions=1)
    except (ParameterError, TypeError) as exc:
        raise ParameterError(f"{str(path)!r} is not a valid irs-train config: {exc}") from None
    return config, hp


def _start(
    config: TrainConfig,
    hp: Hyperparams,
    record: dict[str, Any],
    run_dir: Path,
    n_envs: int,
    timesteps: int,
    session: int,
    started: _dt.datetime,
    point: ResumePoint | None,
    guard: _StartGuard,
) -> _Session:
    # Record the session in config.yaml, then build its envs, model and
    # callbacks; a failure on the way removes what the start made.
    files = session_files(session)
    seed = config.seed + SESSION_SEED_STEP * session
    entry: dict[str, Any] = {
        "session": session,
        "status": "running",
        "pid": os.getpid(),
        "host": socket.gethostname(),
        "started": started.isoformat(timespec="seconds"),
        "seed": seed,
        "start_timesteps": 0 if point is None else int(point.timesteps or 0),
        "resumed_from": None if point is None else str(point.model.relative_to(run_dir)),
        "files": dataclasses.asdict(files),
    }
    record["sessions"].append(entry)
    try:
        write_run_config(run_dir, record)
        if point is None:
            write_json(run_dir / VERSIONS_FILE, versions())
        venv, model = _build_model(config, hp, record, run_dir, n_envs, seed, files, point)
        try:
            model.set_logger(make_logger(run_dir, files, config.tensorboard))
            eval_kwargs = record.get("eval_env_kwargs")
            if eval_kwargs:
                eval_kwargs = env_kwargs_from_mapping(eval_kwargs, "eval_env_kwargs")
            callbacks, eval_env = make_callbacks(config, hp, run_dir, n_envs, eval_kwargs, files)
        except BaseException:
            venv.close()
            raise
    except BaseException:
        guard.rollback()
        raise
    from stable_baselines3.common.vec_env import VecNormalize

    if eval_env is not None and isinstance(venv, VecNormalize):
        eval_env.obs_rms = venv.obs_rms
    entry["start_timesteps"] = int(model.num_timesteps)
    return _Session(
        config, run_dir, record, entry, timesteps, n_envs, venv, model, callbacks, eval_env,
        resumed=point is not None,
    )  # fmt: skip


def _build_model(
    config: TrainConfig,
    hp: Hyperparams,
    record: dict[str, Any],
    run_dir: Path,
    n_envs: int,
    seed: int,
    files: Any,
    point: ResumePoint | None,
) -> tuple[Any, Any]:
    # The session's monitored (residual, normalized) vector env and its model:
    # new, or loaded from the resume point and reseeded with the session's seed.
    from stable_baselines3.common.vec_env import VecNormalize

    # (As a resumed session reads them back from config.yaml: lists as tuples.)
    env_kwargs = env_kwargs_from_mapping(record["env_kwargs"])
    venv = make_vec_env(
        config.env_id,
        n_envs,
        config.vec,
        env_kwargs,
        seed=seed,
        monitor_path=str(run_dir / files.monitor),
        env_wrappers=hp.make_wrappers(),
    )
    cls = algo_class(config.algo)
    try:
        if point is not None and point.normalizer is not None and hp.normalize is not None:
            inner = with_residual(venv, config, env_kwargs)
            try:
                venv = VecNormalize.load(str(point.normalizer), inner)
            except (AssertionError, ValueError) as exc:  # statistics of another env
                raise ParameterError(
                    f"{str(point.normalizer)!r} does not fit the run's env "
                    f"{inner.observation_space.shape}: {one_line(exc)}"
                ) from None
            venv.training = True
        else:
            venv = wrap_vec_env(venv, config, hp, env_kwargs, training=True)
        if point is None:
            try:
                model = cls(
                    policy_class(hp.policy), venv, seed=config.seed, device=config.device,
                    verbose=config.verbose, **hp.algo_kwargs,
                )  # fmt: skip
            except (AssertionError, TypeError, ValueError) as exc:
                raise ParameterError(
                    f"{config.algo} rejects the hyperparameters: {one_line(exc)}"
                ) from None
            if config.residual is not None:
                zero_correction(model)  # a residual starts as exactly its base
            return venv, model
        try:
            model = cls.load(str(point.model), env=venv, device=config.device)
        except (AssertionError, ValueError) as exc:  # a model of another env
            raise ParameterError(
                f"{str(point.model)!r} does not fit the run's env: {one_line(exc)}"
            ) from None
        model.set_random_seed(seed)  # SB3's load reseeds with the run's own seed
        buffer = run_dir / REPLAY_BUFFER_FILE
        if config.algo in ("sac", "td3") and buffer.is_file():
            try:
                model.load_replay_buffer(str(buffer))
            except Exception as exc:  # unpickling a bad file fails in many ways
                raise ParameterError(
                    f"{str(buffer)!r} holds no readable replay buffer (truncated or corrupt: "
                    f"{one_line(exc)})"
                ) from None
    except BaseException:
        venv.close()  # close monitor.csv
        raise
    return venv, model


def _learn(s: _Session) -> None:
    # Train; however it ends, save the model and complete the session's record.
    config, model = s.config, s.model
    start_steps = int(model.num_timesteps)
    quiet = not config.progress_bar and config.verbose == 0
    status(
        f"irs-train: {config.algo} on {config.env_id}, {s.n_envs} {config.vec} envs, "
        f"{s.timesteps} steps from {start_steps}, run folder {s.run_dir}",
        quiet=quiet,
    )
    outcome = "failed"
    t0 = time.perf_counter()
    try:
        with warnings.catch_warnings():
            # SB3's progress bar is tqdm's rich bar, which announces itself as
            # experimental on every use; that notice is not ours to act on.
            warnings.filterwarnings("ignore", category=TqdmExperimentalWarning)
            model.learn(
                total_timesteps=s.timesteps,
                callback=s.callbacks,
                progress_bar=config.progress_bar,
                reset_num_timesteps=not s.resumed,
            )
        outcome = "finished"
    except KeyboardInterrupt:
        outcome = "interrupted"
        raise
    finally:
        wall = time.perf_counter() - t0
        with deferred_interrupts():  # a second Ctrl-C waits for the save and the record
            _end(s, outcome, wall)
    steps = model.num_timesteps - start_steps
    status(
        f"irs-train: {steps} steps in {wall:.1f} s ({steps / max(wall, 1e-9):.0f} steps/s); "
        f"saved {s.run_dir}",
        quiet=quiet,
    )


def _end(s: _Session, outcome: str, wall: float) -> None:
    # Save the model and complete the session's record; a save that fails is
    # recorded (status failed, the error, resume from the last checkpoint)
    # and raised once the record is written and the envs are closed.
    model = s.model
    error: BaseException | None = None
    try:
        save_model(model, s.venv, s.run_dir, s.config.algo in ("sac", "td3"))
    except Exception as exc:  # a full disk: OSError, or torch's RuntimeError
        error = exc
    s.entry.update(status=outcome, end_timesteps=int(model.num_timesteps), wall_s=round(wall, 2))
    if error is None:
        s.record["resolved"]["num_timesteps"] = int(model.num_timesteps)
    else:
        s.entry["status"] = "failed"
        s.entry["error"] = f"final save failed: {one_line(error)}"
    try:
        write_run_config(s.run_dir, s.record)
    finally:
        model.logger.close()
        s.venv.close()
        if s.eval_env is not None:
            s.eval_env.close()
    if error is not None:
        raise OSError(
            f"could not save the model in {str(s.run_dir)!r} ({one_line(error)}); the session is "
            "recorded failed, and --resume continues from the last complete model or checkpoint"
        ) from error
