r"""``irs-eval``: evaluate scripted baselines and trained runs on the IRS protocol.

Example::

    irs-eval --policies dac p runs/ppo_1 --speeds 3.0 3.5 --maneuvers sine step \
        --seeds 3 --out results/

Policies are baseline names (:func:`baselines.list_policies`), run folders
of ``irs-train`` or the runs the package ships, ``pretrained:<name>``
(:func:`train.evaluation.learned.list_pretrained`; ``LABEL=...`` names one).
A run is loaded without unpickling anything (:func:`~train.evaluation.learned.load_run`);
a folder written before that was possible loads after a one-line warning
that it must be trusted. The grid is described in
:mod:`train.evaluation.grid` and the output folder in
:mod:`train.evaluation.results`. ``--report`` also builds the report
(:func:`train.report.build.build_report`).
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

import baselines
from irs_gym.validation import ParameterError
from train.common.cli import (
    MAX_THREADS,
    ArgumentParser,
    check_count,
    float_list,
    run_cli,
    status,
)
from train.evaluation.grid import EvalSettings, evaluate_grid
from train.evaluation.policies import resolve_policies
from train.evaluation.protocol import CONDITIONS, DEFAULT_MANEUVERS, MANEUVERS, TEST_CAR_SEED
from train.evaluation.results import write_results

__all__ = ["build_parser", "main"]


def build_parser() -> ArgumentParser:
    """Build the ``irs-eval`` argument parser."""
    p = ArgumentParser(
        prog="irs-eval",
        description="Evaluate scripted baselines and irs-train runs on the IRS protocol.",
        epilog=f"baselines: {', '.join(baselines.list_policies())}; "
        f"maneuvers: {', '.join(MANEUVERS)}; conditions: {', '.join(CONDITIONS)}",
    )
    p.add_argument(
        "--policies", nargs="+", required=True, metavar="POLICY",
        help="baseline names, run folders and/or shipped runs pretrained:NAME (LABEL=... to "
        "name one)",
    )  # fmt: skip
    p.add_argument(
        "--speeds", nargs="+", metavar="U",
        help="speeds [m/s] (default 2.0 to 4.5 in 0.25 steps; a condition with speeds of its "
        "own runs at those: "
        + ", ".join(
            f"{c.name} at {' and '.join(f'{u:g}' for u in c.speeds)} m/s"
            for c in CONDITIONS.values()
            if c.speeds is not None
        )
        + ")",
    )  # fmt: skip
    p.add_argument(
        "--maneuvers", nargs="+", default=list(DEFAULT_MANEUVERS),
        help=f"maneuvers (default {' '.join(DEFAULT_MANEUVERS)}; all: {' '.join(MANEUVERS)})",
    )  # fmt: skip
    p.add_argument(
        "--conditions", nargs="+", default=list(CONDITIONS),
        help=f"plant conditions (default all: {' '.join(CONDITIONS)})",
    )  # fmt: skip
    p.add_argument(
        "--seeds", type=int, default=EvalSettings.seeds,
        help=f"cars per cell of a random-car condition (default {EvalSettings.seeds})",
    )  # fmt: skip
    p.add_argument(
        "--seed", type=int, default=TEST_CAR_SEED,
        help=f"first car seed (default {TEST_CAR_SEED}: the test cars, which no training uses)",
    )  # fmt: skip
    p.add_argument(
        "--trace-speeds", nargs="*", default=None, metavar="U",
        help="speeds of the grid with traces (default 3.0 3.5; no value: none)",
    )  # fmt: skip
    p.add_argument("--no-frequency", action="store_true", help="skip the frequency score")
    p.add_argument(
        "--frequency-speeds", nargs="+", metavar="U", help="speeds of the frequency score"
    )
    p.add_argument("--out", default="results", help="output folder (default results/)")
    p.add_argument("--report", action="store_true", help="also build report.md and report.html")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--device", default="cpu", help="torch device (default cpu)")
    p.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    return p


def _main(argv: Sequence[str] | None) -> int:
    args = build_parser().parse_args(argv)
    import torch

    torch.set_num_threads(check_count(args.threads, "--threads", high=MAX_THREADS))
    speeds: dict[str, tuple[float, ...]] = {}  # the ones given (else EvalSettings' defaults)
    for key, flag in (
        ("speeds", "--speeds"),
        ("trace_speeds", "--trace-speeds"),
        ("frequency_speeds", "--frequency-speeds"),
    ):
        values = float_list(getattr(args, key), flag)
        if values is not None:
            speeds[key] = values
    settings = EvalSettings(
        maneuvers=tuple(args.maneuvers),
        conditions=tuple(args.conditions),
        seeds=args.seeds,
        seed=args.seed,
        frequency=not args.no_frequency,
        **speeds,
    )
    sources = resolve_policies(args.policies, device=args.device)
    result = evaluate_grid(sources, settings, progress=not args.no_progress)
    for what in result.skipped:
        print(f"irs-eval: skipped {what}", file=sys.stderr, flush=True)
    if not result.rows:
        raise ParameterError(
            "nothing to evaluate: every cell was skipped (" + "; ".join(result.skipped) + ")"
        )
    out = write_results(result, args.out)
    status(f"irs-eval: {len(result.rows)} episodes in {result.wall_s:.1f} s; wrote {out}/")
    if args.report:
        from train.report.build import build_report

        build_report(out)
        status(f"irs-eval: wrote {out}/report.md and {out}/report.html")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``irs-eval`` on ``argv`` (default ``sys.argv[1:]``); return the exit status.

    Bad arguments give status 2 and one line on stderr (:func:`train.common.cli.run_cli`).
    """
    return run_cli("irs-eval", _main, argv)


if __name__ == "__main__":
    sys.exit(main())
