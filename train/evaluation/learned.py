"""A saved ``irs-train`` run as a policy with the common ``predict`` interface.

:func:`load_run` reads a run folder (see :mod:`train.training.runs`): the policy, its
observation statistics and the env options it was trained with. Bound to
an evaluation env (:meth:`LoadedRun.policy_for`), it is a policy like the
scripted baselines::

    action, state = policy.predict(obs, state, episode_start, deterministic=True)

It takes the env's raw observation, picks the entries the model was trained
on by name (so a model trained on ``IRS/YawTracking-v1`` runs on the
treadmill, whose observation only adds entries), normalizes them with the
saved statistics (frozen), asks the model, and for a residual run adds the
base controller's command (:mod:`train.training.residual`).

Loading runs no code from the folder: the policy is rebuilt from
``policy.json`` and its weights (``policy.pt``, read with
``torch.load(..., weights_only=True)``), the statistics come from
``vecnormalize.npz`` and the options from ``config.yaml``
(:mod:`train.training.policy_files`), a run of a ``Dict`` observation
(``privileged=True``: the asymmetric critic, a teacher) included, its
statistics per key. A folder written before those files existed is loaded
with SB3's pickles, after a one-line warning that it must be trusted.

The benchmark's published runs ship with the package (:data:`PRETRAINED_DIR`,
only those plain-data files): ``load_run("pretrained:ppo_s0")`` loads one
by name, and :func:`list_pretrained` names them.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

import irs_gym
from baselines.inputs import check_observation
from baselines.policy import PolicyContext
from irs_gym.observation import ObservationLayout
from irs_gym.validation import ParameterError
from train.evaluation.actor import deterministic_actor
from train.training.algos import RECURRENT_ALGOS, algo_class
from train.training.env_options import POLICY_ENV_OPTIONS, env_kwargs_from_mapping
from train.training.envs import make_env
from train.training.loading import load_model, load_normalizer, trust_warning
from train.training.policy_files import (
    POLICY_META_FILE,
    POLICY_WEIGHTS_FILE,
    SAFE_NORMALIZER_FILE,
    has_safe_files,
)
from train.training.runs import CONFIG_FILE, MODEL_FILE, VECNORMALIZE_FILE, read_run_config
from train.training.safe_loading import load_safe_model, load_safe_normalizer

__all__ = [
    "PRETRAINED_DIR",
    "PRETRAINED_INDEX",
    "PRETRAINED_PREFIX",
    "LearnedPolicy",
    "LoadedRun",
    "list_pretrained",
    "load_run",
    "observation_index",
    "pretrained_index",
    "pretrained_run_dir",
]

PRETRAINED_PREFIX = "pretrained:"
"""Prefix of a shipped run's name (``load_run("pretrained:ppo_s0")``)."""

PRETRAINED_DIR = Path(irs_gym.__file__).resolve().parent / "pretrained"
"""The shipped runs, one folder per name (package data of ``irs_gym``)."""

PRETRAINED_INDEX = "index.json"
"""The shipped runs' index in :data:`PRETRAINED_DIR`: name -> algorithm, seed, budget, source."""

_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]*")


def observation_index(source: ObservationLayout, target: ObservationLayout) -> NDArray[np.intp]:
    """Return the indices into a ``source`` observation that give a ``target`` observation.

    Parameters
    ----------
    source : ObservationLayout
        Layout of the env's observation.
    target : ObservationLayout
        Layout the policy was trained on.

    Returns
    -------
    ndarray of int
        ``obs_source[..., index]`` is laid out as ``target``.

    Raises
    ------
    ParameterError
        If an entry of ``target`` is missing from ``source`` or has another length.
    """
    parts = []
    for name in target.names:
        if name not in source.slices or source.lengths[name] != target.lengths[name]:
            got = source.lengths.get(name)
            raise ParameterError(
                f"the policy reads observation entry {name!r} of length {target.lengths[name]}, "
                f"the env has {'none' if got is None else f'length {got}'}: evaluate it on an env "
                "with the same history and delay options"
            )
        sl = source.slices[name]
        parts.append(np.arange(sl.start, sl.stop))
    return np.concatenate(parts) if parts else np.zeros(0, np.intp)


