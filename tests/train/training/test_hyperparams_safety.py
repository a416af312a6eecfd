"""env_wrapper takes only Gymnasium wrapper classes and normalize only VecNormalize's keys."""

from __future__ import annotations

import gymnasium as gym
import pytest

from irs_gym.validation import ParameterError
from train.commands.train import main
from train.training.hyperparams import NORMALIZE_KEYS, resolve_hyperparams


@pytest.mark.parametrize(
    ("wrapper", "needle"),
    [
        ("os.getcwd", "is not a gymnasium.Wrapper subclass"),
        ("os.system", "is not a gymnasium.Wrapper subclass"),
        ("gymnasium.Env", "is not a gymnasium.Wrapper subclass"),
        ("builtins.print", "is not a gymnasium.Wrapper subclass"),
        ("no_such_module.Wrapper", "cannot be imported"),
        ("getcwd", "must be a dotted path"),
        ("os.path.__class__", "is not a gymnasium.Wrapper subclass"),
        ({"gymnasium.wrappers.TimeLimit": {"bogus": 1}}, "does not take"),
    ],
)
def test_env_wrapper_refuses_anything_but_a_gymnasium_wrapper_class(wrapper, needle) -> None:
    with pytest.raises(ParameterError, match=needle) as info:
        resolve_hyperparams({"env_wrapper": wrapper})
    assert "\n" not in str(info.value)


def test_env_wrapper_accepts_gymnasium_wrapper_classes_with_their_kwargs() -> None:
    hp = resolve_hyperparams(
        {"env_wrapper": ["gymnasium.wrappers.RecordEpisodeStatistics",
                         {"gymnasium.wrappers.TimeLimit": {"max_episode_steps": 5}}]}
    )  # fmt: skip
    wrappers = hp.make_wrappers()
    env = gym.make("IRS/YawTracking-v1")
    for wrap in wrappers:
        env = wrap(env)
    assert isinstance(env, gym.wrappers.TimeLimit)
    env.close()


@pytest.mark.parametrize(
    ("normalize", "needle"),
    [
        ("dict(bogus=1)", "unknown key 'bogus'"),
        ({"training": False}, "unknown key 'training'"),
        ({"norm_obs": "yes"}, "norm_obs must be True or False"),
        ({"clip_obs": -1.0}, "clip_obs must be a finite number > 0"),
        ({"epsilon": float("nan")}, "epsilon must be a finite number > 0"),
        ({"gamma": 1.5}, r"gamma must be a number in \(0, 1\]"),
    ],
)
def test_normalize_refuses_unknown_keys_and_bad_values(normalize, needle) -> None:
    with pytest.raises(ParameterError, match=needle) as info:
        resolve_hyperparams({"normalize": normalize})
    assert "\n" not in str(info.value)
    with pytest.raises(ParameterError, match=needle):
        resolve_hyperparams({"normalize": True, "normalize_kwargs": normalize})


def test_normalize_accepts_every_known_key() -> None:
    values = {"norm_obs": True, "norm_reward": False, "clip_obs": 5.0, "clip_reward": 10.0,
              "gamma": 0.99, "epsilon": 1e-8}  # fmt: skip
    assert set(values) == set(NORMALIZE_KEYS)
    assert resolve_hyperparams({"normalize": values}).normalize == values


@pytest.mark.parametrize("override", ["env_wrapper=os.getcwd", "normalize=dict(bogus=1)"])
def test_irs_train_refuses_them_in_one_line_before_any_file(
    override: str, tmp_path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    assert main(["--timesteps", "64", "--out", str(out), "--vec", "dummy",
                 "--hyperparams", override, "--no-progress"]) == 2  # fmt: skip
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert "Traceback" not in err
    assert not out.exists()
