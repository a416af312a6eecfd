"""Running the benchmark: train, evaluate against the scripted baselines, write the report.

:func:`run_bench` runs a :class:`~train.bench.config.BenchConfig`. The quick
benchmark (about 5 minutes on 2 CPU cores):

1. trains PPO (``train/hyperparams/ppo.yml``: observation history 8,
   ``log_std_init=-2``) for 200k steps on ``IRS/YawTracking-v0`` with speed
   randomization (2.0-4.5 m/s) and the as-built protocol as domain
   randomization (every chassis and servo parameter +-15 % per episode, the
   sensor-arm yaw rate plus 0.01 rad/s noise); a run already in the output
   folder with the same settings is reused (``--retrain`` trains anew);
2. meanwhile (a second process) evaluates ``open_loop``, ``p``, ``dac``,
   ``dac_no_actuator``, ``scheduled_dac`` and ``adaptive_dac``; then the
   trained policy: maneuvers ``sine`` and ``lane_change``, speeds 2.0 to 4.5
   m/s every 0.5, both plant conditions, 3 seeds (as-built cars), and the
   closed-loop frequency score at 3.0 and 3.5 m/s;
3. runs the scale transfer (:mod:`train.evaluation.scale_transfer`) while the
   baselines finish: every controller, designed or trained on the IRS car, on
   the Pi-matched full-size twin (CommonRoad BMW 320i) at highway speed and on
   the twin whose friction group matches too, with brush tires, on a 5 s
   ``sine`` at 3.0 m/s (one seed: the maneuver is deterministic), plus the
   nonlinear-range similitude study of both twins;
4. writes the output folder: the ``irs-eval`` tables, ``runs/`` (the
   trained run), ``scale_transfer.csv``/``.json``, ``bench.json`` (command,
   settings, timings) and the report (:mod:`train.report.build`): ``report.md``
   and the self-contained ``report.html``.

``--full`` runs the multi-seed benchmark: every algorithm (PPO, SAC, TD3, A2C,
RecurrentPPO when sb3-contrib is installed, and PPO as a residual on the DAC),
3 training seeds each, its hyperparameter file's budget, the default
``irs-eval`` grid (2.0-4.5 m/s every 0.25, all maneuvers, 5 seeds); the report
gives each algorithm's mean over its training seeds with a 95 % t-interval.
That takes hours on 2 cores (``--jobs`` trains in parallel).

``irs-bench`` is :mod:`train.commands.bench`; :func:`~train.bench.config.quick_config`
and :func:`~train.bench.config.full_config` are the presets, and
:func:`spec_from_bench` turns a configuration into a sweep spec (``--full`` runs
on :mod:`train.sweep.run`).
"""

from __future__ import annotations

import dataclasses
import multiprocessing as mp
import time
from concurrent.futures import Future, ProcessPoolExecutor
from pathlib import Path
from typing import Any

from irs_gym.validation import ParameterError
from train.bench.config import BenchConfig, TrainJob, quick_config
from train.common.cli import status
from train.common.files import write_json, yaml_safe
from train.sweep.spec import AlgorithmEntry, SweepSpec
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
        out=str(Path(config.out) / "runs" / job.label),
        progress_bar=progress,
        tensorboard=True,
    )


def _check_reusable(run_dir: Path, wanted: Any) -> None:
    found = read_run_config(run_dir)["irs_train"]
    want = yaml_safe(wanted.to_dict())
    for key in ("algo", "env_id", "timesteps", "seed", "env_kwargs", "residual"):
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


def _evaluate_worker(specs: list[str], settings: Any, queue: Any) -> Any:
    # Runs in a worker process: evaluate, report each cell through the queue.
    import torch

    from train.evaluation.grid import evaluate_grid
    from train.evaluation.policies import resolve_policies

    torch.set_num_threads(1)
    return evaluate_grid(
        resolve_policies(specs), settings, progress=False, on_cell=lambda: queue.put(1)
    )


def _train_worker(config: BenchConfig, job: TrainJob) -> dict[str, Any]:
    import torch

    torch.set_num_threads(1)
    return _train_job(config, job, progress=False)


