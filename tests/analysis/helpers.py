"""Cars shared by the similitude tests: IRS vehicle 2 and cars with its Pi groups."""

from __future__ import annotations

import irs_gym
from irs_gym.analysis.pi_twin import pi_matched_vehicle
from irs_gym.vehicles import Chassis, Vehicle


def irs2_chassis() -> Chassis:
    """The canonical IRS car's chassis."""
    return irs_gym.get_vehicle("irs2").chassis


def rescaled(c: Chassis, mass: float, length: float, time: float) -> Chassis:
    """The same car in other units: 1 new mass unit = 1/mass kg, etc."""
    force = mass * length / time**2
    return Chassis(
        mass=c.mass * mass,
        yaw_inertia=c.yaw_inertia * mass * length**2,
        cg_to_front=c.cg_to_front * length,
        cg_to_rear=c.cg_to_rear * length,
        cornering_stiffness_front=c.cornering_stiffness_front * force,
        cornering_stiffness_rear=c.cornering_stiffness_rear * force,
        friction_coefficient=c.friction_coefficient,
    )


def similar_car(c: Chassis, mass: float, length: float, speed: float) -> Chassis:
    """A physically different car (same units) with the same Pi groups at speed * U."""
    return Chassis(
        mass=c.mass * mass,
        yaw_inertia=c.yaw_inertia * mass * length**2,
        cg_to_front=c.cg_to_front * length,
        cg_to_rear=c.cg_to_rear * length,
        cornering_stiffness_front=c.cornering_stiffness_front * mass * speed**2 / length,
        cornering_stiffness_rear=c.cornering_stiffness_rear * mass * speed**2 / length,
    )


def irs2_sedan_twin(match_friction_group: bool = False, speed: float = 25.0) -> Vehicle:
    """The Pi-matched twin of irs2 at 3 m/s with the mass and wheelbase of the sedan."""
    return pi_matched_vehicle(
        irs_gym.get_vehicle("irs2"),
        3.0,
        irs_gym.get_vehicle("rajamani_sedan"),
        speed,
        match_friction_group=match_friction_group,
    )
