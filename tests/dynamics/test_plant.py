"""The batched simulation core against python-control and against itself."""

import math

import control
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import irs_gym
from irs_gym.dynamics import BicycleModel, ChainConfig, Plant, chain_matrices
from irs_gym.dynamics.zoh import zoh
from irs_gym.validation import ParameterError

from .helpers import held_response, hold, relative_error, shift

DT = 0.001  # plant step [s]
SUBSTEPS = 10  # plant steps per control step
HORIZON = 1000  # control steps: 10 s


def run(plant, commands):
    """Step a plant through commands (n_steps, n_envs, 2); states after each step."""
    states = [plant.state.copy()]
    flags = []
    for c in commands:
        flags.append(plant.step(c))
        states.append(plant.state.copy())
    return np.array(states), flags


def full_state_system(vehicle, speed, config):
    A, B = chain_matrices(vehicle, speed, config)
    n = A.shape[0]
    return control.ss(A, B, np.eye(n), np.zeros((n, 2)))


def aggressive_commands(rng, n_steps, n_envs=1, amplitude=3.0):
    # Random switching between large commands: saturates and engages the rate limit.
    return rng.choice([-amplitude, -1.0, 0.0, 1.0, amplitude], size=(n_steps, n_envs, 2))


# ----------------------------------------------------- against python-control


@pytest.mark.parametrize(("name", "speed"), [("irs2", 3.0), ("irs3", 2.5), ("irs1", 3.5)])
def test_linear_plant_matches_forced_response_of_the_continuous_chain(name, speed):
    v = irs_gym.get_vehicle(name)
    config = ChainConfig.linear()
    rng = np.random.default_rng(1)
    commands = rng.uniform(-1.0, 1.0, size=(HORIZON, 1, 2))
    states, _ = run(Plant(v, speed, config, substeps=SUBSTEPS), commands)
    # Reference: continuous chain, commands held, delay as an exact 15-step shift.
    assert round(v.delay / DT) == 15
    u = shift(hold(commands[:, 0], SUBSTEPS), 15)
    ref = held_response(full_state_system(v, speed, config), u, DT)[::SUBSTEPS]
    assert states.shape == (HORIZON + 1, 1, 8)
    assert relative_error(states[:, 0], ref) < 1e-6
    assert np.abs(ref[:, 1]).max() > 0.1  # a real yaw-rate excursion [rad/s]


def test_linear_plant_with_other_substeps_matches_forced_response():
    v = irs_gym.get_vehicle("irs2")
    config = ChainConfig.linear()
    rng = np.random.default_rng(2)
    commands = rng.uniform(-1.0, 1.0, size=(500, 1, 2))  # 2 s of 4 ms control steps
    states, _ = run(Plant(v, 3.0, config, substeps=4), commands)
    u = shift(hold(commands[:, 0], 4), 15)
    ref = held_response(full_state_system(v, 3.0, config), u, DT)[::4]
    assert relative_error(states[:, 0], ref) < 1e-6


def test_ideal_plant_matches_forced_response_of_the_bicycle_state_space():
    v = irs_gym.get_vehicle("irs2")
    rng = np.random.default_rng(3)
    commands = rng.uniform(-1.0, 1.0, size=(HORIZON, 1, 2))
    states, _ = run(Plant(v, 3.0, ChainConfig.ideal(), substeps=SUBSTEPS), commands)
    gains = np.array([v.front_steer.gain, v.rear_steer.gain])
    steer = hold(commands[:, 0], SUBSTEPS) * gains
    ref = held_response(BicycleModel(v, 3.0).state_space(), steer, DT)[::SUBSTEPS]
    assert relative_error(states[:, 0], ref) < 1e-6


