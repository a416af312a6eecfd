"""The linear period's workspace: zeroed and cache-line aligned, whatever numpy gives."""

from __future__ import annotations

import numpy as np

import irs_gym
from irs_gym.dynamics import Plant, period


def test_workspace_is_zeroed_and_64_byte_aligned():
    for _ in range(20):  # (allocations land at different offsets)
        work = period.workspace()
        assert work.shape == (period.WORK_SIZE,)
        assert work.dtype == np.float64
        assert work.flags.c_contiguous
        assert work.flags.writeable
        assert work.ctypes.data % 64 == 0
        assert not work.any()


def test_period_results_do_not_depend_on_the_workspace_offset():
    # The same periods with the workspace aligned and 8 bytes off give the same bits.
    vehicle = irs_gym.get_vehicle("irs2")
    plants = [Plant([vehicle] * 11, 3.0) for _ in range(2)]
    offset = np.zeros(period.WORK_SIZE + 16)
    offset = offset[(-offset.ctypes.data % 64) // 8 + 1 :][: period.WORK_SIZE]
    assert offset.ctypes.data % 64 != 0
    aligned = period.Lanes.new(11)
    lanes = [
        aligned,
        period.Lanes(offset, period.lane_rows(), aligned.lifting.copy(), aligned.stepping.copy()),
    ]
    c = plants[0].config
    rng = np.random.default_rng(3)
    for _ in range(40):
        commands = rng.uniform(-4.0, 4.0, (11, 2))
        for plant, workspace in zip(plants, lanes, strict=True):
            period.advance_linear(
                plant.arrays, commands, plant.substeps, c.plant_step, c.saturation, True, workspace
            )
    np.testing.assert_array_equal(plants[0].state, plants[1].state)
    np.testing.assert_array_equal(plants[0].arrays.flags, plants[1].arrays.flags)
    assert np.abs(plants[0].state).max() > 0.0
