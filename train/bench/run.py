"""Running the benchmark: train, evaluate against the scripted baselines, write the report.

:func:`run_bench` runs a :class:`~train.bench.config.BenchConfig`. The quick
benchmark (``irs-bench``, a few minutes on 2 CPU cores):

1. trains PPO, PPO as a residual on the paper's DAC and PPO with an
   asymmetric critic
   (``train/hyperparams/ppo.yml``: observation history 8,
   ``log_std_init=-2``), 3 training seeds each, on ``IRS/YawTracking-v1``
   with the training speed range (2.0-4.5 m/s) and the ``as_built``
   distribution drawn per episode (the sensor arm and its noise too);
   nothing of ``as_built_ood`` is seen. The residual starts as exactly the
   DAC and gets the authority its validation cars allow
   (:mod:`train.training.residual_gate`). Runs already in the output folder
   with the same settings are reused (``--retrain`` trains anew);
2. evaluates every scripted controller the suite ships and every trained
   run on the protocol (:mod:`train.evaluation.protocol`): maneuvers ``sine``
   and ``lane_change``, the three plant conditions (``nominal``;
   ``as_built`` and ``as_built_ood`` with 20 test cars each, seeds no training
   uses), speeds 2.0 to 4.5 m/s every 0.5 (``as_built_ood`` at its own 1.5 and
   5.0 m/s), plus the closed-loop frequency score at 3.0 and 3.5 m/s;
3. runs the adaptive DAC's identification study
   (:mod:`train.evaluation.adaptation`: 30 s episodes, NRMSE after its
   window, parameter error over time) and the scale transfer
   (:mod:`train.evaluation.scale_transfer`) of every controller to the
   Pi-matched full-size twins;
4. writes the output folder: the ``irs-eval`` tables (``metrics.csv``,
   ``cars.csv``, ...), ``adaptation.csv``, ``scale_transfer.csv``/``.json``,
   ``runs/`` (the trained runs, with their learning curves),
   ``bench.json`` (command, settings, timings) and the report
   (:mod:`train.report.build`): ``report.md`` and the self-contained
   ``report.html``.

Every piece of work is a cell of the sweep machinery (:func:`quick_cells`,
:mod:`train.sweep.cells`): a training cell per run, an evaluation cell per
scripted controller, each trained run's evaluation cell (it needs the run's
training cell, so it starts as soon as that run has trained), and task cells
for the studies (the scale transfer needs every training). They run on the
sweep's process-pool backend (``--jobs`` processes, 2 by default;
:class:`train.sweep.backends.PoolBackend`), scheduled, recorded and reused
as ``irs-sweep`` does (:func:`train.sweep.run.run_cells`): the output folder
holds ``cells/`` and ``cells.csv``, a second run reuses every finished cell
whose settings did not change, a changed one runs again (``--retrain`` runs
everything again). The results are put together in a fixed order, so two
runs of the same command write the same tables. Ctrl-C, SIGTERM or SIGHUP
stop every worker (a training in progress saves its model and records itself
``interrupted``; a worker still alive after
:data:`train.sweep.workers.WORKER_STOP_S` is killed) and the command ends; a
worker whose parent dies without that (SIGKILL) gets SIGTERM from the kernel
(Linux).

``--full`` runs the same protocol with every algorithm (PPO, SAC, TD3, A2C,
RecurrentPPO when sb3-contrib is installed), the residuals on ``dac`` and
``robust_dac``, PPO with an asymmetric critic and the teacher-student
contender (per seed a teacher on ``ppo_teacher.yml``, then the student
distilled from it once the teacher has trained; the student alone is
evaluated), 5 training seeds, PPO and
its variants on the big-batch file (10M steps, an evaluation every 100k for
the learning curves), the other algorithms on their files' budgets, and the
full ``irs-eval`` grid on the sweep engine (hours on 2 cores; an interrupted
run resumes from its finished cells).

``irs-bench`` is :mod:`train.commands.bench`; :func:`~train.bench.config.quick_config`
and :func:`~train.bench.config.full_config` are the presets, and
:func:`spec_from_bench` turns a configuration into a sweep spec (``--full`` runs
on :mod:`train.sweep.run`).
"""

from __future__ import annotations

import dataclasses
import datetime as dt
import time
from pathlib import Path
from typing import Any