class LearnedPolicy:
    """An SB3 model with frozen observation statistics, behind ``predict``.

    Parameters
    ----------
    model : stable_baselines3.common.base_class.BaseAlgorithm
        The model.
    normalizer : VecNormalize or None
        Its observation statistics (frozen), or None.
    index : ndarray of int or None
        Observation entries the model reads (:func:`observation_index`);
        None: all, in order.
    recurrent : bool
        The model keeps a hidden state (RecurrentPPO).
    layout : ObservationLayout, optional
        The env's observation layout: each observation is checked against it
        (:func:`baselines.policy.check_observation`: shape, real and finite
        numbers), as a scripted controller checks its own. None: not checked.
    name : str, optional
        The policy, for those errors.
    """

    def __init__(
        self,
        model: Any,
        normalizer: Any,
        index: NDArray[np.intp] | None = None,
        recurrent: bool = False,
        layout: ObservationLayout | None = None,
        name: str = "learned policy",
    ) -> None:
        self.model = model
        self.normalizer = normalizer
        self.index = index
        self.recurrent = recurrent
        self.layout = layout
        self.name = name
        # An asymmetric-critic model (train.training.asymmetric) observes a Dict; its
        # actor reads only "observation", so it runs on the documented observation.
        self.privileged = isinstance(model.observation_space, spaces.Dict)
        if self.privileged:
            from train.training.asymmetric import AsymmetricActorCriticPolicy

            if not isinstance(model.policy, AsymmetricActorCriticPolicy):
                raise ParameterError(
                    f"the run's {type(model.policy).__name__} acts on the privileged entry "
                    "(the true car: a teacher), which no testbed controller observes; evaluate "
                    "its distilled student (irs-train --algo distill) or an asymmetric-critic run"
                )
        # The deterministic action without SB3's per-call overhead, where it
        # is the same to the bit (train.evaluation.actor).
        self.actor = None if recurrent else deterministic_actor(model)

    def predict(
        self,
        observation: NDArray,
        state: Any = None,
        episode_start: NDArray | None = None,
        deterministic: bool = True,
    ) -> tuple[NDArray[np.float32], Any]:
        """Return normalized rear action(s) for raw env observation(s); see the module docs."""
        if self.layout is not None:
            observation = check_observation(observation, self.layout, self.name)
        obs = np.asarray(observation, dtype=np.float32)
        single = obs.ndim == 1
        batch = obs[None] if single else obs
        if self.index is not None:
            batch = batch[:, self.index]
        if self.privileged:
            from train.training.asymmetric import actor_observation

            batch = actor_observation(batch, self.model.observation_space)
            if self.normalizer is not None:
                batch = self.normalizer.normalize_obs(batch)
        elif self.normalizer is not None:
            batch = self.normalizer.normalize_obs(batch).astype(np.float32)
        n = 1 if single else obs.shape[0]
        start = None
        if episode_start is not None:
            start = np.asarray(episode_start, dtype=bool).reshape(-1)
        elif self.recurrent and state is None:
            start = np.ones(n, bool)
        if deterministic and self.actor is not None:
            action = self.actor(batch)
        else:
            action, state = self.model.predict(
                batch, state=state, episode_start=start, deterministic=deterministic
            )
        action = np.clip(np.asarray(action, dtype=np.float32).reshape(n, -1), -1, 1)
        return (action[0] if single else action), state


