"""Why a controller design failed: the exceptions of the scripted baselines' design code.

Every infeasible design raises a subclass of :class:`InfeasibleDesignError`
(a ``ValueError``) that says what failed and why.
"""

from __future__ import annotations

__all__ = [
    "CausalityError",
    "CommonFactorError",
    "InfeasibleDesignError",
    "ModelFollowingError",
    "UnstableCancellationError",
    "UnstableClosedLoopError",
]


class InfeasibleDesignError(ValueError):
    """A controller design cannot be built for the given plant and choices."""


class CommonFactorError(InfeasibleDesignError):
    """The plant's numerator and denominator share a (near-)common root."""


class CausalityError(InfeasibleDesignError):
    """The chosen degrees give a non-causal (improper) controller."""


class UnstableClosedLoopError(InfeasibleDesignError):
    """The designed closed loop (or the chosen observer or model) is unstable."""


class UnstableCancellationError(InfeasibleDesignError):
    """The design would cancel an unstable (or poorly damped) factor."""


class ModelFollowingError(InfeasibleDesignError):
    """The reference model lacks a plant zero that no controller can remove."""
