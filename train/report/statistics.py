"""Benchmark statistics in rliable's conventions: IQM, stratified bootstrap, P(improvement).

Agarwal et al., "Deep Reinforcement Learning at the Edge of the Statistical
Precipice" (NeurIPS 2021) ask of an RL comparison: aggregate over all runs
with a robust statistic (the interquartile mean), report stratified-bootstrap
confidence intervals, give the probability of improvement, and show
performance profiles. Here a *run* is one episode score (NRMSE, lower is
better) of one (car, training seed) on one maneuver at one speed, and the
(maneuver, speed) cells are the strata: a bootstrap resample draws runs with
replacement within each stratum, so every resample keeps the grid's cells
(rliable resamples runs within each task the same way). The resampling is
:func:`scipy.stats.bootstrap`'s (the percentile method, 2000 resamples, a
fixed seed), with one sample per stratum; a stratum of one run (a scripted
controller on the one nominal car) joins every resample as it is.

- :func:`interval`: a statistic (:func:`iqm` or the mean) and its 95 %
  interval;
- :func:`probability_of_improvement`: ``P(X < Y)`` for two controllers on the
  same (maneuver, speed, car) tasks, each task's pairs of runs compared
  (Mann-Whitney, ties counting one half, as rliable does), averaged over
  tasks, with a bootstrap interval over tasks (rliable resamples the runs
  within each task instead);
- :func:`performance_profile`: the fraction of runs with a score at most
  ``tau``, for a grid of ``tau``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.stats
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "BOOTSTRAP_RESAMPLES",
    "BOOTSTRAP_SEED",
    "Interval",
    "interval",
    "iqm",
    "performance_profile",
    "probability_of_improvement",
]

BOOTSTRAP_RESAMPLES = 2000
"""Bootstrap resamples of every interval."""

BOOTSTRAP_SEED = 12345
"""Seed of every bootstrap (the intervals repeat from run to run)."""

CONFIDENCE = 0.95
"""Confidence level of the intervals."""


def iqm(values: ArrayLike, axis: int = -1) -> NDArray[np.float64] | float:
    """Interquartile mean: the mean of the middle 50 % of the values.

    Parameters
    ----------
    values : array_like
        Scores.
    axis : int, optional
        Axis to reduce.

    Returns
    -------
    float or ndarray
        ``scipy.stats.trim_mean(values, 0.25)``.
    """
    return scipy.stats.trim_mean(np.asarray(values, dtype=float), 0.25, axis=axis)


def _mean(values: ArrayLike, axis: int = -1) -> NDArray[np.float64] | float:
    return np.mean(np.asarray(values, dtype=float), axis=axis)


STATISTICS: dict[str, Callable[..., object]] = {"iqm": iqm, "mean": _mean}
"""The aggregate statistics by name."""


@dataclass(frozen=True)
class Interval:
    """A statistic of a set of runs and its bootstrap interval.

    Attributes
    ----------
    value : float
        The statistic of the runs.
    low, high : float
        The 95 % interval (equal to ``value`` when there is one run per stratum).
    n : int
        Runs.
    """

    value: float
    low: float
    high: float
    n: int

    def separates_from(self, other: Interval) -> bool:
        """Whether the two intervals do not overlap."""
        return self.high < other.low or other.high < self.low


def _strata(samples: Mapping[object, Sequence[float]]) -> list[NDArray[np.float64]]:
    out = [np.asarray(v, dtype=float) for v in samples.values() if len(v)]
    if not out:
        raise ValueError("no runs to aggregate")
    return out


def _bootstrap(
    data: tuple[NDArray[np.float64], ...], statistic: Callable[..., Any], value: float, n: int
) -> Interval:
    # The percentile bootstrap of every interval of the report (its resamples,
    # confidence and seed); the interval always holds the point value.
    res = scipy.stats.bootstrap(
        data,
        statistic,
        n_resamples=BOOTSTRAP_RESAMPLES,
        confidence_level=CONFIDENCE,
        method="percentile",
        vectorized=True,
        rng=np.random.default_rng(BOOTSTRAP_SEED),
    )
    low, high = res.confidence_interval
    return Interval(value, float(min(low, value)), float(max(high, value)), n)


def interval(samples: Mapping[object, Sequence[float]], statistic: str = "iqm") -> Interval:
    """Return a statistic of every run and its stratified-bootstrap 95 % interval.

    Parameters
    ----------
    samples : mapping
        Stratum (a (maneuver, speed) cell) -> that stratum's run scores
        (finite).
    statistic : {"iqm", "mean"}, optional
        The aggregate.

    Returns
    -------
    Interval
        The statistic of all runs together, and its interval: runs resampled
        with replacement within each stratum (:func:`scipy.stats.bootstrap`,
        percentile method).
    """
    fn = STATISTICS[statistic]
    strata = _strata(samples)
    value = float(fn(np.concatenate(strata)))  # type: ignore[arg-type]
    n = sum(len(s) for s in strata)
    varying = [s for s in strata if len(s) > 1]
    if not varying:
        return Interval(value, value, value, n)
    # A stratum of one run resamples to itself: it joins every resample as it is
    # (scipy.stats.bootstrap needs two or more observations per sample).
    fixed = np.concatenate([s for s in strata if len(s) == 1] or [np.empty(0)])

    def pooled(*parts: NDArray[np.float64], axis: int = -1) -> NDArray[np.float64]:
        ones = np.broadcast_to(fixed, (*parts[0].shape[:-1], fixed.size))
        return fn(np.concatenate([*parts, ones], axis=axis), axis=axis)  # type: ignore[return-value]

    return _bootstrap(tuple(varying), pooled, value, n)


def probability_of_improvement(
    better: Mapping[object, Sequence[float]], worse: Mapping[object, Sequence[float]]
) -> Interval:
    """Return ``P(X < Y)``: that a run of ``better`` scores lower than one of ``worse``.

    Parameters
    ----------
    better, worse : mapping
        Task (a (maneuver, speed, car) cell) -> the runs of each controller on
        it (its training seeds; one run for a scripted controller). Only tasks
        both have count.

    Returns
    -------
    Interval
        The mean over tasks of each task's ``P(x < y) + P(x = y) / 2`` over
        its pairs of runs (the Mann-Whitney statistic, as rliable computes
        it), and a 95 % interval: the tasks resampled with replacement.

    Raises
    ------
    ValueError
        If the two share no task, or a shared task has a score that is not
        finite.
    """
    tasks = [t for t in better if t in worse and len(better[t]) and len(worse[t])]
    if not tasks:
        raise ValueError("no common tasks")
    bad = [t for t in tasks if not np.isfinite([*better[t], *worse[t]]).all()]
    if bad:
        raise ValueError(
            f"probability_of_improvement: scores must be finite; task {bad[0]!r} has "
            "NaN or inf (leave unscored runs out first)"
        )
    per_task = []
    for t in tasks:
        x = np.asarray(better[t], dtype=float)[:, None]
        y = np.asarray(worse[t], dtype=float)[None, :]
        per_task.append(float(np.mean((x < y) + 0.5 * (x == y))))
    values = np.array(per_task)
    value = float(values.mean())
    if len(values) < 2:
        return Interval(value, value, value, len(values))
    return _bootstrap((values,), np.mean, value, len(values))


def performance_profile(scores: ArrayLike, taus: ArrayLike) -> NDArray[np.float64]:
    """Return the fraction of runs with a score at most each ``tau``.

    Parameters
    ----------
    scores : array_like
        Run scores (lower is better).
    taus : array_like
        Thresholds.

    Returns
    -------
    ndarray
        ``mean(scores <= tau)`` per ``tau``.
    """
    s = np.sort(np.asarray(scores, dtype=float))
    return np.searchsorted(s, np.asarray(taus, dtype=float), side="right") / max(len(s), 1)
