r"""``irs-train``: train a Stable-Baselines3 rear-steer policy on an IRS env.

Examples
--------
PPO on the full steer chain with speed and parameter randomization, the
as-built sensor model, 300k steps, the native vector env::

    irs-train --algo ppo --env IRS/YawTracking-v1 --speed 2.0 4.5 --as-built \
        --timesteps 300000 --seed 0

A residual policy on top of the DAC, continued later for 100k more steps::

    irs-train --algo ppo --residual dac --out runs/ppo_residual
    irs-train --resume runs/ppo_residual --timesteps 100000

Hyperparameters come from ``train/hyperparams/<algo>.yml`` (the
rl-baselines3-zoo format, one entry per env id; see
:mod:`train.training.hyperparams`); ``--hyperparams key=value`` overrides entries
and ``--env-kwargs`` / the convenience flags add env options on top of the
file's ``env_kwargs``. The run folder is described in :mod:`train.training.runs`.

This module is the command line: :func:`build_parser`, :func:`config_from_args`
(parsed arguments -> :class:`~train.training.config.TrainConfig`) and
:func:`main` (``argv`` -> exit status). The training itself is
:func:`train.training.session.run_training` and
:func:`~train.training.session.resume_training`.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from typing import Any

import yaml

from irs_gym.validation import ParameterError
from train.common.cli import ArgumentParser, float_list, run_cli
from train.common.files import load_yaml
from train.evaluation.protocol import CONDITIONS
from train.training.algos import ALGOS
from train.training.config import TrainConfig
from train.training.env_options import parse_env_kwargs
from train.training.session import resume_training, run_training
from train.training.vec_env import VEC_KINDS

__all__ = ["build_parser", "config_from_args", "main", "parse_args"]


def _overrides(items: Sequence[str] | None) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for item in items or ():
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ParameterError(f"--hyperparams takes key=value items, got {item!r}")
        try:
            out[key] = load_yaml(value)
        except yaml.YAMLError:
            raise ParameterError(f"--hyperparams {key}: cannot parse {value!r}") from None
    return out


def _randomize_value(text: str) -> float | str:
    """``--randomize``: a fraction, or the name of a randomization preset."""
    try:
        return float(text)
    except ValueError:
        return text  # the env names the presets it knows if this is not one


def build_parser() -> ArgumentParser:
    """Build the ``irs-train`` argument parser."""
    p = ArgumentParser(
        prog="irs-train",
        description="Train a Stable-Baselines3 rear-steer policy on an IRS env.",
    )
    p.add_argument(
        "--algo", default="ppo", choices=[*sorted(ALGOS), "distill"],
        help="algorithm (default ppo; distill: a student of --teacher, train.training.distill)",
    )  # fmt: skip
    p.add_argument("--teacher", metavar="RUN_DIR", help="--algo distill: the teacher run")
    p.add_argument("--env", default="IRS/YawTracking-v1", help="IRS env id (default %(default)s)")
    p.add_argument("--timesteps", type=int, help="env steps (default: the hyperparameter file's)")
    p.add_argument("--seed", type=int, default=0, help="seed (default 0)")
    p.add_argument("--n-envs", type=int, help="number of envs (default: the file's n_envs)")
    p.add_argument("--vec", default="native", choices=VEC_KINDS, help="vector env (default native)")
    g = p.add_argument_group("env options (on top of the hyperparameter file's env_kwargs)")
    g.add_argument("--env-kwargs", help="env options as a YAML/JSON mapping, e.g. '{history: 8}'")
    g.add_argument(
        "--speed", nargs="+", metavar="U", help="speed [m/s], or LOW HIGH drawn per episode"
    )
    g.add_argument(
        "--randomize",
        type=_randomize_value,
        metavar="F|PRESET",
        help="randomize every chassis and servo parameter by +-F per episode, "
        "or a preset: as_built, as_built_ood",
    )
    g.add_argument("--noise", type=float, metavar="STD", help="yaw-rate noise std [rad/s]")
    g.add_argument("--sensor-arm", action="store_true", help="measure yaw rate with the sensor arm")
    g.add_argument("--history", type=int, metavar="H", help="observation history length")
    g.add_argument("--driver", help="front-steer driver (default: the env's, 'random')")
    g.add_argument(
        "--as-built",
        action="store_true",
        help="train on the as-built protocol: --randomize as_built --sensor-arm --noise 0.01",
    )
    h = p.add_argument_group("hyperparameters, residual policy, evaluation, output")
    h.add_argument("--hyperparams", nargs="+", metavar="KEY=VALUE", help="override entries")
    h.add_argument(
        "--hyperparams-file",
        help="YAML file instead of train/hyperparams/<algo>.yml (a relative path that is not "
        "there is looked up in the installed package: train/hyperparams/ppo_big_batch.yml "
        "works from any folder)",
    )
    h.add_argument(
        "--residual",
        metavar="BASELINE",
        help="learn a correction added to this controller's command (e.g. dac)",
    )
    h.add_argument(
        "--residual-scale", type=float, default=0.3,
        help="correction per unit action (default 0.3)",
    )  # fmt: skip
    h.add_argument(
        "--eval-maneuver", default="sine", help="maneuver of the evaluation callback ('none': off)"
    )
    h.add_argument("--eval-freq", type=int, default=25_000, help="env steps between evaluations")
    h.add_argument("--eval-episodes", type=int, default=4, help="episodes per evaluation")
    h.add_argument(
        "--checkpoint-freq", type=int, default=100_000, help="env steps between checkpoints"
    )
    h.add_argument("--out", help="run folder (default runs/<env>__<algo>__<seed>__<time>)")
    h.add_argument("--runs-dir", default="runs", help="parent of default run folders")
    h.add_argument("--resume", metavar="RUN_DIR", help="continue this run for --timesteps more")
    h.add_argument(
        "--threads", type=int, help="torch threads (default 1; with --resume, the run's)"
    )
    h.add_argument("--device", default="cpu", help="torch device (default cpu)")
    h.add_argument("--no-progress", action="store_true", help="no progress bar")
    h.add_argument("--no-tensorboard", action="store_true", help="no TensorBoard events")
    h.add_argument("--verbose", type=int, default=0, help="SB3 verbosity")
    return p


def parse_args(argv: Sequence[str] | None = None) -> Any:
    """Parse the command line (see ``irs-train --help``)."""
    return build_parser().parse_args(argv)


def config_from_args(args: Any) -> TrainConfig:
    """Build a :class:`TrainConfig` from parsed arguments."""
    env_kwargs = parse_env_kwargs(args.env_kwargs)
    if args.as_built:
        env_kwargs.update(CONDITIONS["as_built"].env_kwargs())
    speed = float_list(args.speed, "--speed")
    if speed is not None:
        if len(speed) > 2:
            raise ParameterError(f"--speed takes one speed or LOW HIGH [m/s], got {args.speed}")
        env_kwargs["speed"] = speed[0] if len(speed) == 1 else speed
    for flag, key in (
        ("randomize", "randomize"),
        ("noise", "yaw_rate_noise"),
        ("history", "history"),
        ("driver", "driver"),
    ):
        value = getattr(args, flag)
        if value is not None:
            env_kwargs[key] = value
    if args.sensor_arm:
        env_kwargs["sensor_arm"] = True
    return TrainConfig(
        algo=args.algo,
        env_id=args.env,
        timesteps=args.timesteps,
        seed=args.seed,
        n_envs=args.n_envs,
        vec=args.vec,
        env_kwargs=env_kwargs,
        hyperparams=_overrides(args.hyperparams),
        hyperparams_file=args.hyperparams_file,
        residual=args.residual,
        residual_scale=args.residual_scale,
        eval_maneuver=None if args.eval_maneuver in (None, "none") else args.eval_maneuver,
        eval_freq=args.eval_freq,
        eval_episodes=args.eval_episodes,
        checkpoint_freq=args.checkpoint_freq,
        out=args.out,
        runs_dir=args.runs_dir,
        torch_threads=1 if args.threads is None else args.threads,
        device=args.device,
        progress_bar=not args.no_progress,
        tensorboard=not args.no_tensorboard,
        verbose=args.verbose,
    )


RESUME_FLAGS = ("resume", "timesteps", "threads", "no_progress")
"""The arguments ``--resume`` takes: the rest of the run is as its ``config.yaml`` says."""


def _refuse_flags_besides_resume(args: Any) -> None:
    # --resume continues the run as it was configured: any other setting given is refused.
    defaults = vars(build_parser().parse_args([]))
    given = [
        "--" + name.replace("_", "-")
        for name, value in vars(args).items()
        if name not in RESUME_FLAGS and value != defaults[name]
    ]
    if given:
        raise ParameterError(
            f"--resume continues the run with its own settings (its config.yaml); "
            f"{', '.join(given)} cannot change them: with --resume give only --timesteps, "
            "--threads and --no-progress"
        )


def _main(argv: Sequence[str] | None) -> int:
    args = parse_args(argv)
    if args.resume:
        _refuse_flags_besides_resume(args)
        resume_training(
            args.resume,
            args.timesteps,
            progress_bar=not args.no_progress,
            torch_threads=args.threads,
        )
        return 0
    if args.algo == "distill" or args.teacher:
        _distill(args)
        return 0
    run_training(config_from_args(args))
    return 0


def _distill(args: Any) -> None:
    # --algo distill --teacher RUN: the teacher-student distillation's own settings.
    from train.training.distill import distill
    from train.training.distill_config import DistillConfig

    if args.algo != "distill" or not args.teacher or not args.out:
        raise ParameterError("distillation takes --algo distill --teacher RUN_DIR --out RUN_DIR")
    given = {"timesteps": args.timesteps, "n_envs": args.n_envs, "history": args.history}
    config = DistillConfig(
        teacher=args.teacher,
        out=args.out,
        seed=args.seed,
        torch_threads=1 if args.threads is None else args.threads,
        progress_bar=not args.no_progress,
        **{k: v for k, v in given.items() if v is not None},
    )
    distill(config)


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``irs-train`` on ``argv`` (default ``sys.argv[1:]``); return the exit status.

    Bad arguments give status 2 and one line on stderr (:func:`train.common.cli.run_cli`).
    """
    return run_cli("irs-train", _main, argv)


if __name__ == "__main__":
    sys.exit(main())
