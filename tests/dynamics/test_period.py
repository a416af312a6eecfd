"""The compiled control period: one implementation, the same bits in any batch.

Every simulation runs :func:`irs_gym.dynamics.period.advance_linear` (or the
tire kernel); an env's arithmetic does not depend on the batch around it (nor
on the SIMD lane it runs in), its car's parameter row does not depend on which
rows were built with it, and the kernel's pieces (delay source, rate clamp,
the chain's block structure) are what their definitions say.
"""

import dataclasses
import math

import numpy as np
import pytest

import irs_gym
from irs_gym.dynamics import ChainConfig, Plant, chain_matrices
from irs_gym.dynamics import period as kernel
from irs_gym.dynamics.parameter_table import ParameterTable
from irs_gym.dynamics.reference import ReferenceModel
from irs_gym.dynamics.zoh import substep_sources, zoh
from irs_gym.envs.config import Randomization


def aggressive(rng, n_steps, n_envs):
    return rng.choice([-3.0, -1.0, 0.0, 0.4, 1.0, 3.0], size=(n_steps, n_envs, 2))


@pytest.mark.parametrize(("delay", "substeps"), [(0, 10), (15, 10), (15, 1), (25, 10), (7, 3)])
def test_delay_source_is_the_stacked_command_of_substep_sources(delay, substeps):
    expected = substep_sources(delay, substeps)
    assert [kernel.delay_source(delay, substeps, j) for j in range(substeps)] == expected


@pytest.mark.parametrize("rate_after", [-9.0, -6.0, -1.0, 0.0, 2.5, 6.0, 7.5])
@pytest.mark.parametrize("change", [-0.01, -0.006, -0.002, 0.0, 0.004, 0.006, 0.02])
def test_rate_clamp_bounds_the_rate_and_the_angle_change(rate_after, change):
    limit, dt = 6.0, 0.001
    after = 0.1 + change
    angle, rate, engaged = kernel.clamp_servo(0.1, after, rate_after, limit, dt)
    assert abs(rate) <= limit
    assert abs(angle - 0.1) <= limit * dt * (1 + 1e-12)
    assert engaged == (abs(rate_after) > limit or abs(after - 0.1) > limit * dt)
    if not engaged:
        assert (angle, rate) == (after, rate_after)  # untouched, not recomputed


@pytest.mark.parametrize("config", [ChainConfig(), ChainConfig.ideal()], ids=["full", "ideal"])
@pytest.mark.parametrize("name", ["irs1", "irs2", "irs3"])
def test_parameter_rows_hold_the_exact_one_step_maps_of_chain_matrices(name, config):
    vehicle = irs_gym.get_vehicle(name)
    rows = kernel.chain_parameter_rows([(vehicle, 2.0), (vehicle, 3.3)], config)
    for row, speed in zip(rows, (2.0, 3.3), strict=True):
        phi, gamma = zoh(*chain_matrices(vehicle, speed, config), config.plant_step)
        n = phi.shape[0]
        table_phi = row[kernel.PHI : kernel.PHI + 64].reshape(8, 8)
        table_gamma = row[kernel.GAMMA : kernel.GAMMA + 16].reshape(8, 2)
        np.testing.assert_array_equal(table_phi[:n, :n], phi)
        np.testing.assert_array_equal(table_gamma[:n], gamma)
        if n == 4:  # ideal steer: the "servo" rows hold gain * cmd, nothing else
            assert not table_phi[4:].any()
            assert not table_phi[:, 4:].any()


def test_parameter_rows_built_together_equal_rows_built_one_at_a_time():
    vehicle = irs_gym.get_vehicle("irs2")
    speeds = [2.01, 2.37, 3.11, 3.49]
    together = kernel.chain_parameter_rows([(vehicle, s) for s in speeds], ChainConfig())
    for speed, row in zip(speeds, together, strict=True):
        alone = kernel.chain_parameter_rows([(vehicle, speed)], ChainConfig())[0]
        np.testing.assert_array_equal(row, alone)


