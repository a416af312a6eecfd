"""Stable-Baselines3 vector envs for the IRS ids: native, subprocess or in-process.

SB3 does not take a Gymnasium :class:`~gymnasium.vector.VectorEnv`: its
:class:`~stable_baselines3.common.vec_env.VecEnv` resets a finished env in
the same ``step`` call, returns the new episode's first observation, and puts
the last observation of the finished episode in
``info["terminal_observation"]`` (with ``info["TimeLimit.truncated"]`` telling
truncation from termination). :class:`GymnasiumVecEnv` is the adapter. It
accepts a Gymnasium vector env in any of the three autoreset modes of
Gymnasium 1.x:

``SAME_STEP``
    The vector env already resets in the same step and returns
    ``info["final_obs"]``; the adapter only renames. The irs-gym native
    vector envs run in this mode for training
    (:func:`~train.training.envs.make_native_vector_env` with ``same_step=True``).
``DISABLED``
    The adapter resets the finished envs itself with
    ``reset(options={"reset_mask": done})``.
``NEXT_STEP`` (Gymnasium's default)
    Refused: the reset happens on the *next* ``step``, which also advances
    every other env, so it cannot give SB3's same-step resets.

Per-step ``infos`` are kept small (SB3 reads only the two keys above, and
:class:`~stable_baselines3.common.vec_env.VecMonitor` adds ``"episode"``):
every info dict is empty except on the step an episode ends, unless
``info_keys`` names entries to copy.

:func:`make_vec_env` builds any of the three kinds (``"native"``,
``"subproc"``, ``"dummy"``) for an IRS id, with the same seeding rule
(``seed + i`` for env ``i``), so that the three give the same episodes for
the same seed.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from numpy.typing import NDArray
from stable_baselines3.common.vec_env import (
    DummyVecEnv,
    SubprocVecEnv,
    VecEnv,
    VecMonitor,
)
from stable_baselines3.common.vec_env.base_vec_env import VecEnvIndices, VecEnvStepReturn

from irs_gym.envs.warm_up import warm_up
from irs_gym.validation import ParameterError, check_choice, check_positive_int
from train.training.envs import check_env_id, make_env, make_native_vector_env

__all__ = ["VEC_KINDS", "GymnasiumVecEnv", "make_vec_env"]

VEC_KINDS: tuple[str, ...] = ("native", "subproc", "dummy")
"""Vector-env kinds of :func:`make_vec_env`."""


class GymnasiumVecEnv(VecEnv):
    """SB3 ``VecEnv`` view of a Gymnasium ``VectorEnv`` (see the module docs).

    Parameters
    ----------
    venv : gymnasium.vector.VectorEnv
        The vector env (Box observations and actions).
    info_keys : sequence of str, optional
        ``info`` entries of the vector env to copy into every per-env info
        dict at every step (default none: cheaper).

    Notes
    -----
    ``get_attr``/``set_attr``/``env_method`` act on the one vector env and
    return its answer once per requested index. ``env_is_wrapped`` is False
    for every env (the vector env has no per-env wrappers).
    """

    def __init__(self, venv: VectorEnv, info_keys: Sequence[str] = ()) -> None:
        if not isinstance(venv, VectorEnv):
            raise ParameterError(f"venv must be a gymnasium VectorEnv, got {venv!r}")
        self.venv = venv
        self.autoreset_mode = AutoresetMode(
            venv.metadata.get("autoreset_mode", AutoresetMode.NEXT_STEP)
        )
        if self.autoreset_mode is AutoresetMode.NEXT_STEP:
            raise ParameterError(
                f"{type(venv.unwrapped).__name__} autoresets on the next step; SB3 needs "
                "same-step resets: build it with autoreset_mode=SAME_STEP or DISABLED "
                "(or use vec='dummy')"
            )
        self.info_keys = tuple(info_keys)
        self.render_mode = getattr(venv, "render_mode", None)
        self._actions: NDArray | None = None
        super().__init__(venv.num_envs, venv.single_observation_space, venv.single_action_space)
        self.metadata = dict(venv.metadata)

    # ---------------------------------------------------------------- API
    def reset(self) -> NDArray[np.float32]:
        """Reset every env with the seeds and options set by ``seed``/``set_options``."""
        seeds = list(self._seeds)
        seed: list[int | None] | None = None if all(s is None for s in seeds) else seeds
        options = self._options[0] if self._options and self._options[0] else None
        obs, info = self.venv.reset(seed=seed, options=options)
        self._reset_seeds()
        self._reset_options()
        self.reset_infos = [self._per_env_info(info, i) for i in range(self.num_envs)]
        return _obs_map(obs, np.asarray)

    def step_async(self, actions: NDArray) -> None:
        """Store the actions for :meth:`step_wait`."""
        self._actions = actions

    def step_wait(self) -> VecEnvStepReturn:
        """Step every env; reset the finished ones in the same step."""
        if self._actions is None:
            raise ParameterError("step_wait called without step_async")
        obs, reward, terminated, truncated, info = self.venv.step(self._actions)
        self._actions = None
        obs = _obs_map(obs, np.array)  # (a copy; a Dict observation key by key)
        terminated = np.asarray(terminated, dtype=bool)
        truncated = np.asarray(truncated, dtype=bool)
        done = terminated | truncated
        infos = [self._per_env_info(info, i) for i in range(self.num_envs)]
        if done.any():
            index = np.flatnonzero(done)
            mode = self.autoreset_mode
            if mode is AutoresetMode.SAME_STEP:
                final = info["final_obs"]
                terminal = {int(i): _obs_map(final[i], np.asarray) for i in index}
            else:
                terminal = {int(i): _obs_map(obs, lambda v, i=i: v[i].copy()) for i in index}
                fresh, _ = self.venv.reset(options={"reset_mask": done})
                for key, value in obs.items() if isinstance(obs, dict) else [(None, obs)]:
                    new = fresh[key] if key is not None else fresh
                    value[done] = np.asarray(new)[done]
            for i in index:
                infos[i]["terminal_observation"] = terminal[int(i)]
                infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
        return obs, np.asarray(reward, dtype=np.float32), done, infos

    def _per_env_info(self, info: dict[str, Any], i: int) -> dict[str, Any]:
        return {k: info[k][i] for k in self.info_keys if k in info}

    def close(self) -> None:
        """Close the vector env."""
        self.venv.close()

    def get_images(self) -> Sequence[NDArray | None]:
        """One frame per env (the vector env's ``render``)."""
        frames = self.venv.render()
        return [None] * self.num_envs if frames is None else list(frames)

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """Return the vector env's attribute, once per index."""
        value = getattr(self.venv, attr_name)
        return [value for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """Set an attribute of the vector env (all envs share it)."""
        setattr(self.venv, attr_name, value)

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **kwargs: Any
    ) -> list[Any]:
        """Call a method of the vector env once; its result once per index."""
        result = getattr(self.venv, method_name)(*method_args, **kwargs)
        return [result for _ in self._get_indices(indices)]

    def env_is_wrapped(
        self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None
    ) -> list[bool]:
        """Return False for every env: the vector env has no per-env wrappers."""
        return [False for _ in self._get_indices(indices)]


def _obs_map(obs: Any, fn: Callable[[Any], Any]) -> Any:
    # fn on an observation array, or on each entry of a Dict observation.
    if isinstance(obs, dict):
        return {key: fn(value) for key, value in obs.items()}
    return fn(obs)


def make_vec_env(
    env_id: str,
    n_envs: int,
    vec: str = "native",
    env_kwargs: dict[str, Any] | None = None,
    seed: int | None = None,
    monitor_path: str | None = None,
    env_wrappers: Sequence[Callable[[gym.Env], gym.Env]] = (),
    info_keys: Sequence[str] = (),
) -> VecEnv:
    """Build an SB3 vector env of an IRS id, wrapped in ``VecMonitor``.

    Parameters
    ----------
    env_id : str
        Registered IRS id.
    n_envs : int
        Number of envs.
    vec : {"native", "subproc", "dummy"}, optional
        ``"native"``: the id's batched vector env through
        :class:`GymnasiumVecEnv` (one process, fastest); ``"subproc"``:
        :class:`~stable_baselines3.common.vec_env.SubprocVecEnv`, one process
        per env (each child imports :mod:`irs_gym`, so the ids are
        registered; the env's kernels are first compiled into numba's disk
        cache here, :func:`irs_gym.envs.warm_up.warm_up`, so that the children
        load them rather than each compiling them at once); ``"dummy"``:
        :class:`~stable_baselines3.common.vec_env.DummyVecEnv`.
    env_kwargs : dict, optional
        The env's options.
    seed : int, optional
        Env ``i`` is reset with ``seed + i`` at the first reset.
    monitor_path : str, optional
        ``VecMonitor`` file (``monitor.csv``); None: no file.
    env_wrappers : sequence of callable, optional
        Gymnasium wrappers applied to each single env (``"dummy"`` and
        ``"subproc"`` only; the native env has no single envs).
    info_keys : sequence of str, optional
        Info entries the native env copies into every step's per-env info
        (the single envs' infos hold every entry).

    Returns
    -------
    stable_baselines3.common.vec_env.VecEnv
        The vector env, monitored.
    """
    check_choice(vec, "vec", VEC_KINDS)
    check_env_id(env_id)
    n_envs = check_positive_int(n_envs, "n_envs")
    kwargs = dict(env_kwargs or {})
    venv: VecEnv
    if vec == "native":
        if env_wrappers:
            raise ParameterError(
                "env_wrapper needs single envs: use vec='dummy' or 'subproc' with it"
            )
        native = make_native_vector_env(env_id, n_envs, kwargs, same_step=True)
        venv = GymnasiumVecEnv(native, info_keys=info_keys)
    else:
        fns = [_wrapped_factory(env_id, kwargs, tuple(env_wrappers)) for _ in range(n_envs)]
        if vec == "subproc":
            warm_up(env_id, **kwargs)
        venv = SubprocVecEnv(fns) if vec == "subproc" else DummyVecEnv(fns)
    if seed is not None:
        venv.seed(int(seed))
    return VecMonitor(venv, filename=monitor_path)


def _wrapped_factory(
    env_id: str, kwargs: dict[str, Any], wrappers: tuple[Callable[[gym.Env], gym.Env], ...]
) -> Callable[[], gym.Env]:
    if not wrappers:
        return functools.partial(make_env, env_id, kwargs)
    return functools.partial(_apply_wrappers, env_id, kwargs, wrappers)


def _apply_wrappers(
    env_id: str, kwargs: dict[str, Any], wrappers: tuple[Callable[[gym.Env], gym.Env], ...]
) -> gym.Env:
    env = make_env(env_id, kwargs)
    for wrap in wrappers:
        env = wrap(env)
    return env
