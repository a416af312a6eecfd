import numpy as np
import pytest

import baselines
from baselines.scheduled_dac import bank_speeds, interpolation_weights
from irs_gym.validation import ParameterError

from .helpers import episode_nrmse, make_env, rollout

SINE = {"driver": "sine", "driver_options": {"amplitude": 0.3, "frequency": 0.5}}


@pytest.fixture(scope="module")
def env():
    return make_env(speed=3.5, **SINE)


@pytest.fixture(scope="module")
def scheduled(env):
    return baselines.make_policy("scheduled_dac", env)


def test_default_bank_covers_1_5_to_5_and_the_env_range():
    assert bank_speeds((3.0, 3.0)) == (1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 4.5, 5.0)
    assert bank_speeds((0.8, 6.2))[0] == 0.5
    assert bank_speeds((0.8, 6.2))[-1] == 6.5


def test_interpolation_weights_are_a_partition_of_unity_clamped_at_the_ends():
    nodes = np.array([1.5, 2.0, 3.0])
    w = interpolation_weights(nodes, np.array([1.0, 1.5, 1.75, 2.5, 3.0, 9.0]))
    np.testing.assert_allclose(w.sum(axis=1), 1.0)
    np.testing.assert_allclose(w[0], [1, 0, 0])
    np.testing.assert_allclose(w[2], [0.5, 0.5, 0])
    np.testing.assert_allclose(w[3], [0, 0.5, 0.5])
    np.testing.assert_allclose(w[5], [0, 0, 1])


def test_scheduled_dac_beats_the_fixed_dac_off_design():
    fixed = episode_nrmse("dac", speed=3.5, **SINE)
    scheduled = episode_nrmse("scheduled_dac", speed=3.5, **SINE)
    assert scheduled < fixed / 10.0


def test_between_nodes_the_schedule_still_beats_the_fixed_dac():
    fixed = episode_nrmse("dac", speed=3.75, **SINE)
    scheduled = episode_nrmse("scheduled_dac", speed=3.75, **SINE)
    assert scheduled < fixed


def test_at_a_node_the_schedule_is_that_nodes_dac(env, scheduled):
    dac = baselines.make_policy("dac", env, design_speed=3.5)
    a = rollout(scheduled, env, steps=150)
    b = rollout(dac, env, steps=150)
    np.testing.assert_allclose(a["action"], b["action"], atol=1e-6)


def test_command_is_bumpless_when_the_speed_crosses_a_bank_node(env, scheduled):
    # Run at 3.4 m/s, then evaluate the same state just below and just above the 3.5 node
    # and far inside the next interval: the command is continuous in the speed.
    layout = env.unwrapped.observation_layout
    run = rollout(scheduled, env, steps=120)
    state = run["state"][-1]
    obs = np.zeros(layout.size, np.float32)
    obs[layout.slices["front_cmd"]] = 0.2
    obs[layout.slices["yaw_rate"]] = 0.4
    actions = []
    for speed in (3.5 - 1e-6, 3.5, 3.5 + 1e-6):
        obs[layout.slices["speed"]] = speed
        actions.append(scheduled.predict(obs, state)[0][0])
    assert np.ptp(actions) < 1e-5
    # The members differ, so switching instead of blending would jump.
    u_all, _ = scheduled.bank.step(np.array([0.2]), np.array([0.4]), state)
    j = int(np.searchsorted(scheduled.speeds, 3.5))
    assert abs(u_all[0, j - 1] - u_all[0, j + 1]) > 100 * np.ptp(actions)


def test_speeds_option_is_validated(env):
    with pytest.raises(ParameterError, match="increasing"):
        baselines.make_policy("scheduled_dac", env, speeds=[3.0, 2.0])
    with pytest.raises(ParameterError, match="> 0"):
        baselines.make_policy("scheduled_dac", env, speeds=[0.0, 2.0])
    custom = baselines.make_policy("scheduled_dac", env, speeds=[3.0, 4.0])
    assert len(custom.designs) == 2


def test_env_speeds_outside_the_default_bank_are_refused_naming_the_bank():
    # Issue 15: 0.05 m/s used to build silently and score 321 %; 1e4 m/s raised MemoryError
    # (the env now refuses speeds above 100 m/s itself).
    with pytest.raises(ParameterError, match=r"leave the bank 0\.5-5\.0 m/s"):
        baselines.make_policy("scheduled_dac", make_env(speed=0.05))
    with pytest.raises(ParameterError, match="at most 64"):
        baselines.make_policy("scheduled_dac", make_env(speed=90.0))
    with pytest.raises(ParameterError, match=r"speed must be in \(0, 100\]"):
        make_env(speed=1e4)
    with pytest.raises(ParameterError, match=r"leave the bank 3\.0-4\.0 m/s"):
        baselines.make_policy("scheduled_dac", make_env(speed=(2.5, 4.0)), speeds=[3.0, 4.0])


def test_default_bank_widens_on_its_grid_to_cover_the_env():
    policy = baselines.make_policy("scheduled_dac", make_env(speed=(0.8, 6.2)))
    assert policy.speed_range == (0.5, 6.5)


def test_observed_speed_outside_the_bank_is_refused(env, scheduled):
    layout = env.unwrapped.observation_layout
    obs = np.zeros(layout.size, np.float32)
    obs[layout.slices["speed"]] = 5.0
    scheduled.predict(obs)  # the bank's edge
    obs[layout.slices["speed"]] = 7.0
    with pytest.raises(ParameterError, match=r"outside its bank 1\.5-5 m/s"):
        scheduled.predict(obs)


def test_a_bank_speed_without_a_dac_design_is_refused():
    with pytest.raises(ParameterError, match=r"no DAC design at the bank speed 0\.05"):
        baselines.make_policy("scheduled_dac", make_env(speed=0.05), speeds=[0.05, 1.0])