def test_a_shared_batch_equals_single_runs_to_the_bit_with_the_rate_limit_engaged():
    vehicle = irs_gym.get_vehicle("irs2")
    n = 40
    commands = aggressive(np.random.default_rng(3), 120, n)
    commands[:, ::3] *= 0.05  # some envs stay gentle
    batch = Plant([vehicle] * n, 3.0)
    states, limited = [], []
    for c in commands:
        limited.append(batch.step(c).rate_limited.copy())
        states.append(batch.state)
    assert np.array(limited).sum() > 100
    for i in (0, 1, 7, 39):
        single = Plant(vehicle, 3.0)
        for k, c in enumerate(commands):
            flags = single.step(c[[i]])
            np.testing.assert_array_equal(single.state[0], states[k][i])
            np.testing.assert_array_equal(flags.rate_limited[0], limited[k][i])


@pytest.mark.parametrize("tire_model", ["linear", "brush"])
def test_randomized_cars_speeds_and_delays_equal_single_runs_to_the_bit(tire_model):
    base = irs_gym.get_vehicle("irs2")
    draw = Randomization.parse(0.15)
    delays = [0.015, 0.025, 0.015, 0.019, 0.0, 0.021]
    vehicles = [
        dataclasses.replace(draw.sample(base, np.random.default_rng(i)), delay=d)
        for i, d in enumerate(delays)
    ]
    speeds = np.linspace(2.2, 3.8, 6)
    config = ChainConfig(tire_model=tire_model)
    commands = aggressive(np.random.default_rng(4), 80, 6)
    batch = Plant(vehicles, speeds, config)
    assert batch.history == 3  # ceil(25 ms / 10 ms)
    np.testing.assert_array_equal(batch.delays, [15, 25, 15, 19, 0, 21])
    states = []
    for c in commands:
        batch.step(c)
        states.append(batch.state)
    for i in range(6):
        single = Plant(vehicles[i], speeds[i], config)
        for c in commands:
            single.step(c[[i]])
        np.testing.assert_array_equal(single.state[0], states[-1][i])


def test_envs_in_any_lane_and_block_equal_single_runs_to_the_bit():
    # Envs go kernel.LANES at a time; here lanes change rows from block to
    # block, the last block has idle lanes, the delays differ per env, and the
    # speeds change halfway (the rows move: the lanes must reload theirs).
    base = irs_gym.get_vehicle("irs2")
    n = 2 * kernel.LANES + 3
    speeds = np.array([2.2, 3.0, 3.7])[np.arange(n) * 5 % 3]
    later = np.array([3.3, 2.6])[np.arange(n) % 2]
    vehicles = [dataclasses.replace(base, delay=[0.015, 0.007, 0.02][i % 3]) for i in range(n)]
    commands = aggressive(np.random.default_rng(9), 60, n)
    batch = Plant(vehicles, speeds, max_delay=0.02)
    outputs = []
    for k, c in enumerate(commands):
        if k == 30:
            batch.set_speeds(later)
        flags = batch.step(c)
        outputs.append((batch.state, flags.rate_limited, batch.lateral_acceleration))
    assert np.array([o[1] for o in outputs]).sum() > 50
    for i in (0, kernel.LANES - 1, kernel.LANES + 4, n - 1):
        single = Plant(vehicles[i], speeds[i], max_delay=0.02)
        for k, c in enumerate(commands):
            if k == 30:
                single.set_speeds(later[i])
            flags = single.step(c[[i]])
            np.testing.assert_array_equal(single.state[0], outputs[k][0][i])
            np.testing.assert_array_equal(flags.rate_limited[0], outputs[k][1][i])
            np.testing.assert_array_equal(single.lateral_acceleration[0], outputs[k][2][i])