def _drain(queue: Any, bar: Any, future: Future[Any]) -> None:
    import queue as _queue

    while True:
        try:
            queue.get(timeout=0.2)
            bar.update(1)
        except _queue.Empty:
            if future.done():
                break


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
    from train.evaluation.grid import evaluate_grid
    from train.evaluation.policies import resolve_policies

    config = config or quick_config()
    if config.full:
        return _run_full(config)
    t_start = time.perf_counter()
    out = Path(config.out)
    out.mkdir(parents=True, exist_ok=True)
    settings = config.eval_settings()
    resolve_policies(list(config.baselines))  # bad names fail before any work
    status(
        f"irs-bench (quick): {len(config.jobs)} policies to train, {len(config.baselines)} "
        f"baselines, {len(settings.speeds)} speeds x {len(settings.maneuvers)} maneuvers x "
        f"{len(settings.conditions)} conditions x {settings.seeds} seeds -> {out}/"
    )
    timings: dict[str, float] = {}
    ctx = mp.get_context("spawn")
    workers = max(1, config.workers)
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
        manager = ctx.Manager()
        queue = manager.Queue()
        t0 = time.perf_counter()
        baseline_future: Future[Any] | None = None
        if workers >= 2:
            status(f"irs-bench: evaluating {len(config.baselines)} baselines in a second process")
            baseline_future = pool.submit(_evaluate_worker, list(config.baselines), settings, queue)
        # Training: in this process (with SB3's progress bar) when one job
        # runs at a time, else in the pool with status lines.
        parallel = workers >= 3 or (workers >= 2 and baseline_future is None)
        training = _train_jobs(config, pool, parallel)
        timings["training_s"] = time.perf_counter() - t0
        # The trained policies are evaluated here while the baselines may
        # still be running in the other process.
        t1 = time.perf_counter()
        learned_specs = [f"{r['label']}={r['run_dir']}" for r in training]
        learned = None
        if learned_specs:
            status(f"irs-bench: evaluating {len(learned_specs)} trained policies")
            learned = evaluate_grid(
                resolve_policies(learned_specs), settings, progress=config.progress
            )
        timings["learned_eval_s"] = time.perf_counter() - t1
        transfer = None
        if config.scale_transfer is not None:
            from train.evaluation.scale_transfer import evaluate_scale_transfer

            t3 = time.perf_counter()
            status("irs-bench: scale transfer of every controller to the full-size twins")
            transfer = evaluate_scale_transfer(
                resolve_policies([*config.baselines, *learned_specs]), config.scale_transfer
            )
            timings["scale_transfer_s"] = time.perf_counter() - t3
        baselines_result = _baselines_result(config, settings, baseline_future, queue)
        timings["baselines_done_s"] = time.perf_counter() - t0
        manager.shutdown()
    result = baselines_result if learned is None else baselines_result.merged(learned)
    return _write_quick(config, result, transfer, training, timings, t_start)


def _train_jobs(config: BenchConfig, pool: ProcessPoolExecutor, parallel: bool) -> list[dict]:
    # Every training job: in the pool when parallel (and more than one), else here.
    training: list[dict[str, Any]] = []
    if parallel and len(config.jobs) > 1:
        futures = {pool.submit(_train_worker, config, job): job for job in config.jobs}
        for future, job in futures.items():
            training.append(future.result())
            status(f"irs-bench: trained {job.label}")
        return training
    for job in config.jobs:
        status(f"irs-bench: training {job.label} ({job.algo}, seed {job.seed})")
        record = _train_job(config, job, progress=config.progress)
        status(
            f"irs-bench: {job.label}: {record['timesteps']} steps"
            + (" (reused)" if record["reused"] else f" in {record['wall_s']:.0f} s")
        )
        training.append(record)
    return training


def _baselines_result(
    config: BenchConfig, settings: Any, future: Future[Any] | None, queue: Any
) -> Any:
    # The baselines' evaluation: the other process's (its progress drained
    # into a bar here), or run here when there is no other process.
    from tqdm.auto import tqdm

    from train.evaluation.grid import evaluate_grid
    from train.evaluation.policies import resolve_policies

    if future is None:
        return evaluate_grid(
            resolve_policies(list(config.baselines)), settings, progress=config.progress
        )
    if not future.done():
        status("irs-bench: waiting for the baseline evaluation")
    bar = tqdm(
        total=len(config.baselines) * settings.n_cells,
        desc="baselines",
        unit="cell",
        disable=not config.progress,
    )
    _drain(queue, bar, future)
    bar.close()
    return future.result()


def _write_quick(
    config: BenchConfig,
    result: Any,
    transfer: Any,
    training: list[dict[str, Any]],
    timings: dict[str, float],
    t_start: float,
) -> Path:
    # The output folder of the quick benchmark: tables, bench.json, report.
    from train.evaluation.results import write_results
    from train.evaluation.scale_transfer import write_scale_transfer
    from train.report.build import build_report

    out = Path(config.out)
    write_results(result, out)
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

    runs = Path(config.out) / "runs"
    learned = sorted(f"{d.name}={d}" for d in runs.iterdir() if d.is_dir() and d.name[0] != ".")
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
        Its ``jobs`` (label, algo, seed, timesteps, residual, group),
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
    for job in config.jobs:
        group = job.group or job.label
        entries.setdefault(
            group, AlgorithmEntry(group, job.algo, residual=job.residual, timesteps=job.timesteps)
        )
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
    )
