"""Scripted rear-steer controllers behind one SB3-shaped policy interface.

``make_policy(name, env, **options)`` builds a controller for an IRS env
from the env's own configuration; ``list_policies()`` names them:

==========================  ===========================================================
``"dac"``                   the paper's Driver-Assisted Control: 2-DOF polynomial (RST)
                            law plus the known-disturbance compensator (Sec. IV)
``"dac_inverse"``           idealized DAC: exact inverse feedforward, feedback on an
                            exact copy of the scoring reference (an upper bound)
``"dac_no_actuator"``       the DAC designed with the servos as DC gains
``"p"``                     P-control on the reference yaw-rate error (paper's rule)
``"p_tuned"``               P-control with the gain of least nominal NRMSE
``"open_loop"``             rear command 0
``"feedforward"``           rear = k(U) front (zero steady-state sideslip)
``"feedforward_filtered"``  first-order lead/lag of the feedforward
``"yaw_feedback"``          rear from the measured yaw rate
``"scheduled_dac"``         bank of DAC designs interpolated on the measured speed
``"adaptive_dac"``          RLS identification of the car driven, then DAC redesigned
``"robust_dac"``            H-infinity 2-DOF model matching for the as-built set
``"dac_oracle"``            oracle bound (kind ``oracle``): the DAC designed at every reset
                            on the episode's true car; needs ``privileged=True``
==========================  ===========================================================

Every policy but ``dac_oracle`` is of kind ``classical`` (``policy_kind(name)``):
it reads only the observation a testbed controller has.

Every policy has ``predict(obs, state=None, episode_start=None,
deterministic=True) -> (action, state)`` (see :mod:`baselines.policy`).
"""

from baselines import (  # noqa: F401  (registration)
    adaptive_dac,
    classic,
    dac,
    dac_oracle,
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
from baselines.policy import (
    Policy,
    PolicyContext,
    list_policies,
    make_policy,
    policy_kind,
    register_policy,
)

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
    "policy_kind",
    "register_policy",
]