from irs_gym.validation import ParameterError
from train.bench.config import BenchConfig, TrainJob, quick_config
from train.common.cli import status
from train.common.files import write_json
from train.sweep.cells import EVAL, TASK, TRAIN, Cell, fingerprint, train_fingerprint
from train.sweep.spec import AlgorithmEntry, Resources, SweepSpec

__all__ = ["adaptation_task", "quick_cells", "run_bench", "spec_from_bench", "transfer_task"]


def _train_config(config: BenchConfig, job: TrainJob, progress: bool) -> Any:
    from train.training.config import TrainConfig

    return TrainConfig(
        algo=job.algo,
        env_id=config.env_id,
        timesteps=job.timesteps,
        seed=job.seed,
        env_kwargs=dict(config.train_env_kwargs),
        residual=job.residual,
        hyperparams_file=job.hyperparams_file,
        out=str(Path(config.out) / "runs" / job.label),
        eval_freq=config.eval_freq,
        progress_bar=progress,
        tensorboard=True,
    )


def _train_payload(config: BenchConfig, job: TrainJob) -> dict[str, Any]:
    # A quick training cell's TrainConfig fields, without what the cell sets
    # where it runs (folder, device, threads, progress bar).
    train = dataclasses.asdict(_train_config(config, job, progress=False))
    return {k: v for k, v in train.items() if k not in _CELL_SETS}


_CELL_SETS = ("out", "device", "torch_threads", "progress_bar")


def adaptation_task(root: str, seeds: int) -> dict[str, Any]:
    """Run the adaptive DAC's identification study (a task cell of ``irs-bench``).

    Parameters
    ----------
    root : str
        Output folder (``adaptation.csv`` is written there).
    seeds : int
        Test cars.

    Returns
    -------
    dict
        ``files``: what it wrote.
    """
    from train.evaluation.adaptation import (
        AdaptationSettings,
        evaluate_adaptation,
        write_adaptation,
    )

    write_adaptation(evaluate_adaptation(AdaptationSettings(cars=seeds)), Path(root))
    return {"files": ["adaptation.csv"]}


def transfer_task(root: str, specs: list[str], settings: Any) -> dict[str, Any]:
    """Run every controller on the full-size twins (a task cell of ``irs-bench``).

    Parameters
    ----------
    root : str
        Output folder (``scale_transfer.csv`` and ``.json`` are written there).
    specs : list of str
        The controllers (``irs-eval`` policy specs).
    settings : ScaleTransferSettings
        The study.

    Returns
    -------
    dict
        ``files``: what it wrote.
    """
    from train.evaluation.policies import resolve_policies
    from train.evaluation.scale_transfer import evaluate_scale_transfer, write_scale_transfer

    write_scale_transfer(evaluate_scale_transfer(resolve_policies(specs), settings), Path(root))
    return {"files": ["scale_transfer.csv", "scale_transfer.json"]}


def quick_cells(config: BenchConfig) -> list[Cell]:
    """Return the quick benchmark's cells, each naming the cells it needs.

    Parameters
    ----------
    config : BenchConfig
        The benchmark.

    Returns
    -------
    list of Cell
        One training cell per job (``train-<label>``, run folder
        ``runs/<label>``, as many CPUs as its threads), the baselines'
        evaluation cells (``eval-baseline-<name>``), the adaptation study,
        each run's evaluation (``eval-<label>``, after its training) and the
        scale transfer (after every training), in that order.
    """
    settings = dataclasses.asdict(config.eval_settings())
    trains: list[Cell] = []
    evals: list[Cell] = []
    for job in config.jobs:
        if job.teacher is not None:
            raise ParameterError(
                f"job {job.label}: the quick benchmark trains no distilled student (--full does)"
            )
        payload = _train_payload(config, job)
        train_fp = train_fingerprint(payload)
        meta = {"algorithm": job.group or job.label, "seed": job.seed}
        trains.append(
            Cell(
                f"train-{job.label}", TRAIN, job.label, job.group or None, job.label, payload,
                (), Resources(num_cpus=job.threads), train_fp, meta,
            )
        )  # fmt: skip
        if job.evaluate:
            evals.append(
                Cell(
                    f"eval-{job.label}", EVAL, job.label, job.group or None, job.label,
                    {"settings": settings, "baseline": None}, (f"train-{job.label}",),
                    Resources(), fingerprint(
                        {"kind": EVAL, "settings": settings, "label": job.label, "run": train_fp}
                    ), meta,
                )
            )  # fmt: skip
    baselines = [
        Cell(
            f"eval-baseline-{name}",
            EVAL,
            name,
            None,
            None,
            {"settings": settings, "baseline": name},
            (),
            Resources(),
            fingerprint({"kind": EVAL, "settings": settings, "baseline": name}),
        )
        for name in config.baselines
    ]
    studies: list[Cell] = []
    if config.adaptation and "adaptive_dac" in config.baselines:
        kwargs: dict[str, Any] = {"seeds": config.seeds}
        studies.append(_task_cell("adaptation", "adaptation_task", kwargs, ()))
    if config.scale_transfer is not None:
        learned = sorted(f"{j.label}={Path(config.out) / 'runs' / j.label}" for j in config.jobs
                         if j.evaluate)  # fmt: skip
        kwargs = {"specs": [*config.baselines, *learned], "settings": config.scale_transfer}
        needs = tuple(c.id for c in trains)
        transfer = _task_cell("scale_transfer", "transfer_task", kwargs, needs)
        # Its fingerprint holds the trained runs'.
        transfer = dataclasses.replace(
            transfer,
            fingerprint=fingerprint([transfer.fingerprint, *(c.fingerprint for c in trains)]),
        )
        return [*trains, *baselines, *studies, *evals, transfer]
    return [*trains, *baselines, *studies, *evals]


