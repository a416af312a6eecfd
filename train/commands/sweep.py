r"""``irs-sweep``: the benchmark grid as independent cells, on Ray or in this process.

Examples
--------
The shipped paper-style benchmark (``train/sweep/specs/paper.yml``: every
algorithm x 3 seeds x 3 training conditions, the full evaluation grid) on a
local Ray that uses every core of this machine::

    irs-sweep

The same on a Ray cluster (run on the head node, or anywhere with Ray
Client), results in a folder every node sees::

    irs-sweep --address auto --out /shared/irs/paper
    irs-sweep --address ray://head:10001 --out /shared/irs/paper

Quick edits of the spec, without Ray (one cell after another here)::

    irs-sweep --algos ppo a2c --seeds 0 1 --timesteps 20000 --speeds 3.0 3.5 \
        --backend local --out runs/sweeps/small

How the cells run, what they write and how a re-run finishes a sweep is
described in :mod:`train.sweep.run` (:func:`~train.sweep.run.run_sweep` does
it from Python). The exit status is 0 when every cell finished, 1 when some
failed, 2 for a bad argument or spec (one line, before any cell runs).
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from irs_gym.validation import ParameterError
from train.common.cli import ArgumentParser, command_line, float_list, run_cli, status
from train.sweep.backends import CODE_MODES
from train.sweep.cells import EVAL, TRAIN, expand_cells
from train.sweep.load import load_spec
from train.sweep.report import write_sweep_report
from train.sweep.run import BACKENDS, DEFAULT_OUT_DIR, BackendOptions, run_sweep
from train.sweep.spec import PAPER_SPEC, SweepSpec
from train.sweep.store import CELLS_DIR, SweepStore

__all__ = ["build_parser", "main"]


def build_parser() -> ArgumentParser:
    """Build the ``irs-sweep`` argument parser."""
    p = ArgumentParser(
        prog="irs-sweep",
        description="Run a benchmark sweep (algorithms x training conditions x seeds, then the "
        "evaluation grid) as independent cells on Ray, or in this process without it.",
        epilog=f"default spec: {PAPER_SPEC}",
    )
    p.add_argument("spec", nargs="?", help="sweep spec YAML (default: the shipped paper.yml)")
    p.add_argument("--out", help="output folder (default runs/sweeps/<spec name>)")
    g = p.add_argument_group("quick edits of the spec")
    g.add_argument(
        "--algos", nargs="*", metavar="NAME", help="algorithm entries or algos (none: baselines)"
    )
    g.add_argument("--seeds", nargs="+", type=int, metavar="S", help="training seeds")
    g.add_argument("--timesteps", type=int, help="env steps of every training run")
    g.add_argument("--conditions", nargs="+", metavar="NAME", help="training conditions to keep")
    g.add_argument("--speeds", nargs="+", metavar="U", help="evaluation speeds [m/s]")
    g.add_argument("--maneuvers", nargs="+", help="evaluation maneuvers")
    g.add_argument("--eval-conditions", nargs="+", metavar="NAME", help="evaluation conditions")
    g.add_argument("--eval-seeds", type=int, metavar="N", help="evaluation seeds per cell")
    g.add_argument("--baselines", nargs="*", metavar="NAME", help="baselines (no names: none)")
    g.add_argument("--cpus-per-cell", type=float, metavar="N", help="CPUs every cell asks for")
    g.add_argument("--max-retries", type=int, metavar="N", help="extra attempts of a failing cell")
    r = p.add_argument_group("where the cells run")
    r.add_argument(
        "--backend",
        default="auto",
        choices=BACKENDS,
        help="auto (default): Ray if installed; pool: --num-cpus processes here",
    )
    r.add_argument("--address", help="Ray cluster: auto, host:port or ray://host:port")
    r.add_argument(
        "--num-cpus", type=int,
        help="CPUs of a local Ray, processes of --backend pool (default: all)",
    )  # fmt: skip
    r.add_argument("--num-gpus", type=int, help="GPUs of a local Ray (default: detected)")
    r.add_argument(
        "--code", default="auto", choices=CODE_MODES, help="how Ray workers get the project code"
    )
    r.add_argument("--ray-logs", action="store_true", help="show the Ray workers' output")
    o = p.add_argument_group("what to do")
    o.add_argument(
        "--dry-run", action="store_true",
        help="check every cell as a run would (nothing trained, nothing written), list them",
    )  # fmt: skip
    o.add_argument("--report-only", action="store_true", help="only rebuild the report")
    o.add_argument("--force", action="store_true", help="run finished cells again")
    o.add_argument("--no-report", action="store_true", help="no report at the end")
    o.add_argument("--no-progress", action="store_true", help="status lines instead of a bar")
    return p


def _spec_from_args(args: Any) -> SweepSpec:
    speeds = float_list(args.speeds, "--speeds")
    return load_spec(
        args.spec,
        algos=args.algos,
        seeds=args.seeds,
        timesteps=args.timesteps,
        conditions=args.conditions,
        speeds=speeds,
        maneuvers=args.maneuvers,
        eval_conditions=args.eval_conditions,
        eval_seeds=args.eval_seeds,
        baselines=args.baselines,
        max_retries=args.max_retries,
        num_cpus=args.cpus_per_cell,
    )


def _dry_run(
    spec: SweepSpec, out: Path, print_: Callable[[str], None], force: bool = False
) -> None:
    # Each cell as a run would see it: --force runs the finished ones again.
    store = SweepStore(out)
    cells = expand_cells(spec)
    width = max(len(c.id) for c in cells)
    print_(f"{'cell':<{width}}  kind   cpus  gpus  state     needs")
    for c in cells:
        done = not force and store.is_finished(c.id, c.fingerprint)
        state = "finished" if done else "to run"
        print_(
            f"{c.id:<{width}}  {c.kind:<5}  {c.resources.num_cpus:>4g}  "
            f"{c.resources.num_gpus:>4g}  {state:<8}  {' '.join(c.depends)}"
        )
    n_train = sum(1 for c in cells if c.kind == TRAIN)
    n_eval = sum(1 for c in cells if c.kind == EVAL)
    print_(f"{len(cells)} cells ({n_train} training, {n_eval} evaluation) -> {store.root}/")


def _last_run(root: Path) -> tuple[str, float]:
    # The backend and wall time the folder's last run recorded in bench.json, which a
    # report of its records (--report-only) keeps: it runs nothing itself.
    try:
        sweep = json.loads((root / "bench.json").read_text())
    except (OSError, ValueError):
        return "", math.nan
    if not isinstance(sweep, dict):
        return "", math.nan
    backend = (sweep.get("sweep") or {}).get("backend", "")
    total = (sweep.get("timings_s") or {}).get("total_s", math.nan)
    number = isinstance(total, int | float) and not isinstance(total, bool)
    return (backend if isinstance(backend, str) else ""), (float(total) if number else math.nan)


def _main(argv: Sequence[str] | None) -> int:
    args = build_parser().parse_args(argv)
    command = command_line("irs-sweep", argv)
    BackendOptions(args.backend, args.address, args.num_cpus, args.num_gpus, code=args.code).check()
    spec = _spec_from_args(args)
    out = Path(args.out) if args.out else DEFAULT_OUT_DIR / spec.name
    if args.dry_run:
        _dry_run(spec, out, print, force=args.force)
        return 0
    if args.report_only:
        store = SweepStore(out)
        if not (store.root / CELLS_DIR).is_dir():  # a report makes no folder, no lock
            raise ParameterError(f"--report-only: {str(store.root)!r} holds no sweep")
        cells = expand_cells(spec)
        last = _last_run(store.root)
        with store.lock():
            report = write_sweep_report(
                spec, cells, store, {}, command=command, backend=last[0], wall_s=last[1],
                cells_without_results=False,
            )  # fmt: skip
        if report is None:
            raise ParameterError(f"{str(store.root)!r} holds no finished evaluation of this sweep")
        status(f"irs-sweep: report: {report}")
        return 0
    outcome = run_sweep(
        spec,
        out,
        backend=args.backend,
        address=args.address,
        num_cpus=args.num_cpus,
        num_gpus=args.num_gpus,
        code=args.code,
        force=args.force,
        progress=not args.no_progress,
        report=not args.no_report,
        command=command,
        log_to_driver=args.ray_logs,
    )
    if not outcome.complete:
        print(
            f"irs-sweep: {len(outcome.failed)} cell(s) failed, {len(outcome.blocked)} skipped "
            f"(see {outcome.out / 'cells.csv'}); run the same command again to retry them",
            file=sys.stderr,
        )
        return 1
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``irs-sweep``.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
        Exit status: 0 every cell finished, 1 some failed, 2 a bad argument or
        spec (one line, before any cell runs), 130 interrupted.
    """
    return run_cli("irs-sweep", _main, argv)


if __name__ == "__main__":
    raise SystemExit(main())
