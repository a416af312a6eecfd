"""IRS/YawTracking-v1 and IRS/BicycleYaw-v1: actions, observations, reward, options."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import irs_gym
from irs_gym.dynamics import BicycleModel, ChainConfig, Plant
from irs_gym.dynamics.reference import ReferenceConfig, ReferenceModel
from irs_gym.envs import YawTrackingEnv
from irs_gym.envs.drivers import SineDriver

ZERO = np.zeros(1, np.float32)


def rollout(env: gym.Env, actions, seed: int = 0):
    """Observations, rewards and infos of a run with the given actions."""
    obs, info = env.reset(seed=seed)
    out = {"obs": [obs], "reward": [], "info": [info]}
    for a in actions:
        obs, reward, terminated, truncated, info = env.step(np.array([a], np.float32))
        out["obs"].append(obs)
        out["reward"].append(reward)
        out["info"].append(info)
        if terminated or truncated:
            break
    return out


# ------------------------------------------------------------------ actions


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_nan_or_infinite_action_raises_value_error_naming_the_action(bad):
    env = gym.make("IRS/YawTracking-v1")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action must be finite"):
        env.step(np.array([bad], np.float32))


def test_wrong_action_shape_raises():
    env = YawTrackingEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action must hold 1"):
        env.step(np.zeros(2, np.float32))


def test_out_of_range_action_is_clipped_and_reported():
    # A clipped action gives exactly the run of the limit action, and info
    # reports the clipping and its running fraction.
    clipped = rollout(YawTrackingEnv(driver="sine"), [3.0, -7.0, 0.5, 1.0])
    limit = rollout(YawTrackingEnv(driver="sine"), [1.0, -1.0, 0.5, 1.0])
    np.testing.assert_array_equal(np.array(clipped["obs"]), np.array(limit["obs"]))
    assert clipped["reward"] == limit["reward"]
    assert [i["action_clipped"] for i in clipped["info"][1:]] == [True, True, False, False]
    assert clipped["info"][-1]["action_clipped_fraction"] == pytest.approx(0.5)
    assert clipped["info"][2]["rear_cmd"] == -1.0  # irs2's 1 V command limit


def test_action_is_the_rear_command_over_its_command_limit():
    env = YawTrackingEnv(driver="sine")
    run = rollout(env, [0.25])
    assert run["info"][1]["rear_cmd"] == pytest.approx(0.25 * 1.0)
    assert env.action_space == gym.spaces.Box(-1, 1, (1,), np.float32)


# ------------------------------------------------------ plant and reference


@pytest.mark.parametrize(
    ("env_id", "chain"),
    [("IRS/YawTracking-v1", ChainConfig()), ("IRS/BicycleYaw-v1", ChainConfig.ideal())],
)
def test_zero_rear_command_reproduces_the_open_loop_plant(env_id, chain):
    # The env with rear command 0 equals a Plant driven by the same front
    # commands, and its reference equals a ReferenceModel of the nominal car.
    env = gym.make(env_id, driver="sine", driver_options={"amplitude": 0.6, "frequency": 1.5})
    run = rollout(env, [0.0] * 300)
    vehicle = irs_gym.get_vehicle("irs2")
    plant = Plant(vehicle, 3.0, chain, 10)
    reference = ReferenceModel(
        vehicle,
        3.0,
        ReferenceConfig(actuator=chain.actuator_dynamics),
        substeps=10,
        delay=chain.delay,
    )
    info = run["info"][1:]
    # The env's front commands are the driver's (its sines by rotation: to rounding) ...
    front = np.array([i["front_cmd"] for i in info])
    formula = SineDriver(0.6, 1.5).command(np.arange(300) * 0.01)
    np.testing.assert_allclose(front, np.clip(formula, -1, 1), rtol=0, atol=1e-12)
    # ... and with them the plant and the reference are the env's, to the bit.
    r, r_ref = [], []
    for f in front:
        r_ref.append(reference.step([f])[0])
        plant.step([[f, 0.0]])
        r.append(plant.yaw_rate[0])
    np.testing.assert_array_equal([i["yaw_rate"] for i in info], r)
    np.testing.assert_array_equal([i["yaw_rate_ref"] for i in info], r_ref)


def test_observation_entries_follow_the_documented_timing():
    env = YawTrackingEnv(driver="sine", history=3)
    layout = env.observation_layout
    assert layout == irs_gym.envs.ObservationLayout(delay_history=2, history=3)
    obs, _ = env.reset(seed=0)
    actions = [0.3, -0.2, 0.1, 0.4, 0.0]
    previous = obs
    for k, a in enumerate(actions):
        obs, _, _, _, info = env.step(np.array([a], np.float32))
        # The front command in obs[k] is the one applied over step k.
        assert info["front_cmd"] == pytest.approx(layout.read(previous, "front_cmd"))
        # Newest-first histories of what was applied and measured.
        rear_hist = layout.read(obs, "rear_cmd_history")
        expect = ([*actions[: k + 1][::-1], 0, 0, 0])[: len(rear_hist)]
        np.testing.assert_allclose(rear_hist, expect, atol=1e-7)
        assert layout.read(obs, "front_cmd_history")[0] == pytest.approx(info["front_cmd"])
        assert layout.read(obs, "yaw_rate_history")[0] == pytest.approx(
            layout.read(previous, "yaw_rate")
        )
        # The first M rear commands are those still inside the delay.
        np.testing.assert_allclose(
            rear_hist[:2], env.core.plant.command_history[0, :, 1], atol=1e-7
        )
        assert layout.read(obs, "yaw_rate") == pytest.approx(info["yaw_rate"], rel=1e-6)
        assert layout.read(obs, "speed") == 3.0
        err = (info["yaw_rate_ref"] - info["yaw_rate"]) / env.yaw_rate_scale
        assert layout.read(obs, "tracking_error") == pytest.approx(err, rel=1e-5, abs=1e-7)
        previous = obs


def test_yaw_rate_scale_is_reference_dc_gain_times_front_limit():
    env = YawTrackingEnv(speed=3.5)
    env.reset(seed=0)
    vehicle = irs_gym.get_vehicle("irs2")
    dc = 1.2 * BicycleModel(vehicle, 3.5).steady_state_yaw_gain("front") * 0.35
    assert env.yaw_rate_scale == pytest.approx(dc * 1.0)
    frozen = YawTrackingEnv(speed=3.5, reference={"speed": 3.0})
    frozen.reset(seed=0)
    dc3 = 1.2 * BicycleModel(vehicle, 3.0).steady_state_yaw_gain("front") * 0.35
    assert frozen.yaw_rate_scale == pytest.approx(dc3)


# ------------------------------------------------------------------- reward


def test_reward_is_the_documented_formula_and_equals_its_terms():
    env = YawTrackingEnv(driver="sine", reward={"effort_weight": 0.02, "rate_weight": 0.3})
    env.reset(seed=0)
    u_prev = 0.0
    for a in [0.2, -0.4, 0.1]:
        _, reward, _, _, info = env.step(np.array([a], np.float32))
        u = float(np.float32(a))
        e = (info["yaw_rate"] - info["yaw_rate_ref"]) / info["yaw_rate_scale"]
        expect = -((e / 0.05) ** 2 + 0.02 * u**2 + 0.3 * (u - u_prev) ** 2)
        assert reward == pytest.approx(expect, rel=1e-9)
        terms = info["reward_tracking"] + info["reward_effort"] + info["reward_rate"]
        assert reward == pytest.approx(terms, rel=1e-12)
        assert info["tracking_error"] == pytest.approx(e, rel=1e-9)
        u_prev = u


def test_yaw_feedback_earns_much_more_than_doing_nothing():
    # The scale makes a reasonable controller earn near 0 per step and the
    # zero action clearly less (paper's 0.5 Hz sine).
    def episode(gain: float) -> float:
        env = gym.make("IRS/YawTracking-v1", driver="sine")
        layout = env.unwrapped.observation_layout
        obs, _ = env.reset(seed=0)
        total, done = 0.0, False
        while not done:
            u = gain * (layout.read(obs, "yaw_rate") - layout.read(obs, "yaw_rate_ref"))
            obs, reward, terminated, truncated, _ = env.step(np.array([u], np.float32))
            total += reward
            done = terminated or truncated
        return total / 1000

    zero, feedback = episode(0.0), episode(1.0)
    assert zero < -0.2
    assert -0.1 < feedback <= 0.0
    assert feedback > 5 * zero


# ------------------------------------------------------------ reproducibility


def test_seeded_runs_repeat_to_the_bit_and_seeds_differ():
    kw = {"speed": (2.5, 3.5), "randomize": 0.1, "yaw_rate_noise": 0.02, "sensor_arm": True}
    actions = np.random.default_rng(1).uniform(-1, 1, 150)
    a, b = (rollout(gym.make("IRS/YawTracking-v1", **kw), actions, seed=7) for _ in range(2))
    c = rollout(gym.make("IRS/YawTracking-v1", **kw), actions, seed=8)
    np.testing.assert_array_equal(np.array(a["obs"]), np.array(b["obs"]))
    assert a["reward"] == b["reward"]
    assert not np.array_equal(np.array(a["obs"]), np.array(c["obs"]))


def _front_commands(env: YawTrackingEnv, seed: int | None, steps: int = 50) -> np.ndarray:
    # The observed front commands of an episode under a zero action.
    obs, _ = env.reset(seed=seed)
    out = [obs[3]]
    for _ in range(steps):
        obs, *_ = env.step(np.zeros(1, np.float32))
        out.append(obs[3])
    return np.array(out)


def test_reset_without_seed_starts_the_next_episode_of_the_stream():
    env = YawTrackingEnv()
    first = _front_commands(env, 3)
    assert env.core.streams.episodes[0] == 0
    second = _front_commands(env, None)
    assert env.core.streams.episodes[0] == 1
    assert not np.array_equal(first, second)
    np.testing.assert_array_equal(_front_commands(env, 3), first)
    np.testing.assert_array_equal(_front_commands(env, None), second)


def test_noise_does_not_change_the_drawn_maneuver():
    quiet, noisy = YawTrackingEnv(), YawTrackingEnv(yaw_rate_noise=0.05)
    np.testing.assert_array_equal(_front_commands(quiet, 11), _front_commands(noisy, 11))


# ---------------------------------------------------------------- options


def test_speed_range_is_drawn_per_episode_within_the_range():
    env = YawTrackingEnv(speed=(2.0, 4.0))
    speeds = []
    for seed in range(8):
        obs, _ = env.reset(seed=seed)
        speeds.append(env.speed)
        assert env.observation_layout.read(obs, "speed") == pytest.approx(env.speed)
    assert all(2.0 <= s <= 4.0 for s in speeds)
    assert len(set(speeds)) == 8


def test_randomize_perturbs_the_plant_within_bounds_and_keeps_the_nominal_car():
    env = YawTrackingEnv(randomize={"mass": 0.2, "rear_gain": 0.1})
    nominal = irs_gym.get_vehicle("irs2")
    masses = []
    for seed in range(6):
        env.reset(seed=seed)
        built = env.plant_vehicle
        masses.append(built.chassis.mass)
        assert 0.8 * 4.0 <= built.chassis.mass <= 1.2 * 4.0
        assert 0.9 * 0.30 <= built.rear_steer.gain <= 1.1 * 0.30
        assert built.chassis.yaw_inertia == nominal.chassis.yaw_inertia
        assert env.config.vehicle == nominal
        assert env.core.reference._vehicles[0] == nominal
    assert len(set(masses)) == 6


def test_plant_vehicle_is_simulated_while_reference_uses_the_nominal_car():
    heavy = irs_gym.get_vehicle("irs3")
    env = YawTrackingEnv(plant_vehicle=heavy, driver="step")
    run = rollout(env, [0.0] * 100)
    nominal = YawTrackingEnv(driver="step")
    base = rollout(nominal, [0.0] * 100)
    refs = [i["yaw_rate_ref"] for i in run["info"]]
    assert refs == [i["yaw_rate_ref"] for i in base["info"]]
    assert [i["yaw_rate"] for i in run["info"]] != [i["yaw_rate"] for i in base["info"]]


def test_yaw_rate_noise_has_the_requested_standard_deviation():
    env = YawTrackingEnv(driver="sine", yaw_rate_noise=0.1)
    run = rollout(env, [0.0] * 999)
    diff = [i["yaw_rate_measured"] - i["yaw_rate"] for i in run["info"]]
    assert np.std(diff) == pytest.approx(0.1, rel=0.1)
    assert abs(np.mean(diff)) < 0.02


def test_sensor_arm_estimate_is_quantized_but_close_to_the_true_yaw_rate():
    coarse = YawTrackingEnv(driver="sine", sensor_arm=4096)
    run = rollout(coarse, [0.0] * 300)
    err = np.array([i["yaw_rate_measured"] - i["yaw_rate"] for i in run["info"][1:]])
    # Backward difference: lag T/2 plus at most 2 * 3 half counts / T.
    bound = 2 * 3 * (np.pi / 4096) / 0.01
    r_dot = np.diff([i["yaw_rate"] for i in run["info"]])
    assert np.max(np.abs(err)) < bound + 0.6 * np.max(np.abs(r_dot))
    assert np.any(err != 0.0)


def test_history_option_extends_the_observation():
    assert YawTrackingEnv(history=8).observation_space.shape == (5 + 8 + 8 + 8,)
    assert YawTrackingEnv().observation_space.shape == (7,)


@pytest.mark.parametrize(
    ("steps", "period", "length"), [(300, 0.01, 3.0), (100, 0.02, 2.0), (50, 0.005, 0.25)]
)
def test_episode_length_and_control_period_give_the_right_truncation(steps, period, length):
    env = gym.make("IRS/YawTracking-v1", control_period=period, episode_length=length)
    env.reset(seed=0)
    for k in range(1, steps + 1):
        _, _, terminated, truncated, info = env.step(ZERO)
        assert not terminated
        assert truncated == (k == steps)
    assert info["time"] == pytest.approx(length)


def test_longer_episodes_run_to_episode_length_with_max_episode_steps():
    env = gym.make("IRS/YawTracking-v1", episode_length=12.0, max_episode_steps=1200)
    env.reset(seed=0)
    truncated, k = False, 0
    while not truncated:
        _, _, _, truncated, _ = env.step(ZERO)
        k += 1
    assert k == 1200


def test_chain_options_switch_rate_limit_and_saturation_off():
    env = YawTrackingEnv(
        driver="step", driver_options={"amplitude": 2.0}, rate_limit=False, saturation=False
    )
    assert env.config.chain == ChainConfig(rate_limit=False, saturation=False)
    run = rollout(env, [0.0] * 80)
    assert max(i["front_cmd"] for i in run["info"]) == 2.0
    assert not any(i["saturated"].any() for i in run["info"])
    linear = YawTrackingEnv(chain="linear")
    assert linear.config.chain == ChainConfig.linear()


def test_bicycle_env_has_ideal_steer_no_delay_and_an_ideal_steer_reference():
    env = gym.make("IRS/BicycleYaw-v1")
    cfg = env.unwrapped.config
    assert cfg.chain == ChainConfig.ideal()
    assert cfg.reference.actuator is False
    assert env.unwrapped.observation_layout.delay_history == 0
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([0.5], np.float32))
    # Instantaneous steer: the angle is gain * command within the first period.
    assert info["rear_angle"] == pytest.approx(0.30 * 0.5)


def test_config_exposes_what_the_baselines_need():
    env = gym.make("IRS/YawTracking-v1", speed=3.5, control_period=0.02)
    cfg = env.unwrapped.config
    assert cfg.vehicle.name == "irs2"
    assert cfg.speed == 3.5
    assert cfg.control_period == 0.02
    assert cfg.substeps == 20
    assert cfg.max_episode_steps == 500
    with pytest.raises(AttributeError):
        cfg.speed = 3.0  # frozen


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"drivr": "sine"}, r"unknown IRS/YawTracking-v1 option \['drivr'\]; known:"),
        ({"vehicle": "irs1"}, "no rear steer"),
        ({"vehicle": "nope"}, "unknown vehicle 'nope'"),
        ({"vehicle": "f1tenth"}, "no steer actuator"),
        ({"speed": -1.0}, "speed must be"),
        ({"speed": (4.0, 2.0)}, "low <= high"),
        ({"driver": "zigzag"}, "driver must be a Driver or one of"),
        ({"driver": "sine", "driver_options": {"amplitud": 1}}, "unknown 'sine' driver option"),
        ({"control_period": 0.0105}, r"control_period must be a whole number.*0\.0105 s$"),
        ({"control_period": np.float32(0.01)}, r"float32's rounding .* pass a Python float"),
        ({"episode_length": 0.015}, "episode_length must be a whole number"),
        ({"history": -1}, "history must be an int"),
        ({"randomize": 1.5}, r"randomize must be in \[0, 0.999\]"),
        ({"randomize": {"mas": 0.1}}, "unknown randomize field 'mas'"),
        ({"reference": {"dampin": 1.0}}, "unknown reference option"),
        ({"reward": {"error_scale": 0.0}}, "reward error_scale"),
        ({"chain": "fast"}, "chain must be one of"),
        ({"rate_limit": "yes"}, "rate_limit must be a bool"),
        ({"yaw_rate_noise": -0.1}, "yaw_rate_noise"),
        ({"sensor_arm": "on"}, "sensor_arm must be"),
        ({"yaw_rate_filter": 0.05}, "yaw_rate_filter filters the sensor arm"),
        ({"driver": "lateral"}, "lateral-position driver steers on the treadmill"),
        ({"render_mode": "video"}, "render_mode must be None or one of"),
    ],
)
def test_bad_options_raise_clear_errors(options, match):
    with pytest.raises(ValueError, match=match):
        YawTrackingEnv(**options)


def test_reset_options_are_refused():
    env = YawTrackingEnv()
    with pytest.raises(ValueError, match="takes no options"):
        env.reset(seed=0, options={"speed": 3.0})
