"""The zoo-format hyperparameter loader: safe parsing, schedules, shipped files."""

from __future__ import annotations

import pytest
import torch
import yaml

import irs_gym
from train.training.algos import ALGOS
from train.training.hyperparams import (
    HYPERPARAMS_DIR,
    load_hyperparams,
    parse_expression,
    resolve_hyperparams,
)


def test_parse_expression_reads_zoo_policy_kwargs() -> None:
    value = parse_expression(
        "dict(log_std_init=-2, ortho_init=False, activation_fn=nn.ReLU,"
        " net_arch=dict(pi=[64, 64], vf=[32]), optimizer_class=th.optim.Adam)"
    )
    assert value == {
        "log_std_init": -2,
        "ortho_init": False,
        "activation_fn": torch.nn.ReLU,
        "net_arch": {"pi": [64, 64], "vf": [32]},
        "optimizer_class": torch.optim.Adam,
    }
    assert parse_expression("{'norm_obs': True, 'gamma': 0.9}") == {"norm_obs": True, "gamma": 0.9}


@pytest.mark.parametrize(
    "text",
    [
        "__import__('os').system('true')",
        "dict(a=open('x'))",
        "nn.Module.__subclasses__()",
        "os.system",
        "[x for x in range(3)]",
        "1 + 2",
        "nn.functional",
        "dict(**{'a': 1})",
        "lambda: 0",
    ],
)
def test_parse_expression_refuses_anything_but_literals(text: str) -> None:
    with pytest.raises(ValueError):
        parse_expression(text)


def test_lin_schedule_decays_linearly_to_zero() -> None:
    hp = resolve_hyperparams({"learning_rate": "lin_3e-4", "clip_range": "lin_0.2"})
    lr = hp.algo_kwargs["learning_rate"]
    assert lr(1.0) == pytest.approx(3e-4)
    assert lr(0.25) == pytest.approx(0.75e-4)
    assert hp.algo_kwargs["clip_range"](0.5) == pytest.approx(0.1)


def test_resolve_splits_zoo_keys_from_algorithm_arguments() -> None:
    hp = resolve_hyperparams(
        {
            "n_timesteps": 1e5,
            "policy": "MlpPolicy",
            "n_envs": 4,
            "normalize": "{'norm_obs': True, 'norm_reward': False}",
            "env_kwargs": {"history": 3},
            "noise_type": "normal",
            "noise_std": 0.2,
            "gamma": 0.9,
        },
        overrides={"gamma": 0.8},
    )
    assert hp.n_timesteps == 100_000
    assert hp.n_envs == 4
    assert hp.policy == "MlpPolicy"
    assert hp.normalize == {"norm_obs": True, "norm_reward": False}
    assert hp.env_kwargs == {"history": 3}
    assert hp.algo_kwargs["gamma"] == 0.8
    noise = hp.algo_kwargs["action_noise"]
    assert noise._sigma == pytest.approx([0.2])


def test_unsupported_and_malformed_entries_raise() -> None:
    with pytest.raises(ValueError, match="frame_stack"):
        resolve_hyperparams({"frame_stack": 4})
    with pytest.raises(ValueError, match="noise_type"):
        resolve_hyperparams({"noise_type": "pink"})
    with pytest.raises(ValueError, match="lin_"):
        resolve_hyperparams({"learning_rate": "lin_fast"})
    with pytest.raises(ValueError, match="no entry"):
        load_hyperparams("ppo", "CartPole-v1")


def test_every_algorithm_ships_every_env_id() -> None:
    for algo in ("ppo", "sac", "td3", "a2c", "recurrentppo"):
        data = yaml.safe_load((HYPERPARAMS_DIR / f"{algo}.yml").read_text())
        assert set(irs_gym.ENV_IDS) <= set(data), algo
        for env_id in irs_gym.ENV_IDS:
            hp = resolve_hyperparams(load_hyperparams(algo, env_id))
            assert hp.n_timesteps
            assert hp.n_timesteps > 0
            # a memoryless policy cannot represent the DAC (docs/guide/training.md)
            assert hp.env_kwargs.get("history", 0) > 0


def test_ppo_yaw_tracking_is_tuned_with_a_small_initial_std() -> None:
    hp = resolve_hyperparams(load_hyperparams("ppo", "IRS/YawTracking-v1"))
    assert hp.algo_kwargs["policy_kwargs"]["log_std_init"] == pytest.approx(-2.0)


def test_every_shipped_entry_builds_its_model() -> None:
    from train.training.envs import make_env

    for algo, cls in ALGOS.items():
        for env_id in irs_gym.ENV_IDS:
            hp = resolve_hyperparams(load_hyperparams(algo, env_id))
            env = make_env(env_id, hp.env_kwargs)
            kwargs = dict(hp.algo_kwargs)
            if "buffer_size" in kwargs:
                kwargs["buffer_size"] = 1000  # the shipped 1e5 is not needed to build
            model = cls(hp.policy, env, device="cpu", **kwargs)
            assert model.observation_space.shape == env.observation_space.shape
            env.close()