def _task_cell(name: str, function: str, kwargs: dict[str, Any], needs: tuple[str, ...]) -> Cell:
    payload = {"function": f"{__name__}:{function}", "kwargs": kwargs}
    return Cell(
        f"task-{name}", TASK, name, None, None, payload, needs, Resources(),
        fingerprint({"kind": TASK, **payload}),
    )  # fmt: skip


def run_bench(config: BenchConfig | None = None) -> Path:
    """Run the benchmark and write its report.

    Parameters
    ----------
    config : BenchConfig, optional
        Default: :func:`~train.bench.config.quick_config`.

    Returns
    -------
    Path
        ``report.md`` in the output folder.

    Raises
    ------
    RuntimeError
        If a cell of the quick benchmark failed (its error is in ``cells.csv``).
    """
    from train.evaluation.policies import resolve_policies
    from train.sweep.report import cell_rows, write_cells_csv
    from train.sweep.run import BackendOptions, SweepOutcome, run_cells
    from train.sweep.store import SweepStore

    config = config or quick_config()
    if config.full:
        return _run_full(config)
    t_start = time.perf_counter()
    started = dt.datetime.now()
    out = Path(config.out)
    out.mkdir(parents=True, exist_ok=True)
    settings = config.eval_settings()
    resolve_policies(list(config.baselines))  # bad names fail before any work
    workers = max(1, config.workers)
    cells = quick_cells(config)
    status(
        f"irs-bench (quick): {len(config.jobs)} training runs, {len(config.baselines)} scripted "
        f"controllers, {len(settings.maneuvers)} maneuvers x {len(settings.conditions)} "
        f"conditions ({settings.seeds} test cars per as-built cell), {workers} processes -> {out}/"
    )
    store = SweepStore(out)
    outcome = SweepOutcome(out=store.root, cells=cells, status={})
    with store.lock():
        state = run_cells(
            cells, store, BackendOptions("pool", num_cpus=workers), outcome, max_retries=0,
            force=config.retrain, progress=config.progress, verbose=True, name="irs-bench",
        )  # fmt: skip
        write_cells_csv(out / "cells.csv", cell_rows(cells, store, state))
    lost = [c for c in cells if state[c.id] not in ("ok", "done")]
    if lost:
        first = store.read_record(lost[0].id) or {}
        raise RuntimeError(
            f"irs-bench: {len(lost)} cell(s) did not finish ({', '.join(c.id for c in lost)}); "
            f"{lost[0].id}: {first.get('error')} (see {out / 'cells.csv'})"
        )
    timings: dict[str, float] = {"work_s": time.perf_counter() - t_start}
    records = {c.id: store.finished_record(c.id, c.fingerprint) or {} for c in cells}
    for cell in cells:  # this invocation's cells: wall time, and when they finished
        if state[cell.id] == "ok":
            finished = dt.datetime.fromisoformat(records[cell.id]["finished"])
            timings[f"{cell.id}_s"] = float(records[cell.id]["wall_s"])
            timings[f"{cell.id}_done_s"] = (finished - started).total_seconds()
    training = [
        _training_record(config, job, records[f"train-{job.label}"], state) for job in config.jobs
    ]
    # Baselines first, then the trained runs in job order: a fixed order.
    order = [f"eval-baseline-{b}" for b in config.baselines]
    order += [f"eval-{j.label}" for j in config.jobs if j.evaluate]
    evals = [_evaluation(records[c]["result"], settings) for c in order]
    result = evals[0]
    for more in evals[1:]:
        result = result.merged(more)
    result = _reorder(result, [*config.baselines, *(j.label for j in config.jobs)])
    result = _sources_relative_to(result, Path(config.out))
    adaptation = "task-adaptation" in records
    transfer = "task-scale_transfer" in records
    return _write_quick(config, result, transfer, adaptation, training, timings, t_start)