def test_plant_through_speed_changes_matches_forced_response():
    v = irs_gym.get_vehicle("irs2")
    config = ChainConfig.linear()
    speeds = np.repeat([3.0, 3.5, 2.0, 3.0], HORIZON // 4)
    rng = np.random.default_rng(4)
    commands = rng.uniform(-1.0, 1.0, size=(HORIZON, 1, 2))
    plant = Plant(v, speeds[0], config, substeps=SUBSTEPS)
    states = [plant.state.copy()]
    for speed, c in zip(speeds, commands, strict=True):
        plant.set_speeds(speed)
        plant.step(c)
        states.append(plant.state.copy())
    states = np.array(states)
    systems = {s: full_state_system(v, s, config) for s in np.unique(speeds)}
    per_plant_step = [systems[s] for s in np.repeat(speeds, SUBSTEPS)]
    u = shift(hold(commands[:, 0], SUBSTEPS), 15)
    ref = held_response(per_plant_step, u, DT)[::SUBSTEPS]
    assert relative_error(states[:, 0], ref) < 1e-6
    assert plant.speeds[0] == 3.0


# ------------------------------------------------------------ servo and delay


def test_front_servo_bandwidth_from_a_sine_sweep_through_the_plant_is_8_hz():
    v = irs_gym.get_vehicle("irs2")
    freqs = np.geomspace(2.0, 20.0, 41)  # [Hz]
    n_envs = len(freqs) + 1  # the last env measures the DC gain with a constant command
    amplitude = 0.1  # [V]: small enough that the 6 rad/s rate limit never engages
    plant = Plant([v] * n_envs, 3.0, ChainConfig(), substeps=1)
    t = DT * np.arange(3000)
    angles = np.empty((len(t), n_envs))
    for k, tk in enumerate(t):
        cmd = np.zeros((n_envs, 2))
        cmd[:-1, 0] = amplitude * np.sin(2 * np.pi * freqs * tk)
        cmd[-1, 0] = amplitude
        flags = plant.step(cmd)
        assert not flags.rate_limited.any()
        angles[k] = plant.steer_angles[:, 0]
    # Least-squares amplitude over the last 2 s (transient gone).
    tail = slice(1000, None)
    gains = []
    for i, f in enumerate(freqs):
        basis = np.column_stack([np.sin(2 * np.pi * f * t[tail]), np.cos(2 * np.pi * f * t[tail])])
        coef, *_ = np.linalg.lstsq(basis, angles[tail, i], rcond=None)
        gains.append(np.hypot(*coef) / amplitude)
    dc = angles[-1, -1] / amplitude
    assert dc == pytest.approx(v.front_steer.gain, rel=1e-9)
    ratio = np.array(gains) / dc
    below = np.flatnonzero(ratio < 1 / math.sqrt(2))[0]
    # Interpolate the -3 dB crossing in log frequency.
    x0, x1 = np.log(freqs[below - 1]), np.log(freqs[below])
    y0, y1 = ratio[below - 1], ratio[below]
    f_3db = math.exp(x0 + (1 / math.sqrt(2) - y0) * (x1 - x0) / (y1 - y0))
    assert f_3db == pytest.approx(8.0, rel=0.10)


def test_front_servo_bandwidth_from_the_discrete_models_frequency_response_is_8_hz():
    v = irs_gym.get_vehicle("irs2")
    A, B = chain_matrices(v, 3.0, ChainConfig())
    phi, gamma = zoh(A, B, DT)
    # The servo block (front angle and rate) does not see the chassis; the chassis
    # has integrators (psi, y) at z = 1, so take the servo's own 2 x 2 block.
    np.testing.assert_array_equal(phi[4:6, :4], 0.0)
    phi_s, gamma_s = phi[4:6, 4:6], gamma[4:6, 0]
    f = np.linspace(1.0, 20.0, 19001)
    z = np.exp(2j * np.pi * f * DT)
    response = np.array([np.linalg.solve(zk * np.eye(2) - phi_s, gamma_s)[0] for zk in z])
    dc = np.linalg.solve(np.eye(2) - phi_s, gamma_s)[0]
    assert dc == pytest.approx(v.front_steer.gain, rel=1e-9)
    f_3db = f[np.argmax(np.abs(response) / dc < 1 / math.sqrt(2))]
    assert f_3db == pytest.approx(8.0, rel=0.10)


@pytest.mark.parametrize("channel", [0, 1])
def test_delay_is_exactly_15_plant_steps(channel):
    v = irs_gym.get_vehicle("irs2")
    plant = Plant(v, 3.0, ChainConfig(), substeps=1)
    cmd = np.zeros((1, 2))
    cmd[0, channel] = 0.5
    angle_index = 4 if channel == 0 else 6
    for _ in range(15):
        plant.step(cmd)
        np.testing.assert_array_equal(plant.state, 0.0)
    plant.step(cmd)
    assert plant.state[0, angle_index] != 0.0
    assert plant.state[0, angle_index] > 0  # positive command, positive angle
    other = 6 if channel == 0 else 4
    assert plant.state[0, other] == 0.0
    assert plant.delay_steps == 15


def test_delay_at_the_control_period_shows_after_two_periods():
    v = irs_gym.get_vehicle("irs2")
    fine = Plant(v, 3.0, ChainConfig(), substeps=1)
    coarse = Plant(v, 3.0, ChainConfig(), substeps=10)
    cmd = np.array([[0.5, -0.3]])
    coarse.step(cmd)
    np.testing.assert_array_equal(coarse.state, 0.0)  # t = 10 ms < 15 ms
    coarse.step(cmd)
    for _ in range(20):
        fine.step(cmd)
    assert coarse.state[0, 4] > 0
    np.testing.assert_allclose(coarse.state, fine.state, rtol=1e-12, atol=1e-18)


def test_without_the_delay_the_response_starts_in_the_first_plant_step():
    plant = Plant(irs_gym.get_vehicle("irs2"), 3.0, ChainConfig(delay=False), substeps=1)
    plant.step(np.array([[0.5, 0.0]]))
    assert plant.state[0, 4] > 0
    assert plant.delay_steps == 0


commands_strategy = arrays(
    np.float64, (12, 3, 2), elements=st.floats(-5.0, 5.0, allow_nan=False, width=64)
)


@settings(max_examples=30, deadline=None)
@given(
    commands=commands_strategy,
    speed=st.sampled_from([2.0, 3.0, 3.5]),
    names=st.lists(st.sampled_from(["irs2", "irs3", "irs1"]), min_size=3, max_size=3),
)
def test_rate_limit_and_saturation_are_never_exceeded(commands, speed, names):
    vehicles = [irs_gym.get_vehicle(n) for n in names]
    fine = Plant(vehicles, speed, ChainConfig(), substeps=1)
    coarse = Plant(vehicles, speed, ChainConfig(), substeps=SUBSTEPS)
    limits = np.array(
        [
            [v.front_steer.rate_limit, v.rear_steer.rate_limit if v.rear_steer else np.inf]
            for v in vehicles
        ]
    )
    cmd_limits = np.array([[v.front_steer.command_limit] * 2 for v in vehicles])
    for c in commands:
        flags = coarse.step(c)
        np.testing.assert_array_equal(flags.saturated, np.abs(c) > cmd_limits)
        assert np.all(np.abs(coarse.command_history) <= cmd_limits[:, None, :])
        for _ in range(SUBSTEPS):
            before = fine.steer_angles
            fine.step(c)
            assert np.all(np.abs(fine.steer_rates) <= limits * (1 + 1e-12))
            assert np.all(np.abs(fine.steer_angles - before) <= limits * DT * (1 + 1e-9))
        assert np.all(np.abs(coarse.steer_rates) <= limits * (1 + 1e-12))
        # One lifted control period equals ten plant steps taken one at a time.
        np.testing.assert_allclose(coarse.state, fine.state, rtol=1e-9, atol=1e-12)


def test_aggressive_commands_engage_the_rate_limit_and_the_limits_hold():
    v = irs_gym.get_vehicle("irs2")
    plant = Plant(v, 3.0, ChainConfig(), substeps=1)
    rng = np.random.default_rng(5)
    commands = np.repeat(aggressive_commands(rng, 200), 10, axis=0)
    engaged = 0.0
    peak_rate = 0.0
    for c in commands:
        flags = plant.step(c)
        engaged += flags.rate_limited.sum()
        peak_rate = max(peak_rate, np.abs(plant.steer_rates).max())
    assert engaged > 100
    assert peak_rate == pytest.approx(6.0, rel=1e-12)


def test_saturation_clips_the_command_only_when_on():
    v = irs_gym.get_vehicle("irs2")
    on = Plant(v, 3.0, ChainConfig.ideal())
    off = Plant(v, 3.0, ChainConfig(actuator_dynamics=False, delay=False, rate_limit=False,
                                    saturation=False))  # fmt: skip
    for _ in range(3):
        on_flags = on.step(np.array([[2.0, -3.0]]))
        off.step(np.array([[2.0, -3.0]]))
    np.testing.assert_array_equal(on_flags.saturated, [[True, True]])
    np.testing.assert_allclose(on.steer_angles, [[0.35, -0.30]])
    np.testing.assert_allclose(off.steer_angles, [[0.70, -0.90]])


# ---------------------------------------------------------------- symmetries


def test_zero_input_stays_exactly_at_zero():
    vehicles = [irs_gym.get_vehicle(n) for n in ("irs1", "irs2", "irs3")]
    for config in (ChainConfig(), ChainConfig.ideal(), ChainConfig.linear()):
        plant = Plant(vehicles, [2.0, 3.0, 3.5], config)
        for _ in range(300):
            flags = plant.step(np.zeros((3, 2)))
        np.testing.assert_array_equal(plant.state, 0.0)
        np.testing.assert_array_equal(plant.lateral_acceleration, 0.0)
        assert not flags.saturated.any()
        assert not flags.rate_limited.any()


@pytest.mark.parametrize("config", [ChainConfig(), ChainConfig.ideal()], ids=["full", "ideal"])
def test_mirrored_steering_gives_a_mirrored_response_to_the_bit(config):
    v = irs_gym.get_vehicle("irs2")
    rng = np.random.default_rng(6)
    commands = aggressive_commands(rng, 300)
    left, flags_left = run(Plant(v, 3.0, config), commands)
    right, flags_right = run(Plant(v, 3.0, config), -commands)
    np.testing.assert_array_equal(right, -left)
    assert sum(f.rate_limited.sum() for f in flags_left) == sum(
        f.rate_limited.sum() for f in flags_right
    )
    if config.rate_limit:
        assert sum(f.rate_limited.sum() for f in flags_left) > 0


def test_batch_equals_single_runs_to_the_bit():
    names = ["irs2", "irs3", "irs1", "irs2", "irs3"]
    speeds = [3.0, 2.5, 3.5, 2.0, 3.0]
    vehicles = [irs_gym.get_vehicle(n) for n in names]
    rng = np.random.default_rng(7)
    commands = aggressive_commands(rng, 300, n_envs=5)
    commands[:, [1, 3]] *= 0.02  # gentle in envs 1 and 3: their rate limit never engages
    batch_states, batch_flags = run(Plant(vehicles, speeds), commands)
    rate_limited = np.array([f.rate_limited for f in batch_flags]).sum(axis=(0, 2))
    assert np.all(rate_limited[[0, 2, 4]] > 0)
    assert np.all(rate_limited[[1, 3]] == 0)
    for i, (v, s) in enumerate(zip(vehicles, speeds, strict=True)):
        single_states, single_flags = run(Plant(v, s), commands[:, [i]])
        np.testing.assert_array_equal(batch_states[:, i], single_states[:, 0])
        for fb, fs in zip(batch_flags, single_flags, strict=True):
            np.testing.assert_array_equal(fb.rate_limited[i], fs.rate_limited[0])
            np.testing.assert_array_equal(fb.saturated[i], fs.saturated[0])


def test_seeded_runs_repeat_to_the_bit():
    vehicles = [irs_gym.get_vehicle(n) for n in ("irs2", "irs3")]

    def seeded_run(seed, plant=None):
        plant = plant if plant is not None else Plant(vehicles, [3.0, 2.5])
        commands = aggressive_commands(np.random.default_rng(seed), 200, n_envs=2)
        return run(plant, commands)[0], plant

    first, plant = seeded_run(11)
    second, _ = seeded_run(11)
    np.testing.assert_array_equal(first, second)
    plant.reset()
    np.testing.assert_array_equal(plant.state, 0.0)
    np.testing.assert_array_equal(plant.command_history, 0.0)
    again, _ = seeded_run(11, plant)
    np.testing.assert_array_equal(first, again)
    other, _ = seeded_run(12)
    assert not np.array_equal(first, other)


def test_reset_with_a_mask_keeps_the_other_envs():
    v = irs_gym.get_vehicle("irs2")
    plant = Plant([v, v], 3.0)
    for _ in range(5):
        plant.step(np.full((2, 2), 0.5))
    kept = plant.state[1].copy()
    plant.reset(np.array([True, False]))
    np.testing.assert_array_equal(plant.state[0], 0.0)
    np.testing.assert_array_equal(plant.command_history[0], 0.0)
    np.testing.assert_array_equal(plant.state[1], kept)


def test_changing_speed_between_steps_uses_the_new_model_and_the_mask():
    v = irs_gym.get_vehicle("irs2")
    rng = np.random.default_rng(8)
    commands = rng.uniform(-0.5, 0.5, size=(100, 2, 2))
    plant = Plant([v, v], 3.0)
    run(plant, commands[:50])
    plant.set_speeds([3.5, 9.9], mask=[True, False])
    np.testing.assert_array_equal(plant.speeds, [3.5, 3.0])
    # From the same state, env 0 must now evolve like a fresh 3.5 m/s plant.
    fresh = Plant(v, 3.5)
    fresh.state = plant.state[[0]].copy()
    fresh.command_history = plant.command_history[[0]].copy()
    twin = Plant(v, 3.0)
    twin.state = plant.state[[1]].copy()
    twin.command_history = plant.command_history[[1]].copy()
    for c in commands[50:]:
        plant.step(c)
        fresh.step(c[[0]])
        twin.step(c[[1]])
    np.testing.assert_array_equal(plant.state[0], fresh.state[0])
    np.testing.assert_array_equal(plant.state[1], twin.state[0])


def test_front_steer_only_car_ignores_rear_commands():
    v = irs_gym.get_vehicle("irs1")
    rng = np.random.default_rng(9)
    commands = aggressive_commands(rng, 100)
    with_rear, _ = run(Plant(v, 3.0), commands)
    no_rear = commands.copy()
    no_rear[..., 1] = 0.0
    without, _ = run(Plant(v, 3.0), no_rear)
    np.testing.assert_array_equal(with_rear, without)
    np.testing.assert_array_equal(with_rear[..., 6:], 0.0)


# -------------------------------------------------------- lateral acceleration


def test_lateral_acceleration_equals_a_finite_difference_of_v_plus_u_r():
    v = irs_gym.get_vehicle("irs2")
    U = 3.0
    plant = Plant(v, U, ChainConfig(), substeps=1)
    rng = np.random.default_rng(10)
    commands = np.repeat(rng.uniform(-0.4, 0.4, size=(40, 1, 2)), 50, axis=0)
    lat_v, yaw, a_y = [0.0], [0.0], [0.0]
    for c in commands:
        plant.step(c)
        lat_v.append(plant.lateral_velocity[0])
        yaw.append(plant.yaw_rate[0])
        a_y.append(plant.lateral_acceleration[0])
    lat_v, yaw, a_y = map(np.array, (lat_v, yaw, a_y))
    v_dot = (lat_v[2:] - lat_v[:-2]) / (2 * DT)
    np.testing.assert_allclose(
        a_y[1:-1], v_dot + U * yaw[1:-1], rtol=0, atol=2e-3 * np.abs(a_y).max()
    )


def test_lateral_acceleration_in_steady_state_is_speed_times_yaw_rate():
    v = irs_gym.get_vehicle("irs2")
    for config in (ChainConfig(), ChainConfig.ideal()):
        plant = Plant(v, 3.0, config)
        for _ in range(500):  # 5 s: every transient has died out
            plant.step(np.array([[0.3, 0.0]]))
        c = v.chassis
        expected = 9.0 / (c.wheelbase + c.understeer_gradient * 9.0) * 0.3 * v.front_steer.gain
        assert plant.lateral_acceleration[0] == pytest.approx(3.0 * plant.yaw_rate[0], rel=1e-9)
        assert plant.lateral_acceleration[0] == pytest.approx(expected, rel=1e-9)


def test_ideal_steer_angles_are_the_gain_times_the_command():
    v = irs_gym.get_vehicle("irs2")
    plant = Plant(v, 3.0, ChainConfig.ideal())
    plant.step(np.array([[0.5, -0.5]]))
    np.testing.assert_allclose(plant.steer_angles, [[0.175, -0.15]])
    np.testing.assert_array_equal(plant.steer_rates, 0.0)


# --------------------------------------------------------------------- errors


def test_plant_refuses_bad_vehicles_speeds_and_commands():
    v = irs_gym.get_vehicle("irs2")
    with pytest.raises(ParameterError, match="chassis-only"):
        Plant(irs_gym.get_vehicle("f1tenth"), 5.0)
    with pytest.raises(ParameterError, match="at least one"):
        Plant([], 3.0)
    with pytest.raises(ParameterError, match="Vehicle objects"):
        Plant(["irs2"], 3.0)
    with pytest.raises(ValueError, match=r"delay.*integer multiple"):
        Plant(v.replace(delay=0.0155), 3.0)
    for bad in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(ParameterError, match="speed"):
            Plant(v, bad)
    with pytest.raises(ParameterError, match="substeps"):
        Plant(v, 3.0, substeps=0)
    plant = Plant(v, 3.0)
    with pytest.raises(ParameterError, match="commands must be finite"):
        plant.step(np.array([[math.nan, 0.0]]))
    with pytest.raises(ParameterError, match=r"vehicle\.delay must be at most"):
        plant.set_vehicle(0, v.replace(delay=0.02))
