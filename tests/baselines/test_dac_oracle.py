"""``dac_oracle``: the paper's DAC designed on each episode's true car (kind ``oracle``)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import baselines
from baselines.dac_oracle import oracle_design
from irs_gym.validation import ParameterError
from train.evaluation.rollout import episode_metrics, rollout

SINE = {"driver": "sine", "driver_options": {"amplitude": 0.3, "frequency": 0.5}}
AS_BUILT = {"randomize": "as_built", "sensor_arm": True, "yaw_rate_noise": 0.01}


def _venv(n, **kwargs):
    return gym.make_vec(
        "IRS/YawTracking-v1", num_envs=n, vectorization_mode="vector_entry_point", **kwargs
    )


def _run(name, n, seeds, **kwargs):
    venv = _venv(n, **kwargs)
    policy = baselines.make_policy(name, venv)
    traj = rollout(policy, venv, seeds)
    return traj, np.array([m["nrmse"] for m in episode_metrics(traj)]), policy


def test_registered_as_the_only_oracle():
    assert "dac_oracle" in baselines.list_policies()
    assert baselines.policy_kind("dac_oracle") == "oracle"
    others = [n for n in baselines.list_policies() if n != "dac_oracle"]
    assert {baselines.policy_kind(n) for n in others} == {"classical"}
    with pytest.raises(ParameterError, match="kind"):
        baselines.register_policy("x_bad_kind", lambda c: None, kind="magic")


def test_needs_a_privileged_env_and_its_dict_observation():
    with pytest.raises(ParameterError, match="privileged=True"):
        baselines.make_policy("dac_oracle", gym.make("IRS/YawTracking-v1"))
    env = gym.make("IRS/YawTracking-v1", privileged=True)
    policy = baselines.make_policy("dac_oracle", env)
    obs, _ = env.reset(seed=0)
    with pytest.raises(ParameterError, match="Dict"):
        policy.predict(obs["observation"])
    with pytest.raises(ParameterError, match="factors > 0"):
        policy.predict({**obs, "privileged": np.zeros(15, np.float32)})
    action, state = policy.predict(obs)
    assert action.shape == (1,)
    assert action.dtype == np.float32
    assert state["design"].tolist() == [0.0]


def test_equals_dac_to_the_bit_on_the_nominal_car_at_its_design_speed():
    kwargs = {**SINE, "yaw_rate_noise": 0.01, "speed": 3.0}
    t_dac, e_dac, _ = _run("dac", 2, [0, 1], **kwargs)
    t_oracle, e_oracle, policy = _run("dac_oracle", 2, [0, 1], privileged=True, **kwargs)
    np.testing.assert_array_equal(t_oracle.signals["rear_cmd"], t_dac.signals["rear_cmd"])
    np.testing.assert_array_equal(e_oracle, e_dac)
    assert policy.designs == [policy.nominal]
    rst_dac = baselines.make_policy("dac", _venv(1)).design.rst_controller
    np.testing.assert_array_equal(policy.nominal.rst_controller.a, rst_dac.a)


def test_tracks_the_as_built_cars_better_than_dac():
    # Median NRMSE over 6 as-built test cars (sine, sensor arm, noise) at 3.0 and 4.5 m/s.
    seeds = list(range(1000, 1006))
    for speed in (3.0, 4.5):
        kwargs = {**SINE, **AS_BUILT, "speed": speed}
        _, e_dac, _ = _run("dac", 6, seeds, **kwargs)
        _, e_oracle, policy = _run("dac_oracle", 6, seeds, privileged=True, **kwargs)
        assert np.median(e_oracle) < 0.25 * np.median(e_dac), (speed, e_oracle, e_dac)
        assert len(policy.designs) == 6  # one design per car
        assert policy.fallbacks == 0


def test_redesigns_at_every_reset_and_caches_designs():
    kwargs = {**SINE, **AS_BUILT, "episode_length": 0.05, "autoreset_mode": "SameStep"}
    venv = _venv(2, privileged=True, **kwargs)
    policy = baselines.make_policy("dac_oracle", venv)
    obs, _ = venv.reset(seed=[5, 6])
    state, start = None, np.ones(2, bool)
    used = []
    for _ in range(10):  # two episodes of 5 steps per env (same-step autoreset, SB3's)
        action, state = policy.predict(obs, state, start)
        used.append(state["design"].copy())
        obs, _, term, trunc, _ = venv.step(action)
        start = term | trunc
    assert len(policy.designs) == 4  # two cars per env, each designed once
    assert {tuple(u) for u in used} == {(0.0, 1.0), (2.0, 3.0)}
    # The same cars again: the designs come from the cache.
    before = oracle_design.cache_info().hits
    again = baselines.make_policy("dac_oracle", venv)
    obs, _ = venv.reset(seed=[5, 6])
    again.predict(obs)
    assert oracle_design.cache_info().hits >= before + 2
    assert again.designs[0] is policy.designs[0]


def test_batch_predict_equals_one_by_one():
    venv = _venv(3, privileged=True, speed=(2.5, 4.0), randomize="as_built", **SINE)
    policy = baselines.make_policy("dac_oracle", venv)
    obs, _ = venv.reset(seed=5)
    batch_state, singles = None, [None] * 3
    for k in range(20):
        start = np.array([k == 0, k == 0, k in (0, 12)])
        actions, batch_state = policy.predict(obs, batch_state, episode_start=start)
        for i in range(3):
            one = {key: value[i] for key, value in obs.items()}
            a, singles[i] = policy.predict(one, singles[i], episode_start=start[i : i + 1])
            np.testing.assert_allclose(a, actions[i], rtol=0, atol=1e-6)
        obs, *_ = venv.step(actions)


@pytest.mark.parametrize("bad", [np.full(7, np.nan), "x", np.zeros(8)])
def test_refuses_a_bad_observation_entry(bad):
    env = gym.make("IRS/YawTracking-v1", privileged=True)
    policy = baselines.make_policy("dac_oracle", env)
    obs, _ = env.reset(seed=0)
    with pytest.raises(ParameterError, match="observation"):
        policy.predict({**obs, "observation": bad})
    with pytest.raises(ParameterError, match="privileged rows"):
        policy.predict({"observation": np.zeros((2, 7)), "privileged": np.ones((3, 15))})
