import dataclasses

import gymnasium as gym
import numpy as np
import pytest

import baselines
import irs_gym
from baselines.policy import PolicyContext, policy_options
from irs_gym.dynamics import ChainConfig
from irs_gym.dynamics.reference import ReferenceConfig
from irs_gym.observation import ObservationLayout
from irs_gym.validation import ParameterError

from .helpers import make_env

ALL = [n for n in baselines.list_policies() if baselines.policy_kind(n) == "classical"]
"""The classical policies (the oracle needs a privileged env: see test_dac_oracle.py)."""
DRIVER = {"driver": "multisine", "driver_options": {"amplitude": (0.4, 0.6)}}


def test_registry_lists_every_policy_of_the_issue():
    assert set(baselines.list_policies()) == {*ALL, "dac_oracle"}
    assert set(ALL) == {
        "adaptive_dac",
        "dac",
        "dac_inverse",
        "dac_no_actuator",
        "feedforward",
        "feedforward_filtered",
        "open_loop",
        "p",
        "p_tuned",
        "robust_dac",
        "scheduled_dac",
        "yaw_feedback",
    }
    summaries = baselines.list_policies(summaries=True)
    assert all(isinstance(v, str) and v for v in summaries.values())


def test_unknown_names_and_options_raise_clear_errors():
    env = make_env()
    with pytest.raises(ParameterError, match="known policies") as err:
        baselines.make_policy("lqr", env)
    assert "dac" in str(err.value)
    with pytest.raises(ParameterError, match="known"):
        baselines.make_policy("p", env, gian=0.1)
    assert "gain" in policy_options("p")
    with pytest.raises(ParameterError, match="config"):
        baselines.make_policy("dac", object())


@pytest.mark.parametrize("name", ALL)
def test_policy_acts_in_the_single_env(name):
    env = make_env(speed=3.0, **DRIVER)
    policy = baselines.make_policy(name, env)
    obs, _ = env.reset(seed=3)
    state = None
    for _ in range(30):
        action, state = policy.predict(obs, state, deterministic=True)
        assert action.shape == (1,)
        assert action.dtype == np.float32
        assert env.action_space.contains(action)
        obs, *_ = env.step(action)


@pytest.mark.parametrize("name", ALL)
def test_batch_predict_equals_one_by_one_on_the_vector_env(name):
    venv = gym.make_vec(
        "IRS/YawTracking-v1",
        num_envs=3,
        vectorization_mode="vector_entry_point",
        speed=(2.5, 4.0),
        **DRIVER,
    )
    # The adaptive DAC redesigns inside this run, so that per-env redesigns are compared too.
    fast = {"identification_window": 0.2, "pe_threshold": 0.0, "pe_tolerance": 1e9}
    fast = fast if name == "adaptive_dac" else {}
    policy = baselines.make_policy(name, venv, **fast)
    obs, _ = venv.reset(seed=5)
    batch_state = None
    single_states = [None] * 3
    for k in range(40):
        start = np.array([k == 0, k == 0, k in (0, 12)])
        actions, batch_state = policy.predict(obs, batch_state, episode_start=start)
        assert actions.shape == (3, 1)
        assert actions.dtype == np.float32
        for i in range(3):
            a, single_states[i] = policy.predict(
                obs[i], single_states[i], episode_start=start[i : i + 1]
            )
            np.testing.assert_allclose(a, actions[i], rtol=0, atol=1e-6)
        obs, *_ = venv.step(actions)
    venv.close()
    if name == "adaptive_dac":
        assert batch_state["redesigns"].sum() > 0


@pytest.mark.parametrize("name", ["dac", "scheduled_dac", "adaptive_dac", "feedforward_filtered"])
def test_predict_does_not_change_the_state_it_is_given(name):
    env = make_env(**DRIVER)
    policy = baselines.make_policy(name, env)
    obs, _ = env.reset(seed=0)
    _, state = policy.predict(obs)
    obs, *_ = env.step(np.zeros(1, np.float32))
    copy = {k: v.copy() for k, v in state.items()}
    first, _ = policy.predict(obs, state)
    second, _ = policy.predict(obs, state)
    np.testing.assert_array_equal(first, second)
    for key, value in copy.items():
        np.testing.assert_array_equal(state[key], value)


BAD_OBSERVATIONS = {
    "nan": lambda size: np.full(size, np.nan),
    "inf in a batch": lambda size: np.vstack([np.zeros(size), np.r_[np.zeros(size - 1), np.inf]]),
    "dict": lambda size: {"yaw_rate": 0.0},
    "string": lambda size: "0" * size,
    "none": lambda size: None,
    "complex": lambda size: np.zeros(size, complex),
    "objects": lambda size: np.array([object()] * size),
    "ragged": lambda size: [[0.0] * size, [0.0]],
    "3-d": lambda size: np.zeros((1, 1, size)),
    "empty batch": lambda size: np.zeros((0, size)),
}


@pytest.mark.parametrize("name", ALL)
@pytest.mark.parametrize("case", sorted(BAD_OBSERVATIONS))
def test_every_policy_refuses_bad_observations_with_a_parameter_error(name, case):
    env = make_env()
    policy = baselines.make_policy(name, env)
    size = env.unwrapped.observation_layout.size
    with pytest.raises(ParameterError, match="observation"):
        policy.predict(BAD_OBSERVATIONS[case](size))


