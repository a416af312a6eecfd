"""``irs-scale-transfer``: run IRS policies on the Pi-matched full-size car, score the transfer.

Example::

    irs-scale-transfer --policies dac p scheduled_dac runs/ppo_1 --maneuvers sine step

(``python -m train.commands.scale_transfer`` runs the same.) It writes
``scale_transfer.csv`` and ``scale_transfer.json`` and prints the tables: the
cars, the summary and the nonlinear-range similitude study. What is run and
scored is described in :mod:`train.evaluation.scale_transfer`.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from irs_gym.dynamics.tires import TIRE_MODELS
from irs_gym.validation import ParameterError
from train.common.cli import (
    MAX_THREADS,
    ArgumentParser,
    check_count,
    float_list,
    run_cli,
    status,
)
from train.evaluation.policies import resolve_policies
from train.evaluation.scale_transfer import (
    ScaleTransferSettings,
    evaluate_scale_transfer,
    write_scale_transfer,
)
from train.report.scale_transfer import similitude_tables, summary_table, twin_table
from train.report.tables import markdown_table

__all__ = ["build_parser", "main"]


def build_parser() -> ArgumentParser:
    """Build the ``irs-scale-transfer`` argument parser."""
    defaults = ScaleTransferSettings()
    p = ArgumentParser(
        prog="irs-scale-transfer",
        description="Run IRS policies on the Pi-matched full-size twins in normalized time and "
        "score how much of their tracking carries over.",
    )
    p.add_argument(
        "--policies", nargs="+", required=True, metavar="POLICY",
        help="baseline names, run folders and/or shipped runs pretrained:NAME (LABEL=... to "
        "name one)",
    )  # fmt: skip
    p.add_argument("--target", default=defaults.target, help="full-size catalogue car")
    p.add_argument("--speed", type=float, default=defaults.speed, help="IRS speed [m/s]")
    p.add_argument("--highway-speed", type=float, help="Pi twin's speed [m/s] (target's)")
    p.add_argument("--maneuvers", nargs="+", default=list(defaults.maneuvers), help="maneuvers")
    p.add_argument(
        "--conditions", nargs="+", default=list(defaults.conditions), help="plant conditions"
    )
    p.add_argument("--seeds", type=int, default=defaults.seeds, help="seeds per cell")
    p.add_argument("--seed", type=int, default=defaults.seed, help="first seed")
    p.add_argument(
        "--tire-model", default=defaults.tire_model, help=f"tire law ({', '.join(TIRE_MODELS)})"
    )
    p.add_argument("--episode-length", type=float, help="IRS episode length [s]")
    p.add_argument(
        "--amplitudes", nargs="+", metavar="V", help="similitude-study command steps [V]"
    )
    p.add_argument("--out", default="scale_transfer", help="output folder")
    p.add_argument("--no-progress", action="store_true", help="no status lines")
    p.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    return p


def _main(argv: Sequence[str] | None) -> int:
    args = build_parser().parse_args(argv)
    import torch

    torch.set_num_threads(check_count(args.threads, "--threads", high=MAX_THREADS))
    amplitudes = float_list(args.amplitudes, "--amplitudes")
    settings = ScaleTransferSettings(
        target=args.target,
        speed=args.speed,
        highway_speed=args.highway_speed,
        maneuvers=tuple(args.maneuvers),
        conditions=tuple(args.conditions),
        seeds=args.seeds,
        seed=args.seed,
        tire_model=args.tire_model,
        episode_length=args.episode_length,
        **({"amplitudes": amplitudes} if amplitudes else {}),
    )
    sources = resolve_policies(args.policies)
    result = evaluate_scale_transfer(sources, settings, progress=not args.no_progress)
    for what in result.skipped:
        print(f"irs-scale-transfer: skipped {what}", file=sys.stderr, flush=True)
    if not result.rows:
        raise ParameterError(
            "nothing to evaluate: every policy was skipped (" + "; ".join(result.skipped) + ")"
        )
    path = write_scale_transfer(result, args.out)
    print(markdown_table(*twin_table(result.twins)) + "\n")
    print(markdown_table(*summary_table(result.summary)) + "\n")
    for title, header, rows in similitude_tables(result.studies):
        print(title + "\n\n" + markdown_table(header, rows) + "\n")
    status(f"irs-scale-transfer: {len(result.rows)} runs in {result.wall_s:.1f} s; wrote {path}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``irs-scale-transfer`` on ``argv`` (default ``sys.argv[1:]``); return the exit status.

    Bad arguments give status 2 and one line on stderr (:func:`train.common.cli.run_cli`).
    """
    return run_cli("irs-scale-transfer", _main, argv)


if __name__ == "__main__":
    sys.exit(main())