@dataclass
class LoadedRun:
    """A loaded run folder.

    Attributes
    ----------
    run_dir : Path
        The folder.
    config : dict
        Its ``config.yaml``.
    model : object
        The SB3 model.
    normalizer : VecNormalize or None
        The observation statistics.
    layout : ObservationLayout
        Observation layout of the training env.
    """

    run_dir: Path
    config: dict[str, Any]
    model: Any
    normalizer: Any
    layout: ObservationLayout

    @property
    def algo(self) -> str:
        """Algorithm name."""
        return str(self.config["irs_train"]["algo"])

    @property
    def env_id(self) -> str:
        """Training env id."""
        return str(self.config["env_id"])

    @property
    def env_kwargs(self) -> dict[str, Any]:
        """Training env options."""
        return env_kwargs_from_mapping(self.config.get("env_kwargs"))

    @property
    def policy_env_kwargs(self) -> dict[str, Any]:
        """The training options an evaluation env must share (:data:`POLICY_ENV_OPTIONS`)."""
        return {k: v for k, v in self.env_kwargs.items() if k in POLICY_ENV_OPTIONS}

    @property
    def residual(self) -> dict[str, Any] | None:
        """``{"base": name, "scale": s}`` for a residual run, else None."""
        return self.config.get("residual")

    def policy_for(self, env: Any, authority: Any = None) -> Any:
        """Return the run's policy for an evaluation env.

        Parameters
        ----------
        env : gymnasium.Env or vector env
            An IRS env, or a vector env of them, as
            :meth:`baselines.policy.PolicyContext.from_env` takes it (its
            ``observation_layout`` decides which entries the model reads).
        authority : float or AuthoritySchedule, optional
            A residual run's gain on its correction (one, or by speed:
            :class:`~train.training.authority.AuthoritySchedule`); default the
            schedule chosen after training (:mod:`train.training.residual_gate`;
            1 for a run without the choice).

        Returns
        -------
        LearnedPolicy or ResidualPolicy
            The policy.
        """
        layout = PolicyContext.from_env(env).layout
        index = observation_index(layout, self.layout)
        policy: Any = LearnedPolicy(
            self.model,
            self.normalizer,
            None if np.array_equal(index, np.arange(layout.size)) else index,
            recurrent=self.algo in RECURRENT_ALGOS,
            layout=layout,
            name=f"run {self.run_dir.name}",
        )
        if self.residual:
            from train.training.authority import AuthoritySchedule, read_authority
            from train.training.residual import ResidualPolicy, make_base_policy

            if authority is None:
                schedule = read_authority(self.run_dir)
            elif isinstance(authority, AuthoritySchedule):
                schedule = authority
            else:
                schedule = AuthoritySchedule.constant(float(authority))
            base = make_base_policy(str(self.residual["base"]), env)
            policy = ResidualPolicy(policy, base, float(self.residual["scale"]), schedule)
        return policy


def list_pretrained() -> list[str]:
    """Return the names of the shipped runs (``load_run("pretrained:<name>")``), sorted.

    Returns
    -------
    list of str
        Each a folder of :data:`PRETRAINED_DIR` with a ``config.yaml`` and a
        ``policy.json``; empty when none is shipped.
    """
    root = PRETRAINED_DIR
    if not root.is_dir():
        return []
    return sorted(
        d.name
        for d in root.iterdir()
        if d.is_dir() and (d / CONFIG_FILE).is_file() and (d / POLICY_META_FILE).is_file()
    )


def pretrained_index() -> dict[str, Any]:
    """Return the shipped runs' index (:data:`PRETRAINED_INDEX`; empty when none is shipped).

    Returns
    -------
    dict
        ``runs`` (name -> ``algo``, ``seed``, ``residual``, ``timesteps``...)
        and where they come from.
    """
    path = PRETRAINED_DIR / PRETRAINED_INDEX
    if not path.is_file():
        return {"runs": {}}
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise ParameterError(f"{str(path)!r} is not readable JSON: {exc}") from None


def pretrained_run_dir(name: str) -> Path:
    """Return the folder of the shipped run ``name`` (``"ppo_s0"`` or ``"pretrained:ppo_s0"``).

    Parameters
    ----------
    name : str
        The run's name, with or without :data:`PRETRAINED_PREFIX`.

    Returns
    -------
    Path
        Its folder in :data:`PRETRAINED_DIR`.

    Raises
    ------
    ParameterError
        For a name that is not one of :func:`list_pretrained` (the names listed).
    """
    name = str(name).removeprefix(PRETRAINED_PREFIX)
    known = list_pretrained()
    if not _NAME.fullmatch(name) or name not in known:
        shipped = ", ".join(known) if known else "none are shipped in this installation"
        raise ParameterError(f"no pretrained run {name!r}; pretrained runs: {shipped}")
    return PRETRAINED_DIR / name


