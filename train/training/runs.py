"""The run folder of ``irs-train``: layout, sessions, lock, reading it back.

A run folder (``runs/<env>__<algo>__<seed>__<time>/`` by default) holds:

==========================  ==============================================================
``model.zip``               the trained SB3 model (final, saved when a session ends): a
                            zip of cloudpickled entries, read by ``irs-train --resume``
``vecnormalize.pkl``        the ``VecNormalize`` statistics (when the run normalizes): a
                            pickle, read by ``--resume``
``policy.pt``               the final policy's weights alone (a torch state dict, read with
                            ``weights_only=True``), written beside ``model.zip``
``policy.json``             what rebuilds the policy around them (algorithm, policy name
                            and kwargs, observation and action spaces, a Box or a Dict of
                            Boxes; plain JSON)
``vecnormalize.npz``        the statistics as plain arrays, per key for a Dict observation
                            (when the run normalizes)
``replay_buffer.pkl``       the replay buffer of an off-policy run (SAC, TD3), for ``--resume``
``config.yaml``             the resolved configuration: every ``irs-train`` argument, the
                            hyperparameters, the env kwargs given and every env option after
                            defaults, the residual settings, and one record per training
                            session (written when the session starts, completed when it ends)
``versions.json``           python, numpy, gymnasium, stable-baselines3, torch, irs-gym...
                            and the git commit
``best/``                   ``best_model.zip`` of the evaluation callback (the best mean
                            evaluation return of every session)
``checkpoints/``            ``model_<steps>_steps.zip`` and ``model_vecnormalize_<steps>_steps.pkl``
``evaluations.npz``         the evaluation callback's log (timesteps, returns, lengths)
``monitor.csv``             every training episode's return and length (``VecMonitor``)
``progress.csv``            SB3's logged scalars
``tensorboard/``            the same scalars as TensorBoard events
``.lock``                   who holds the folder's lock (:func:`lock_run_folder`; the lock is
                            on the folder itself, so deleting this file does not free it)
==========================  ==============================================================

Which loader reads which: evaluation (:func:`train.evaluation.learned.load_run`,
``irs-eval``, the shipped ``pretrained:`` runs) reads ``policy.json``,
``policy.pt``, ``vecnormalize.npz`` and ``config.yaml``, none of them a
pickle (:mod:`train.training.policy_files`); it falls back to ``model.zip``
and ``vecnormalize.pkl``, after a one-line warning that the folder must be
trusted, only for a folder without them (an older irs-gym's, or a policy
that plain data cannot describe). ``irs-train --resume`` reads SB3's files
(the optimizer, the schedules, ``replay_buffer.pkl``) through
:mod:`train.training.loading`, after the same warning.

Sessions are append-only. Session ``k`` (0 for the first, 1, 2... for each
``--resume``) writes its own log files (:func:`session_files`):
``monitor.csv``, ``progress.csv`` and ``evaluations.npz`` for session 0,
``monitor_<k>.monitor.csv``, ``progress_<k>.csv`` and ``evaluations_<k>.npz``
after; no session rewrites another's. Its record in ``config.yaml``
(``sessions``) holds ``session``, ``status`` (``running`` while it trains,
and still so after a SIGKILL; ``finished``, ``interrupted`` (Ctrl-C, SIGTERM, SIGHUP)
or ``failed``, with an ``error`` entry when the final save failed),
``pid``, ``host``, ``started``, ``seed`` (its env seed, the run's seed plus
7919 k), ``start_timesteps``, ``resumed_from``, ``files``, and when it ends
``end_timesteps`` and ``wall_s``.

:func:`read_run_config` reads ``config.yaml`` back (a missing or malformed
file is one line naming it); :mod:`train.training.loading` loads the model
and its statistics, and :mod:`train.evaluation.learned` a run as a policy.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from irs_gym.validation import ParameterError
from train.common.cli import MAX_ENVS
from train.common.files import atomic_write_text, load_yaml, yaml_safe
from train.common.lock import folder_lock

__all__ = [
    "CHECKPOINTS_DIR",
    "CONFIG_FILE",
    "MODEL_FILE",
    "REPLAY_BUFFER_FILE",
    "VECNORMALIZE_FILE",
    "VERSIONS_FILE",
    "SessionFiles",
    "best_mean_return",
    "check_run_path",
    "check_run_record",
    "is_run_dir",
    "lock_run_folder",
    "next_session",
    "read_evaluations",
    "read_run_config",
    "run_name",
    "run_totals",
    "session_files",
    "write_run_config",
]

MODEL_FILE = "model.zip"
VECNORMALIZE_FILE = "vecnormalize.pkl"
REPLAY_BUFFER_FILE = "replay_buffer.pkl"
CONFIG_FILE = "config.yaml"
VERSIONS_FILE = "versions.json"
CHECKPOINTS_DIR = "checkpoints"


def run_name(env_id: str, algo: str, seed: int, when: _dt.datetime | None = None) -> str:
    """Default run folder name ``<env>__<algo>__<seed>__<time>`` (``/`` in ids -> ``-``).

    Parameters
    ----------
    env_id : str
        Env id.
    algo : str
        Algorithm name.
    seed : int
        Training seed.
    when : datetime, optional
        Start time (default now, local).

    Returns
    -------
    str
        E.g. ``"IRS-YawTracking-v1__ppo__0__20250101-120000"``.
    """
    when = when or _dt.datetime.now()
    return f"{env_id.replace('/', '-')}__{algo}__{seed}__{when:%Y%m%d-%H%M%S}"


def is_run_dir(path: str | Path) -> bool:
    """Whether ``path`` is a folder with a ``config.yaml`` and a ``model.zip``."""
    p = Path(path)
    return p.is_dir() and (p / CONFIG_FILE).is_file() and (p / MODEL_FILE).is_file()


# ----------------------------------------------------------------- sessions


@dataclass(frozen=True)
class SessionFiles:
    """The log files of one training session (names inside the run folder).

    Attributes
    ----------
    monitor : str
        ``VecMonitor`` episodes (SB3 wants names ending in ``monitor.csv``).
    progress : str
        SB3's logged scalars.
    evaluations : str
        The evaluation callback's log.
    """

    monitor: str
    progress: str
    evaluations: str

    def names(self) -> tuple[str, str, str]:
        """Return the three names."""
        return (self.monitor, self.progress, self.evaluations)


def session_files(session: int) -> SessionFiles:
    """Return the log file names of session ``session`` (see the module docs).

    Parameters
    ----------
    session : int
        Session index (0: the first).

    Returns
    -------
    SessionFiles
        The names.
    """
    if session == 0:
        return SessionFiles("monitor.csv", "progress.csv", "evaluations.npz")
    return SessionFiles(
        f"monitor_{session}.monitor.csv", f"progress_{session}.csv", f"evaluations_{session}.npz"
    )


def next_session(run_dir: str | Path, record: Mapping[str, Any]) -> int:
    """Index of the next session: after every recorded one, and with no log file yet.

    Parameters
    ----------
    run_dir : str or Path
        The run folder.
    record : mapping
        Its configuration (``sessions``).

    Returns
    -------
    int
        The first index past the recorded sessions whose log files do not
        exist (a folder written by an older irs-gym may hold logs of sessions
        it never recorded).
    """
    folder = Path(run_dir)
    recorded = [s.get("session", i) for i, s in enumerate(record.get("sessions") or [])]
    k = max([-1, *[int(i) for i in recorded]]) + 1
    while any((folder / name).exists() for name in session_files(k).names()):
        k += 1
    return k


# --------------------------------------------------------------- the folder


def check_run_path(path: str | Path, name: str = "--out") -> Path:
    """Refuse a run folder path that cannot be a folder (it, or a parent, is a file).

    Parameters
    ----------
    path : str or Path
        The run folder (it need not exist).
    name : str, optional
        Used in the message.

    Returns
    -------
    Path
        The path.

    Raises
    ------
    ParameterError
        If the path or one of its parents exists and is not a folder.
    """
    p = Path(path)
    for candidate in (p, *p.parents):
        if candidate.exists() or candidate.is_symlink():
            if not candidate.is_dir():
                what = "is" if candidate == p else f"is under {str(candidate)!r}, which is"
                raise ParameterError(f"{name} {str(p)!r} {what} a file, not a folder")
            break
    return p


@contextlib.contextmanager
def lock_run_folder(run_dir: str | Path) -> Iterator[Path]:
    """Hold a run folder's lock: one process writes a run folder at a time.

    Parameters
    ----------
    run_dir : str or Path
        The run folder (it must exist).

    Yields
    ------
    Path
        The lock file (``.lock`` in the folder).

    Raises
    ------
    ParameterError
        If another process holds it (one line naming its pid).
    """
    folder = str(run_dir)
    with folder_lock(
        run_dir,
        lambda holder: (
            f"run folder {folder!r} is in use by another training process "
            f"({holder}); wait for it to end or use another --out"
        ),
    ) as path:
        yield path


# ------------------------------------------------------------------ config


def _malformed(path: Path, what: str) -> ParameterError:
    return ParameterError(f"{str(path)!r} is not a valid irs-train config: {what}")


def read_run_config(run_dir: str | Path, *, require_model: bool = True) -> dict[str, Any]:
    """Read a run folder's ``config.yaml``.

    Parameters
    ----------
    run_dir : str or Path
        The run folder.
    require_model : bool, optional
        Also require ``model.zip`` (False for a resume, which may start from a
        checkpoint).

    Returns
    -------
    dict
        The configuration.

    Raises
    ------
    ParameterError
        If the folder, its ``config.yaml`` or ``model.zip`` is missing, or
        ``config.yaml`` is not valid YAML or not an irs-train config (one line
        naming the file).
    """
    p = Path(run_dir)
    if not p.is_dir():
        raise ParameterError(f"run folder {str(p)!r} does not exist")
    for name in (CONFIG_FILE, MODEL_FILE) if require_model else (CONFIG_FILE,):
        if not (p / name).is_file():
            raise ParameterError(f"{str(p)!r} is not a run folder: it has no {name}")
    path = p / CONFIG_FILE
    try:
        data = load_yaml(path.read_text())
    except yaml.YAMLError as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ParameterError(f"{str(path)!r} is not valid YAML: {first}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ParameterError(f"cannot read {str(path)!r}: {exc}") from None
    if not isinstance(data, dict) or not isinstance(data.get("irs_train"), dict):
        raise ParameterError(f"{str(path)!r} is not an irs-train config")
    return data


def check_run_record(record: Mapping[str, Any], path: str | Path) -> None:
    """Check that a ``config.yaml`` holds what a resume reads.

    Parameters
    ----------
    record : mapping
        The configuration (:func:`read_run_config`).
    path : str or Path
        The file, for the message.

    Raises
    ------
    ParameterError
        Naming the file and the first missing or malformed entry.
    """
    path = Path(path)
    for key in ("hyperparams", "resolved"):
        if not isinstance(record.get(key), dict):
            raise _malformed(path, f"{key!r} must be a mapping, got {record.get(key)!r}")
    for key in ("timesteps", "n_envs"):
        value = record["resolved"].get(key)
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise _malformed(path, f"resolved.{key} must be an int >= 1, got {value!r}")
    if record["resolved"]["n_envs"] > MAX_ENVS:
        raise _malformed(
            path, f"resolved.n_envs must be at most {MAX_ENVS}, got {record['resolved']['n_envs']}"
        )
    for key in ("env_kwargs", "eval_env_kwargs"):
        if record.get(key) is not None and not isinstance(record[key], dict):
            raise _malformed(path, f"{key!r} must be a mapping, got {record[key]!r}")
    sessions = record.get("sessions", [])
    if not isinstance(sessions, list) or not all(isinstance(s, dict) for s in sessions):
        raise _malformed(path, f"'sessions' must be a list of mappings, got {sessions!r}")


def write_run_config(run_dir: str | Path, record: Mapping[str, Any]) -> None:
    """Write ``config.yaml`` whole or not at all (a kill never leaves half a file).

    Parameters
    ----------
    run_dir : str or Path
        The run folder.
    record : mapping
        The configuration (made :func:`~train.common.files.yaml_safe`).
    """
    text = yaml.safe_dump(yaml_safe(record), sort_keys=False)
    atomic_write_text(Path(run_dir) / CONFIG_FILE, text)


def run_totals(config: Mapping[str, Any]) -> tuple[int, float]:
    """Env steps trained and training wall time of a run, from its ``config.yaml``.

    Parameters
    ----------
    config : mapping
        A run's configuration (:func:`read_run_config`).

    Returns
    -------
    timesteps : int
        The model's step count after its last session [env steps] (the
        planned budget when no session has finished).
    wall_s : float
        Wall time of every session that ended, summed [s] (a killed session
        has none).
    """
    resolved = config["resolved"]
    timesteps = int(resolved.get("num_timesteps", resolved["timesteps"]))
    walls = [s.get("wall_s") for s in config.get("sessions", [])]
    return timesteps, float(sum(w for w in walls if isinstance(w, int | float)))


# ------------------------------------------------------------- evaluations


def read_evaluations(run_dir: str | Path) -> list[tuple[str, dict[str, np.ndarray]]]:
    """Return the evaluation logs of every session that has one, in session order.

    Parameters
    ----------
    run_dir : str or Path
        The run folder.

    Returns
    -------
    list of (str, dict)
        File name and its arrays (``timesteps``, ``results``, ``ep_lengths``);
        a file that cannot be read is left out.
    """
    folder = Path(run_dir)
    names = ["evaluations.npz"]
    numbered = []
    for path in folder.glob("evaluations_*.npz"):
        index = path.stem.removeprefix("evaluations_")
        if index.isdigit():
            numbered.append((int(index), path.name))
    names += [name for _, name in sorted(numbered)]
    out = []
    for name in names:
        path = folder / name
        if not path.is_file():
            continue
        try:
            with np.load(path) as data:
                out.append((name, {k: np.asarray(data[k]) for k in data.files}))
        except (OSError, ValueError, EOFError, KeyError):
            continue
    return out


def best_mean_return(run_dir: str | Path) -> float:
    """Return the best mean evaluation return of every session's log (``-inf``: none).

    Parameters
    ----------
    run_dir : str or Path
        The run folder.

    Returns
    -------
    float
        ``max`` over evaluations of the mean return of its episodes.
    """
    best = -math.inf
    for _, data in read_evaluations(run_dir):
        results = np.asarray(data.get("results", []), dtype=float)
        if results.ndim == 2 and results.shape[0] > 0 and results.shape[1] > 0:
            best = max(best, float(np.max(np.mean(results, axis=1))))
    return best
