"""What ``irs-bench`` runs: ``BenchConfig``, its training jobs and the two presets.

:func:`quick_config` is the quick benchmark: PPO and PPO as a residual on the
paper's DAC (100k steps each) and PPO with an asymmetric critic (1M steps on
its big batch: the adaptive contender), 3 training seeds each (a short budget:
its learning curves have not flattened), against every scripted controller the suite
ships, on the three plant conditions (``nominal``, ``as_built``,
``as_built_ood``: :mod:`train.evaluation.protocol`) with 20 test cars per
as-built condition; :func:`full_config` the same protocol with every
algorithm, 5 training seeds, the full grid and the budget where learning
competes: PPO, its residuals and PPO with an asymmetric critic on the big-batch file
(``train/hyperparams/ppo_big_batch.yml``: 256 native envs, minibatches of
4096, 10M steps, 2 torch threads), residuals on both the paper's DAC and
``robust_dac``, the teacher-student contender (a teacher on
``ppo_teacher.yml``, then its student distilled from it, per seed; the student
alone evaluated), an evaluation every :data:`FULL_EVAL_EVERY` steps for the
learning curves. :mod:`train.bench.run` runs them.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from irs_gym.validation import ParameterError, check_positive_int
from train.evaluation.protocol import CONDITIONS, MANEUVERS, TRAINING_SEED_LIMIT

if TYPE_CHECKING:
    from train.evaluation.scale_transfer import ScaleTransferSettings

__all__ = [
    "ASYMMETRIC_FILE",
    "BIG_BATCH_FILE",
    "FULL_EVAL_EVERY",
    "FULL_TRAIN_SEEDS",
    "QUICK_TIMESTEPS",
    "QUICK_TRAIN_SEEDS",
    "TEACHER_FILE",
    "TRAIN_ENV_KWARGS",
    "BenchConfig",
    "TrainJob",
    "every_baseline",
    "full_config",
    "learned_jobs",
    "quick_config",
    "quick_jobs",
    "quick_scale_transfer",
]

TRAIN_ENV_KWARGS: dict[str, Any] = {"speed": (2.0, 4.5), **CONDITIONS["as_built"].env_kwargs()}
"""Training env options on top of the hyperparameter file's: the training speed range and the
``as_built`` distribution (a new car per episode, the sensor arm, the noise); nothing of
``as_built_ood``."""

QUICK_TIMESTEPS = 100_000
"""Budget of each quick-benchmark training run [env steps]."""

QUICK_ASYMMETRIC_TIMESTEPS = 1_000_000
"""Budget of each quick-benchmark asymmetric-critic PPO run [env steps]: its big batch
(:data:`ASYMMETRIC_FILE`) trains many times faster per env step than ``ppo.yml``
(``benchmarks/train_throughput.py``), so it gets ten times the steps of the others."""

QUICK_TRAIN_SEEDS = 3
"""Training seeds per learned policy in the quick benchmark."""

FULL_TRAIN_SEEDS = 5
"""Training seeds per learned policy in the full benchmark."""

BIG_BATCH_FILE = "ppo_big_batch.yml"
"""The full benchmark's PPO file in ``train/hyperparams`` (10M steps, 256 envs, batch 4096)."""

ASYMMETRIC_FILE = "ppo_asymmetric.yml"
"""The big-batch PPO with an asymmetric critic (its value network sees the true car)."""

TEACHER_FILE = "ppo_teacher.yml"
"""The teacher of the teacher-student contender (its policy and value see the true car)."""

BIG_BATCH_THREADS = 2
"""Torch threads of a big-batch PPO run (faster than 1 on an idle 2-core machine)."""

FULL_EVAL_EVERY = 100_000
"""Env steps between a full-benchmark run's evaluations (100 points on a 10M-step curve)."""

RESIDUAL_BASES = {"ppo_residual": "dac", "ppo_residual_robust": "robust_dac"}
"""Residual contender -> its base controller (the paper's DAC; the best classical one)."""


