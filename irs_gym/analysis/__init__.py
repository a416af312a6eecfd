"""Analysis of the IRS cars: dynamic similitude and offline identification.

The layer above :mod:`irs_gym.dynamics` and :mod:`irs_gym.envs`: algebra on
vehicle parameters, estimation from recorded data, and the experiments that
run the plant or the envs. Import the submodules; each has one job.

Submodules
----------
similitude
    Pi groups, friction group, normalized poles, the dimensionless model.
similitude_tables
    The groups and poles of the catalogue as a table (the paper's Table II).
pi_matching
    Treadmill speed and ballast that match a scaled car to a full-size one.
pi_twin
    The Pi-matched full-size twin of a scaled car and the time map
    (:class:`~irs_gym.analysis.pi_twin.ScaleMap`) between them.
similitude_study
    Both cars on the plant through increasing steer amplitude with
    saturating tires.
pendulum
    Yaw inertia from a torsional-pendulum record.
tire_fit
    Cornering stiffness from tire-rig data.
servo_fit
    Steer servo (second order plus delay) fitted to a record.
frequency_response
    The model's Bode data and its estimation from data or from the plant.
env_identification
    The frequency response of the Gymnasium envs themselves (the one
    submodule that imports :mod:`irs_gym.envs`).
records
    Checks of sampled records shared by the fits.
tracking
    The yaw-rate NRMSE every study and the benchmark compute.

``import irs_gym.analysis`` imports none of them: each loads on first use
(``irs_gym.analysis.similitude``) or by its own import.
"""

from __future__ import annotations

import importlib
from types import ModuleType

SUBMODULES: tuple[str, ...] = (
    "env_identification",
    "frequency_response",
    "pendulum",
    "pi_matching",
    "pi_twin",
    "records",
    "servo_fit",
    "similitude",
    "similitude_study",
    "similitude_tables",
    "tire_fit",
    "tracking",
)
"""The submodules, each loaded on first attribute access."""

__all__ = list(SUBMODULES)


def __getattr__(name: str) -> ModuleType:
    """Import a submodule on first access (PEP 562).

    Parameters
    ----------
    name : str
        A name of :data:`SUBMODULES`.

    Returns
    -------
    module
        The imported submodule.

    Raises
    ------
    AttributeError
        For any other name.
    """
    if name in SUBMODULES:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    """List the module's names and its submodules."""
    return sorted(set(globals()) | set(SUBMODULES))
