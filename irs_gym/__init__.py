"""irs-gym: the Illinois Roadway Simulator as a Gymnasium suite.

Import ``irs_gym`` to register the environments (``IRS/YawTracking-v0``,
``IRS/BicycleYaw-v0``, ``IRS/Treadmill-v0``) and to reach the vehicle
catalogue and the plant models.
"""

from gymnasium.envs.registration import register as _register
from gymnasium.envs.registration import registry as _registry

from irs_gym import envs, identification, similitude
from irs_gym.dynamics import BicycleModel, ChainConfig, Plant, plant_transfer_function
from irs_gym.similitude import pi_groups
from irs_gym.validation import ParameterError
from irs_gym.vehicles import (
    Body,
    Chassis,
    SteerActuator,
    Vehicle,
    get_vehicle,
    list_vehicles,
    register_vehicle,
)

__version__ = "0.1.0"

ENV_IDS: tuple[str, ...] = ("IRS/YawTracking-v0", "IRS/BicycleYaw-v0", "IRS/Treadmill-v0")
"""The registered environment ids."""

# Gymnasium registration, the one place it happens. ``max_episode_steps`` is
# the default episode, 10 s at the 10 ms control period; the envs also
# truncate themselves at their ``episode_length``.
for _id, _entry, _vector in (
    (
        "IRS/YawTracking-v0",
        "irs_gym.envs.yaw_tracking:YawTrackingEnv",
        "irs_gym.envs.vector:YawTrackingVectorEnv",
    ),
    (
        "IRS/BicycleYaw-v0",
        "irs_gym.envs.yaw_tracking:BicycleYawEnv",
        "irs_gym.envs.vector:BicycleYawVectorEnv",
    ),
    (
        "IRS/Treadmill-v0",
        "irs_gym.envs.treadmill:TreadmillEnv",
        "irs_gym.envs.treadmill:TreadmillVectorEnv",
    ),
):
    if _id not in _registry:  # re-imports (e.g. importlib.reload) must not warn
        _register(id=_id, entry_point=_entry, vector_entry_point=_vector, max_episode_steps=1000)

__all__ = [
    "ENV_IDS",
    "BicycleModel",
    "Body",
    "ChainConfig",
    "Chassis",
    "ParameterError",
    "Plant",
    "SteerActuator",
    "Vehicle",
    "__version__",
    "envs",
    "get_vehicle",
    "identification",
    "list_vehicles",
    "pi_groups",
    "plant_transfer_function",
    "register_vehicle",
    "similitude",
]
