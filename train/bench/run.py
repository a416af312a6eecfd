"""Running the benchmark: train, evaluate against the scripted baselines, write the report.

:func:`run_bench` runs a :class:`~train.bench.config.BenchConfig`. The quick
benchmark (``irs-bench``, a few minutes on 2 CPU cores):

1. trains PPO and PPO as a residual on the paper's DAC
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

Every piece of work is a task of one process pool (``--jobs`` processes, 2 by
default): the trainings, the baselines' evaluation in chunks, each trained
run's evaluation as soon as it has trained, the studies; the results are put
together in a fixed order, so two runs of the same command write the same
tables. Ctrl-C, SIGTERM or SIGHUP stop every worker (a training in progress
saves its model and records itself ``interrupted``; a worker still alive
after :data:`train.sweep.workers.WORKER_STOP_S` is killed) and the command ends; a worker whose
parent dies without that (SIGKILL) gets SIGTERM from the kernel (Linux).

``--full`` runs the same protocol with every algorithm (PPO, SAC, TD3, A2C,
RecurrentPPO when sb3-contrib is installed), the residuals on ``dac`` and
``robust_dac`` and PPO with an asymmetric critic, 5 training seeds, PPO and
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
import multiprocessing as mp
import time
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from pathlib import Path
from typing import Any

from irs_gym.validation import ParameterError
from train.bench.config import BenchConfig, TrainJob, quick_config
from train.common.cli import status
from train.common.files import write_json, yaml_safe
from train.sweep.spec import AlgorithmEntry, Resources, SweepSpec
from train.sweep.workers import init_worker, run_task, stop_workers
from train.training.runs import is_run_dir, lock_run_folder, read_run_config, run_totals

__all__ = ["run_bench", "spec_from_bench"]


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


def _check_reusable(run_dir: Path, wanted: Any) -> None:
    found = read_run_config(run_dir)["irs_train"]
    want = yaml_safe(wanted.to_dict())
    keys = ("algo", "env_id", "timesteps", "seed", "env_kwargs", "residual", "hyperparams_file")
    for key in keys:
        if yaml_safe(found.get(key)) != want.get(key):
            raise ParameterError(
                f"{str(run_dir)!r} was trained with {key}={found.get(key)!r}, the benchmark "
                f"wants {want.get(key)!r}: pass --retrain or another --out"
            )


def _train_job(config: BenchConfig, job: TrainJob, progress: bool) -> dict[str, Any]:
    import shutil

    from train.training.session import run_training

    train_config = _train_config(config, job, progress)
    run_dir = Path(train_config.out)
    record = {
        "label": job.label,
        "algo": job.algo,
        "seed": job.seed,
        "residual": job.residual,
        "env_kwargs": dict(config.train_env_kwargs),
        "run_dir": str(run_dir),
    }
    if is_run_dir(run_dir) and not config.retrain:
        _check_reusable(run_dir, train_config)
        record["reused"] = True
    else:
        if run_dir.exists():
            with lock_run_folder(run_dir):  # not a run another process is training
                shutil.rmtree(run_dir)
        run_training(train_config)
        record["reused"] = False
    record["timesteps"], record["wall_s"] = run_totals(read_run_config(run_dir))
    return record


def _evaluate_task(specs: list[str], settings: Any) -> Any:
    # A pool task: evaluate some controllers on the grid.
    import torch

    from train.evaluation.grid import evaluate_grid
    from train.evaluation.policies import resolve_policies

    torch.set_num_threads(1)
    return evaluate_grid(resolve_policies(specs), settings, progress=False)


def _train_task(config: BenchConfig, job: TrainJob) -> dict[str, Any]:
    # A pool task: one training run (reused when the folder holds it).
    import torch

    torch.set_num_threads(1)
    return _train_job(config, job, progress=False)


def _adaptation_task(seeds: int) -> Any:
    # A pool task: the adaptive DAC's identification study on the test cars.
    from train.evaluation.adaptation import AdaptationSettings, evaluate_adaptation

    return evaluate_adaptation(AdaptationSettings(cars=seeds))


def _transfer_task(specs: list[str], settings: Any) -> Any:
    # A pool task: every controller on the full-size twins.
    import torch

    from train.evaluation.policies import resolve_policies
    from train.evaluation.scale_transfer import evaluate_scale_transfer

    torch.set_num_threads(1)
    return evaluate_scale_transfer(resolve_policies(specs), settings)


def _chunks(items: list[str], n: int) -> list[list[str]]:
    # n interleaved chunks (the slow controllers spread over them).
    return [c for c in (items[i::n] for i in range(n)) if c]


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
    """
    from tqdm.auto import tqdm

    from train.evaluation.policies import resolve_policies

    config = config or quick_config()
    if config.full:
        return _run_full(config)
    t_start = time.perf_counter()
    out = Path(config.out)
    out.mkdir(parents=True, exist_ok=True)
    settings = config.eval_settings()
    resolve_policies(list(config.baselines))  # bad names fail before any work
    workers = max(1, config.workers)
    status(
        f"irs-bench (quick): {len(config.jobs)} training runs, {len(config.baselines)} scripted "
        f"controllers, {len(settings.maneuvers)} maneuvers x {len(settings.conditions)} "
        f"conditions ({settings.seeds} test cars per as-built cell), {workers} processes -> {out}/"
    )
    ctx = mp.get_context("spawn")
    tasks: dict[Future[Any], tuple[str, str]] = {}
    results: dict[tuple[str, str], Any] = {}
    timings: dict[str, float] = {}
    cpu: dict[str, float] = {}
    pool = ProcessPoolExecutor(
        max_workers=workers, mp_context=ctx, initializer=init_worker
    )
    try:

        def submit(kind: str, name: str, fn: Any, *args: Any) -> None:
            tasks[pool.submit(run_task, fn, *args)] = (kind, name)

        for job in config.jobs:
            submit("train", job.label, _train_task, config, job)
        for i, chunk in enumerate(_chunks(list(config.baselines), workers)):
            submit("eval", f"baselines_{i}", _evaluate_task, chunk, settings)
        if config.adaptation and "adaptive_dac" in config.baselines:
            submit("adaptation", "adaptive_dac", _adaptation_task, settings.seeds)
        total = len(tasks) + len(config.jobs) + (config.scale_transfer is not None)
        bar = tqdm(total=total, desc="irs-bench", unit="task", disable=not config.progress)
        learned: list[str] = []
        while tasks:
            done, _ = wait(list(tasks), return_when=FIRST_COMPLETED)
            for future in done:
                kind, name = tasks.pop(future)
                results[(kind, name)], cpu[f"{kind}_{name}"] = future.result()
                timings[f"{kind}_{name}_done_s"] = time.perf_counter() - t_start
                bar.update(1)
                status(f"irs-bench: {kind} {name} done ({time.perf_counter() - t_start:.0f} s)")
                if kind == "train":
                    spec = f"{name}={results[(kind, name)]['run_dir']}"
                    learned.append(spec)
                    submit("eval", name, _evaluate_task, [spec], settings)
                    if len(learned) == len(config.jobs) and config.scale_transfer is not None:
                        specs = [*config.baselines, *sorted(learned)]
                        submit("transfer", "all", _transfer_task, specs, config.scale_transfer)
            running = sorted(f"{k} {n}" for k, n in tasks.values())
            bar.set_postfix_str(", ".join(running)[:60])
        bar.close()
    except BaseException:  # Ctrl-C, SIGTERM, SIGHUP, a failed task: no worker outlives us
        stop_workers(pool)
        raise
    pool.shutdown(wait=True)
    timings["work_s"] = time.perf_counter() - t_start
    timings.update({f"{task}_cpu_s": seconds for task, seconds in cpu.items()})
    timings["tasks_cpu_s"] = sum(cpu.values())
    training = [results[("train", j.label)] for j in config.jobs]
    # Baselines first, then the trained runs in job order: a fixed order.
    order = [f"baselines_{i}" for i in range(workers)] + [j.label for j in config.jobs]
    by_name = {n: results[("eval", n)] for kind, n in results if kind == "eval"}
    evals = [by_name[n] for n in order if n in by_name]
    result = evals[0]
    for more in evals[1:]:
        result = result.merged(more)
    result = _reorder(result, [*config.baselines, *(j.label for j in config.jobs)])
    result = _sources_relative_to(result, Path(config.out))
    adaptation = results.get(("adaptation", "adaptive_dac"))
    transfer = results.get(("transfer", "all"))
    return _write_quick(config, result, transfer, adaptation, training, timings, t_start)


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
    transfer: Any,
    adaptation: Any,
    training: list[dict[str, Any]],
    timings: dict[str, float],
    t_start: float,
) -> Path:
    # The output folder of the quick benchmark: tables, bench.json, report.
    from train.evaluation.adaptation import write_adaptation
    from train.evaluation.results import write_results
    from train.evaluation.scale_transfer import write_scale_transfer
    from train.report.build import build_report

    out = Path(config.out)
    write_results(result, out)
    if adaptation is not None:
        write_adaptation(adaptation, out)
    else:
        (out / "adaptation.csv").unlink(missing_ok=True)
    if transfer is not None:
        write_scale_transfer(transfer, out)
    else:  # no stale section from an earlier run in this folder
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
    learned = sorted(
        f"{d.name}={d}" for d in runs.iterdir() if d.is_dir() and d.name in evaluated
    )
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