def every_baseline() -> tuple[str, ...]:
    """Return every scripted controller the suite ships, the ``dac_oracle`` bound included."""
    import baselines

    return tuple(baselines.list_policies())


def learned_jobs(
    algos: Sequence[str] = ("ppo",),
    seeds: int = QUICK_TRAIN_SEEDS,
    timesteps: int | None = QUICK_TIMESTEPS,
    residual: bool = True,
    residual_bases: Sequence[str] = ("ppo_residual",),
    big_batch: bool = False,
    asymmetric: bool = False,
    teacher_student: bool = False,
    asymmetric_timesteps: int | None = None,
) -> tuple[TrainJob, ...]:
    """Return the training jobs: each algorithm, and PPO as a residual on the DAC, per seed.

    Parameters
    ----------
    algos : sequence of str, optional
        Algorithms.
    seeds : int, optional
        Training seeds ``0 .. seeds - 1`` (below
        :data:`~train.evaluation.protocol.TRAINING_SEED_LIMIT`).
    timesteps : int or None, optional
        Budget per run (None: each hyperparameter file's).
    residual : bool, optional
        Also the residual contenders of ``residual_bases``.
    residual_bases : sequence of str, optional
        Residual contenders, keys of :data:`RESIDUAL_BASES` (default ``ppo_residual``:
        PPO as a residual on the paper's DAC; ``ppo_residual_robust`` on ``robust_dac``).
    big_batch : bool, optional
        PPO and its residuals on :data:`BIG_BATCH_FILE` with :data:`BIG_BATCH_THREADS`
        torch threads (default the shipped ``ppo.yml``, 1 thread).
    asymmetric : bool, optional
        Also ``ppo_asymmetric``: the big-batch PPO with an asymmetric critic
        (:data:`ASYMMETRIC_FILE`: the value network sees the true car, the policy does not).
    teacher_student : bool, optional
        Also the teacher-student contender (RMA, :mod:`train.training.distill`):
        per seed a teacher ``ppo_teacher_s<seed>`` on :data:`TEACHER_FILE`
        (:data:`BIG_BATCH_THREADS` threads; trained, never evaluated: it needs
        the true car), then ``ppo_student_s<seed>`` distilled from it (its
        budget ``timesteps``, None: the distillation's default), evaluated.
    asymmetric_timesteps : int or None, optional
        Budget of the asymmetric-critic runs (default ``timesteps``).

    Returns
    -------
    tuple of TrainJob
        Labels ``<group>_s<seed>``.
    """
    check_positive_int(seeds, "train_seeds")
    if seeds > TRAINING_SEED_LIMIT:
        raise ParameterError(f"train_seeds must be at most {TRAINING_SEED_LIMIT}, got {seeds}")
    unknown = sorted(set(residual_bases) - set(RESIDUAL_BASES))
    if unknown:
        raise ParameterError(
            f"unknown residual contenders {unknown}; known: {list(RESIDUAL_BASES)}"
        )
    big, threads = (_shipped(BIG_BATCH_FILE), BIG_BATCH_THREADS) if big_batch else (None, 1)

    def job(
        label: str,
        algo: str,
        seed: int,
        base: str | None = None,
        file: str | None = big,
        budget: int | None = timesteps,
    ) -> TrainJob:
        ppo = algo == "ppo"
        return TrainJob(
            f"{label}_s{seed}", algo, seed, budget, base, group=label,
            hyperparams_file=file if ppo else None, threads=threads if ppo else 1,
        )  # fmt: skip

    jobs = [job(a, a, s) for a in algos for s in range(seeds)]
    if residual:
        jobs += [job(g, "ppo", s, RESIDUAL_BASES[g]) for g in residual_bases for s in range(seeds)]
    if asymmetric:
        file = _shipped(ASYMMETRIC_FILE)
        budget = timesteps if asymmetric_timesteps is None else asymmetric_timesteps
        jobs += [job("ppo_asymmetric", "ppo", s, file=file, budget=budget) for s in range(seeds)]
    if teacher_student:
        file = _shipped(TEACHER_FILE)
        for s in range(seeds):
            teacher = job("ppo_teacher", "ppo", s, file=file)
            jobs.append(dataclasses.replace(teacher, threads=BIG_BATCH_THREADS, evaluate=False))
        jobs += [
            TrainJob(f"ppo_student_s{s}", "distill", s, timesteps, group="ppo_student",
                     teacher=f"ppo_teacher_s{s}")
            for s in range(seeds)
        ]  # fmt: skip
    return tuple(jobs)


