"""``IRS/YawTracking-v1`` and ``IRS/BicycleYaw-v1``: rear-steer yaw-rate tracking.

The single env is a batch of one of :class:`~irs_gym.envs.core.YawTrackingCore`,
the same code the native vector env runs with N envs.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from irs_gym.envs.config import YawTrackingConfig
from irs_gym.envs.core import YawTrackingCore
from irs_gym.envs.options import OPTIONS, build_config
from irs_gym.envs.privileged import PrivilegedObservation
from irs_gym.observation import ObservationLayout
from irs_gym.validation import ParameterError, check_action, check_no_unknown_keys

__all__ = ["BicycleYawEnv", "CopiesWithoutRenderer", "YawTrackingEnv", "check_action"]

Observation = NDArray[np.float32] | dict[str, NDArray[np.float32]]
"""An observation: the ``Box`` array, or the ``Dict`` of it and the privileged entry."""

RENDER_FPS = 100
"""``metadata["render_fps"]`` at the default 10 ms control period: one frame per step.

An env instance's ``metadata["render_fps"]`` is ``1 / control_period`` of its own configuration."""


def _single_action(action: Any) -> float:
    # check_action(action, 1)[0], with a shortcut for the usual (1,) array.
    if type(action) is np.ndarray and action.shape == (1,) and action.dtype.kind == "f":
        a = float(action[0])
        if math.isfinite(a):
            return a
    return float(check_action(action, 1)[0])


class CopiesWithoutRenderer:
    """A mixin for the envs that render: a copy leaves the renderer (matplotlib's figure) behind.

    The copy draws its own frames, from its own core, at its next ``render``.
    """

    def __getstate__(self) -> dict[str, Any]:
        """Return the env's state for ``copy`` and ``pickle``, without its renderer."""
        state = self.__dict__.copy()
        state["_renderer"] = None
        return state


