"""The fast paths of the simulation core give the bits of the plain ones.

The plant and the reference model advance a batch with one matrix product
(irs_gym.dynamics.batched), build the maps of many speeds at once and test the
rate limit with a cheap bound first; each of these must change nothing.
"""

import numpy as np
import pytest

import irs_gym
from irs_gym.dynamics import ChainConfig, Plant, chain_matrices
from irs_gym.dynamics import plant as plant_module
from irs_gym.dynamics.batched import RowMaps
from irs_gym.dynamics.plant import _chain_matrices_batch, _env_maps, _Layout
from irs_gym.dynamics.reference import ReferenceModel
from irs_gym.envs.config import Randomization


def aggressive(rng, n_steps, n_envs):
    return rng.choice([-3.0, -1.0, 0.0, 0.4, 1.0, 3.0], size=(n_steps, n_envs, 2))


@pytest.mark.parametrize("config", [ChainConfig(), ChainConfig.ideal()], ids=["full", "ideal"])
@pytest.mark.parametrize("name", ["irs1", "irs2", "irs3"])
def test_chain_matrices_of_many_speeds_equal_chain_matrices_to_the_bit(name, config):
    vehicle = irs_gym.get_vehicle(name)
    speeds = np.array([0.7, 2.0, 3.0, 3.3, 5.9])
    A, B = _chain_matrices_batch(vehicle, speeds, config)
    for i, speed in enumerate(speeds):
        A1, B1 = chain_matrices(vehicle, float(speed), config)
        np.testing.assert_array_equal(A[i], A1)
        np.testing.assert_array_equal(B[i], B1)


def test_maps_built_together_equal_maps_built_one_at_a_time():
    vehicle = irs_gym.get_vehicle("irs2")
    layout = _Layout(8, 2, 10, True)
    speeds = [2.01, 2.37, 3.11, 3.49]
    together = _env_maps([(vehicle, s) for s in speeds], ChainConfig(), layout, 15)
    for speed, maps in zip(speeds, together, strict=True):
        plant_module._MAPS.clear()
        alone = _env_maps([(vehicle, speed)], ChainConfig(), layout, 15)[0]
        for field in ("w", "exact", "threshold", "samples", "step", "accel_state"):
            np.testing.assert_array_equal(getattr(maps, field), getattr(alone, field))


def test_a_shared_batch_equals_single_runs_to_the_bit_with_the_rate_limit_engaged():
    # One car and speed for all: one product for the whole batch.
    vehicle = irs_gym.get_vehicle("irs2")
    n = 40
    commands = aggressive(np.random.default_rng(3), 120, n)
    commands[:, ::3] *= 0.05  # some envs stay gentle
    batch = Plant([vehicle] * n, 3.0)
    states, limited = [], []
    for c in commands:
        limited.append(batch.step(c).rate_limited.copy())
        states.append(batch.state.copy())
    assert np.array(limited).sum() > 100
    for i in (0, 1, 7, 39):
        single = Plant(vehicle, 3.0)
        for k, c in enumerate(commands):
            flags = single.step(c[[i]])
            np.testing.assert_array_equal(single.state[0], states[k][i])
            np.testing.assert_array_equal(flags.rate_limited[0], limited[k][i])


def test_randomized_cars_at_new_speeds_equal_single_runs_to_the_bit():
    # Every env its own car and speed: per-env products, maps built together.
    base = irs_gym.get_vehicle("irs2")
    draw = Randomization.parse(0.15)
    vehicles = [draw.sample(base, np.random.default_rng(i)) for i in range(6)]
    speeds = np.linspace(2.2, 3.8, 6)
    commands = aggressive(np.random.default_rng(4), 80, 6)
    batch = Plant(vehicles, speeds)
    states = []
    for c in commands:
        batch.step(c)
        states.append(batch.state.copy())
    for i in range(6):
        single = Plant(vehicles[i], speeds[i])
        for c in commands:
            single.step(c[[i]])
        np.testing.assert_array_equal(single.state[0], states[-1][i])


def test_rate_bound_never_misses_an_engaging_check():
    # Random servo states and commands: wherever an exact check exceeds 1, the
    # bound exceeds its threshold.
    rng = np.random.default_rng(5)
    for name in ("irs1", "irs2", "irs3"):
        plant = Plant(irs_gym.get_vehicle(name), 3.0)
        maps = plant._maps[0]
        lay = plant._layout
        z = np.zeros((20000, lay.k))
        z[:, 4:8] = rng.normal(0.0, [0.2, 8.0, 0.2, 8.0], size=(20000, 4))
        z[:, 8:] = rng.uniform(-1.0, 1.0, size=(20000, lay.k - 8))
        exact = np.abs(z @ maps.exact)
        deviations = np.abs(z @ maps.w[:, lay.check : lay.check + lay.n_checks])
        bound = deviations @ plant._bound_sum
        for c in range(2):
            engaged = (exact[:, [4 * j + 2 * c + t for j in range(10) for t in (0, 1)]] > 1).any(1)
            assert engaged.any() == np.isfinite(maps.rate_limit[c])  # irs1 has no rear servo
            assert np.all(bound[engaged, c] > maps.threshold[c])
            assert (bound[:, c] <= maps.threshold[c]).any()  # and the bound does pass some rows


def test_row_maps_give_the_same_bits_shared_or_per_env():
    rng = np.random.default_rng(6)
    w = rng.normal(size=(14, 24))
    shared = RowMaps(9, 14, 24)
    split = RowMaps(9, 14, 24)
    assert shared.rows == 10  # an odd batch carries a spare row
    z = rng.normal(size=(shared.rows, 17))[:, :14]
    for i in range(9):
        shared.set(i, w)
        split.set(i, w.copy() if i % 2 else w)  # equal values, different maps
    assert shared.shared is not None
    assert split.shared is None
    np.testing.assert_array_equal(shared.apply(z)[:9], split.apply(z)[:9])
    single = RowMaps(1, 14, 24)
    single.set(0, w)
    for i in range(9):
        np.testing.assert_array_equal(single.apply(np.vstack([z[i], z[i]]))[0], shared.apply(z)[i])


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