def quick_jobs(
    algos: Sequence[str] = ("ppo",),
    seeds: int = QUICK_TRAIN_SEEDS,
    timesteps: int | None = None,
    residual: bool = True,
) -> tuple[TrainJob, ...]:
    """Return the quick benchmark's training jobs: short-budget runs and one adaptive contender.

    Parameters
    ----------
    algos : sequence of str, optional
        Algorithms.
    seeds : int, optional
        Training seeds per learned policy.
    timesteps : int or None, optional
        Budget of every run (default :data:`QUICK_TIMESTEPS`, and
        :data:`QUICK_ASYMMETRIC_TIMESTEPS` for the asymmetric-critic PPO).
    residual : bool, optional
        Also PPO as a residual on the DAC.

    Returns
    -------
    tuple of TrainJob
        :func:`learned_jobs`, with ``ppo_asymmetric`` (the policy sees what a
        deployed controller sees, its value network the true car) when PPO is
        among ``algos``.
    """
    return learned_jobs(
        algos,
        seeds,
        QUICK_TIMESTEPS if timesteps is None else timesteps,
        residual,
        asymmetric="ppo" in algos,
        asymmetric_timesteps=QUICK_ASYMMETRIC_TIMESTEPS if timesteps is None else timesteps,
    )


def _shipped(name: str) -> str:
    # A hyperparameter file of train/hyperparams, as the path a run records.
    from train.training.hyperparams import HYPERPARAMS_DIR

    return str(HYPERPARAMS_DIR / name)


def quick_scale_transfer() -> ScaleTransferSettings:
    """Return the quick benchmark's scale transfer: a 5 s ``sine`` at 3.0 m/s, one seed."""
    from train.evaluation.scale_transfer import ScaleTransferSettings

    return ScaleTransferSettings(episode_length=5.0, study_duration=20.0)


@dataclass(frozen=True)
class TrainJob:
    """One policy the benchmark trains.

    Parameters
    ----------
    label : str
        Name in the results (and the run folder's name under ``runs/``).
    algo : str
        Algorithm.
    seed : int
        Training seed.
    timesteps : int or None
        Budget (None: the hyperparameter file's).
    residual : str or None
        Base controller of a residual policy.
    group : str
        Name the report aggregates the label under (the algorithm).
    hyperparams_file : str or None
        Hyperparameter file instead of the shipped ``<algo>.yml``.
    threads : int
        Torch threads of the run (the full benchmark; the quick one trains on 1).
    teacher : str or None
        ``algo="distill"``: the label of the job whose run is the teacher.
    evaluate : bool
        Evaluate the run (False: trained only, e.g. a teacher).
    """

    label: str
    algo: str
    seed: int
    timesteps: int | None
    residual: str | None = None
    group: str = ""
    hyperparams_file: str | None = None
    threads: int = 1
    teacher: str | None = None
    evaluate: bool = True

    def __post_init__(self) -> None:
        check_positive_int(self.threads, "threads")
        if (self.algo == "distill") != (self.teacher is not None):
            raise ParameterError(
                f"job {self.label}: algo distill and teacher go together, got algo "
                f"{self.algo!r} and teacher {self.teacher!r}"
            )


