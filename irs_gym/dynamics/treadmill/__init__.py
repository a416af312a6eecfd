"""The treadmill's math: belt and position servo, their parameters, the car's footprint.

No Gymnasium here; the treadmill env (:mod:`irs_gym.envs.treadmill`) composes it.

Submodules
----------
belt
    Belt speed, its position servo, the car's pose on the belt (functions
    ``belt.step``, ``initial_state``, ``car_pose``, ``advance_belt``).
params
    The belt's, its drive's and the position servo's parameters
    (:class:`BeltParams`, :class:`PositionServoParams`).
footprint
    The car's footprint corners and their distance to the belt edges
    (``footprint.body_corners``, ``edge_margin``, ``off_belt``).
"""

from irs_gym.dynamics.treadmill.belt import (
    TreadmillState,
    advance_belt,
    advance_belts,
    belt_constants_of,
    car_pose,
    friction_deceleration,
    initial_state,
    step,
)
from irs_gym.dynamics.treadmill.footprint import (
    body_corners,
    corner,
    edge_distance,
    edge_margin,
    footprint_margin,
    off_belt,
)
from irs_gym.dynamics.treadmill.params import BeltParams, PositionServoParams

__all__ = [
    "BeltParams",
    "PositionServoParams",
    "TreadmillState",
    "advance_belt",
    "advance_belts",
    "belt_constants_of",
    "body_corners",
    "car_pose",
    "corner",
    "edge_distance",
    "edge_margin",
    "footprint_margin",
    "friction_deceleration",
    "initial_state",
    "off_belt",
    "step",
]
