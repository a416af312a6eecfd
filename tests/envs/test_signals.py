"""Episode signals: a reset of many envs gives each env the blocks of its own source."""

from __future__ import annotations

import numpy as np

from irs_gym.envs import drivers as d
from irs_gym.envs import kernel
from irs_gym.envs.signals import EpisodeSignals, OpenLoopSource, SignalSource


def _sources(seed: int, n: int) -> list[OpenLoopSource]:
    out = []
    for i in range(n):
        driver = d.RandomDriver().episode(np.random.default_rng(seed + i))
        noise = np.random.default_rng(1000 + seed + i) if i % 3 else None
        out.append(OpenLoopSource(driver, 0.01, noise, 5))
    return out


class _Ramp(SignalSource):
    # A source of another class: its own evaluation, one env at a time.
    def __init__(self, slope: float) -> None:
        self.slope = slope

    def __call__(self, start: int, count: int) -> np.ndarray:
        out = np.zeros((count, 5))
        out[:, 4] = self.slope * np.arange(start, start + count)
        return out


def test_a_batched_reset_writes_each_envs_own_blocks_to_the_bit():
    n, horizon = 150, 40  # more envs than one evaluation batch
    batch = EpisodeSignals(n, horizon, 5)
    sources = _sources(0, n)
    envs = list(range(n))
    mixed = [_Ramp(0.5 * i) if i % 7 == 0 else s for i, s in enumerate(sources)]
    batch.reset(envs, mixed)
    twins = _sources(0, n)  # fresh noise generators, the same draws
    for i in range(n):
        one = EpisodeSignals(1, horizon, 5)
        one.reset([0], [_Ramp(0.5 * i) if i % 7 == 0 else twins[i]])
        assert batch.values[:, i].tobytes() == one.values[:, 0].tobytes()
    assert np.abs(batch.values[:, :, kernel.SIGNAL_FRONT]).max() > 1.0  # (saturated when read)
    assert not batch.values[:, :, kernel.SIGNAL_CHANNELS : 4].any()
    assert not batch.values[:, ::3, kernel.SIGNAL_NOISE].any()  # (i % 3 == 0: no noise)
    assert batch.values[:, 1::3, kernel.SIGNAL_NOISE].any()


def test_refills_continue_each_source_after_a_batched_reset():
    n, horizon = 6, 3000  # longer than a block: the next block is computed later
    batch = EpisodeSignals(n, horizon, 5)
    sources = _sources(7, n)
    batch.reset([5, 1, 3], [sources[5], sources[1], sources[3]])
    block = batch.block
    steps = np.zeros(n, np.int64)
    steps[[1, 3, 5]] = block - 1
    batch.refill(steps)
    twins = _sources(7, n)
    for i in (1, 3, 5):
        twins[i](0, block)  # the first block, then the next one from the same generators
        expected = twins[i](block - 1, block)
        np.testing.assert_array_equal(batch.values[:, i], expected)
        assert batch.start[i] == block - 1
