"""The observation vector of the IRS envs: names, order, units.

The contract between envs and controllers: every controller, scripted or
learned, reads the env only through this documented vector, and
:class:`ObservationLayout` says where each named entry lives, so a scripted
baseline can write ``layout.read(obs, "front_cmd")`` instead of hard-coding
an index. It sits below :mod:`irs_gym.envs` so that controllers import it
without importing the envs.

Entries, in order (``M`` = rear commands still inside the delay,
``ceil(delay / control_period)``; ``h`` = the ``history`` option):

======================  =========  =====  ==============================================
name                    length     unit   meaning
======================  =========  =====  ==============================================
``yaw_rate``            1          rad/s  measured yaw rate r (with the sensor model)
``yaw_rate_ref``        1          rad/s  reference-model yaw rate r_ref
``tracking_error``      1          -      (r_ref - r) / yaw_rate_scale
``front_cmd``           1          V      driver's front command for the coming period
``speed``               1          m/s    forward speed U for the coming period
``rear_cmd_history``    max(M, h)  V      applied rear commands u[k-1], u[k-2], ...
``front_cmd_history``   h          V      past front commands f[k-1], ..., f[k-h]
``yaw_rate_history``    h          rad/s  past measured yaw rates r[k-1], ..., r[k-h]
``belt_pose``           3          m, m,  car's x, y on the belt and heading
                                   rad    (treadmill only)
``lateral_target``      1          m      driver's target lateral position (treadmill)
======================  =========  =====  ==============================================

Histories are newest first. ``yaw_rate_scale`` is the reference model's DC
gain times the front command limit [rad/s] (see the env docs).
"""

from __future__ import annotations

from collections import namedtuple
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from irs_gym.validation import ParameterError

__all__ = ["SIGNALS", "ObservationLayout"]

SIGNALS = namedtuple(
    "ObservationSignals", ("yaw_rate", "yaw_rate_ref", "tracking_error", "front_cmd", "speed")
)(*range(5))
"""The first entries of every observation, one element each, and their columns."""


@dataclass(frozen=True)
class ObservationLayout:
    """Where each named entry sits in the observation vector.

    Parameters
    ----------
    delay_history : int
        ``M``: number of past rear commands still inside the delay.
    history : int
        ``h``: the env's observation-history length (0 for none).
    treadmill : bool
        Whether the treadmill entries (``belt_pose``, ``lateral_target``) follow.
    """

    delay_history: int
    history: int = 0
    treadmill: bool = False

    def __post_init__(self) -> None:
        for name in ("delay_history", "history"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise ParameterError(f"ObservationLayout.{name} must be an int >= 0, got {value!r}")

    @cached_property
    def lengths(self) -> dict[str, int]:
        """Entry name -> number of elements, in order."""
        out = dict.fromkeys(type(SIGNALS).__match_args__, 1)
        out |= {
            "rear_cmd_history": max(self.delay_history, self.history),
            "front_cmd_history": self.history,
            "yaw_rate_history": self.history,
        }
        if self.treadmill:
            out["belt_pose"] = 3
            out["lateral_target"] = 1
        return out

    @cached_property
    def slices(self) -> dict[str, slice]:
        """Entry name -> slice into the observation vector."""
        out, start = {}, 0
        for name, length in self.lengths.items():
            out[name] = slice(start, start + length)
            start += length
        return out

    @property
    def size(self) -> int:
        """Length of the observation vector."""
        return sum(self.lengths.values())

    @property
    def names(self) -> tuple[str, ...]:
        """Entry names in order."""
        return tuple(self.lengths)

    def read(self, obs: NDArray[np.floating], name: str) -> NDArray[np.floating]:
        """Return entry ``name`` of an observation or a batch of them.

        Parameters
        ----------
        obs : ndarray, shape (size,) or (n_envs, size)
            Observation(s).
        name : str
            Entry name (see the module docstring).

        Returns
        -------
        ndarray
            Shape ``(length,)`` or ``(n_envs, length)``; entries of length 1
            are returned as shape ``()`` or ``(n_envs,)``.
        """
        if name not in self.slices:
            raise ParameterError(f"unknown observation entry {name!r}; known: {list(self.names)}")
        obs = np.asarray(obs)
        if obs.shape[-1] != self.size:
            raise ParameterError(
                f"observation has {obs.shape[-1]} entries, this layout expects {self.size}"
            )
        value = obs[..., self.slices[name]]
        return value[..., 0] if self.lengths[name] == 1 else value