@dataclass(frozen=True)
class BenchConfig:
    """What ``irs-bench`` runs.

    Parameters
    ----------
    out : str
        Output folder.
    jobs : tuple of TrainJob
        Policies to train.
    baselines : tuple of str
        Scripted controllers (default every one the suite ships).
    env_id : str
        Training env.
    train_env_kwargs : dict
        Training env options (on top of the hyperparameter file's).
    speeds, maneuvers, conditions : tuple
        Evaluation grid (a condition with its own speeds runs at those).
    seeds : int
        Test cars per cell of an as-built condition.
    frequency_speeds : tuple of float
        Speeds of the frequency score.
    frequency_conditions : tuple of str
        Conditions of the frequency score.
    adaptation : bool
        Also the adaptive DAC's identification study (30 s episodes on the
        ``as_built`` test cars: NRMSE after its window, parameter error over time).
    scale_transfer : ScaleTransferSettings or None
        The scale transfer of every controller to the full-size twins
        (:mod:`train.evaluation.scale_transfer`); None skips it.
    eval_freq : int
        Env steps between a training run's evaluations (its learning curve's points).
    workers : int
        Processes (2: the baselines are evaluated while the policy trains); a
        training cell takes as many as its ``threads``.
    retrain : bool
        Train anew even if the output folder holds the runs.
    progress : bool
        Progress bars.
    full : bool
        The multi-seed benchmark: its cells run on :mod:`train.sweep.run` (Ray
        when installed, else in-process).
    backend : str
        Sweep backend of ``--full``: ``"auto"``, ``"ray"``, ``"local"`` or ``"pool"``
        (the quick benchmark runs on the pool of ``workers`` processes).
    address : str or None
        Ray cluster address of ``--full`` (``"auto"``, ``"host:port"``,
        ``"ray://host:port"``); None starts a local Ray.
    command : str
        The command line, for the report.
    """

    out: str = "irs_bench_output"
    jobs: tuple[TrainJob, ...] = field(default_factory=quick_jobs)
    baselines: tuple[str, ...] = field(default_factory=every_baseline)
    env_id: str = "IRS/YawTracking-v1"
    train_env_kwargs: dict[str, Any] = field(default_factory=lambda: dict(TRAIN_ENV_KWARGS))
    speeds: tuple[float, ...] = (2.0, 2.5, 3.0, 3.5, 4.0, 4.5)
    maneuvers: tuple[str, ...] = ("sine", "lane_change")
    conditions: tuple[str, ...] = tuple(CONDITIONS)
    seeds: int = 20
    frequency_speeds: tuple[float, ...] = (3.0, 3.5)
    frequency_conditions: tuple[str, ...] = ("nominal",)
    adaptation: bool = True
    scale_transfer: ScaleTransferSettings | None = field(default_factory=quick_scale_transfer)
    eval_freq: int = 20_000
    workers: int = 2
    retrain: bool = False
    progress: bool = True
    full: bool = False
    backend: str = "auto"
    address: str | None = None
    command: str = "irs-bench"

    def __post_init__(self) -> None:
        check_positive_int(self.workers, "jobs")
        freq = self.eval_freq
        if isinstance(freq, bool) or not isinstance(freq, int) or freq < 0:
            raise ParameterError(f"eval_freq must be an int >= 0 [env steps], got {freq!r}")
        labels = [j.label for j in self.jobs]
        if len(set(labels)) != len(labels):
            raise ParameterError(f"training labels must be unique, got {labels}")
        for job in self.jobs:
            if job.teacher is not None and job.teacher not in labels:
                raise ParameterError(
                    f"the teacher {job.teacher!r} of {job.label} is not one of the jobs {labels}"
                )
            if not 0 <= job.seed < TRAINING_SEED_LIMIT:
                raise ParameterError(
                    f"training seed of {job.label} must be in [0, {TRAINING_SEED_LIMIT}) "
                    f"(the evaluation cars' seeds lie above), got {job.seed}"
                )

    def eval_settings(self) -> Any:
        """Return the evaluation grid as :class:`train.evaluation.grid.EvalSettings`."""
        from train.evaluation.grid import EvalSettings

        return EvalSettings(
            speeds=self.speeds,
            maneuvers=self.maneuvers,
            conditions=self.conditions,
            seeds=self.seeds,
            frequency_speeds=self.frequency_speeds,
            frequency_conditions=self.frequency_conditions,
        )


