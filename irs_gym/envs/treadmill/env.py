"""``IRS/Treadmill-v1``: the yaw-tracking task on the treadmill, by composition.

:class:`TreadmillEnv` is the yaw-tracking env whose core composes the
treadmill's stages (:mod:`irs_gym.envs.treadmill.stage`): the belt and its
position servo under the car, a speed profile, the lateral-position driver
and the off-belt termination. :class:`TreadmillVectorEnv` is its native
vector env, the same core with N envs.
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

from irs_gym.dynamics.treadmill import BeltParams, PositionServoParams
from irs_gym.envs.config import YawTrackingConfig
from irs_gym.envs.drivers import LateralPositionDriver, make_driver
from irs_gym.envs.options import OPTIONS
from irs_gym.envs.speed_profiles import SpeedProfile
from irs_gym.envs.treadmill.config import TREADMILL_OPTIONS, TreadmillConfig
from irs_gym.envs.vector import YawTrackingVectorEnv
from irs_gym.envs.yaw_tracking import YawTrackingEnv
from irs_gym.validation import ParameterError, check_no_unknown_keys, dataclass_from

__all__ = ["TreadmillEnv", "TreadmillVectorEnv", "treadmill_config"]

_LATERAL_OPTIONS = ("driver", "driver_options")


def treadmill_config(
    config: YawTrackingConfig,
    *,
    driver: str | LateralPositionDriver = "lateral",
    driver_options: dict[str, Any] | None = None,
    speed_profile: SpeedProfile | float | str | None = None,
    belt: BeltParams | dict[str, Any] | None = None,
    servo: PositionServoParams | dict[str, Any] | None = None,
    off_belt_penalty: float = 10.0,
) -> YawTrackingConfig:
    """Return ``config`` put on the treadmill.

    Parameters
    ----------
    config : YawTrackingConfig
        A yaw-tracking configuration without treadmill.
    driver : str or LateralPositionDriver, optional
        ``"lateral"`` (default) or a :class:`LateralPositionDriver`.
    driver_options : dict, optional
        Options of the ``"lateral"`` driver: ``path`` (``"random"``,
        ``"lane_change"`` or a :class:`~irs_gym.envs.drivers.Path`),
        ``natural_frequency``, ``damping``.
    speed_profile : SpeedProfile, float or str, optional
        ``None``: the env's speed; a number: constant; ``"steps"``,
        ``"ramp"``: the default :class:`~irs_gym.envs.speed_profiles.SpeedSteps` /
        :class:`~irs_gym.envs.speed_profiles.SpeedRamp`.
    belt : BeltParams or dict, optional
        Belt parameters.
    servo : PositionServoParams or dict, optional
        Position servo gains.
    off_belt_penalty : float, optional
        See :class:`TreadmillConfig`.

    Returns
    -------
    YawTrackingConfig
        The treadmill configuration.
    """
    if config.treadmill is not None:
        raise ParameterError("this env is already on the treadmill")
    lateral = make_driver(driver, driver_options)
    if not isinstance(lateral, LateralPositionDriver):
        raise ParameterError(
            f"the treadmill's driver must be 'lateral' or a LateralPositionDriver, got {driver!r}"
        )
    tcfg = TreadmillConfig(
        speed_profile=speed_profile,
        belt=_params(BeltParams, belt, "belt"),
        servo=_params(PositionServoParams, servo, "servo"),
        off_belt_penalty=off_belt_penalty,
    )
    new = dataclasses.replace(config, driver=lateral, treadmill=tcfg)
    high = new.speed_range[1]
    top = tcfg.belt.top_speed
    if high > top:
        given = "speed_profile" if speed_profile is not None else "speed"
        raise ParameterError(
            f"{given} must stay within the belt's top speed {top:g} m/s, got speeds up to "
            f"{high:g} m/s"
        )
    return new


def _params(cls: type, value: Any, name: str) -> Any:
    return cls() if value is None else dataclass_from(cls, value, name)


class TreadmillEnv(YawTrackingEnv):
    r"""The yaw-tracking task on the IRS treadmill (``IRS/Treadmill-v1``).

    ## Description

    The car of :class:`~irs_gym.envs.YawTrackingEnv` runs on the 2.44 m
    x 1.22 m belt. Under every step the belt and its
    position servo (:mod:`irs_gym.dynamics.treadmill.belt`) hold the car at its
    longitudinal set point; the forward speed follows ``speed_profile`` and
    is set into the plant every step (the reference model follows the
    current speed unless ``reference`` freezes it); the driver is the
    :class:`~irs_gym.envs.drivers.LateralPositionDriver`, which steers the
    front wheels to follow a target path across the belt (lane changes). The
    agent still commands the rear steer.

    The env is composed, not wrapped: its core runs the treadmill's world
    and driver stages (:mod:`irs_gym.envs.treadmill.stage`) around the same
    compiled control period as ``IRS/YawTracking-v1``.

    ## Action space

    As ``IRS/YawTracking-v1``: ``Box(-1, 1, (1,), float32)``, the normalized
    rear command.

    ## Observation space

    ``IRS/YawTracking-v1``'s entries, then (``ObservationLayout(treadmill=True)``):

    | index | name | meaning | unit | range |
    |---|---|---|---|---|
    | size-4 .. size-2 | ``belt_pose`` | measured x, y on the belt, heading | m, m, rad | note |
    | size-1 | ``lateral_target`` | driver's target lateral position | m | +- half width |

    (note: x and y within the belt plus a car diagonal, heading +-2 pi.)

    ``front_cmd`` is now the lateral driver's command and ``speed`` the
    profile's speed of the coming period. With ``sensor_arm`` the pose
    is the arm's quantized measurement (the driver and the belt servo use it
    too), otherwise the true pose.

    ## Reward

    ``IRS/YawTracking-v1``'s reward plus ``reward_off_belt = -off_belt_penalty *
    (steps left in the episode)`` on the step the car leaves the belt
    (default penalty 10 per step left, so leaving never pays).

    ## Episode end

    Termination when any corner of the car's footprint leaves the belt, or,
    as in ``IRS/YawTracking-v1``, when the observation (the treadmill's
    entries included) leaves the observation space: ``info["diverged"]``,
    the observation clipped into the space and ``reward_diverged = -10 *
    steps_left`` added to that step's reward. Truncation as
    ``IRS/YawTracking-v1`` (``episode_length``).

    ## Info

    ``IRS/YawTracking-v1``'s entries plus ``belt_speed`` [m/s], ``belt_x``,
    ``belt_y`` [m], ``belt_heading`` [rad] (true pose), ``lateral_target``
    [m], ``edge_margin`` [m] (distance of the worst corner to the nearest
    edge, negative once off), ``off_belt`` (bool), ``reward_off_belt``.

    ## Options

    | option | default | range | meaning |
    |---|---|---|---|
    | ``speed_profile`` | ``None`` | ``None``, a speed in (0, 6.7] [m/s], | forward speed over |
    | | | ``"steps"``, ``"ramp"`` or a | the episode; ``None``: the env's ``speed``, |
    | | | ``SpeedProfile`` | constant (``ConstantSpeed``, ``SpeedSteps``, ``SpeedRamp``) |
    | ``driver`` | ``"lateral"`` | ``"lateral"`` or a | the driver that steers the front |
    | | | ``LateralPositionDriver`` | wheels to follow the target path |
    | ``driver_options`` | ``{}`` | dict: ``path`` (``"random"``, | options of ``"lateral"`` |
    | | | ``"lane_change"`` or a ``Path``), | |
    | | | ``natural_frequency`` [rad/s], | |
    | | | ``damping`` | |
    | ``belt`` | ``BeltParams()`` | ``BeltParams`` or dict | belt size, top speed, drive, friction |
    | ``servo`` | ``PositionServoParams()`` | ``PositionServoParams`` or dict | belt position |
    | | | | servo gains |
    | ``off_belt_penalty`` | 10 | [0, 1e6] [-] | penalty per step left when the car leaves |
    | | | | the belt |

    ``IRS/Treadmill-v1`` takes these and every option of
    ``IRS/YawTracking-v1`` (whose ``driver`` it replaces). Speeds must stay
    within the belt's 6.7 m/s top speed.

    ## Rendering

    ``"rgb_array"``: a ``(480, 640, 3)`` uint8 frame of the belt from above
    with the car, its front and rear wheels at their steer angles, the
    sensor arm and the target path (belt axes in metres); ``"human"``: the
    same in a window. As for ``IRS/YawTracking-v1``, every control step is
    one frame and ``metadata["render_fps"]`` is ``1 / control_period``, so
    videos and the window play in simulated real time.

    ## Version history

    * v1: the driver commands, target paths and the sensor noise come from a counter-based
      random stream inside the compiled step (no per-episode precomputation): the same
      seed gives different episodes than v0; the task, options and spaces are unchanged;
      ``-v0`` raises.
    * v0: initial release.

    Parameters
    ----------
    render_mode : {None, "rgb_array", "human"}, optional
        Render mode.
    config : YawTrackingConfig, optional
        A ready treadmill configuration (:func:`treadmill_config`) instead of the options.
    **options
        The options of ``IRS/YawTracking-v1`` (but ``driver``) and the
        treadmill options above.
    """

    ENV_NAME: ClassVar[str] = "IRS/Treadmill-v1"
    TREADMILL: ClassVar[bool] = True

    @classmethod
    def config_from_options(cls, options: dict[str, Any]) -> YawTrackingConfig:
        """Validate the options (yaw-tracking and treadmill ones) into a configuration."""
        options = dict(options)
        treadmill = {
            k: options.pop(k) for k in (*TREADMILL_OPTIONS, *_LATERAL_OPTIONS) if k in options
        }
        check_no_unknown_keys(
            options,
            [k for k in OPTIONS if k not in _LATERAL_OPTIONS],
            f"{cls.ENV_NAME} option (besides the treadmill options "
            f"{[*TREADMILL_OPTIONS, *_LATERAL_OPTIONS]})",
        )
        return treadmill_config(super().config_from_options(options), **treadmill)


class TreadmillVectorEnv(YawTrackingVectorEnv):
    """Native vector env of ``IRS/Treadmill-v1`` (see :class:`TreadmillEnv`).

    Parameters
    ----------
    num_envs : int, optional
        Number of envs. Default 1.
    max_episode_steps : int, optional
        See :class:`~irs_gym.envs.vector.YawTrackingVectorEnv`.
    render_mode : {None, "rgb_array"}, optional
        Render mode.
    config : YawTrackingConfig, optional
        A ready treadmill configuration instead of the options.
    autoreset_mode : AutoresetMode or str, optional
        See :class:`~irs_gym.envs.vector.YawTrackingVectorEnv`.
    **options
        The options of ``IRS/Treadmill-v1``.
    """

    SINGLE_ENV: ClassVar[type[YawTrackingEnv]] = TreadmillEnv
    ENV_NAME: ClassVar[str] = TreadmillEnv.ENV_NAME