def load_run(run_dir: str | Path, model_file: str | None = None, device: str = "cpu") -> LoadedRun:
    """Load a run folder, or a shipped run by name; nothing in it is unpickled when it can be.

    Parameters
    ----------
    run_dir : str or Path
        The run folder, or ``"pretrained:<name>"`` for a shipped run
        (:func:`list_pretrained`).
    model_file : str, optional
        Weights inside it (default the final policy, ``policy.pt``; e.g.
        ``best/best_model.zip``, whose weights entry is read the same way).
    device : str, optional
        Torch device. Default ``"cpu"``.

    Returns
    -------
    LoadedRun
        The run.

    Raises
    ------
    ParameterError
        If the folder is not a run folder, or one of its files (``config.yaml``,
        ``policy.json``, the weights, the statistics) is malformed, truncated
        or corrupt (one line naming the file).

    Notes
    -----
    A folder with ``policy.json``, ``policy.pt`` (and ``vecnormalize.npz``
    when the run normalizes) is loaded from those and ``config.yaml`` alone:
    weights through ``torch.load(..., weights_only=True)``, statistics from
    plain arrays, options from YAML. A folder without them (written by an
    older irs-gym) is loaded with SB3's ``model.zip`` and ``vecnormalize.pkl``,
    which are pickles and can run code: a one-line warning on stderr says so
    first. Load such folders only when you trust where they come from.
    """
    if isinstance(run_dir, str) and run_dir.startswith(PRETRAINED_PREFIX):
        run_dir = pretrained_run_dir(run_dir)
    run_dir = Path(run_dir)
    config = read_run_config(run_dir, require_model=False)
    config_path = run_dir / CONFIG_FILE
    normalizes = config.get("normalize") is not None
    safe = has_safe_files(run_dir, normalizes=normalizes)
    path = run_dir / (model_file or MODEL_FILE)
    if (model_file is not None or not safe) and not path.is_file():
        raise ParameterError(f"run folder {str(run_dir)!r} has no {model_file or MODEL_FILE}")
    try:
        algo = str(config["irs_train"].get("algo"))
        cls = algo_class(algo)
        env_id = str(config.get("env_id"))
        env_kwargs = env_kwargs_from_mapping(config.get("env_kwargs"))
        probe = make_env(env_id, env_kwargs)
    except (ParameterError, TypeError, ValueError) as exc:
        where = str(config_path)
        raise ParameterError(f"{where!r} is not a valid irs-train config: {exc}") from None
    layout = probe.unwrapped.observation_layout
    probe.close()
    normalizer: Any = None
    if safe:
        model: Any = load_safe_model(run_dir, None if model_file is None else path, device=device)
        if model.algo != algo:
            raise ParameterError(
                f"{str(run_dir / POLICY_META_FILE)!r} describes a {model.algo} policy, "
                f"{str(config_path)!r} a {algo} run"
            )
        if normalizes:
            obs_space = model.observation_space
            shape = (
                {k: v.shape for k, v in obs_space.spaces.items()}
                if isinstance(obs_space, spaces.Dict)
                else obs_space.shape
            )
            normalizer = load_safe_normalizer(run_dir / SAFE_NORMALIZER_FILE, shape)
    else:
        wanted = [POLICY_META_FILE, POLICY_WEIGHTS_FILE, *([SAFE_NORMALIZER_FILE] * normalizes)]
        missing = ", ".join(name for name in wanted if not (run_dir / name).is_file())
        trust_warning(run_dir, f"it has no {missing}: written by an older irs-gym")
        model = load_model(cls, path, device=device)
        stats = run_dir / VECNORMALIZE_FILE
        if normalizes:
            if not stats.is_file():
                raise ParameterError(
                    f"run folder {str(run_dir)!r} normalizes but has no {VECNORMALIZE_FILE}"
                )
            normalizer = load_normalizer(stats, model.observation_space.shape)
    space = getattr(model.observation_space, "spaces", {}).get(
        "observation", model.observation_space
    )
    if space.shape != (layout.size,):
        raise ParameterError(
            f"run {str(run_dir)!r}: the model's observation size {space.shape} "
            f"does not match its env's ({layout.size},)"
        )
    return LoadedRun(
        run_dir=run_dir, config=config, model=model, normalizer=normalizer, layout=layout
    )