def test_non_finite_observation_error_names_the_entry():
    env = make_env()
    policy = baselines.make_policy("adaptive_dac", env)
    layout = env.unwrapped.observation_layout
    obs = np.zeros((2, layout.size))
    obs[1, layout.slices["front_cmd"]] = np.nan
    with pytest.raises(ParameterError, match=r"env 1, index 3 \('front_cmd'\)"):
        policy.predict(obs)


def test_bad_observations_and_states_raise():
    env = make_env()
    policy = baselines.make_policy("dac", env)
    size = env.unwrapped.observation_layout.size
    with pytest.raises(ParameterError, match="observation"):
        policy.predict(np.zeros(size + 1))
    _, state = policy.predict(np.zeros(size))
    with pytest.raises(ParameterError, match="state"):
        policy.predict(np.zeros((2, size)), state)
    with pytest.raises(ParameterError, match="state"):
        policy.predict(np.zeros(size), {"x": np.zeros(1)})
    with pytest.raises(ParameterError, match="episode_start"):
        policy.predict(np.zeros((3, size)), None, episode_start=np.array([True, False]))
    with pytest.raises(ParameterError, match="episode_start"):
        policy.predict(np.zeros(size), None, episode_start="yes")
    with pytest.raises(ParameterError, match="state"):
        policy.predict(np.zeros(size), {"controller": "x"})


def test_actions_are_clipped_like_sb3_clips_to_the_box():
    env = make_env()
    policy = baselines.make_policy("p", env, gain=100.0)
    layout = env.unwrapped.observation_layout
    obs = np.zeros(layout.size)
    obs[layout.slices["yaw_rate_ref"]] = 1.0
    action, _ = policy.predict(obs)
    assert action[0] == -1.0


def test_context_from_wrapped_env_and_by_hand_agree():
    env = gym.wrappers.RecordEpisodeStatistics(make_env(speed=3.0, history=3))
    context = PolicyContext.from_env(env)
    assert context.layout == env.unwrapped.observation_layout
    assert context.layout.history == 3
    by_hand = PolicyContext(
        vehicle=irs_gym.get_vehicle("irs2"),
        speed=3.0,
        control_period=0.01,
        reference=ReferenceConfig(),
        chain=ChainConfig(),
        layout=ObservationLayout(delay_history=2, history=3),
    )
    a = baselines.make_policy("dac", context)
    b = baselines.make_policy("dac", by_hand)
    np.testing.assert_allclose(a.design.r, b.design.r)
    with pytest.raises(ParameterError, match="rear steer"):
        PolicyContext(
            irs_gym.get_vehicle("irs1"),
            3.0,
            0.01,
            ReferenceConfig(),
            ChainConfig(),
            ObservationLayout(2),
        )


@pytest.mark.parametrize("kind", ["sync", "async", "sb3_dummy"])
def test_a_vector_env_of_single_envs_gives_the_context_of_its_envs(kind):
    from stable_baselines3.common.vec_env import DummyVecEnv

    def one():
        return gym.make("IRS/YawTracking-v1", speed=3.5, history=4)

    if kind == "sync":
        venv = gym.make_vec(
            "IRS/YawTracking-v1", 2, vectorization_mode="sync", speed=3.5, history=4
        )
    elif kind == "async":
        venv = gym.vector.AsyncVectorEnv([one, one])
    else:
        venv = DummyVecEnv([one, one])
    native = gym.make_vec(
        "IRS/YawTracking-v1", 2, vectorization_mode="vector_entry_point", speed=3.5, history=4
    )
    try:
        assert PolicyContext.from_env(venv) == PolicyContext.from_env(native)
        dac = baselines.make_policy("dac", venv)
        obs = native.reset(seed=0)[0]
        np.testing.assert_array_equal(
            dac.predict(obs)[0], baselines.make_policy("dac", native).predict(obs)[0]
        )
    finally:
        venv.close()
    mixed = gym.vector.SyncVectorEnv(
        [one, lambda: gym.make("IRS/YawTracking-v1", speed=3.5, history=4, yaw_rate_noise=0.01)]
    )
    with pytest.raises(ParameterError, match="its 2 envs have different configurations"):
        PolicyContext.from_env(mixed)


def test_policies_read_the_history_layout():
    # With an observation history the rear history is longer; the policies read by name.
    env = make_env(history=4, **DRIVER)
    for name in ALL:
        policy = baselines.make_policy(name, env)
        obs, _ = env.reset(seed=0)
        action, _ = policy.predict(obs)
        assert np.isfinite(action).all()


@pytest.mark.parametrize(
    "name", ["p", "p_tuned", "dac", "dac_inverse", "robust_dac", "adaptive_dac"]
)
@pytest.mark.parametrize("speed", [float("nan"), -1.0, 500.0, 1e300, [3.0], "3"])
def test_a_bad_design_speed_is_named_with_its_range(name, speed):
    env = make_env()
    with pytest.raises(ParameterError, match=r"design_speed must be (in \(0, 100\]|a real number)"):
        baselines.make_policy(name, env, design_speed=speed)


@pytest.mark.parametrize(
    ("speed", "match"),
    [
        (float("nan"), r"speed must be in \(0, 100\]"),
        (-3.0, r"speed must be in \(0, 100\]"),
        ((5.0, 1.0), "low <= high"),
        ("fast", "speed must be a real number"),
        ((1.0, 2.0, 3.0), r"a \(low, high\) range"),
    ],
)
def test_a_context_refuses_a_bad_speed(speed, match):
    context = PolicyContext.from_env(make_env())
    with pytest.raises(ParameterError, match=match):
        dataclasses.replace(context, speed=speed)
    assert dataclasses.replace(context, speed=[2.0, 4.5]).speed == (2.0, 4.5)
