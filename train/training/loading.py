"""Loading a run's files back, each checked: the model, its statistics, a resume point.

A file that cannot be read (truncated, garbage, not what its name says) is
one :class:`~irs_gym.validation.ParameterError` line naming the file and what
is wrong, never a traceback from deep inside SB3, ``zipfile`` or ``pickle``.

:func:`resume_point` picks where a resume starts: the newest of ``model.zip``
and the checkpoints that loads (with its ``VecNormalize`` statistics when the
run normalizes). A corrupt newest file, e.g. a checkpoint a kill cut short,
falls back to the previous good one; with none the resume is refused before
any file is touched.

SB3's files are pickles, and unpickling runs whatever code a file names:
these functions are for ``irs-train --resume`` and for run folders written
before the plain-data files of :mod:`train.training.policy_files` existed,
each after :func:`trust_warning`. Evaluation loads a run from those
plain-data files and unpickles nothing.
"""

from __future__ import annotations

import json
import pickle
import re
import sys
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from irs_gym.validation import ParameterError
from train.common.errors import one_line
from train.training.runs import CHECKPOINTS_DIR, MODEL_FILE, VECNORMALIZE_FILE

__all__ = [
    "ResumePoint",
    "load_model",
    "load_normalizer",
    "model_timesteps",
    "resume_point",
    "trust_warning",
]

_CHECKPOINT = re.compile(r"model_(\d+)_steps\.zip")


def load_model(algo_class: type[Any], path: str | Path, *, device: str = "cpu") -> Any:
    """Load an SB3 model file, or say in one line which file is unreadable and why.

    Parameters
    ----------
    algo_class : type
        The SB3 (or sb3-contrib) algorithm class.
    path : str or Path
        The ``.zip`` file.
    device : str, optional
        Torch device.

    Returns
    -------
    BaseAlgorithm
        The model (no env attached).

    Raises
    ------
    ParameterError
        If the file is missing, truncated or corrupt.
    """
    path = Path(path)
    if not path.is_file():
        raise ParameterError(f"{str(path)!r} does not exist")
    try:
        return algo_class.load(str(path), device=device)
    except Exception as exc:  # any failure to read the file means the file is bad
        raise ParameterError(
            f"{str(path)!r} is not a loadable {algo_class.__name__} model (truncated or corrupt: "
            f"{one_line(exc)})"
        ) from None


def load_normalizer(path: str | Path, observation_shape: tuple[int, ...] | None = None) -> Any:
    """Load ``VecNormalize`` statistics (frozen), or say which file is unreadable and why.

    This unpickles the file: only for folders the user trusts (see the module docs).

    Parameters
    ----------
    path : str or Path
        The ``.pkl`` file.
    observation_shape : tuple of int, optional
        The observation shape the statistics must have (the model's).

    Returns
    -------
    stable_baselines3.common.vec_env.VecNormalize
        The statistics, ``training`` off (no env attached).

    Raises
    ------
    ParameterError
        If the file is missing, truncated, corrupt or holds something else.
    """
    from stable_baselines3.common.vec_env import VecNormalize

    path = Path(path)
    if not path.is_file():
        raise ParameterError(f"{str(path)!r} does not exist")
    try:
        with path.open("rb") as handle:
            normalizer = pickle.load(handle)
    except Exception as exc:  # unpickling a bad file fails in many ways
        raise ParameterError(
            f"{str(path)!r} holds no readable VecNormalize statistics (truncated or corrupt: "
            f"{one_line(exc)})"
        ) from None
    if not isinstance(normalizer, VecNormalize):
        raise ParameterError(
            f"{str(path)!r} holds a {type(normalizer).__name__}, not VecNormalize statistics"
        )
    shape = getattr(getattr(normalizer, "observation_space", None), "shape", None)
    if observation_shape is not None and shape != tuple(observation_shape):
        raise ParameterError(
            f"{str(path)!r} holds statistics of observations of shape {shape}, the model reads "
            f"{tuple(observation_shape)}: it belongs to another run"
        )
    normalizer.training = False
    return normalizer


