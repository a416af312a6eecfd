"""Native vector envs: N IRS episodes on one batched core.

``gymnasium.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point")``
builds these. They run :class:`~irs_gym.envs.core.YawTrackingCore` with N
envs, the same code as the single env (a core of one), with Gymnasium 1.x
next-step autoreset: when an env terminates or truncates, its next ``step``
ignores its action, resets it and returns the reset observation with reward
0 and ``terminated = truncated = False``.

``autoreset_mode=`` also offers Gymnasium's other two modes:
``"SameStep"`` resets a finished env inside the step that ends its episode
and returns the last observation and info in ``info["final_obs"]`` and
``info["final_info"]``; ``"Disabled"`` never resets by itself (call
``reset(options={"reset_mask": mask})``). ``reset`` takes the
``reset_mask`` option in every mode.

Seeding follows :class:`gymnasium.vector.SyncVectorEnv`: ``reset(seed=s)``
seeds env ``i`` with ``s + i``; a list gives one seed per env; ``None``
keeps each env's generator (a fresh unseeded one the first time). So with
the same seeds a vector env equals N single envs (through ``SyncVectorEnv``
with the same ``autoreset_mode``) step for step, to the bit, autoresets
included.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numpy.typing import NDArray

from irs_gym.envs.config import YawTrackingConfig
from irs_gym.envs.core import YawTrackingCore
from irs_gym.envs.privileged import PrivilegedObservation
from irs_gym.envs.yaw_tracking import (
    RENDER_FPS,
    BicycleYawEnv,
    CopiesWithoutRenderer,
    YawTrackingEnv,
    check_action,
)
from irs_gym.observation import ObservationLayout
from irs_gym.validation import ParameterError, check_positive_int

__all__ = ["BicycleYawVectorEnv", "YawTrackingVectorEnv"]


class YawTrackingVectorEnv(CopiesWithoutRenderer, VectorEnv):
    """Native vector env of ``IRS/YawTracking-v1`` (see :class:`~irs_gym.envs.YawTrackingEnv`).

    Parameters
    ----------
    num_envs : int, optional
        Number of envs N. Default 1.
    max_episode_steps : int, optional
        Truncate after this many steps (``make_vec`` passes the registered
        1000); episodes also end after ``episode_length``, whichever comes
        first, as with the single env under ``gymnasium.make``. The early-end
        penalties count the steps left of ``episode_length`` all the same, as the
        single env's do (its ``TimeLimit`` is hidden from it).
    render_mode : {None, "rgb_array"}, optional
        ``"rgb_array"``: :meth:`render` returns one frame per env;
        ``metadata["render_fps"]`` is ``1 / control_period`` (one frame per step).
    config : YawTrackingConfig, optional
        A ready configuration instead of the options.
    autoreset_mode : AutoresetMode or str, optional
        ``"NextStep"`` (default), ``"SameStep"`` or ``"Disabled"`` (see the
        module docs); ``metadata["autoreset_mode"]`` reports it.
    **options
        The single env's options (see its docs).

    Notes
    -----
    Observations ``(N, size)`` float32 (with ``privileged=True`` a dict of
    ``"observation"`` ``(N, size)`` and ``"privileged"`` ``(N, 15)``, see
    :mod:`irs_gym.envs.privileged`), rewards ``(N,)`` float64,
    ``terminated``/``truncated`` ``(N,)`` bool. ``info`` holds one array per
    entry of the single env's info (``(N,)``, or ``(N, 2)`` for
    ``saturated``/``rate_limited``) and, as ``SyncVectorEnv`` does, a
    boolean mask ``"_" + name`` per entry (all true: every env reports every
    entry, one read-only array; after ``reset(options={"reset_mask": m})``
    the mask is ``m`` and the other envs' values are 0). Actions ``(N, 1)`` or ``(N,)``; NaN or
    infinite actions of envs that are not autoresetting raise ``ValueError``.
    """

    metadata: ClassVar[dict[str, Any]] = {  # type: ignore[misc]
        "render_modes": ["rgb_array"],
        "render_fps": RENDER_FPS,
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }
    SINGLE_ENV: ClassVar[type[YawTrackingEnv]] = YawTrackingEnv
    ENV_NAME: ClassVar[str] = YawTrackingEnv.ENV_NAME

    def __init__(
        self,
        num_envs: int = 1,
        max_episode_steps: int | None = None,
        render_mode: str | None = None,
        config: YawTrackingConfig | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        **options: Any,
    ) -> None:
        try:
            mode = AutoresetMode(autoreset_mode)
        except ValueError:
            raise ParameterError(
                f"autoreset_mode must be one of {[m.value for m in AutoresetMode]} (or the "
                f"AutoresetMode enum), got {autoreset_mode!r}"
            ) from None
        self.autoreset_mode = mode
        self.metadata = {**type(self).metadata, "autoreset_mode": mode}
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ParameterError(
                f"render_mode must be None or one of {self.metadata['render_modes']}, "
                f"got {render_mode!r}"
            )
        cfg = self.SINGLE_ENV.resolve_config(config, options)
        if max_episode_steps is not None:
            max_episode_steps = check_positive_int(max_episode_steps, "max_episode_steps")
            if max_episode_steps < cfg.max_episode_steps:
                gym.logger.warn(
                    f"max_episode_steps={max_episode_steps} truncates episodes before "
                    f"episode_length={cfg.episode_length} s ({cfg.max_episode_steps} steps)"
                )
        self.render_mode = render_mode
        self._configure(cfg, num_envs, max_episode_steps)

    def _configure(
        self, config: YawTrackingConfig, num_envs: int, max_episode_steps: int | None
    ) -> None:
        self.config = config
        self.metadata = {**self.metadata, "render_fps": 1.0 / config.control_period}
        limit = config.max_episode_steps
        if max_episode_steps is not None:
            limit = min(limit, max_episode_steps)
        traces = 0
        if self.render_mode is not None:
            from irs_gym.envs.rendering import trace_steps

            traces = trace_steps(config.control_period)
        self.core = YawTrackingCore(config, num_envs, max_episode_steps=limit, keep_traces=traces)
        self.num_envs = num_envs
        low, high = self.core.observation_bounds
        self.single_observation_space = spaces.Box(low, high, dtype=np.float32)
        self.single_action_space = spaces.Box(-1.0, 1.0, (1,), dtype=np.float32)
        self._privileged = None
        if config.privileged:
            self._privileged = PrivilegedObservation(config.vehicle, num_envs)
            self.single_observation_space = PrivilegedObservation.space(
                self.single_observation_space
            )
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._autoreset = np.zeros(num_envs, bool)
        self._any_autoreset = False
        self._started = np.zeros(num_envs, bool)  # reset at least once
        self._all_started = False
        self._renderer = None
        self._mask_names: dict[str, str] = {}  # "_" + name of each info entry
        self._every_mask: dict[str, NDArray[np.bool_]] | None = None  # (see _infos)

    # ------------------------------------------------------------ properties
    @property
    def observation_layout(self) -> ObservationLayout:
        """Where each named entry sits in an observation row."""
        return self.core.layout

    @property
    def speed(self) -> NDArray[np.float64]:
        """Nominal forward speed of each env's current episode [m/s] (a copy)."""
        return self.core.nominal_speed.copy()

    @property
    def yaw_rate_scale(self) -> NDArray[np.float64]:
        """``yaw_rate_scale`` of each env at its current reference speed [rad/s] (a copy)."""
        return self.core.scale.copy()

    # --------------------------------------------------------------- API
    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        """Reset every env, or those in ``options["reset_mask"]``; see the module docs."""
        n = self.num_envs
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        if options:
            raise ParameterError(
                f"{self.ENV_NAME} reset takes only the 'reset_mask' option, got {sorted(options)}"
            )
        if mask is None:
            mask = np.ones(n, bool)
        elif (
            not (isinstance(mask, np.ndarray) and mask.shape == (n,) and mask.dtype == np.bool_)
            or not mask.any()
        ):
            raise ParameterError(
                f"options['reset_mask'] must be a bool array of shape ({n},) with a True value, "
                f"got {mask!r}"
            )
        if seed is None:
            seeds: list[int | None] = [None] * n
        elif isinstance(seed, int | np.integer) and not isinstance(seed, bool):
            super().reset(seed=int(seed))
            seeds = [int(seed) + i for i in range(n)]
        else:
            try:
                seeds = list(seed)
            except TypeError:
                raise ParameterError(
                    f"seed must be an int, None or {n} seeds (ints or None), got {seed!r}"
                ) from None
            if len(seeds) != n:
                raise ParameterError(f"seed must be an int, None or {n} seeds, got {seed!r}")
        core = self.core
        envs = np.flatnonzero(mask)
        for i in envs:
            if seeds[i] is not None or core.rngs[i] is None:
                core.rngs[i], _ = seeding.np_random(seeds[i])
        self._reset_core(envs)
        self._autoreset[mask] = False
        self._any_autoreset = bool(self._autoreset.any())
        self._started[mask] = True
        self._all_started = bool(self._started.all())
        return self._observation(), self._infos(None if mask.all() else mask)

    def _reset_core(self, envs: NDArray[np.intp]) -> None:
        # Reset the listed envs (and their privileged car entries).
        self.core.reset(envs)
        if self._privileged is not None:
            self._privileged.reset(self.core.plant.vehicles, envs)

    def _observation(self) -> NDArray[np.float32] | dict[str, NDArray[np.float32]]:
        obs = self.core.observation()
        if self._privileged is not None:
            return self._privileged.observe(obs, self.core.speed)
        return obs

    def step(
        self, actions: NDArray[np.float32]
    ) -> tuple[NDArray[np.float32], NDArray[np.float64], NDArray, NDArray, dict[str, Any]]:
        """Step every env (autoreset per ``autoreset_mode``); see the module docs."""
        n = self.num_envs
        if not self._all_started:
            never = np.flatnonzero(~self._started).tolist()
            raise gym.error.ResetNeeded(
                f"{self.ENV_NAME}: call reset() before step(); envs {never} were never reset"
            )
        auto = self._autoreset
        any_auto = self._any_autoreset
        core = self.core
        # The actions of autoresetting envs are ignored (any real number, NaN too).
        a = check_action(actions, n, skip=auto if any_auto else None)
        reward, terminated, truncated = core.step(a)
        if any_auto:
            self._reset_core(np.flatnonzero(auto))
            reward[auto] = 0.0
            terminated[auto] = False
            truncated[auto] = False
        done = terminated | truncated
        if self.autoreset_mode is AutoresetMode.NEXT_STEP:
            self._autoreset = done
            self._any_autoreset = bool(done.any())
        elif self.autoreset_mode is AutoresetMode.SAME_STEP and done.any():
            final_obs = self._observation()
            final_info = self._infos(done)
            self._reset_core(np.flatnonzero(done))
            infos = self._infos(None)
            infos["final_obs"] = np.full(n, None, dtype=object)
            for i in np.flatnonzero(done):
                infos["final_obs"][i] = (
                    final_obs[i]
                    if isinstance(final_obs, np.ndarray)
                    else {key: value[i] for key, value in final_obs.items()}
                )
            infos["_final_obs"] = done.copy()
            infos["final_info"] = final_info
            infos["_final_info"] = done.copy()
            return self._observation(), reward, terminated, truncated, infos
        return self._observation(), reward, terminated, truncated, self._infos(None)

    def _infos(self, rows: NDArray[np.bool_] | None) -> dict[str, Any]:
        # Every entry with its mask, as SyncVectorEnv gathers them; with rows,
        # only those envs report (the others' values are zero, as there).
        info = self.core.info_batch()
        if rows is None:
            # Every env reports every entry: one read-only all-true mask, shared
            # by the entries and the steps (it never changes, so it can be shared).
            if self._every_mask is None:
                every = np.ones(self.num_envs, bool)
                every.flags.writeable = False
                self._every_mask = {"_" + name: every for name in info}
            info.update(self._every_mask)
            return info
        mask = rows.copy()
        out: dict[str, Any] = {}
        masks = self._mask_names
        for name, value in info.items():
            # (new arrays: the float entries are views of the core's info array)
            out[name] = np.where(
                rows if value.ndim == 1 else rows[:, None], value, value.dtype.type(0)
            )
            out[masks.get(name) or masks.setdefault(name, "_" + name)] = mask
        return out

    def render(self) -> tuple[NDArray[np.uint8], ...] | None:
        """One frame per env (``render_mode="rgb_array"``)."""
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array'")
            return None
        if self._renderer is None:
            from irs_gym.envs.rendering import Renderer

            self._renderer = Renderer(self.core, human=False)
        return tuple(self._renderer.draw(i) for i in range(self.num_envs))

    def close_extras(self, **kwargs: Any) -> None:
        """Release the renderer."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


class BicycleYawVectorEnv(YawTrackingVectorEnv):
    """Native vector env of ``IRS/BicycleYaw-v1`` (see :class:`~irs_gym.envs.BicycleYawEnv`)."""

    SINGLE_ENV: ClassVar[type[YawTrackingEnv]] = BicycleYawEnv
    ENV_NAME: ClassVar[str] = BicycleYawEnv.ENV_NAME
