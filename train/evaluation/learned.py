"""A saved ``irs-train`` run as a policy with the common ``predict`` interface.

:func:`load_run` reads a run folder (see :mod:`train.training.runs`): the model, its
``VecNormalize`` statistics and the env options it was trained with. Bound to
an evaluation env (:meth:`LoadedRun.policy_for`), it is a policy like the
scripted baselines::

    action, state = policy.predict(obs, state, episode_start, deterministic=True)

It takes the env's raw observation, picks the entries the model was trained
on by name (so a model trained on ``IRS/YawTracking-v0`` runs on the
treadmill, whose observation only adds entries), normalizes them with the
saved statistics (frozen), asks the model, and for a residual run adds the
base controller's command (:mod:`train.training.residual`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from irs_gym.observation import ObservationLayout
from irs_gym.validation import ParameterError
from train.evaluation.actor import deterministic_actor
from train.training.algos import RECURRENT_ALGOS, algo_class
from train.training.env_options import POLICY_ENV_OPTIONS, env_kwargs_from_mapping
from train.training.envs import make_env
from train.training.loading import load_model, load_normalizer
from train.training.runs import CONFIG_FILE, MODEL_FILE, VECNORMALIZE_FILE, read_run_config

__all__ = ["LearnedPolicy", "LoadedRun", "load_run", "observation_index"]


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
    """

    def __init__(
        self,
        model: Any,
        normalizer: Any,
        index: NDArray[np.intp] | None = None,
        recurrent: bool = False,
    ) -> None:
        self.model = model
        self.normalizer = normalizer
        self.index = index
        self.recurrent = recurrent
        # An asymmetric-critic model (train.training.asymmetric) observes a Dict; its
        # actor reads only "observation", so it runs on the documented observation.
        self.privileged = isinstance(model.observation_space, spaces.Dict)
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
            An IRS env (its ``observation_layout`` decides which entries the
            model reads).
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
        layout = getattr(env, "observation_layout", None) or env.unwrapped.observation_layout
        index = observation_index(layout, self.layout)
        policy: Any = LearnedPolicy(
            self.model,
            self.normalizer,
            None if np.array_equal(index, np.arange(layout.size)) else index,
            recurrent=self.algo in RECURRENT_ALGOS,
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


def load_run(run_dir: str | Path, model_file: str | None = None, device: str = "cpu") -> LoadedRun:
    """Load a run folder.

    Parameters
    ----------
    run_dir : str or Path
        The run folder.
    model_file : str, optional
        Model inside it (default ``model.zip``; e.g. ``best/best_model.zip``).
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
        the model, ``vecnormalize.pkl``) is malformed, truncated or corrupt
        (one line naming the file).
    """
    run_dir = Path(run_dir)
    config = read_run_config(run_dir)
    config_path = run_dir / CONFIG_FILE
    path = run_dir / (model_file or MODEL_FILE)
    if not path.is_file():
        raise ParameterError(f"run folder {str(run_dir)!r} has no {model_file or MODEL_FILE}")
    try:
        cls = algo_class(str(config["irs_train"].get("algo")))
        env_id = str(config.get("env_id"))
        env_kwargs = env_kwargs_from_mapping(config.get("env_kwargs"))
        probe = make_env(env_id, env_kwargs)
    except (ParameterError, TypeError, ValueError) as exc:
        where = str(config_path)
        raise ParameterError(f"{where!r} is not a valid irs-train config: {exc}") from None
    layout = probe.unwrapped.observation_layout
    probe.close()
    model = load_model(cls, path, device=device)
    normalizer = None
    stats = run_dir / VECNORMALIZE_FILE
    if config.get("normalize") is not None:
        if not stats.is_file():
            raise ParameterError(
                f"run folder {str(run_dir)!r} normalizes but has no {VECNORMALIZE_FILE}"
            )
        normalizer = load_normalizer(stats)
    space = getattr(model.observation_space, "spaces", {}).get(
        "observation", model.observation_space
    )
    if space.shape != (layout.size,):
        raise ParameterError(
            f"run {str(run_dir)!r}: the model's observation size {model.observation_space.shape} "
            f"does not match its env's ({layout.size},)"
        )
    return LoadedRun(
        run_dir=run_dir, config=config, model=model, normalizer=normalizer, layout=layout
    )
