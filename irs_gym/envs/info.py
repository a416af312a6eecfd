"""The info entries of a core: their names, columns and kinds, and the array that holds them.

A core's info is one float array, one row per entry and one column per env
(:func:`entry_major`). Its entries are the kernel's (:data:`irs_gym.envs.kernel.INFO`)
and then its stages' (:class:`~irs_gym.envs.stages.Stages`); :class:`InfoLayout`
names them and says how each reaches the info dict: a float, a boolean, or one
half of a front/rear pair (``saturated``, ``rate_limited``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from irs_gym.dynamics.layout import names
from irs_gym.envs import kernel

__all__ = ["PAIRS", "InfoLayout", "entry_major"]

PAIRS: dict[str, tuple[str, str]] = {
    "saturated": ("front_saturated", "rear_saturated"),
    "rate_limited": ("front_rate_limited", "rear_rate_limited"),
}
"""Info entries reported as a (front, rear) pair, and the two entries of each."""


@dataclass(frozen=True)
class InfoLayout:
    """The info entries of a core and where each sits in its info array.

    Attributes
    ----------
    names : tuple of str
        The entries, in row order: the kernel's, then the stages'.
    columns : dict of str to int
        Each entry's row.
    pair_columns : tuple of int
        The rows of the :data:`PAIRS` entries, in their order.
    float_items, bool_items : tuple of (str, int)
        The float and the boolean entries (not in a pair) and their rows.
    single_items : tuple of (str, int, bool)
        Every entry not in a pair, its row and whether it is boolean, in row order.
    """

    names: tuple[str, ...]
    columns: dict[str, int]
    pair_columns: tuple[int, ...]
    float_items: tuple[tuple[str, int], ...]
    bool_items: tuple[tuple[str, int], ...]
    single_items: tuple[tuple[str, int, bool], ...]

    @classmethod
    def build(cls, stage_names: tuple[str, ...], stage_bools: tuple[str, ...]) -> InfoLayout:
        """Lay out the kernel's info entries and the stages'.

        Parameters
        ----------
        stage_names : tuple of str
            The stages' entries (:attr:`~irs_gym.envs.stages.Stages.info_names`).
        stage_bools : tuple of str
            Those of them that are boolean.

        Returns
        -------
        InfoLayout
            The layout.
        """
        all_names = names(kernel.INFO) + stage_names
        columns = {name: i for i, name in enumerate(all_names)}
        pair_names = tuple(name for pair in PAIRS.values() for name in pair)
        bools = (*(name for name in kernel.INFO_BOOLS if name not in pair_names), *stage_bools)
        floats = tuple(name for name in all_names if name not in (*bools, *pair_names))
        return cls(
            names=all_names,
            columns=columns,
            pair_columns=tuple(columns[name] for name in pair_names),
            float_items=tuple((name, columns[name]) for name in floats),
            bool_items=tuple((name, columns[name]) for name in bools),
            single_items=tuple(
                (name, j, name in bools)
                for j, name in enumerate(all_names)
                if name not in pair_names
            ),
        )


def entry_major(entries: int, n_envs: int, fill: bool = True) -> NDArray[np.float64]:
    """Return zeros ``(entries, n_envs)`` whose rows lie an odd number of cache lines apart.

    A kernel that writes every entry of one env touches one element of each
    row; rows a multiple of 4 KiB apart (``n_envs`` a multiple of 512) would
    all map to the same L1 cache set and evict each other. The rows are
    padded to ``8 (mod 16)`` elements (always: one array type for every batch
    size) and the result is a view of the first ``n_envs`` columns.

    Parameters
    ----------
    entries : int
        Number of rows.
    n_envs : int
        Number of columns.
    fill : bool, optional
        False: leave the values unset (``numpy.empty``), for an array whose
        every entry is written before it is read.

    Returns
    -------
    ndarray, shape (entries, n_envs)
        Zeros (a non-contiguous view).
    """
    width = n_envs + 1 + (7 - n_envs) % 16  # the smallest > n_envs that is 8 (mod 16)
    return (np.zeros if fill else np.empty)((entries, width))[:, :n_envs]
