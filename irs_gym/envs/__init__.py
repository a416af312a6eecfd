"""Gymnasium environments of the IRS, their drivers and configuration.

======================  ==============================  =============================
id                      single env (entry point)        native vector env
======================  ==============================  =============================
``IRS/YawTracking-v1``  :class:`YawTrackingEnv`         :class:`YawTrackingVectorEnv`
``IRS/BicycleYaw-v1``   :class:`BicycleYawEnv`          :class:`BicycleYawVectorEnv`
``IRS/Treadmill-v1``    :class:`TreadmillEnv`           :class:`TreadmillVectorEnv`
======================  ==============================  =============================

``import irs_gym`` registers the ids; ``gymnasium.make("irs_gym:IRS/YawTracking-v1")``
works without it. Every env runs on :class:`~irs_gym.envs.core.YawTrackingCore`:
the single env is a core of one env, the vector env a core of N; the
treadmill env's core composes the treadmill stages.
"""

from irs_gym.envs import drivers
from irs_gym.envs.config import Randomization, RewardConfig, SensorConfig, YawTrackingConfig
from irs_gym.envs.core import YawTrackingCore
from irs_gym.envs.speed_profiles import ConstantSpeed, SpeedProfile, SpeedRamp, SpeedSteps
from irs_gym.envs.treadmill import (
    TreadmillConfig,
    TreadmillEnv,
    TreadmillVectorEnv,
    treadmill_config,
)
from irs_gym.envs.vector import BicycleYawVectorEnv, YawTrackingVectorEnv
from irs_gym.envs.yaw_tracking import BicycleYawEnv, YawTrackingEnv
from irs_gym.observation import ObservationLayout

__all__ = [
    "BicycleYawEnv",
    "BicycleYawVectorEnv",
    "ConstantSpeed",
    "ObservationLayout",
    "Randomization",
    "RewardConfig",
    "SensorConfig",
    "SpeedProfile",
    "SpeedRamp",
    "SpeedSteps",
    "TreadmillConfig",
    "TreadmillEnv",
    "TreadmillVectorEnv",
    "YawTrackingConfig",
    "YawTrackingCore",
    "YawTrackingEnv",
    "YawTrackingVectorEnv",
    "drivers",
    "treadmill_config",
]
