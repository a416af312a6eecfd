"""PPO with an asymmetric critic: the value sees the privileged entry, the action does not."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch as th
from gymnasium import spaces

from irs_gym.validation import ParameterError
from tests.train.conftest import TINY_ENV, TINY_PPO
from train.training.algos import policy_class
from train.training.asymmetric import AsymmetricActorCriticPolicy, actor_observation
from train.training.vec_env import make_vec_env

ENV = {**TINY_ENV, "privileged": True, "randomize": "as_built", "speed": (2.0, 4.5)}


@pytest.fixture(scope="module")
def model():
    from stable_baselines3 import PPO

    venv = make_vec_env("IRS/YawTracking-v1", 4, "native", ENV, seed=0)
    policy_kwargs = {"log_std_init": -2, "net_arch": {"pi": [32, 32], "vf": [32, 32]}}
    model = PPO(AsymmetricActorCriticPolicy, venv, seed=0, policy_kwargs=policy_kwargs, **TINY_PPO)
    model.learn(256)  # a few updates: the critic's weights on the privileged entry are nonzero
    return model


def _tensor(model, obs):
    tensor, _ = model.policy.obs_to_tensor(obs)
    return tensor


def test_the_action_does_not_depend_on_the_privileged_entry(model):
    venv = model.get_env()
    obs = venv.reset()
    other = {
        "observation": obs["observation"],
        "privileged": np.random.default_rng(1).uniform(0.5, 1.5, obs["privileged"].shape),
    }
    other["privileged"] = other["privileged"].astype(np.float32)
    assert not np.array_equal(other["privileged"], obs["privileged"])
    a1, _ = model.predict(obs, deterministic=True)
    a2, _ = model.predict(other, deterministic=True)
    np.testing.assert_array_equal(a1, a2)
    with th.no_grad():
        d1 = model.policy.get_distribution(_tensor(model, obs)).distribution
        d2 = model.policy.get_distribution(_tensor(model, other)).distribution
        th.testing.assert_close(d1.mean, d2.mean, rtol=0, atol=0)
        th.testing.assert_close(d1.stddev, d2.stddev, rtol=0, atol=0)
        v1 = model.policy.predict_values(_tensor(model, obs))
        v2 = model.policy.predict_values(_tensor(model, other))
    assert not th.equal(v1, v2)  # the critic does read it
    # The actor alone runs on a Box observation.
    a3, _ = model.predict(
        actor_observation(obs["observation"], model.observation_space), deterministic=True
    )
    np.testing.assert_array_equal(a1, a3)


def test_no_actor_gradient_flows_from_the_privileged_entry(model):
    obs = _tensor(model, model.get_env().reset())
    obs["privileged"].requires_grad_(True)
    obs["observation"].requires_grad_(True)
    mean = model.policy.get_distribution(obs).distribution.mean
    mean.sum().backward()
    assert obs["privileged"].grad is None or not obs["privileged"].grad.any()
    assert obs["observation"].grad.abs().sum() > 0


def test_needs_the_privileged_dict_observation():
    def get_schedule_fn(value):
        return lambda _: value

    box = spaces.Box(-1, 1, (7,))
    action = spaces.Box(-1, 1, (1,))
    with pytest.raises(ParameterError, match="privileged=True"):
        AsymmetricActorCriticPolicy(box, action, get_schedule_fn(1e-3))
    wrong = spaces.Dict({"observation": box, "extra": box})
    with pytest.raises(ParameterError, match="privileged=True"):
        AsymmetricActorCriticPolicy(wrong, action, get_schedule_fn(1e-3))


def _train_asymmetric(tmp_path: Path, timesteps: int, seed: int) -> Path:
    """A tiny irs-train run of the asymmetric-critic policy, chosen by name."""
    from train.training.config import TrainConfig
    from train.training.session import run_training

    return Path(
        run_training(
            TrainConfig(
                algo="ppo",
                timesteps=timesteps,
                n_envs=2,
                seed=seed,
                env_kwargs=ENV,
                hyperparams={**TINY_PPO, "policy": "AsymmetricMultiInputPolicy"},
                eval_freq=0,
                checkpoint_freq=0,
                out=str(tmp_path / "run"),
                progress_bar=False,
            )
        )
    )


def test_selectable_by_name_in_irs_train(tmp_path: Path):
    from train.evaluation.learned import load_model
    from train.training.algos import ALGOS

    assert policy_class("AsymmetricMultiInputPolicy") is AsymmetricActorCriticPolicy
    assert policy_class("MlpPolicy") == "MlpPolicy"
    run = _train_asymmetric(tmp_path, timesteps=256, seed=0)
    loaded = load_model(ALGOS["ppo"], run / "model.zip")
    assert isinstance(loaded.policy, AsymmetricActorCriticPolicy)
    assert isinstance(loaded.observation_space, spaces.Dict)


def test_a_run_is_evaluated_on_the_documented_observation(tmp_path: Path):
    import gymnasium as gym

    from train.evaluation.learned import load_run

    run = _train_asymmetric(tmp_path, timesteps=128, seed=1)
    loaded = load_run(run)
    assert "privileged" not in loaded.policy_env_kwargs
    env = gym.make("IRS/YawTracking-v1", **loaded.policy_env_kwargs)
    twin = gym.make("IRS/YawTracking-v1", privileged=True, **loaded.policy_env_kwargs)
    policy = loaded.policy_for(env)
    obs, _ = env.reset(seed=0)
    dict_obs, _ = twin.reset(seed=0)
    action, _ = policy.predict(obs)
    assert action.shape == (1,)
    # The same action as the model given the true privileged entry (normalized alike).
    normalized = loaded.normalizer.normalize_obs({k: v[None] for k, v in dict_obs.items()})
    expected, _ = loaded.model.predict(normalized, deterministic=True)
    np.testing.assert_array_equal(action, np.clip(expected[0], -1, 1))


@pytest.mark.parametrize("mode", ["SameStep", "Disabled"])
def test_the_sb3_adapter_passes_dict_observations_through_resets(mode):
    import gymnasium as gym

    from train.training.vec_env import GymnasiumVecEnv

    kwargs = {**ENV, "episode_length": 0.05, "autoreset_mode": mode}
    make = {"num_envs": 2, "vectorization_mode": "vector_entry_point"}
    venv = GymnasiumVecEnv(gym.make_vec("IRS/YawTracking-v1", **make, **kwargs))
    plain = GymnasiumVecEnv(
        gym.make_vec("IRS/YawTracking-v1", **make, **{**kwargs, "privileged": False})
    )
    venv.seed(3)
    plain.seed(3)
    obs, ref = venv.reset(), plain.reset()
    ends = 0
    for k in range(12):
        np.testing.assert_array_equal(obs["observation"], ref)
        actions = np.full((2, 1), 0.1 * k, np.float32)
        venv.step_async(actions)
        plain.step_async(actions)
        (obs, _, done, infos), (ref, _, _, ref_infos) = venv.step_wait(), plain.step_wait()
        for i in np.flatnonzero(done):
            ends += 1
            terminal = infos[i]["terminal_observation"]
            np.testing.assert_array_equal(
                terminal["observation"], ref_infos[i]["terminal_observation"]
            )
            assert terminal["privileged"].shape == (15,)
            assert not np.array_equal(terminal["privileged"], obs["privileged"][i])  # a new car
    assert ends == 4  # two 5-step episodes ended in each env
