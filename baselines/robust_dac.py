"""The robust DAC (``"robust_dac"``): H-infinity model matching for the as-built cars.

The DAC of the paper is designed for the nominal car, and its feedback is
weak (the feedforward does the work), so on an as-built car it inherits the
car's model error. ``"robust_dac"`` asks the classical question instead:
which rear-steer controller makes the yaw rate follow the same reference
model for every car of the as-built set (every chassis and servo parameter
within +-15 %, the sensor noise)? Its answer is one H-infinity
mixed-sensitivity synthesis of a two-degree-of-freedom controller from the
driver's command and the measured yaw rate to the rear command (weights, the
achieved ``gamma`` and the robust-stability margin in
:mod:`baselines.robust_design`), discretized by Tustin's method at the env's
control period. Per step it reads ``front_cmd`` and ``yaw_rate`` only.

On cars with every chassis and servo parameter off by up to 15 % (the design
set; sensor arm, noise, the 0.5 Hz sine at 3.0 m/s) it tracks far better than
the fixed DAC, in the median and in the worst car
(``benchmarks/classical_competitors.py`` prints both). The benchmark report's
lead table gives it on the ``as_built`` cars (per-parameter identification
ranges, inside that set) and on the ``as_built_ood`` cars (+-25 %, longer
delay), outside the set it was designed for.
On the nominal car it gives up precision to the DAC (its model matching is a
weighted compromise, not an inverse). Like every fixed-speed design it follows
its design speed's reference model, and it does so closely: off the design
speed, where the env's reference differs from the design speed's, it tracks
worse than the DAC, whose weak feedback lets the car's own speed dependence
through.
"""

from __future__ import annotations

import functools

import numpy as np
from numpy.typing import NDArray

from baselines.inputs import design_speed_of
from baselines.policy import (
    Policy,
    PolicyContext,
    PolicyState,
    register_policy,
)
from baselines.robust_design import DEFAULT_BANDWIDTH, RobustDesign, RobustWeights, robust_design
from irs_gym.dynamics.chain import ChainConfig
from irs_gym.dynamics.reference import ReferenceConfig
from irs_gym.vehicles import Vehicle

__all__ = ["RobustDACPolicy", "make_robust_dac"]

Array = NDArray[np.float64]


class RobustDACPolicy(Policy):
    """Run a :class:`~baselines.robust_design.RobustDesign` (see :mod:`baselines.robust_dac`).

    Parameters
    ----------
    context : PolicyContext
        The env's configuration.
    design : RobustDesign
        The synthesized controller.

    Attributes
    ----------
    design : RobustDesign
        Controller (continuous and discrete), ``gamma``, margin, weights.
    """

    name = "robust_dac"

    def __init__(self, context: PolicyContext, design: RobustDesign) -> None:
        super().__init__(context)
        self.design = design
        self._filter = design.discrete

    def _initial_state(self, n_envs: int) -> PolicyState:
        return {"controller": np.zeros((n_envs, self._filter.n_states))}

    def _act(self, obs: Array, state: PolicyState | None) -> tuple[Array, PolicyState]:
        assert state is not None
        inputs = np.stack([self.read(obs, "front_cmd"), self.read(obs, "yaw_rate")], axis=1)
        u, x = self._filter.step(state["controller"], inputs)
        return u[:, 0], {"controller": x}


def make_robust_dac(
    context: PolicyContext,
    *,
    design_speed: float | None = None,
    uncertainty: float = 0.15,
    bandwidth: float = DEFAULT_BANDWIDTH,
    noise: float = 0.003,
) -> RobustDACPolicy:
    """Build ``"robust_dac"``.

    Parameters
    ----------
    context : PolicyContext
        The env's configuration.
    design_speed : float, optional
        Design speed [m/s]; default the vehicle's design speed.
    uncertainty : float, optional
        Spread of every chassis and servo parameter of the as-built set the
        design covers [-], in [0, 1) (the env's ``randomize``). Default 0.15.
    bandwidth : float, optional
        Performance bandwidth ``w_b`` of the model-matching weight [rad/s].
    noise : float, optional
        Noise weight ``sigma_n`` [rad/s].

    Returns
    -------
    RobustDACPolicy
        The policy.
    """
    speed = design_speed_of(context.vehicle, design_speed)
    design = _cached_design(
        context.vehicle,
        speed,
        context.control_period,
        context.reference,
        context.chain,
        uncertainty,
        RobustWeights(bandwidth=bandwidth, noise=noise),
    )
    return RobustDACPolicy(context, design)


@functools.lru_cache(maxsize=16)
def _cached_design(
    vehicle: Vehicle,
    speed: float,
    period: float,
    reference: ReferenceConfig,
    chain: ChainConfig,
    uncertainty: float,
    weights: RobustWeights,
) -> RobustDesign:
    # A synthesis takes about a second: designs are kept per configuration.
    return robust_design(
        vehicle,
        speed,
        period,
        reference=reference,
        chain=chain,
        uncertainty=uncertainty,
        weights=weights,
    )


register_policy(
    "robust_dac",
    make_robust_dac,
    "H-infinity 2-DOF model matching for the as-built set (+-15 % parameters, sensor noise)",
)
