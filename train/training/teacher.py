"""The teacher of a distillation: its run loaded, and its observation within the student's.

The teacher is a run trained with the env's ``privileged`` option (its
observation is a ``Dict`` of the usual observation and the episode's true car);
the student's observation has a longer history, whose prefix is the teacher's
(:func:`history_prefix_index`). :func:`train.training.distill.distill` uses both.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from irs_gym.observation import ObservationLayout
from irs_gym.validation import ParameterError
from train.training.env_options import env_kwargs_from_mapping
from train.training.envs import check_env_id, make_env
from train.training.loading import load_model, load_normalizer
from train.training.runs import MODEL_FILE, VECNORMALIZE_FILE, read_run_config

__all__ = ["Teacher", "history_prefix_index", "load_teacher"]


@dataclass(frozen=True)
class Teacher:
    """A loaded teacher run.

    Attributes
    ----------
    model : Any
        Its SB3 model (a ``MultiInputPolicy`` on the privileged ``Dict``).
    normalizer : Any or None
        Its frozen ``VecNormalize`` statistics.
    env_id : str
        Its env.
    env_kwargs : dict
        Its training env options (``privileged`` among them).
    layout : ObservationLayout
        Layout of its ``"observation"`` entry.
    """

    model: Any
    normalizer: Any
    env_id: str
    env_kwargs: dict[str, Any]
    layout: ObservationLayout

    def act(self, observation: NDArray, privileged: NDArray) -> NDArray[np.float32]:
        """Deterministic actions of a batch (raw observations, normalized here) [-1, 1]."""
        obs = {"observation": observation, "privileged": privileged}
        if self.normalizer is not None:
            obs = self.normalizer.normalize_obs(obs)
        action, _ = self.model.predict(obs, deterministic=True)
        return np.asarray(action, dtype=np.float32)


def load_teacher(run_dir: str | Path, device: str = "cpu") -> Teacher:
    """Load a teacher run folder (trained with ``privileged=True``).

    Parameters
    ----------
    run_dir : str or Path
        The run folder.
    device : str, optional
        Torch device.

    Returns
    -------
    Teacher
        The teacher.

    Raises
    ------
    ParameterError
        If it is not a run folder, or was not trained with the privileged entry.
    """
    from train.training.algos import algo_class

    run_dir = Path(run_dir)
    record = read_run_config(run_dir)
    env_id = str(record.get("env_id"))
    check_env_id(env_id)
    env_kwargs = env_kwargs_from_mapping(record.get("env_kwargs"))
    if not env_kwargs.get("privileged"):
        raise ParameterError(
            f"teacher {str(run_dir)!r} was not trained with privileged=True (its policy must "
            "see the true car): train it with train/hyperparams/ppo_teacher.yml"
        )
    model = load_model(algo_class(str(record["irs_train"].get("algo"))), run_dir / MODEL_FILE)
    normalizer = None
    if record.get("normalize") is not None:
        normalizer = load_normalizer(run_dir / VECNORMALIZE_FILE)
    probe = make_env(env_id, {**env_kwargs, "privileged": False})
    layout = probe.unwrapped.observation_layout
    probe.close()
    return Teacher(model, normalizer, env_id, env_kwargs, layout)


def history_prefix_index(source: ObservationLayout, target: ObservationLayout) -> NDArray[np.intp]:
    """Return the indices into a ``source`` observation that give a shorter-history ``target``.

    History entries are newest first, so a shorter history is the prefix of a
    longer one; other entries must have the same length.

    Parameters
    ----------
    source : ObservationLayout
        The longer-history layout (the student's).
    target : ObservationLayout
        The layout to produce (the teacher's).

    Returns
    -------
    ndarray of int
        ``obs_source[..., index]`` is laid out as ``target``.

    Raises
    ------
    ParameterError
        If ``target`` has an entry ``source`` lacks or holds fewer values of.
    """
    parts = []
    for name in target.names:
        need = target.lengths[name]
        if name not in source.slices or source.lengths[name] < need:
            raise ParameterError(
                f"the teacher reads observation entry {name!r} of length {need}, the student's "
                f"env has {source.lengths.get(name, 0)}: give the student at least the "
                "teacher's history"
            )
        start = source.slices[name].start
        parts.append(np.arange(start, start + need))
    return np.concatenate(parts) if parts else np.zeros(0, np.intp)