def model_timesteps(path: str | Path) -> int | None:
    """Return the step count saved in an SB3 model file, or None if it cannot be read.

    Parameters
    ----------
    path : str or Path
        The ``.zip`` file.

    Returns
    -------
    int or None
        ``num_timesteps`` from the file's ``data`` entry.
    """
    try:
        with zipfile.ZipFile(path) as archive:
            value = json.loads(archive.read("data").decode()).get("num_timesteps")
    except (OSError, KeyError, ValueError, zipfile.BadZipFile):
        return None
    return int(value) if isinstance(value, int) and not isinstance(value, bool) else None


@dataclass(frozen=True)
class ResumePoint:
    """Where a resume starts.

    Attributes
    ----------
    model : Path
        ``model.zip`` or a checkpoint.
    normalizer : Path or None
        Its ``VecNormalize`` statistics (None when the run does not normalize).
    timesteps : int or None
        The model's step count.
    skipped : tuple of str
        Why each newer file could not be used (one line each, naming it).
    """

    model: Path
    normalizer: Path | None
    timesteps: int | None
    skipped: tuple[str, ...] = ()


def _candidates(run_dir: Path) -> list[tuple[int, int, Path, Path]]:
    # (steps, preference, model, statistics), newest first; model.zip before
    # a checkpoint of the same step count.
    out = []
    final = run_dir / MODEL_FILE
    if final.is_file():
        steps = model_timesteps(final)
        out.append((-1 if steps is None else steps, 1, final, run_dir / VECNORMALIZE_FILE))
    folder = run_dir / CHECKPOINTS_DIR
    for path in folder.glob("model_*_steps.zip") if folder.is_dir() else ():
        match = _CHECKPOINT.fullmatch(path.name)
        if match:
            stats = folder / f"model_vecnormalize_{match.group(1)}_steps.pkl"
            out.append((int(match.group(1)), 0, path, stats))
    return sorted(out, key=lambda c: (c[0], c[1]), reverse=True)


def resume_point(
    run_dir: str | Path, algo_class: type[Any], *, normalize: bool, device: str = "cpu"
) -> ResumePoint:
    """Pick the newest model of a run that loads (see the module docs).

    Parameters
    ----------
    run_dir : str or Path
        The run folder.
    algo_class : type
        The run's algorithm class.
    normalize : bool
        The run normalizes: a model counts only with its statistics.
    device : str, optional
        Torch device for the check.

    Returns
    -------
    ResumePoint
        The model to resume from.

    Raises
    ------
    ParameterError
        If neither ``model.zip`` nor any checkpoint loads (every reason named).
    """
    run_dir = Path(run_dir)
    candidates = _candidates(run_dir)
    if not candidates:
        raise ParameterError(f"cannot resume {str(run_dir)!r}: no {MODEL_FILE} and no checkpoint")
    skipped: list[str] = []
    for steps, _, model, stats in candidates:
        try:
            loaded = load_model(algo_class, model, device=device)
            if normalize:
                if not stats.is_file():
                    raise ParameterError(
                        f"{str(model)!r} has no VecNormalize statistics ({stats.name} is missing)"
                    )
                load_normalizer(stats, loaded.observation_space.shape)
        except ParameterError as exc:
            skipped.append(str(exc))
            continue
        return ResumePoint(
            model=model,
            normalizer=stats if normalize else None,
            timesteps=None if steps < 0 else steps,
            skipped=tuple(skipped),
        )
    raise ParameterError(
        f"cannot resume {str(run_dir)!r}: none of its {len(skipped)} model file(s) loads "
        f"({MODEL_FILE}, {CHECKPOINTS_DIR}/); the newest: {skipped[0]}"
    )


def trust_warning(run_dir: str | Path, why: str, prog: str | None = None) -> None:
    """Print the one-line warning that a run folder is about to be unpickled.

    Parameters
    ----------
    run_dir : str or Path
        The run folder.
    why : str
        Why its pickles are loaded (e.g. ``"it has no policy.json"``).
    prog : str, optional
        Program name the line starts with (default none: ``warning: ...``).
    """
    print(
        f"{prog + ': ' if prog else ''}warning: loading {str(run_dir)!r} with SB3's pickles "
        f"({why}); unpickling runs any code the files hold: load only run folders you trust",
        file=sys.stderr,
    )
