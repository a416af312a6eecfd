"""The DAC policies: ``"dac"``, ``"dac_inverse"`` and ``"dac_no_actuator"`` (paper, Sec. IV).

All three run the Driver-Assisted Control design of :mod:`baselines.dac_design`,
made at one speed (default the vehicle's design speed, 3.0 m/s for irs2) from
the nominal vehicle and the env's reference settings, in continuous time and
discretized by Tustin's method at the env's control period. Per step the policy
reads ``front_cmd`` (the driver's command for the coming period) and
``yaw_rate`` (measured) and returns the rear command.

``"dac"``: the paper's controller
    The two-degree-of-freedom polynomial law ``R u = T f - S y`` plus the
    known-disturbance compensator ``C f`` on the driver's front command (the
    paper's eqs. 37-45), realized as one Tustin filter from ``[f, y]`` to
    ``u``. Its observer polynomial ``A0 = (s + w0)^3`` is an option; the
    default ``w0 = 20.4`` rad/s minimizes the worst nominal sensitivity peak
    over 2.0-4.5 m/s (:mod:`baselines.observer`). On the nominal car at its
    design speed it tracks the reference to a few tenths of a percent, the
    error of the sampled, Tustin-discretized continuous design
    (``benchmarks/classical_competitors.py`` prints it).
``"dac_inverse"``: an idealized upper bound
    The same continuous law written around the model output, ``u = F1 f + (S /
    R) (y_m - y)`` with ``F1 = (G_m - G_f) / G_r`` (Tustin) and ``y_m`` from an
    exact zero-order-hold copy of the env's own reference model (the delay as
    a sample shift, as the env computes its scoring reference). On the nominal
    car ``y_m - y`` stays at the feedforward's discretization error (orders of
    magnitude below ``"dac"``'s): an exact model inverse that knows the scoring
    reference to the bit, which no controller on the testbed had. Use it as
    the ceiling of model-based feedforward, not as the paper's DAC.
``"dac_no_actuator"``
    ``"dac"``'s design with the servos replaced by their DC gains in the
    design plant and in the design's own reference model (the paper's Fig. 15
    study); the env still scores it against its full reference model.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baselines.dac_design import DACDesign, design_dac
from baselines.discrete_lti import DiscreteLTI
from baselines.inputs import design_speed_of
from baselines.policy import (
    Policy,
    PolicyContext,
    PolicyState,
    register_policy,
)
from irs_gym.validation import ParameterError, check_choice, check_positive

__all__ = [
    "REALIZATIONS",
    "BankPolicy",
    "DACBank",
    "DACPolicy",
    "design_for_context",
    "make_dac",
    "make_dac_inverse",
    "make_dac_no_actuator",
]

REALIZATIONS = ("rst", "model_error")
"""Discrete realizations of the DAC law: ``"rst"`` (the paper's form, ``"dac"``) and
``"model_error"`` (exact inverse with the reference copy, ``"dac_inverse"``)."""

Array = NDArray[np.float64]


def design_for_context(
    context: PolicyContext,
    speed: float,
    *,
    actuator: bool = True,
    observer_poles: ArrayLike | None = None,
    observer_bandwidth: float | None = None,
    min_damping: float = 0.5,
    pade_order: int = 1,
    common_factor_rtol: float = 1e-3,
) -> DACDesign:
    """Design a DAC at ``speed`` for an env (its nominal car, chain and period).

    The design models the servos when the env's chain does (and ``actuator``
    is on) and the delay when the chain has one.

    Parameters
    ----------
    context : PolicyContext
        The env's configuration.
    speed : float
        Design speed [m/s].
    actuator : bool, optional
        ``False``: servos replaced by their DC gains (``dac_no_actuator``).
    observer_poles, observer_bandwidth, min_damping, pade_order, common_factor_rtol
        See :func:`~baselines.dac_design.design_from_model`.

    Returns
    -------
    DACDesign
        The design.
    """
    return design_dac(
        context.vehicle,
        check_positive(speed, "design_speed", "m/s"),
        context.control_period,
        reference=context.reference,
        actuator=bool(actuator and context.chain.actuator_dynamics),
        delay=context.chain.delay,
        observer_poles=observer_poles,
        observer_bandwidth=observer_bandwidth,
        min_damping=min_damping,
        pade_order=pade_order,
        common_factor_rtol=common_factor_rtol,
        plant_step=context.chain.plant_step,
    )


class DACBank:
    """Several DAC designs run side by side on a batch of envs.

    Every member sees the same front command and measured yaw rate and keeps
    its own filter states; :meth:`step` returns every member's rear command.
    A single DAC is a bank of one; the scheduled DAC blends a bank's outputs.

    Parameters
    ----------
    designs : sequence of DACDesign
        The members (same control period and delay).
    realization : {"rst", "model_error"}, optional
        Discrete realization (see :data:`REALIZATIONS`).
    """

    def __init__(self, designs: Sequence[DACDesign], realization: str = "rst") -> None:
        if not designs:
            raise ParameterError("a DAC bank needs at least one design")
        self.designs = tuple(designs)
        self.realization = check_choice(realization, "realization", REALIZATIONS)
        self.n_members = m = len(self.designs)
        histories = {d.reference_model.history for d in self.designs}
        if len(histories) > 1:
            raise ParameterError("bank members must share one delay")
        self.front_history = histories.pop()
        if self.realization == "rst":
            self.rst = DiscreteLTI.block_diagonal([d.rst_controller for d in self.designs])
        else:
            self.ff = DiscreteLTI.block_diagonal([d.feedforward_filter for d in self.designs])
            self.fb = DiscreteLTI.block_diagonal([d.feedback_filter for d in self.designs])
            refs = [d.reference_model for d in self.designs]
            sizes = [r.phi.shape[0] for r in refs]
            total = sum(sizes)
            self.ref_phi = np.zeros((total, total))
            self.ref_gamma = np.zeros((total, self.front_history + 1))
            self.ref_out = np.zeros((m, total))
            start = 0
            for j, (r, n) in enumerate(zip(refs, sizes, strict=True)):
                self.ref_phi[start : start + n, start : start + n] = r.phi
                self.ref_gamma[start : start + n] = r.gamma
                self.ref_out[j, start : start + n] = r.output
                start += n

    def initial_state(self, n_envs: int) -> PolicyState:
        """Filter states of ``n_envs`` envs at rest.

        Parameters
        ----------
        n_envs : int
            Batch size.

        Returns
        -------
        dict
            ``"controller"`` (rst) or ``"feedforward"``, ``"feedback"``,
            ``"reference"`` and ``"front_history"`` (model error).
        """
        if self.realization == "rst":
            return {"controller": np.zeros((n_envs, self.rst.n_states))}
        return {
            "feedforward": np.zeros((n_envs, self.ff.n_states)),
            "feedback": np.zeros((n_envs, self.fb.n_states)),
            "reference": np.zeros((n_envs, self.ref_phi.shape[0])),
            "front_history": np.zeros((n_envs, self.front_history)),
        }

    def model_outputs(self, state: PolicyState) -> Array:
        """Each member's reference-model yaw rate ``y_m`` [rad/s], shape (n_envs, M).

        Parameters
        ----------
        state : dict
            Bank state (model-error realization).

        Returns
        -------
        ndarray
            The model outputs.
        """
        return state["reference"] @ self.ref_out.T

    def step(self, front: Array, yaw_rate: Array, state: PolicyState) -> tuple[Array, PolicyState]:
        """Every member's rear command for one control period.

        Parameters
        ----------
        front : ndarray, shape (n_envs,)
            Driver's front command for the coming period [V].
        yaw_rate : ndarray, shape (n_envs,)
            Measured yaw rate [rad/s].
        state : dict
            Bank state.

        Returns
        -------
        commands : ndarray, shape (n_envs, M)
            Rear commands [V].
        state : dict
            Next state.
        """
        m = self.n_members
        if self.realization == "rst":
            w = np.tile(np.stack([front, yaw_rate], axis=1), (1, m))
            u, x = self.rst.step(state["controller"], w)
            return u, {"controller": x}
        error = self.model_outputs(state) - yaw_rate[:, None]
        u_ff, x_ff = self.ff.step(state["feedforward"], np.repeat(front[:, None], m, axis=1))
        u_fb, x_fb = self.fb.step(state["feedback"], error)
        stacked = np.concatenate([front[:, None], state["front_history"]], axis=1)
        x_ref = state["reference"] @ self.ref_phi.T + stacked @ self.ref_gamma.T
        return u_ff + u_fb, {
            "feedforward": x_ff,
            "feedback": x_fb,
            "reference": x_ref,
            "front_history": stacked[:, : self.front_history],
        }


class BankPolicy(Policy):
    """A policy that runs a :class:`DACBank` (the DAC and the scheduled DAC).

    Parameters
    ----------
    context : PolicyContext
        The env's configuration.
    designs : sequence of DACDesign
        The bank's members.
    realization : {"rst", "model_error"}
        Discrete realization of every member (see :data:`REALIZATIONS`).
    """

    def __init__(
        self, context: PolicyContext, designs: Sequence[DACDesign], realization: str
    ) -> None:
        super().__init__(context)
        self.bank = DACBank(designs, realization)

    def _initial_state(self, n_envs: int) -> PolicyState:
        return self.bank.initial_state(n_envs)

    def _member_commands(self, obs: Array, state: PolicyState) -> tuple[Array, PolicyState]:
        # Every member's rear command [V], shape (n_envs, M), and the next state.
        return self.bank.step(self.read(obs, "front_cmd"), self.read(obs, "yaw_rate"), state)


class DACPolicy(BankPolicy):
    """A DAC design as a policy (see :mod:`baselines.dac`).

    Parameters
    ----------
    context : PolicyContext
        The env's configuration.
    design : DACDesign
        The design it runs.
    realization : {"rst", "model_error"}, optional
        Discrete realization (see :data:`REALIZATIONS`).
    name : str, optional
        Registry name shown in ``repr``.

    Attributes
    ----------
    design : DACDesign
        Polynomials ``R, S, T, A0, A_m, B+, B-``, the compensator, the
        closed-loop poles (continuous and sampled) and the discrete filters.
    realization : str
        The discrete realization it runs.
    """

    def __init__(
        self,
        context: PolicyContext,
        design: DACDesign,
        realization: str = "rst",
        name: str = "dac",
    ) -> None:
        super().__init__(context, [design], realization)
        self.name = name
        self.design = design
        self.realization = self.bank.realization

    def _act(self, obs: Array, state: PolicyState | None) -> tuple[Array, PolicyState]:
        assert state is not None
        u, new = self._member_commands(obs, state)
        return u[:, 0], new


def _dac_factory(
    actuator: bool, realization: str, name: str, summary: str
) -> Callable[..., DACPolicy]:
    def make(
        context: PolicyContext,
        *,
        design_speed: float | None = None,
        observer_poles: ArrayLike | None = None,
        observer_bandwidth: float | None = None,
        min_damping: float = 0.5,
        pade_order: int = 1,
        common_factor_rtol: float = 1e-3,
    ) -> DACPolicy:
        speed = design_speed_of(context.vehicle, design_speed)
        design = design_for_context(
            context,
            speed,
            actuator=actuator,
            observer_poles=observer_poles,
            observer_bandwidth=observer_bandwidth,
            min_damping=min_damping,
            pade_order=pade_order,
            common_factor_rtol=common_factor_rtol,
        )
        return DACPolicy(context, design, realization, name)

    make.__name__ = f"make_{name}"
    make.__doc__ = f"""Build ``"{name}"``: {summary}.

    Parameters
    ----------
    context : PolicyContext
        The env's configuration.
    design_speed : float, optional
        Design speed [m/s]; default the vehicle's design speed.
    observer_poles, observer_bandwidth, min_damping, pade_order, common_factor_rtol
        Design options (see :func:`~baselines.dac_design.design_from_model`);
        the default observer is ``(s + 20.4)^3`` (:mod:`baselines.observer`).

    Returns
    -------
    DACPolicy
        The policy.
    """
    return make


_DAC_SUMMARY = (
    "the paper's 2-DOF polynomial DAC, R u = T f - S y + C f (servos, delay modelled; Tustin)"
)
_INVERSE_SUMMARY = (
    "idealized DAC: exact inverse feedforward + feedback on an exact copy of the scoring "
    "reference (an upper bound, not the paper's controller)"
)
_NO_ACTUATOR_SUMMARY = "DAC designed with the servos replaced by their DC gains (paper's Fig. 15)"
make_dac = _dac_factory(True, "rst", "dac", _DAC_SUMMARY)
make_dac_inverse = _dac_factory(True, "model_error", "dac_inverse", _INVERSE_SUMMARY)
make_dac_no_actuator = _dac_factory(False, "rst", "dac_no_actuator", _NO_ACTUATOR_SUMMARY)

register_policy("dac", make_dac, _DAC_SUMMARY)
register_policy("dac_inverse", make_dac_inverse, _INVERSE_SUMMARY)
register_policy("dac_no_actuator", make_dac_no_actuator, _NO_ACTUATOR_SUMMARY)
