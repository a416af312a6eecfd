"""Benchmark statistics against independent computations."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.stats

from train.report.statistics import (
    interval,
    iqm,
    performance_profile,
    probability_of_improvement,
)


def test_iqm_is_the_mean_of_the_middle_half() -> None:
    x = np.random.default_rng(0).lognormal(size=400)
    s = np.sort(x)
    assert iqm(x) == pytest.approx(s[100:300].mean(), rel=1e-12)
    assert iqm(np.r_[np.ones(8), 1e9]) == pytest.approx(1.0)  # an outlier does not move it


def test_the_mean_interval_of_a_large_normal_sample_is_the_textbook_one() -> None:
    rng = np.random.default_rng(1)
    x = rng.normal(3.0, 2.0, size=2000)
    ci = interval({"only": x}, "mean")
    half = 1.96 * x.std(ddof=1) / np.sqrt(len(x))
    assert ci.value == pytest.approx(x.mean())
    assert ci.low == pytest.approx(x.mean() - half, abs=0.15 * half)
    assert ci.high == pytest.approx(x.mean() + half, abs=0.15 * half)
    assert ci.n == 2000


def test_the_bootstrap_resamples_within_strata() -> None:
    # Constant within each stratum: every stratified resample has the same
    # runs, so the interval is the point; an unstratified bootstrap of the
    # pooled runs would not be (its resamples mix 1s and 5s in other shares).
    ci = interval({2.0: [1.0] * 10, 3.0: [5.0] * 10}, "mean")
    assert ci.value == ci.low == ci.high == 3.0
    pooled = scipy.stats.bootstrap(
        (np.r_[[1.0] * 10, [5.0] * 10],), np.mean, method="percentile",
        rng=np.random.default_rng(0),
    )  # fmt: skip
    assert pooled.confidence_interval.high - pooled.confidence_interval.low > 1.0


def test_intervals_repeat_and_hold_their_statistic() -> None:
    rng = np.random.default_rng(2)
    samples = {u: rng.lognormal(size=20) for u in (2.0, 3.0, 4.5)}
    a, b = interval(samples, "iqm"), interval(samples, "iqm")
    assert a == b
    assert a.low <= a.value <= a.high
    assert a.value == pytest.approx(iqm(np.concatenate(list(samples.values()))))


def test_probability_of_improvement_is_the_mann_whitney_statistic_per_task() -> None:
    rng = np.random.default_rng(3)
    better = {t: rng.normal(0.0, 1.0, size=3) for t in range(30)}
    worse = {t: rng.normal(0.5, 1.0, size=1) for t in range(30)}
    expected = np.mean(
        [scipy.stats.mannwhitneyu(worse[t], better[t]).statistic / (3 * 1) for t in range(30)]
    )  # U of worse > better = count of (better < worse) pairs
    poi = probability_of_improvement(better, worse)
    assert poi.value == pytest.approx(expected, rel=1e-12)
    assert poi.low <= poi.value <= poi.high
    assert poi.n == 30
    same = {t: [1.0] for t in range(5)}
    assert probability_of_improvement(same, same).value == 0.5  # ties count half
    assert probability_of_improvement({0: [0.0]}, {0: [1.0], 1: [2.0]}).value == 1.0


def test_performance_profile_is_the_fraction_at_most_tau() -> None:
    x = np.random.default_rng(4).exponential(size=101)
    taus = np.r_[0.0, np.sort(x)[[0, 50, 100]], 10.0]
    expected = [np.mean(x <= t) for t in taus]
    np.testing.assert_allclose(performance_profile(x, taus), expected)
    assert performance_profile(x, [10.0])[0] == 1.0


def test_a_stratum_of_one_run_joins_every_resample_as_it_is() -> None:
    # One nominal run beside strata of many (scipy.stats.bootstrap alone refuses
    # a sample of one): the interval is that of the other strata with the single
    # run added to each resample, computed here with an explicit resampling loop.
    rng = np.random.default_rng(5)
    many = {("sine", 3.0): rng.lognormal(size=12), ("step", 3.0): rng.lognormal(size=9)}
    ci = interval({**many, ("sine", 2.0): [0.25]}, "mean")
    assert ci.value == pytest.approx(np.mean(np.concatenate([*many.values(), [0.25]])))
    assert ci.n == 22
    draws = np.random.default_rng(6)
    means = [
        np.mean(np.concatenate([*(draws.choice(v, size=len(v)) for v in many.values()), [0.25]]))
        for _ in range(4000)
    ]
    low, high = np.percentile(means, [2.5, 97.5])
    width = high - low
    assert ci.low == pytest.approx(low, abs=0.1 * width)
    assert ci.high == pytest.approx(high, abs=0.1 * width)


def test_probability_of_improvement_refuses_unscored_runs() -> None:
    with pytest.raises(ValueError, match=r"scores must be finite; task 1"):
        probability_of_improvement({0: [1.0], 1: [np.nan]}, {0: [2.0], 1: [2.0]})
