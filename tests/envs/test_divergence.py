"""An observation that leaves the observation space ends its episode, flagged and clipped.

At ``speed=100`` (the top accepted speed) the nominal irs2 is lightly damped
(damping ratio about 0.04), and a bang-bang rear command at its yaw
resonance drives the yaw rate past the space's 50 rad/s bound. That step
terminates with ``info["diverged"]`` and returns the observation clipped
into the space; in a vector env only that env ends (and autoresets), the
others run on as single envs do. Normal episodes never set the flag and are
unchanged by the check.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import baselines
import irs_gym  # noqa: F401  (registration)
from irs_gym.dynamics.bicycle import BicycleModel
from irs_gym.envs import kernel
from irs_gym.envs.bounds import YAW_RATE_BOUND
from irs_gym.envs.core import DIVERGED_PENALTY

ENV_ID = "IRS/YawTracking-v1"
TOP_SPEED = 100.0
STEPS = 600
"""Steps of the vector comparison: the divergence (near step 360), its autoreset and more."""


def resonance(env: gym.Env) -> float:
    """The nominal car's yaw natural frequency at the env's speed [Hz]."""
    config = env.unwrapped.config
    return BicycleModel(config.vehicle, TOP_SPEED).natural_frequency / (2.0 * math.pi)


def bang_bang(frequency: float, dt: float):
    """Rear command +-1 switching at ``frequency`` [Hz], as a function of the episode step."""

    def action(k: int) -> np.ndarray:
        return np.array([1.0 if math.sin(2.0 * math.pi * frequency * k * dt) >= 0.0 else -1.0])

    return action


def zero(k: int) -> np.ndarray:
    return np.zeros(1)


def test_the_bound_kernel_flags_and_clips_only_envs_outside_the_bounds():
    low, high = np.array([-1.0, 0.0, -2.0]), np.array([1.0, 5.0, 2.0])
    obs = np.array(
        [
            [0.5, 5.0, -2.0],  # on the bounds: kept
            [3.0, -1.0, 0.0],  # above and below
            [np.nan, np.inf, -np.inf],  # not finite
        ]
    )
    info = np.full((len(kernel.INFO), 3), 7.0)
    assert kernel.bound(obs, np.array([low, high]), info) == 2
    np.testing.assert_array_equal(info[kernel.INFO.diverged], [0.0, 1.0, 1.0])
    np.testing.assert_array_equal(obs, [[0.5, 5.0, -2.0], [1.0, 0.0, 0.0], [0.0, 5.0, -2.0]])
    assert kernel.bound(obs, np.array([low, high]), info) == 0  # (clipped: inside now)
    np.testing.assert_array_equal(info[kernel.INFO.diverged], 0.0)


@pytest.mark.parametrize(
    "options",
    [{}, {"sensor_arm": True, "history": 3}],  # (a sensor stage: the check after the stages)
)
def test_the_nominal_car_at_top_speed_driven_at_its_resonance_terminates_flagged(options):
    env = gym.make(ENV_ID, speed=TOP_SPEED, **options)
    obs, info = env.reset(seed=0)
    assert info["diverged"] is False
    action = bang_bang(resonance(env), env.unwrapped.config.control_period)
    space = env.observation_space
    for k in range(1000):
        obs, reward, terminated, truncated, info = env.step(action(k).astype(np.float32))
        assert space.contains(obs), (k, obs)
        assert math.isfinite(reward)
        assert info["diverged"] is terminated
        if terminated:
            break
        assert info["reward_diverged"] == 0.0
    assert terminated, "the resonance did not leave the space"
    assert not truncated
    # ending the episode early never pays: the steps left cost DIVERGED_PENALTY each
    steps_left = 1000 - (k + 1)
    assert info["reward_diverged"] == -DIVERGED_PENALTY * steps_left
    terms = info["reward_tracking"] + info["reward_effort"] + info["reward_rate"]
    assert reward == pytest.approx(terms + info["reward_diverged"], rel=1e-12)
    # the true yaw rate is past the bound; the observed one is clipped onto it
    assert abs(info["yaw_rate"]) > YAW_RATE_BOUND
    assert abs(obs[0]) == YAW_RATE_BOUND
    # off resonance the same commands stay inside (the frequency matters, not the speed alone)
    assert env.unwrapped.core.stages.active == bool(options)
    env.reset(seed=0)
    off = bang_bang(3.0 * resonance(env), env.unwrapped.config.control_period)
    for k in range(1000):
        obs, _, terminated, _, info = env.step(off(k).astype(np.float32))
        assert not terminated
        assert not info["diverged"]


def _single_runs(seed: int, policies: list, steps: int) -> list[dict[str, list]]:
    # Each env alone, reset by hand where the vector env autoresets (next step).
    runs = []
    for i, policy in enumerate(policies):
        env = gym.make(ENV_ID, speed=TOP_SPEED)
        obs, info = env.reset(seed=seed + i)
        run = {"obs": [], "reward": [], "terminated": [], "diverged": []}
        done, k = False, 0
        for _ in range(steps):
            if done:
                obs, info = env.reset()
                reward, terminated, truncated, k = 0.0, False, False, 0
            else:
                obs, reward, terminated, truncated, info = env.step(policy(k).astype(np.float32))
                k += 1
            done = terminated or truncated
            run["obs"].append(obs)
            run["reward"].append(reward)
            run["terminated"].append(terminated)
            run["diverged"].append(info["diverged"])
        runs.append(run)
    return runs


def test_in_a_vector_env_only_the_diverged_env_ends_and_the_others_equal_single_runs():
    seed = 3
    probe = gym.make(ENV_ID, speed=TOP_SPEED)
    dt = probe.unwrapped.config.control_period
    policies = [zero, bang_bang(resonance(probe), dt), bang_bang(2.0 * resonance(probe), dt)]
    n = len(policies)
    venv = gym.make_vec(ENV_ID, n, vectorization_mode="vector_entry_point", speed=TOP_SPEED)
    obs, info = venv.reset(seed=seed)
    assert info["diverged"].dtype == np.bool_
    assert not info["diverged"].any()
    assert info["_diverged"].all()
    singles = _single_runs(seed, policies, STEPS)
    ks = np.zeros(n, int)
    autoreset = np.zeros(n, bool)
    ended = np.zeros(n, int)
    for t in range(STEPS):
        actions = np.stack([policies[i](int(ks[i])) for i in range(n)]).astype(np.float32)
        obs, reward, terminated, truncated, info = venv.step(actions)
        ks = np.where(autoreset, 0, ks + 1)
        autoreset = terminated | truncated
        ended += terminated
        assert venv.observation_space.contains(obs), t
        np.testing.assert_array_equal(info["diverged"], terminated)
        for i in range(n):
            single = singles[i]
            np.testing.assert_array_equal(obs[i], single["obs"][t])
            assert reward[i] == single["reward"][t]
            assert terminated[i] == single["terminated"][t]
            assert info["diverged"][i] == single["diverged"][t]
    # env 1 diverged once, was reset and ran on; the others never ended
    assert ended.tolist() == [0, 1, 0]
    assert ks[1] > 0


def test_same_step_autoreset_reports_the_divergence_in_the_final_info():
    probe = gym.make(ENV_ID, speed=TOP_SPEED)
    action = bang_bang(resonance(probe), probe.unwrapped.config.control_period)
    venv = gym.make_vec(
        ENV_ID, 2, vectorization_mode="vector_entry_point", speed=TOP_SPEED,
        autoreset_mode="SameStep",
    )  # fmt: skip
    venv.reset(seed=0)
    for k in range(1000):
        actions = np.stack([action(k), action(k)]).astype(np.float32)
        _, _, terminated, _, info = venv.step(actions)
        if terminated.any():
            break
    assert terminated.all()  # (the same car, the same commands)
    assert info["final_info"]["diverged"].all()
    for final in info["final_obs"]:
        assert venv.single_observation_space.contains(final)
    assert not info["diverged"].any()  # the new episodes'


@pytest.mark.parametrize("policy", ["zero", "dac"])
def test_normal_episodes_never_diverge_and_the_check_changes_nothing(policy):
    for seed in range(3):
        runs = []
        for check in (True, False):
            env = gym.make(ENV_ID, speed=3.0, randomize=0.9)
            if not check:  # the same env without the check (its last argument)
                core = env.unwrapped.core
                observe = core._observe_kernel
                core._observe_kernel = lambda *args, observe=observe: observe(*args[:-1], False)
            controller = baselines.make_policy("dac", env) if policy == "dac" else None
            obs, info = env.reset(seed=seed)
            run, state, start = [obs], None, True
            for _ in range(1000):
                if controller is None:
                    action = np.zeros(1, np.float32)
                else:
                    action, state = controller.predict(obs, state, np.array([start]))
                    start = False
                obs, reward, terminated, truncated, info = env.step(action)
                assert not info["diverged"]
                assert not terminated
                run.append(obs)
                run.append(np.array([reward]))
                if truncated:
                    break
            runs.append(np.concatenate(run))
        np.testing.assert_array_equal(runs[0], runs[1])


def test_the_check_compares_the_float32_observation_as_the_space_does():
    # 3.6 as float64 is above float32(3.6), the space's bound, but it is returned as float32.
    high = np.float32(3.6)
    assert float(high) < 3.6
    obs = np.array([[3.6], [3.7], [1e39]])
    info = np.zeros((len(kernel.INFO), 3))
    assert kernel.bound(obs, np.array([[0.0], [float(high)]]), info) == 2
    np.testing.assert_array_equal(info[kernel.INFO.diverged], [0.0, 1.0, 1.0])
    assert obs[0, 0] == 3.6
    assert obs[1, 0] == obs[2, 0] == float(high)