def _training_record(
    config: BenchConfig, job: TrainJob, record: dict[str, Any], state: dict[str, str]
) -> dict[str, Any]:
    # A training run in bench.json (and the report's training table).
    run = record["result"]
    return {
        "label": job.label,
        "algo": job.algo,
        "seed": job.seed,
        "residual": job.residual,
        "env_kwargs": dict(config.train_env_kwargs),
        "run_dir": str(Path(config.out) / "runs" / job.label),
        "reused": state[f"train-{job.label}"] == "done",
        "timesteps": run["timesteps"],
        "wall_s": run["wall_s"],
    }


def _evaluation(result: dict[str, Any], settings: Any) -> Any:
    # An evaluation cell's tables as an EvaluationResult.
    from train.evaluation.grid import EvaluationResult

    return EvaluationResult(
        rows=result["rows"],
        frequency=result["frequency"],
        responses=result["responses"],
        traces=result["traces"],
        cars=result["cars"],
        settings=settings,
        policies=result["policies"],
        wall_s=float(result["wall_s"]),
        skipped=list(result.get("skipped", [])),
    )


def _reorder(result: Any, labels: list[str]) -> Any:
    # The rows of every table in the order of the controllers' labels.
    import dataclasses as dc

    rank = {label: i for i, label in enumerate(labels)}

    def key(row: dict[str, Any]) -> int:
        return rank.get(row["policy"], len(rank))

    return dc.replace(
        result,
        rows=sorted(result.rows, key=key),
        frequency=sorted(result.frequency, key=key),
        responses=sorted(result.responses, key=key),
        traces=sorted(result.traces, key=key),
        policies=sorted(result.policies, key=lambda p: rank.get(p["label"], len(rank))),
    )


def _sources_relative_to(result: Any, out: Path) -> Any:
    # A trained run's source as its folder relative to the output folder
    # ("runs/ppo_s0"): the tables of two runs of the benchmark into two
    # folders are then the same files.
    import dataclasses as dc

    root = out.resolve()

    def local(row: dict[str, Any]) -> dict[str, Any]:
        source = row.get("source")
        if not isinstance(source, str) or not source:
            return row
        path = Path(source).resolve()
        if not path.is_relative_to(root):
            return row
        return {**row, "source": path.relative_to(root).as_posix()}

    tables = ("rows", "frequency", "responses", "traces", "policies")
    return dc.replace(result, **{t: [local(r) for r in getattr(result, t)] for t in tables})


def _write_quick(
    config: BenchConfig,
    result: Any,
    transfer: bool,
    adaptation: bool,
    training: list[dict[str, Any]],
    timings: dict[str, float],
    t_start: float,
) -> Path:
    # The output folder of the quick benchmark: tables, bench.json, report.
    from train.evaluation.results import write_results
    from train.report.build import build_report

    out = Path(config.out)
    write_results(result, out)
    # The study cells wrote their own tables; no stale section from an earlier
    # run in this folder.
    if not adaptation:
        (out / "adaptation.csv").unlink(missing_ok=True)
    if not transfer:
        for name in ("scale_transfer.csv", "scale_transfer.json"):
            (out / name).unlink(missing_ok=True)
    groups = {j.label: j.group for j in config.jobs if j.group and j.group != j.label}
    bench = {
        "command": config.command,
        "mode": "quick",
        "config": {k: v for k, v in dataclasses.asdict(config).items() if k not in ("command",)},
        "training": training,
        "groups": groups,
        "timings_s": {k: round(v, 1) for k, v in timings.items()},
    }
    bench["timings_s"]["until_report_s"] = round(time.perf_counter() - t_start, 1)
    write_json(out / "bench.json", bench)
    t2 = time.perf_counter()
    report = build_report(out, title="irs-gym benchmark (quick)")
    # The report shows the timings up to itself; bench.json gets the total.
    bench["timings_s"]["report_s"] = round(time.perf_counter() - t2, 1)
    bench["timings_s"]["total_s"] = round(time.perf_counter() - t_start, 1)
    write_json(out / "bench.json", bench)
    status(
        f"irs-bench: done in {time.perf_counter() - t_start:.0f} s; report: {report} and "
        f"{out / 'report.html'}"
    )
    return report


