"""irs-gym: the Illinois Roadway Simulator as a Gymnasium suite.

Import ``irs_gym`` to register the environments (``IRS/YawTracking-v1``,
``IRS/BicycleYaw-v1``, ``IRS/Treadmill-v1``) and to reach the vehicle
catalogue, the plant models and the analysis tools.

The import is light: it registers the ids (their entry points are strings)
and loads nothing else. The subpackages (``irs_gym.envs``,
``irs_gym.analysis``, ``irs_gym.dynamics``) and the convenience names below
(``irs_gym.Plant``, ``irs_gym.pi_groups``, ...) load on first use (PEP 562).

The scripted controllers, the learned runs and the programs are ``irs_gym``
names too, resolved on first use from irs-gym's own ``baselines`` and ``train``
packages whatever the working directory holds (:mod:`irs_gym.api`):
``irs_gym.make_policy``, ``irs_gym.list_policies``, ``irs_gym.policy_options``,
``irs_gym.register_policy``, ``irs_gym.Policy``; ``irs_gym.run_training``,
``irs_gym.load_run``, ``irs_gym.run_evaluation``, ``irs_gym.build_report``; and
``irs_gym.irs_train(argv)``, ``irs_gym.irs_eval(argv)``, ... (the console
programs' ``main``). The names of ``train`` need the ``train`` extra.
"""

from __future__ import annotations

import importlib
from typing import Any

from gymnasium.envs.registration import register as _register
from gymnasium.envs.registration import registry as _registry

__version__ = "0.1.0"

ENV_IDS: tuple[str, ...] = ("IRS/YawTracking-v1", "IRS/BicycleYaw-v1", "IRS/Treadmill-v1")
"""The registered environment ids."""

REMOVED_IDS: tuple[str, ...] = ("IRS/YawTracking-v0", "IRS/BicycleYaw-v0", "IRS/Treadmill-v0")
"""Ids that are registered only to say what replaced them (making one raises)."""


def _removed(env_id: str) -> Any:
    # An entry point that raises Gymnasium's DeprecatedEnv, naming the new id and why.
    def make(*args: Any, **kwargs: Any) -> Any:
        from gymnasium.error import DeprecatedEnv

        new = env_id.replace("-v0", "-v1")
        raise DeprecatedEnv(
            f"{env_id} was removed: use {new}, the same task with the same options. In v1 the "
            "driver commands, target paths and sensor noise come from a counter-based random "
            "stream inside the compiled step, so a seed gives different episodes than in v0."
        )

    return make


# Gymnasium registration, the one place it happens. ``max_episode_steps`` is
# the default episode, 10 s at the 10 ms control period; the envs also
# truncate themselves at their ``episode_length``.
for _id, _entry, _vector in (
    (
        "IRS/YawTracking-v1",
        "irs_gym.envs.yaw_tracking:YawTrackingEnv",
        "irs_gym.envs.vector:YawTrackingVectorEnv",
    ),
    (
        "IRS/BicycleYaw-v1",
        "irs_gym.envs.yaw_tracking:BicycleYawEnv",
        "irs_gym.envs.vector:BicycleYawVectorEnv",
    ),
    (
        "IRS/Treadmill-v1",
        "irs_gym.envs.treadmill.env:TreadmillEnv",
        "irs_gym.envs.treadmill.env:TreadmillVectorEnv",
    ),
):
    if _id not in _registry:  # re-imports (e.g. importlib.reload) must not warn
        _register(id=_id, entry_point=_entry, vector_entry_point=_vector, max_episode_steps=1000)
for _id in REMOVED_IDS:
    if _id not in _registry:
        _register(id=_id, entry_point=_removed(_id), vector_entry_point=_removed(_id))

LAZY_SUBMODULES: tuple[str, ...] = (
    "analysis",
    "catalogue",
    "dynamics",
    "envs",
    "observation",
    "validation",
    "vehicles",
)
"""Subpackages and modules reachable as attributes, imported on first access."""

LAZY_NAMES: dict[str, str] = {
    "BicycleModel": "irs_gym.dynamics",
    "ChainConfig": "irs_gym.dynamics",
    "Plant": "irs_gym.dynamics",
    "plant_transfer_function": "irs_gym.dynamics",
    "pi_groups": "irs_gym.analysis.similitude",
    "ParameterError": "irs_gym.validation",
    "Body": "irs_gym.vehicles",
    "Chassis": "irs_gym.vehicles",
    "SteerActuator": "irs_gym.vehicles",
    "Vehicle": "irs_gym.vehicles",
    "get_vehicle": "irs_gym.catalogue",
    "list_vehicles": "irs_gym.catalogue",
    "register_vehicle": "irs_gym.catalogue",
}
"""Convenience names and the module that defines each, imported on first access."""

API_NAMES: tuple[str, ...] = (
    "make_policy",
    "list_policies",
    "policy_options",
    "register_policy",
    "Policy",
    "PolicyContext",
    "InfeasibleDesignError",
    "TrainConfig",
    "run_training",
    "resume_training",
    "load_run",
    "list_pretrained",
    "run_evaluation",
    "build_report",
    "irs_train",
    "irs_eval",
    "irs_bench",
    "irs_scale_transfer",
    "irs_sweep",
)
"""Names of the scripted controllers, learned runs and programs (:data:`irs_gym.api.NAMES`)."""

# __all__ holds the names the base install resolves: ``from irs_gym import *``
# needs no ``train`` extra (the names that load ``train`` are left out of it).
__all__ = [
    "ENV_IDS",
    "BicycleModel",
    "Body",
    "ChainConfig",
    "Chassis",
    "InfeasibleDesignError",
    "ParameterError",
    "Plant",
    "Policy",
    "PolicyContext",
    "SteerActuator",
    "Vehicle",
    "__version__",
    "analysis",
    "envs",
    "get_vehicle",
    "list_policies",
    "list_vehicles",
    "make_policy",
    "pi_groups",
    "plant_transfer_function",
    "policy_options",
    "register_policy",
    "register_vehicle",
]


def __getattr__(name: str) -> Any:
    """Resolve a lazy submodule or convenience name on first access (PEP 562).

    Parameters
    ----------
    name : str
        A name of :data:`LAZY_SUBMODULES`, :data:`LAZY_NAMES` or :data:`API_NAMES`.

    Returns
    -------
    object
        The submodule, or the object the name stands for; cached in the
        module's namespace, so each resolves once.

    Raises
    ------
    AttributeError
        For any other name.
    """
    if name in LAZY_SUBMODULES:
        value: Any = importlib.import_module(f"{__name__}.{name}")
    elif name in LAZY_NAMES:
        value = getattr(importlib.import_module(LAZY_NAMES[name]), name)
    elif name in API_NAMES:
        value = importlib.import_module(f"{__name__}.api").resolve(name)
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    """List the module's names, the lazy ones included."""
    return sorted(set(globals()) | set(LAZY_SUBMODULES) | set(LAZY_NAMES) | set(API_NAMES))
