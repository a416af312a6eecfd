"""Scripted rear-steer controllers behind one SB3-shaped policy interface.

``make_policy(name, env, **options)`` builds a controller for an IRS env
from the env's own configuration; ``list_policies()`` names them:

==========================  ===========================================================
``"dac"``                   model-reference Driver-Assisted Control (paper, Sec. IV)
``"dac_no_actuator"``       the DAC designed with the servos as DC gains
``"p"``                     P-control on the reference yaw-rate error
``"open_loop"``             rear command 0
``"feedforward"``           rear = k(U) front (zero steady-state sideslip)
``"feedforward_filtered"``  first-order lead/lag of the feedforward
``"yaw_feedback"``          rear from the measured yaw rate
``"scheduled_dac"``         bank of DAC designs interpolated on the measured speed
``"adaptive_dac"``          RLS-estimated model, DAC redesigned online
==========================  ===========================================================

Every policy has ``predict(obs, state=None, episode_start=None,
deterministic=True) -> (action, state)`` (see :mod:`baselines.policy`).
"""

from baselines import (  # noqa: F401  (registration)
    adaptive_dac,
    classic,
    dac,
    robust_dac,
    scheduled_dac,
)
from baselines.dac_design import DACDesign, design_dac
from baselines.errors import (
    CausalityError,
    CommonFactorError,
    InfeasibleDesignError,
    ModelFollowingError,
    UnstableCancellationError,
    UnstableClosedLoopError,
)
from baselines.policy import Policy, PolicyContext, list_policies, make_policy, register_policy

__all__ = [
    "CausalityError",
    "CommonFactorError",
    "DACDesign",
    "InfeasibleDesignError",
    "ModelFollowingError",
    "Policy",
    "PolicyContext",
    "UnstableCancellationError",
    "UnstableClosedLoopError",
    "design_dac",
    "list_policies",
    "make_policy",
    "register_policy",
]
