"""The run folder of ``irs-train``: layout, naming, versions, resolved configuration.

A run folder (``runs/<env>__<algo>__<seed>__<time>/`` by default) holds:

======================  ==================================================================
``model.zip``           the trained SB3 model (final)
``vecnormalize.pkl``    the ``VecNormalize`` statistics (when the run normalizes)
``replay_buffer.pkl``   the replay buffer of an off-policy run (SAC, TD3), for ``--resume``
``config.yaml``         the resolved configuration: every ``irs-train`` argument, the
                        hyperparameters, the env kwargs given and every env option after
                        defaults, the residual settings, the training sessions
``versions.json``       python, numpy, gymnasium, stable-baselines3, torch, irs-gym...
                        and the git commit
``best/``               ``best_model.zip`` (+ statistics) of the evaluation callback
``checkpoints/``        ``model_<steps>_steps.zip`` and ``model_vecnormalize_<steps>_steps.pkl``
``evaluations.npz``     the evaluation callback's log (timesteps, returns, lengths)
``monitor.csv``         every training episode's return and length (``VecMonitor``)
``progress.csv``        SB3's logged scalars (``progress_<k>.csv`` for resumed sessions)
``tensorboard/``        the same scalars as TensorBoard events
======================  ==================================================================

:func:`read_run_config` reads ``config.yaml`` back; :mod:`train.evaluation.learned`
loads a run as a policy.
"""

from __future__ import annotations

import datetime as _dt
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from irs_gym.validation import ParameterError

__all__ = [
    "CONFIG_FILE",
    "MODEL_FILE",
    "REPLAY_BUFFER_FILE",
    "VECNORMALIZE_FILE",
    "VERSIONS_FILE",
    "is_run_dir",
    "read_run_config",
    "run_name",
    "run_totals",
]

MODEL_FILE = "model.zip"
VECNORMALIZE_FILE = "vecnormalize.pkl"
REPLAY_BUFFER_FILE = "replay_buffer.pkl"
CONFIG_FILE = "config.yaml"
VERSIONS_FILE = "versions.json"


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
        E.g. ``"IRS-YawTracking-v0__ppo__0__20250101-120000"``.
    """
    when = when or _dt.datetime.now()
    return f"{env_id.replace('/', '-')}__{algo}__{seed}__{when:%Y%m%d-%H%M%S}"


def is_run_dir(path: str | Path) -> bool:
    """Whether ``path`` is a folder with a ``config.yaml`` and a ``model.zip``."""
    p = Path(path)
    return p.is_dir() and (p / CONFIG_FILE).is_file() and (p / MODEL_FILE).is_file()


def read_run_config(run_dir: str | Path) -> dict[str, Any]:
    """Read a run folder's ``config.yaml``.

    Parameters
    ----------
    run_dir : str or Path
        The run folder.

    Returns
    -------
    dict
        The configuration.

    Raises
    ------
    ParameterError
        If the folder or its ``config.yaml``/``model.zip`` is missing.
    """
    p = Path(run_dir)
    if not p.is_dir():
        raise ParameterError(f"run folder {str(p)!r} does not exist")
    for name in (CONFIG_FILE, MODEL_FILE):
        if not (p / name).is_file():
            raise ParameterError(f"{str(p)!r} is not a run folder: it has no {name}")
    data = yaml.safe_load((p / CONFIG_FILE).read_text())
    if not isinstance(data, dict) or "irs_train" not in data:
        raise ParameterError(f"{str(p / CONFIG_FILE)!r} is not an irs-train config")
    return data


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
        Wall time of every training session, summed [s].
    """
    resolved = config["resolved"]
    timesteps = int(resolved.get("num_timesteps", resolved["timesteps"]))
    return timesteps, float(sum(s["wall_s"] for s in config.get("sessions", [])))
