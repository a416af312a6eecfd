"""The interface between the env core and its stages.

A stage (:mod:`irs_gym.envs.stages`) sees the core only through
:class:`CoreView`, and every stage has what :class:`Stage` gives: its info
entries and their columns, and a reset.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from irs_gym.dynamics.plant import Plant
from irs_gym.dynamics.random_stream import Streams
from irs_gym.envs.kernel import EnvArrays
from irs_gym.observation import ObservationLayout

__all__ = ["CoreView", "Stage"]


class CoreView(Protocol):
    """What a stage reads and writes of the core it runs in.

    :class:`~irs_gym.envs.core.YawTrackingCore` is one; stages depend on this
    interface, not on the core.

    Attributes
    ----------
    n_envs, max_steps : int
        Batch size; steps per episode.
    plant : Plant
        The simulated cars.
    layout : ObservationLayout
        The observation layout.
    streams : Streams
        The episodes' random streams and driver program.
    arrays : EnvArrays
        The record of the five arrays below, as the kernels take it.
    scalars, obs, info, reward, steps : ndarray
        The core's per-env floats (:data:`irs_gym.envs.kernel.SCALARS`),
        observations, info rows, rewards and step counts.
    """

    n_envs: int
    max_steps: int
    plant: Plant
    layout: ObservationLayout
    streams: Streams
    arrays: EnvArrays
    scalars: NDArray[np.float64]
    obs: NDArray[np.float64]
    info: NDArray[np.float64]
    reward: NDArray[np.float64]
    steps: NDArray[np.int64]

    @property
    def speed(self) -> NDArray[np.float64]:
        """Forward speed of the coming period [m/s]."""

    @property
    def period_start(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray]:
        """Lateral velocity, yaw angle and speed at the last period's start."""

    def set_speeds(self, speeds: NDArray[np.float64]) -> None:
        """Set the forward speed of the coming period [m/s]."""


class Stage:
    """What every stage has: its info entries, the columns they got, its reset.

    Attributes
    ----------
    info_floats, info_bools : tuple of str
        The info entries the stage writes (floats, then booleans).
    columns : dict of str to int
        Each entry's column in the core's info array (set by :meth:`bind`).
    """

    info_floats: tuple[str, ...] = ()
    info_bools: tuple[str, ...] = ()

    def bind(self, columns: dict[str, int]) -> None:
        """Remember the info columns of the stage's entries."""
        self.columns = {name: columns[name] for name in (*self.info_floats, *self.info_bools)}

    def reset(self, core: CoreView, mask: NDArray[np.bool_]) -> None:
        """Put the envs in ``mask`` at their episode start (default: nothing to do)."""