def quick_config(**changes: Any) -> BenchConfig:
    """Return the quick benchmark's configuration, with ``changes`` applied."""
    return dataclasses.replace(BenchConfig(), **changes)


def full_config(
    algos: Sequence[str] | None = None,
    train_seeds: int = FULL_TRAIN_SEEDS,
    timesteps: int | None = None,
    residual: bool = True,
    asymmetric: bool = True,
    teacher_student: bool = True,
    **changes: Any,
) -> BenchConfig:
    """Return the multi-seed benchmark's configuration: every contender to its plateau.

    PPO, the residuals, the asymmetric-critic PPO (``ppo_asymmetric``,
    :data:`ASYMMETRIC_FILE`) and the teacher of the teacher-student contender
    (:data:`TEACHER_FILE`; its student ``ppo_student`` is distilled from it once
    it has trained, and evaluated alone) train on the big-batch settings (10M steps: the
    big-batch PPO's evaluation return still rose at 8M on one seed; each
    seed's learning curve in the report shows whether it flattened; the
    shipped ``ppo.yml`` plateaus within its budget already), the other algorithms on their own
    files; residuals on the paper's DAC and on ``robust_dac``; an
    evaluation every :data:`FULL_EVAL_EVERY` steps draws each seed's
    learning curve. Finished cells are reused (the sweep's store), so an
    interrupted run resumes where it stopped.

    Parameters
    ----------
    algos : sequence of str, optional
        Algorithms (default every one available).
    train_seeds : int, optional
        Training seeds per algorithm.
    timesteps : int, optional
        Budget per run (default each hyperparameter file's).
    residual : bool, optional
        Also train PPO as a residual on the DAC (``ppo_residual``) and on
        ``robust_dac`` (``ppo_residual_robust``).
    asymmetric : bool, optional
        Also train PPO with an asymmetric critic (``ppo_asymmetric``) when PPO is
        among ``algos``.
    teacher_student : bool, optional
        Also the teacher-student contender when PPO is among ``algos``: per
        seed a teacher on :data:`TEACHER_FILE`, then the student distilled
        from it (``ppo_student``, the one evaluated).
    **changes
        Other :class:`BenchConfig` fields.

    Returns
    -------
    BenchConfig
        The configuration.
    """
    from train.evaluation.grid import EvalSettings
    from train.evaluation.scale_transfer import ScaleTransferSettings
    from train.training.algos import ALGOS

    every = ("ppo", "sac", "td3", "a2c", "recurrentppo")
    algos = list(algos) if algos else [a for a in every if a in ALGOS]
    grid = EvalSettings()
    defaults = {
        "jobs": learned_jobs(
            algos,
            train_seeds,
            timesteps,
            residual,
            tuple(RESIDUAL_BASES),
            big_batch=True,
            asymmetric=asymmetric and "ppo" in algos,
            teacher_student=teacher_student and "ppo" in algos,
        ),
        "eval_freq": FULL_EVAL_EVERY,
        "speeds": grid.speeds,
        "maneuvers": tuple(MANEUVERS),
        "frequency_conditions": ("nominal", "as_built"),
        "full": True,
        "out": "irs_bench_output/full",
        "scale_transfer": ScaleTransferSettings(
            maneuvers=("sine", "step", "chirp", "sine_large"),
            conditions=("nominal", "as_built"),
            seeds=5,
        ),
    }
    return BenchConfig(**{**defaults, **changes})
