"""The treadmill env, ``IRS/Treadmill-v1``: its configuration, its stages and the env.

Submodules
----------
config
    :class:`TreadmillConfig` (belt, servo, speed profile, lateral driver) and
    the treadmill's options (:data:`TREADMILL_OPTIONS`).
stage
    The treadmill's stages of the core: :class:`TreadmillWorld` (belt,
    position servo, pose, off-belt end, speed profile) and
    :class:`LateralDriver` (the lateral-position driver's command).
env
    :class:`TreadmillEnv`, :class:`TreadmillVectorEnv` and
    :func:`treadmill_config`, which puts a yaw-tracking configuration on the
    treadmill.

The treadmill's math (belt, servo, footprint) is :mod:`irs_gym.dynamics.treadmill`;
its driver, :class:`~irs_gym.envs.lateral_driver.LateralPositionDriver`, is one
of the envs' drivers (:data:`~irs_gym.envs.drivers.DRIVERS`, whose paths the
core's compiled period evaluates).
"""

from irs_gym.envs.treadmill.config import (
    MAX_OFF_BELT_PENALTY,
    TREADMILL_OPTIONS,
    TreadmillConfig,
    lateral_accel_gain,
)
from irs_gym.envs.treadmill.env import TreadmillEnv, TreadmillVectorEnv, treadmill_config
from irs_gym.envs.treadmill.stage import (
    BELT,
    FOOTPRINT,
    POSE,
    BeltArrays,
    LateralDriver,
    TreadmillWorld,
)

__all__ = [
    "BELT",
    "FOOTPRINT",
    "MAX_OFF_BELT_PENALTY",
    "POSE",
    "TREADMILL_OPTIONS",
    "BeltArrays",
    "LateralDriver",
    "TreadmillConfig",
    "TreadmillEnv",
    "TreadmillVectorEnv",
    "TreadmillWorld",
    "lateral_accel_gain",
    "treadmill_config",
]
