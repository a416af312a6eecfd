"""irs-train on the command line: flags become the run's configuration."""

from __future__ import annotations

from train.commands.train import config_from_args, parse_args


def test_cli_flags_become_env_kwargs() -> None:
    args = parse_args(
        ["--speed", "2.0", "4.5", "--randomize", "0.1", "--noise", "0.02", "--history", "4",
         "--env-kwargs", "{episode_length: 2.0}", "--hyperparams", "n_steps=128", "gamma=0.9",
         "--residual", "dac"]
    )  # fmt: skip
    config = config_from_args(args)
    assert config.env_kwargs == {
        "episode_length": 2.0,
        "speed": (2.0, 4.5),
        "randomize": 0.1,
        "yaw_rate_noise": 0.02,
        "history": 4,
    }
    assert config.hyperparams == {"n_steps": 128, "gamma": 0.9}
    assert config.residual == "dac"
    as_built = config_from_args(parse_args(["--as-built"])).env_kwargs
    assert as_built == {"randomize": 0.15, "sensor_arm": True, "yaw_rate_noise": 0.01}
