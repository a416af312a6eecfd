"""``irs-bench``: train, evaluate against the scripted baselines, write the report.

With no arguments, the quick benchmark: PPO, PPO as a residual on the DAC and
PPO with an asymmetric critic (its value network sees the true car; the
adaptive contender), 3 training seeds each, against every scripted controller on the nominal car,
20 as-built test cars and 20 held-out (out-of-distribution) cars, with
bootstrap statistics, the adaptive DAC's identification study, the scale
transfer to the full-size twins, and the report. ``--full`` runs the same
protocol with every algorithm and 5 training seeds on the sweep engine, PPO and
its residuals (on the DAC and on ``robust_dac``) on the big-batch file to
their plateau (10M steps each: hours). What
each step does is described in :mod:`train.bench.run`; the presets are
:mod:`train.bench.config`.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from typing import Any

from irs_gym.validation import ParameterError
from train.bench.config import (
    FULL_TRAIN_SEEDS,
    QUICK_TRAIN_SEEDS,
    BenchConfig,
    full_config,
    quick_config,
    quick_jobs,
)
from train.bench.run import run_bench
from train.common.cli import ArgumentParser, command_line, float_list, run_cli
from train.evaluation.protocol import MANEUVERS

__all__ = ["build_parser", "config_from_args", "main"]


def build_parser() -> ArgumentParser:
    """Build the ``irs-bench`` argument parser."""
    p = ArgumentParser(
        prog="irs-bench",
        description="Train PPO, a residual PPO on the DAC and PPO with an asymmetric critic (3 "
        "seeds each), evaluate them beside every scripted controller on nominal, as-built and "
        "held-out cars, write report.md and report.html (quick: a few minutes on 2 cores).",
    )
    p.add_argument(
        "--out", help="output folder (default irs_bench_output/; --full: irs_bench_output/full/)"
    )
    p.add_argument("--full", action="store_true", help="multi-seed benchmark of every algorithm")
    p.add_argument("--timesteps", type=int, help="training budget per policy [env steps]")
    p.add_argument("--algos", nargs="+", help="algorithms to train (--full: all)")
    p.add_argument(
        "--train-seeds", type=int,
        help=f"training seeds per learned policy (quick {QUICK_TRAIN_SEEDS}, "
        f"full {FULL_TRAIN_SEEDS})",
    )  # fmt: skip
    p.add_argument("--seeds", type=int, help="test cars per as-built cell (default 20)")
    p.add_argument("--speeds", nargs="+", metavar="U", help="evaluation speeds [m/s]")
    p.add_argument("--maneuvers", nargs="+", help=f"maneuvers ({' '.join(MANEUVERS)})")
    p.add_argument("--baselines", nargs="+", help="scripted controllers to compare")
    p.add_argument(
        "--no-residual", action="store_true",
        help="skip the residual PPO contenders (on the DAC; --full: also on robust_dac)",
    )  # fmt: skip
    p.add_argument(
        "--no-scale-transfer", action="store_true", help="skip the full-size twin evaluation"
    )
    p.add_argument(
        "--jobs", type=int, default=2,
        help="processes (default 2; --full: the CPUs of a local Ray or the pool)",
    )  # fmt: skip
    p.add_argument(
        "--backend",
        choices=("auto", "ray", "local", "pool"),
        default="auto",
        help="--full: run the cells on Ray (auto: when installed), in-process, or in a pool "
        "of --jobs processes (the quick benchmark always runs on the pool)",
    )
    p.add_argument(
        "--address", help="--full: join this Ray cluster (auto, host:port, ray://host:port)"
    )
    p.add_argument("--retrain", action="store_true", help="train even if the runs exist")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    return p


def config_from_args(args: Any, command: str) -> BenchConfig:
    """Build a :class:`BenchConfig` from parsed arguments."""
    from train.training.algos import algo_class

    for algo in args.algos or ():
        algo_class(algo)
    if not args.full:
        # (the quick benchmark always runs on the local pool: say so rather than ignore them)
        given = [flag for flag, value, default in (
            ("--address", args.address, None), ("--backend", args.backend, "auto"),
        ) if value != default]  # fmt: skip
        if given:
            raise ParameterError(
                f"{' and '.join(given)} choose where --full runs its cells; the quick "
                "benchmark always runs on a local pool of --jobs processes"
            )
    changes: dict[str, Any] = {
        "workers": args.jobs,
        "backend": args.backend,
        "address": args.address,
        "retrain": args.retrain,
        "progress": not args.no_progress,
        "command": command,
    }
    if args.out:
        changes["out"] = args.out
    if args.seeds is not None:
        changes["seeds"] = args.seeds
    speeds = float_list(args.speeds, "--speeds")
    if speeds:
        changes["speeds"] = speeds
    if args.maneuvers:
        changes["maneuvers"] = tuple(args.maneuvers)
    if args.baselines:
        changes["baselines"] = tuple(args.baselines)
    if args.no_scale_transfer:
        changes["scale_transfer"] = None
    if args.full:
        return full_config(
            algos=args.algos,
            train_seeds=FULL_TRAIN_SEEDS if args.train_seeds is None else args.train_seeds,
            timesteps=args.timesteps,
            residual=not args.no_residual,
            **changes,
        )
    changes["jobs"] = quick_jobs(
        args.algos or ["ppo"],
        QUICK_TRAIN_SEEDS if args.train_seeds is None else args.train_seeds,
        args.timesteps,
        residual=not args.no_residual,
    )
    return quick_config(**changes)


def _main(argv: Sequence[str] | None) -> int:
    args = build_parser().parse_args(argv)
    command = command_line("irs-bench", argv)
    import torch

    torch.set_num_threads(1)
    run_bench(config_from_args(args, command))
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``irs-bench`` on ``argv`` (default ``sys.argv[1:]``); return the exit status.

    Bad arguments give status 2 and one line on stderr (:func:`train.common.cli.run_cli`).
    """
    return run_cli("irs-bench", _main, argv)


if __name__ == "__main__":
    sys.exit(main())
