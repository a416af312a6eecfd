"""The lifted period: the plant-step loop's result where the rate limit cannot act.

:func:`irs_gym.dynamics.period.advance_linear` takes an env's period as one
lifted map (``period_maps``) when the rate bounds (``rate_bound_rows``) show
that the rate limit cannot act in it, and runs its plant steps otherwise. The
tests force every env through the plant steps (a table whose lifted maps are
for no delay) and compare: the lifted envs agree to rounding and were indeed
never rate-limited; the others are the plant-step loop's bits.
"""

from __future__ import annotations

import numpy as np
import pytest

import irs_gym
from irs_gym.dynamics import ChainConfig, Plant
from irs_gym.dynamics import period as kernel
from irs_gym.dynamics.chain import chain_matrices
from irs_gym.dynamics.zoh import zoh

N = 64


def _run(plant: Plant, commands: np.ndarray, stepped_only: bool) -> tuple[Plant, np.ndarray, int]:
    # One period of `plant` from its state; returns it, the envs that stepped, their count.
    a = plant.arrays
    if stepped_only:
        table = a.table.copy()
        table[:, kernel.PERIOD_DELAY] = -1.0  # the lifted maps fit no env's delay
        a = a._replace(table=table)
    lanes = kernel.Lanes.new(plant.n_envs)
    c = plant.config
    clamp = c.rate_limit and c.actuator_dynamics
    count = kernel.advance_linear(
        a, commands, plant.substeps, c.plant_step, c.saturation, clamp, lanes
    )
    return plant, lanes.stepping[:count].copy(), count


def _twin_plants(rng: np.random.Generator, config: ChainConfig) -> tuple[Plant, Plant]:
    vehicle = irs_gym.get_vehicle("irs2")
    plants = [Plant([vehicle] * N, 3.0, config) for _ in range(2)]
    state = rng.normal(0.0, 0.05, (N, 8))
    history = rng.uniform(-1.5, 1.5, plants[0].arrays.history.shape)
    for p in plants:
        p.arrays.state[:] = state
        p.arrays.history[:] = history
    return plants[0], plants[1]


@pytest.mark.parametrize("config", [ChainConfig(), ChainConfig.ideal()], ids=["full", "ideal"])
def test_lifted_envs_equal_the_plant_step_loop_to_rounding_and_were_never_rate_limited(config):
    rng = np.random.default_rng(0)
    lifted_total = stepped_total = 0
    for _ in range(20):
        fast, slow = _twin_plants(rng, config)
        commands = rng.uniform(-1.2, 1.2, (N, 2))
        _, stepped, count = _run(fast, commands, stepped_only=False)
        _, _, every_count = _run(slow, commands, stepped_only=True)
        assert every_count == N
        lifted = np.setdiff1d(np.arange(N), stepped)
        lifted_total += lifted.size
        stepped_total += count
        # The stepped envs are the loop's bits; the lifted ones its result to rounding.
        np.testing.assert_array_equal(fast.arrays.state[stepped], slow.arrays.state[stepped])
        np.testing.assert_allclose(
            fast.arrays.state[lifted], slow.arrays.state[lifted], rtol=1e-12, atol=1e-14
        )
        hits = slow.arrays.flags[lifted][:, [2, 3]]  # (rate-limited fractions of the loop)
        assert not hits.any()  # the limit would not have acted
        np.testing.assert_array_equal(fast.arrays.flags, slow.arrays.flags)
        np.testing.assert_allclose(fast.arrays.readouts, slow.arrays.readouts, rtol=1e-12,
                                   atol=1e-14)  # fmt: skip
    assert lifted_total > 0
    if config.rate_limit and config.actuator_dynamics:
        assert stepped_total > 0  # (the random commands do reach the rate limit)
    else:
        assert stepped_total == 0  # no rate limit: every period is lifted


def test_the_rate_bounds_hold_on_simulated_servo_trajectories():
    # max over the period of |rate_j| and |angle_j - angle_j-1|, simulated with the
    # one-step servo map, never exceeds the bound of rate_bound_rows.
    vehicle = irs_gym.get_vehicle("irs2")
    config = ChainConfig()
    phi, gamma = zoh(*chain_matrices(vehicle, 3.0, config), config.plant_step)
    rng = np.random.default_rng(1)
    r = kernel.RATE_BOUND_ROW
    for switch in (0, 3, 5, 10):
        bounds = kernel.rate_bound_rows(phi, gamma, 10, switch)
        for servo in range(2):
            a = 4 + 2 * servo
            block, step_input = phi[a : a + 2, a : a + 2], gamma[a : a + 2, servo]
            b = bounds[servo]
            for _ in range(200):
                z = rng.normal(0.0, [0.2, 3.0])
                u1, u2 = rng.uniform(-1.5, 1.5, 2)
                e_angle = abs(z[0] - b[r.steady_angle] * u1)
                e_rate = abs(z[1] - b[r.steady_rate] * u1)
                du = abs(u2 - u1)
                rate_bound = (
                    abs(b[r.steady_rate] * u1)
                    + b[r.rate_angle] * e_angle + b[r.rate_rate] * e_rate + b[r.rate_du] * du
                )  # fmt: skip
                change_bound = (
                    b[r.change_angle] * e_angle + b[r.change_rate] * e_rate + b[r.change_du] * du
                )
                rates, changes = [], []
                for j in range(10):
                    after = block @ z + step_input * (u1 if j < switch else u2)
                    rates.append(abs(after[1]))
                    changes.append(abs(after[0] - z[0]))
                    z = after
                assert max(rates) <= rate_bound * (1 + 1e-12) + 1e-15
                assert max(changes) <= change_bound * (1 + 1e-12) + 1e-15


@pytest.mark.parametrize(("delay", "substeps"), [(15, 10), (0, 10), (25, 10), (7, 3)])
def test_period_maps_compose_the_one_step_map_with_the_delay_switch(delay, substeps):
    vehicle = irs_gym.get_vehicle("irs1")
    config = ChainConfig()
    phi, gamma = zoh(*chain_matrices(vehicle, 2.5, config), config.plant_step)
    switch = kernel.delay_switch(delay, substeps)
    sources = [kernel.delay_source(delay, substeps, j) for j in range(substeps)]
    assert sources[:switch] == [sources[0]] * switch
    assert len(set(sources[switch:])) <= 1
    period_phi, first, second = kernel.period_maps(phi, gamma, substeps, switch)
    rng = np.random.default_rng(2)
    x0, u1, u2 = rng.normal(size=8), rng.normal(size=2), rng.normal(size=2)
    x = x0.copy()
    for j in range(substeps):
        x = phi @ x + gamma @ (u1 if j < switch else u2)
    np.testing.assert_allclose(period_phi @ x0 + first @ u1 + second @ u2, x, rtol=1e-12,
                               atol=1e-14)  # fmt: skip


def test_an_env_rate_limited_in_its_last_period_runs_its_plant_steps():
    rng = np.random.default_rng(4)
    fast, slow = _twin_plants(rng, ChainConfig())
    limited = np.zeros(N, bool)
    limited[::3] = True
    for plant in (fast, slow):
        plant.arrays.flags[limited, 3] = 0.1  # (the rear rate-limited fraction)
    _, stepped, _ = _run(fast, np.zeros((N, 2)), stepped_only=False)
    assert set(np.flatnonzero(limited)) <= set(stepped.tolist())
    _run(slow, np.zeros((N, 2)), stepped_only=True)
    np.testing.assert_array_equal(fast.arrays.state[limited], slow.arrays.state[limited])