def test_lanes_reload_their_parameters_when_the_table_compacts():
    # A new speed every step: the table compacts (its rows move) several times.
    vehicle = irs_gym.get_vehicle("irs2")
    n, steps = kernel.LANES + 1, 320
    speeds = 2.0 + 0.004 * np.arange(steps)[:, None] + 0.0003 * np.arange(n)
    commands = aggressive(np.random.default_rng(2), steps, n)
    batch = Plant([vehicle] * n, speeds[0])
    states = []
    for k in range(steps):
        batch.set_speeds(speeds[k])
        batch.step(commands[k])
        states.append(batch.state)
    for i in (0, n - 1):
        single = Plant(vehicle, speeds[0, i])
        for k in range(steps):
            single.set_speeds(speeds[k, i])
            single.step(commands[k, [i]])
            np.testing.assert_array_equal(single.state[0], states[k][i])


def test_a_longer_delay_shifts_the_response_by_exactly_the_extra_plant_steps():
    base = irs_gym.get_vehicle("irs2")
    short = Plant(dataclasses.replace(base, delay=0.015), 3.0, substeps=1)
    long = Plant(dataclasses.replace(base, delay=0.022), 3.0, substeps=1)
    out_short, out_long = [], []
    for k in range(80):
        command = [[0.3 if k >= 5 else 0.0, 0.0]]
        short.step(command)
        long.step(command)
        out_short.append(short.yaw_rate[0])
        out_long.append(long.yaw_rate[0])
    np.testing.assert_array_equal(out_long[7:], out_short[:-7])


def test_a_vehicle_with_a_delay_beyond_the_delay_line_is_refused():
    base = irs_gym.get_vehicle("irs2")
    plant = Plant(base, 3.0)
    with pytest.raises(ValueError, match=r"vehicle\.delay must be at most 0\.015 s"):
        plant.set_vehicle(0, dataclasses.replace(base, delay=0.03))
    roomy = Plant(base, 3.0, max_delay=0.03)
    roomy.set_vehicle(0, dataclasses.replace(base, delay=0.03))
    assert roomy.delays.tolist() == [30]


def test_parameter_table_compacts_to_the_rows_in_use_without_changing_them():
    vehicle = irs_gym.get_vehicle("irs2")
    config = ChainConfig()

    def build(pairs):
        return kernel.chain_parameter_rows(pairs, config)

    table = ParameterTable(2, kernel.TABLE_COLUMNS, build, key=("test", config))
    speeds = np.round(np.linspace(1.0, 5.0, 400), 4)
    for k, speed in enumerate(speeds):
        table.assign([k % 2], [(vehicle, float(speed))])
    assert table.rows.shape[0] <= 2 * (4 * 2 + 256)
    for env, speed in ((0, speeds[-2]), (1, speeds[-1])):
        expected = build([(vehicle, float(speed))])[0]
        np.testing.assert_array_equal(table.rows[table.env_rows[env]], expected)


def test_reference_batch_of_many_speeds_equals_single_runs_to_the_bit():
    vehicle = irs_gym.get_vehicle("irs2")
    speeds = np.linspace(2.05, 3.95, 7)
    commands = np.random.default_rng(7).uniform(-1, 1, size=(60, 7))
    batch = ReferenceModel([vehicle] * 7, speeds)
    out = np.array([batch.step(c) for c in commands])
    for i, speed in enumerate(speeds):
        single = ReferenceModel(vehicle, speed)
        np.testing.assert_array_equal([single.step(c[[i]])[0] for c in commands], out[:, i])
    np.testing.assert_array_equal(batch.yaw_rate, out[-1])


def test_structural_zeros_of_the_joint_map_are_exactly_zero_for_every_catalogue_car():
    # chain_parameter_rows raises otherwise; the kernel skips those entries.
    pairs = [
        (irs_gym.get_vehicle(name), speed)
        for name in ("irs1", "irs2", "irs3")
        for speed in (0.5, 3.0, 6.5)
    ]
    rows = kernel.chain_parameter_rows(pairs, ChainConfig())
    assert np.isfinite(rows[:, : kernel.RATE_LIMIT]).all()
    assert math.isinf(rows[0, kernel.RATE_LIMIT + 1])  # irs1 has no rear servo