class YawTrackingEnv(CopiesWithoutRenderer, gym.Env[NDArray[np.float32], NDArray[np.float32]]):
    r"""Rear-steer yaw-rate tracking on the full IRS steer chain (``IRS/YawTracking-v1``).

    ## Description

    The scaled four-wheel-steer car of the Illinois Roadway Simulator drives
    at forward speed ``U``. A driver model steers the front wheels; the agent
    steers the rear wheels so that the car's yaw rate follows the DAC
    reference model: the nominal car's front-command -> yaw-rate response
    with raised damping (1.0) and DC gain (+20 %), times the front servo and
    the delay (:mod:`irs_gym.dynamics.reference`), at the current speed unless ``reference``
    freezes it. The simulated chain is the full one: linear bicycle model,
    both second-order steer servos, their 6 rad/s rate limits, the +-1 V
    command saturation and the 15 ms communication delay, at the 1 ms plant
    step (exact zero-order hold), one action held over each 10 ms control
    period.

    ## Action space

    ``Box(-1, 1, (1,), float32)``:

    | index | meaning | unit | range |
    |---|---|---|---|
    | 0 | rear command / rear command limit (irs2: 1 V, so volts) | - | [-1, 1] |

    Out-of-range actions are clipped to [-1, 1] (``info["action_clipped"]``
    says when, ``info["action_clipped_fraction"]`` gives the episode's
    fraction so far); a NaN or infinite action raises ``ValueError``.

    ## Observation space

    ``Box(float32)``, laid out exactly as
    :class:`~irs_gym.envs.ObservationLayout` (``env.unwrapped.observation_layout``)
    with ``M = ceil(delay / control_period)`` (2 for 15 ms at 10 ms) and
    ``h = history``. Observation ``k`` is taken at ``t_k``:

    | index | name | meaning | unit | range |
    |---|---|---|---|---|
    | 0 | ``yaw_rate`` | measured yaw rate r(t_k) | rad/s | [-50, 50] |
    | 1 | ``yaw_rate_ref`` | reference yaw rate r_ref(t_k) | rad/s | [-50, 50] |
    | 2 | ``tracking_error`` | (r_ref - r) / yaw_rate_scale | - | +-100 / scale |
    | 3 | ``front_cmd`` | driver's saturated command f[k] for [t_k, t_k+1) | V | [-1, 1] |
    | 4 | ``speed`` | forward speed U for [t_k, t_k+1) | m/s | [0, U_max] |
    | 5 .. 4+max(M,h) | ``rear_cmd_history`` | applied u[k-1], u[k-2], ... | V | [-1, 1] |
    | next h | ``front_cmd_history`` | f[k-1], ..., f[k-h] | V | [-1, 1] |
    | next h | ``yaw_rate_history`` | measured r[k-1], ..., r[k-h] | rad/s | [-50, 50] |

    ``f[k]`` is applied together with the agent's action ``u[k]``. The first
    ``M`` rear commands are exactly those still inside the delay
    (``plant.command_history``). Without saturation the command bounds are
    +-10 V. ``yaw_rate_scale = |reference DC gain| * front command limit``
    at the current reference speed (irs2 at 3 m/s: 2.66 rad/s), also
    ``env.unwrapped.yaw_rate_scale``; ``env.unwrapped.speed`` is the
    episode's speed.

    ## Reward

    With ``e = (r - r_ref) / yaw_rate_scale`` at the end of the period (the
    true yaw rate, not the measured one), ``u`` the clipped action and
    ``u_prev`` the previous one (0 after a reset)::

        reward = -[(e / error_scale)^2 + w_u u^2 + w_du (u - u_prev)^2]

    (plus ``reward_spin`` on the step the car spins out when a
    ``sideslip_limit`` is set, and ``reward_diverged`` on the step the
    observation leaves the observation space, see Episode end).

    Defaults ``error_scale = 0.05``, ``w_u = 0.01``, ``w_du = 0.1``: an
    error of 5 % of the full-command yaw rate costs 1 per step. The terms
    are in ``info`` (``reward_tracking``, ``reward_effort``,
    ``reward_rate``, each <= 0). P feedback on the tracking error (the
    ``"p"`` baseline) earns more than a zero action.

    ## Starting state

    At rest: zero lateral velocity, yaw rate, heading, lateral position,
    steer angles and rates, an empty delay line, the reference at rest.
    Randomness is counter-based: ``reset(seed=s)`` draws the env's 64-bit
    key from ``np_random`` and sets its episode number to 0, every later
    ``reset()`` adds 1, and the speed (when ``speed`` is a range), the
    as-built car (``randomize``), the driver's maneuver (randomized drivers)
    and the sensor noise of each step are functions of (key, episode, step),
    each from its own stream (:mod:`irs_gym.envs.signals`). So the same seed
    gives the same episodes, and a vector env seeded ``s`` equals single envs
    seeded ``s, s + 1, ...``.

    ## Episode end

    An episode terminates on the step its observation leaves the
    observation space (an entry outside the bounds above, or NaN: the
    yaw rate past +-50 rad/s, say, on a car driven at its yaw resonance at
    high speed): ``info["diverged"]`` is then ``True`` (``False`` on every
    other step), and the observation returned is clipped into the space
    (each entry out of its bounds onto the nearer bound, a NaN entry to 0),
    so every observation is inside ``observation_space``; that step's reward
    adds ``reward_diverged = -10 * steps_left`` (``core.DIVERGED_PENALTY``), so
    ending an episode this way never pays for a policy whose tracking cost is
    below 10 per step. Otherwise there is no termination by default.
    With ``sideslip_limit`` set, the episode terminates on the step the body
    sideslip ``|atan2(v, U)|`` exceeds it
    (the car spun out: with saturating tires at low friction or high speed
    the constant-speed model slides to sideslips it no longer describes),
    and that step's reward adds ``reward_spin = -sideslip_penalty *
    steps_left``: spinning out never pays for a policy whose tracking cost
    is below ``sideslip_penalty`` (10) per step. Truncation after ``episode_length``
    (10 s = 1000 steps by default): the env truncates itself after ``episode_length /
    control_period`` steps, and ``gymnasium.make`` adds the registered
    ``TimeLimit`` of 1000 steps. For episodes of more than 1000 steps pass
    ``max_episode_steps=`` to ``gymnasium.make`` too (its ``TimeLimit``
    truncates first otherwise; the env warns at the reset after the first
    episode the registered limit cut, ``make_vec`` when it is built).
    ``steps_left`` in the penalties is the steps left of ``episode_length``, in the
    single env and the vector env alike: a shorter ``max_episode_steps`` truncates
    the episode but does not lower the penalties.

    ## Info

    Every ``step`` and ``reset``, SI units: ``time`` [s], ``yaw_rate``
    (true) and ``yaw_rate_measured`` [rad/s], ``yaw_rate_ref``,
    ``yaw_rate_scale`` [rad/s], ``tracking_error`` (``e``, of the true yaw
    rate: the observation's entry of that name has the opposite sign,
    ``(r_ref - r) / scale`` of the measured one), ``front_cmd``
    and ``rear_cmd`` (applied over the period just simulated, after
    saturation) [V], ``front_angle``, ``rear_angle`` [rad], ``speed``
    [m/s], ``lateral_velocity`` [m/s], ``lateral_acceleration`` [m/s^2],
    ``yaw_angle`` [rad], ``lateral_position`` [m], ``saturated`` (front,
    rear: bool array), ``rate_limited`` (front, rear: fraction of the
    period's plant steps), ``action_clipped``, ``action_clipped_fraction``,
    ``reward_tracking``, ``reward_effort``, ``reward_rate``, ``diverged``
    (bool: the observation left the observation space and was clipped, see
    Episode end), ``reward_diverged`` (0 unless it diverged); with a
    ``sideslip_limit`` also ``sideslip`` (signed ``atan2(v, U)``) [rad], ``spun``
    (bool) and ``reward_spin``. States are at the end of the period; at reset commands
    and reward terms are 0.

    ## Options (``gymnasium.make(id, **options)``)

    | option | default | range | meaning |
    |---|---|---|---|
    | ``vehicle`` | ``"irs2"`` | catalogue name or ``Vehicle`` | nominal car; needs a rear steer |
    | ``plant_vehicle`` | ``vehicle`` | as ``vehicle`` | as-built car actually simulated |
    | ``speed`` | design speed (3.0) | (0, 100] [m/s], or ``(low, high)`` | forward speed; a |
    | | | with low <= high | range is drawn uniformly per episode |
    | ``driver`` | ``"random"`` | a name of ``drivers.DRIVERS`` | front-steer driver |
    | | | or a ``Driver`` | |
    | ``driver_options`` | ``{}`` | dict of the driver's fields | e.g. ``{"amplitude": 0.5}``; |
    | | | (each bounded, see ``drivers``) | |
    | ``reference`` | default | ``ReferenceConfig`` or dict | reference model: ``damping``, |
    | | | | ``dc_gain_scale``, ``speed`` to freeze it (in (0, 100] |
    | | | | [m/s]), ``actuator`` |
    | ``randomize`` | ``None`` | fraction in [0, 0.999], | the as-built car per episode: one +- |
    | | | ``"as_built"``, ``"as_built_ood"``, | fraction for every chassis and servo |
    | | | dict or ``Randomization`` | field, the presets (identification |
    | | | | uncertainty; held-out), or field -> fraction |
    | | | | or (low, high) in [0.001, 10]; the wheelbase |
    | | | | is kept; unstable draws are drawn again |
    | ``yaw_rate_noise`` | 0 | [0, 1] [rad/s] | yaw-rate noise standard deviation |
    | ``sensor_arm`` | ``False`` | bool, counts per revolution | yaw rate from the quantized |
    | | | (int in [1, 2**31]) or | sensor arm |
    | | | ``SensorArmParams`` | |
    | ``yaw_rate_filter`` | 0 | [0, 10] [s]; needs ``sensor_arm`` | low-pass time constant of the |
    | | | | arm's yaw-rate estimate |
    | ``control_period`` | 0.01 | (0, 1] [s], whole 1 ms plant steps | time between actions |
    | ``episode_length`` | 10.0 | (0, 86400] [s], whole periods | episode duration |
    | ``history`` | 0 | int in [0, 1000] | observation history length ``h`` |
    | ``chain`` | ``"full"`` | ``"full"``, ``"linear"``, ``"ideal"``, | simulated steer chain |
    | | | ``ChainConfig`` or dict | (plant step in [1e-6, 1] [s], |
    | | | | at most 10000 per control period) |
    | ``rate_limit``, ``saturation`` | the chain's | bool or ``None`` | override the chain's rate |
    | | | | limit / command saturation |
    | ``tire_model`` | ``"linear"`` | ``"linear"``, ``"brush"``, | ``"brush"``, ``"pacejka"``: |
    | | | ``"pacejka"`` | saturating tires (force limit mu times the axle |
    | | | | load; equal to linear at small slip) |
    | ``tire_shape`` | 1.3 | [1, 2) | Pacejka shape factor |
    | ``friction_coefficient`` | the car's | (0, 10] [-] | tire-road mu of the nominal and |
    | | | | as-built car (1.0 for irs2; only saturating tires use it) |
    | ``reward`` | default | ``RewardConfig`` or dict | ``error_scale`` in [1e-6, 1e6], |
    | | | | ``effort_weight``, ``rate_weight`` in [0, 1e6] |
    | ``sideslip_limit`` | ``None`` | (0, pi/2] [rad] or ``None`` | terminate when |
    | | | | ``|atan2(v, U)|`` exceeds it; ``None``: never |
    | ``sideslip_penalty`` | 10 | [0, 1e6] [-] | ``reward_spin = -sideslip_penalty * steps_left`` |
    | ``privileged`` | ``False`` | bool | observe a ``Dict`` with the true car (see |
    | | | | Privileged observation) |
    | ``render_mode`` | ``None`` | ``None``, ``"rgb_array"``, ``"human"`` | see Rendering |
    | ``config`` | ``None`` | a ``YawTrackingConfig`` | a ready configuration instead of the |
    | | | | options (then pass no other option) |

    Unknown options and bad values raise ``ValueError`` naming the option.
    The validated configuration is ``env.unwrapped.config``.

    ## Privileged observation

    With ``privileged=True`` the observation space is
    ``Dict({"observation": Box, "privileged": Box(0, 100, (15,), float32)})``:
    ``"observation"`` is the observation above, bit-equal to the env's
    without the option for the same seed; ``"privileged"`` is what no
    testbed controller can measure, the episode's as-built car as factors of
    the nominal ``vehicle`` (value / nominal value) and the speed as a factor
    of the nominal design speed, all exactly 1 on the nominal car at its
    design speed (:mod:`irs_gym.envs.privileged`):

    | index | name | factor of |
    |---|---|---|
    | 0 | ``mass`` | mass m |
    | 1 | ``yaw_inertia`` | yaw inertia Iz |
    | 2 | ``cg_to_front`` | CG to front axle a (the wheelbase is kept) |
    | 3 | ``cornering_stiffness_front`` | front cornering stiffness Cf |
    | 4 | ``cornering_stiffness_rear`` | rear cornering stiffness Cr |
    | 5, 6, 7, 8 | ``front_gain``, ``front_natural_frequency``, | front servo |
    | | ``front_damping``, ``front_rate_limit`` | |
    | 9, 10, 11, 12 | ``rear_gain``, ``rear_natural_frequency``, | rear servo |
    | | ``rear_damping``, ``rear_rate_limit`` | |
    | 13 | ``delay`` | communication delay (1 if the nominal has none) |
    | 14 | ``speed`` | speed of the coming period / nominal design speed |

    The car entries are set at every reset, the speed at every step. They
    are meant for training signals (an asymmetric critic, a teacher) and for
    the ``dac_oracle`` bound of ``baselines``.

    ## Rendering

    ``"rgb_array"`` returns a ``(480, 640, 3)`` uint8 frame: the car from
    above with its front and rear wheels at their steer angles, and the last
    3 s of yaw rate, reference and commands. ``"human"`` shows it in a
    matplotlib window when an interactive backend is available (otherwise
    it warns once and shows nothing).

    Every control step is one frame, and ``env.metadata["render_fps"]`` is
    ``1 / control_period`` (100 at the default 10 ms), so a video of the
    frames (``gymnasium.wrappers.RecordVideo``) plays in simulated real time:
    2 s of simulated time is a 2 s video. ``"human"`` mode paces each step to
    the wall clock and skips the window updates it has no time for, so the
    window also plays in real time. A frame moves the artists of one
    matplotlib figure (it is not redrawn); the same seed gives the same frames.

    ## Version history

    * v1: the driver commands and the sensor noise come from a counter-based
      random stream inside the compiled step (no per-episode precomputation): the same
      seed gives different episodes than v0; the task, options and spaces are unchanged;
      ``-v0`` raises.
    * v0: initial release (``privileged`` added later, default off: the
      observation is unchanged without it).
    """

    metadata: ClassVar[dict[str, Any]] = {  # type: ignore[misc]
        "render_modes": ["human", "rgb_array"],
        "render_fps": RENDER_FPS,
    }
    ENV_NAME: ClassVar[str] = "IRS/YawTracking-v1"
    DEFAULTS: ClassVar[dict[str, Any]] = {}
    TREADMILL: ClassVar[bool] = False

    def __init__(
        self,
        render_mode: str | None = None,
        config: YawTrackingConfig | None = None,
        **options: Any,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ParameterError(
                f"render_mode must be None or one of {self.metadata['render_modes']}, "
                f"got {render_mode!r}"
            )
        self.render_mode = render_mode
        config = self.resolve_config(config, options)
        self.config = config
        # One frame per control step: videos play in simulated real time.
        self.metadata = {**type(self).metadata, "render_fps": 1.0 / config.control_period}
        traces = 0
        if self.render_mode is not None:
            from irs_gym.envs.rendering import trace_steps

            traces = trace_steps(config.control_period)
        self.core = YawTrackingCore(config, 1, keep_traces=traces)
        low, high = self.core.observation_bounds
        self.observation_space = spaces.Box(low, high, dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (1,), dtype=np.float32)
        self._renderer = None
        self._limit_warned = False
        self._privileged = None
        if config.privileged:
            self._privileged = PrivilegedObservation(config.vehicle, 1)
            self.observation_space = PrivilegedObservation.space(self.observation_space)

    @classmethod
    def config_from_options(cls, options: dict[str, Any]) -> YawTrackingConfig:
        """Validate the env's keyword options into a configuration (the env's defaults first).

        Parameters
        ----------
        options : dict
            The keyword options (see the class docs); an unknown one raises.

        Returns
        -------
        YawTrackingConfig
            The validated configuration.
        """
        check_no_unknown_keys(options, OPTIONS, f"{cls.ENV_NAME} option")
        return build_config(**{**cls.DEFAULTS, **options})

    @classmethod
    def resolve_config(
        cls, config: YawTrackingConfig | None, options: dict[str, Any]
    ) -> YawTrackingConfig:
        """Return the env's configuration from ``config=`` or from its keyword options.

        Parameters
        ----------
        config : YawTrackingConfig or None
            A ready configuration (then ``options`` must be empty); on the
            treadmill exactly when the env is ``IRS/Treadmill-v1``.
        options : dict
            The keyword options.

        Returns
        -------
        YawTrackingConfig
            The validated configuration.
        """
        if config is None:
            return cls.config_from_options(options)
        if options:
            raise ParameterError(
                f"{cls.ENV_NAME}: pass either config= or keyword options, not both "
                f"(got options {sorted(options)})"
            )
        if not isinstance(config, YawTrackingConfig):
            raise ParameterError(f"config must be a YawTrackingConfig, got {config!r}")
        if (config.treadmill is not None) != cls.TREADMILL:
            where = "needs a treadmill configuration" if cls.TREADMILL else "takes no treadmill"
            raise ParameterError(
                f"{cls.ENV_NAME} {where} (IRS/Treadmill-v1 is the treadmill env); "
                f"got config.treadmill={config.treadmill!r}"
            )
        return config

    # ------------------------------------------------------------ properties
    @property
    def observation_layout(self) -> ObservationLayout:
        """Where each named entry sits in the observation."""
        return self.core.layout

    @property
    def speed(self) -> float:
        """Nominal forward speed of the current episode (its speed at t = 0) [m/s]."""
        return float(self.core.nominal_speed[0])

    @property
    def current_speed(self) -> float:
        """Forward speed of the coming control period [m/s]."""
        return float(self.core.speed[0])

    @property
    def yaw_rate_scale(self) -> float:
        """``|reference DC gain| * front command limit`` at the current reference speed [rad/s]."""
        return float(self.core.scale[0])

    @property
    def plant_vehicle(self) -> Any:
        """The as-built vehicle simulated in this episode (randomized when ``randomize``)."""
        return self.core.plant.vehicles[0]

    # --------------------------------------------------------------- API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Observation, dict[str, Any]]:
        """Start an episode; see the class docs. ``options`` must be empty."""
        super().reset(seed=seed)
        if options:
            raise ParameterError(f"{self.ENV_NAME}.reset takes no options, got {options!r}")
        self._warn_if_time_limit_cuts()
        core = self.core
        core.rngs[0] = self.np_random
        core.reset([0])
        if self.render_mode == "human":
            self.render()
        obs = core.observation()[0]
        if self._privileged is not None:
            self._privileged.reset(core.plant.vehicles, [0])
            return self._privileged.observe(obs, core.speed), core.info_single(0)
        return obs, core.info_single(0)

    def step(
        self, action: NDArray[np.float32]
    ) -> tuple[Observation, float, bool, bool, dict[str, Any]]:
        """Apply one rear command for one control period; see the class docs."""
        core = self.core
        reward, terminated, truncated = core.step_single(_single_action(action))
        if self.render_mode == "human":
            self.render()
        obs = core.observation_single()
        if self._privileged is not None:
            obs = self._privileged.observe(obs, core.speed)
        return obs, reward, terminated, truncated, core.info_single(0)

    def _warn_if_time_limit_cuts(self) -> None:
        # gymnasium.make's TimeLimit is invisible to the env (the unwrapped spec
        # has no max_episode_steps); an episode reset after exactly the registered
        # limit, short of episode_length, was most likely cut by it.
        if self._limit_warned or self.spec is None:
            return
        steps, whole = int(self.core.steps[0]), self.core.max_steps
        spec = gym.registry.get(self.spec.id)
        registered = spec.max_episode_steps if spec is not None else None
        if registered is None or not steps == registered < whole:
            return
        self._limit_warned = True
        gym.logger.warn(
            f"this episode was reset after {steps} steps, the registered TimeLimit's, "
            f"before its episode_length={self.core.config.episode_length} s ({whole} steps): "
            f"pass max_episode_steps={whole} to gymnasium.make for whole episodes (or a "
            "shorter episode_length, if the limit is meant)"
        )

    def render(self) -> NDArray[np.uint8] | None:
        """Render a frame (see the class docs)."""
        if self.render_mode is None:
            gym.logger.warn(
                "render() called without a render_mode; pass render_mode='rgb_array' or 'human'"
            )
            return None
        if self._renderer is None:
            from irs_gym.envs.rendering import Renderer

            self._renderer = Renderer(self.core, human=self.render_mode == "human")
        frame = self._renderer.draw(0)
        return frame if self.render_mode == "rgb_array" else None

    def close(self) -> None:
        """Close the render window, if any."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


class BicycleYawEnv(YawTrackingEnv):
    r"""The same task on the bare bicycle model (``IRS/BicycleYaw-v1``).

    Identical to :class:`YawTrackingEnv` (see it for the action, observation,
    reward, info and options) except for the chain default
    ``chain="ideal"``: ideal, instantaneous steer (angle = gain * command),
    no servo dynamics, no delay, no rate limit; commands still saturate at
    +-1 V. The reference model correspondingly leaves out the front servo and
    the delay (``ReferenceConfig(actuator=False)`` and no delay), so a
    perfect controller can track it exactly. With no delay ``M = 0``, so the
    observation has no rear-command entries unless ``history > 0``.

    The easy rung of the ladder: a memoryless policy can do well here.

    ## Version history

    * v1: the driver commands and the sensor noise come from a counter-based
      random stream inside the compiled step (no per-episode precomputation): the same
      seed gives different episodes than v0; the task, options and spaces are unchanged;
      ``-v0`` raises.
    * v0: initial release.
    """

    ENV_NAME: ClassVar[str] = "IRS/BicycleYaw-v1"
    DEFAULTS: ClassVar[dict[str, Any]] = {"chain": "ideal"}