def _run_full(config: BenchConfig) -> Path:
    # The multi-seed benchmark as a sweep (train.sweep): every training and
    # evaluation cell is a Ray task (or runs in-process without Ray), results
    # survive interruptions, and a re-run finishes what is missing. The scale
    # transfer then runs on the finished policies and the report is rebuilt.
    from train.evaluation.policies import resolve_policies
    from train.report.build import build_report
    from train.sweep.run import run_sweep

    title = "irs-gym benchmark (full, multi-seed)"
    outcome = run_sweep(
        spec_from_bench(config),
        config.out,
        backend=config.backend,
        address=config.address,
        num_cpus=config.workers,
        force=config.retrain,
        progress=config.progress,
        title=title,
        command=config.command,
    )
    if outcome.report is None:
        raise ParameterError(f"no evaluation cell finished; see {Path(config.out) / 'cells.csv'}")
    if config.scale_transfer is None:
        return outcome.report
    from train.evaluation.scale_transfer import evaluate_scale_transfer, write_scale_transfer

    # The evaluated runs (a teacher needs the true car: only its student transfers).
    runs = Path(config.out) / "runs"
    evaluated = {c.run for c in outcome.cells if c.kind == "eval" and c.run is not None}
    learned = sorted(f"{d.name}={d}" for d in runs.iterdir() if d.is_dir() and d.name in evaluated)
    status("irs-bench: scale transfer of every controller to the full-size twins")
    transfer = evaluate_scale_transfer(
        resolve_policies([*config.baselines, *learned]), config.scale_transfer
    )
    write_scale_transfer(transfer, Path(config.out))
    return build_report(config.out, title=title)


def spec_from_bench(config: Any, condition: str = "randomized") -> SweepSpec:
    """Turn an ``irs-bench`` configuration into a sweep spec (``irs-bench --full`` on Ray).

    Parameters
    ----------
    config : BenchConfig
        Its ``jobs`` (label, algo, seed, timesteps, residual, group, teacher,
        evaluate: a student's entry names its teacher's group),
        ``env_id``, ``train_env_kwargs``, ``baselines`` and
        ``eval_settings()`` are used.
    condition : str, optional
        Name of the one training condition (the benchmark's training env options).

    Returns
    -------
    SweepSpec
        One algorithm entry per job group, the jobs' seeds, the benchmark's grid.

    Raises
    ------
    ParameterError
        If the groups do not all train the same seeds (a sweep is a full grid).
    """
    entries: dict[str, AlgorithmEntry] = {}
    seeds: dict[str, list[int]] = {}
    group_of = {job.label: job.group or job.label for job in config.jobs}
    for job in config.jobs:
        group = group_of[job.label]
        resources = Resources(num_cpus=job.threads) if job.threads > 1 else None
        teacher = None if job.teacher is None else group_of[job.teacher]
        entries.setdefault(
            group,
            AlgorithmEntry(
                group, job.algo, residual=job.residual, timesteps=job.timesteps,
                hyperparams_file=job.hyperparams_file, resources=resources,
                teacher=teacher, evaluate=job.evaluate,
            ),
        )  # fmt: skip
        seeds.setdefault(group, []).append(int(job.seed))
    distinct = {tuple(sorted(s)) for s in seeds.values()}
    if len(distinct) > 1:
        raise ParameterError(f"a sweep trains every algorithm on the same seeds, got {seeds}")
    return SweepSpec(
        name=Path(config.out).name or "bench",
        env_id=config.env_id,
        seeds=distinct.pop() if distinct else (),
        timesteps=None,
        algorithms=tuple(entries.values()),
        training_conditions={condition: dict(config.train_env_kwargs)},
        baselines=tuple(config.baselines),
        evaluation=config.eval_settings(),
        train={"eval_freq": config.eval_freq},
    )
