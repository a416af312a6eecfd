r"""Teacher-student distillation (RMA, Kumar et al., RSS 2021): a student that identifies its car.

The teacher is a PPO run trained with the env's ``privileged`` option (its
observation is a ``Dict`` of the usual observation and the episode's true car
as factors of the nominal, ``train/hyperparams/ppo_teacher.yml``): it knows
the car it drives. The student sees only what a deployed controller sees, the
usual observation with a history long enough to identify the car
(:data:`DEFAULT_HISTORY` control periods: 0.64 s at the 10 ms period, through
an MLP), and is trained on-policy by DAgger (Ross et al., AISTATS 2011):

1. roll out the student (the first iteration: the teacher) on the training
   distribution for ``n_envs x rollout_steps`` env steps;
2. label every visited observation with the teacher's deterministic action on
   the same step's privileged observation (one env gives both: the
   ``"observation"`` entry of the privileged env is the student's observation,
   the teacher's is its prefix of history :func:`history_prefix_index`);
3. add the pairs to the dataset (the newest ``dataset_size``), regress the
   student's action mean on the teacher's action (mean squared error), repeat.

The student is saved as a standard PPO run folder (``model.zip``: an SB3
``MlpPolicy`` on the student's observation; ``vecnormalize.pkl``: the
observation statistics of its rollouts; ``config.yaml``: its env options
without ``privileged``, the teacher, and the on-policy action error per
iteration, also in ``distill.csv``), so that ``irs-eval`` and the benchmark
load it like any run (:func:`train.evaluation.learned.load_run`). Only the
student is evaluated; the teacher needs the true car.

Command line (``python -m train.training.distill``)::

    irs-train --hyperparams-file train/hyperparams/ppo_teacher.yml --speed 2.0 4.5 \\
        --as-built --threads 2 --out runs/teacher
    python -m train.training.distill --teacher runs/teacher --out runs/student \\
        --timesteps 2000000
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import datetime as _dt
import os
import socket
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from irs_gym.observation import ObservationLayout
from irs_gym.validation import ParameterError, check_positive, check_positive_int
from train.common.files import write_json
from train.common.versions import versions
from train.evaluation.protocol import TRAINING_SEED_LIMIT
from train.training.env_options import env_kwargs_from_mapping
from train.training.envs import check_env_id, make_env, make_native_vector_env
from train.training.loading import load_model, load_normalizer
from train.training.policy_files import write_safe_files
from train.training.runs import (
    CONFIG_FILE,
    MODEL_FILE,
    VECNORMALIZE_FILE,
    VERSIONS_FILE,
    is_run_dir,
    read_run_config,
    write_run_config,
)

__all__ = [
    "DEFAULT_HISTORY",
    "DistillConfig",
    "Teacher",
    "distill",
    "history_prefix_index",
    "load_teacher",
    "main",
]

DEFAULT_HISTORY = 64
"""Student's observation history [control periods]: 0.64 s at the 10 ms period."""

PROGRESS_FILE = "distill.csv"
"""Per-iteration record of a distillation (steps, on-policy action error, loss)."""


@dataclass(frozen=True)
class DistillConfig:
    """A distillation run.

    Parameters
    ----------
    teacher : str
        The teacher's run folder (trained with ``privileged=True``).
    out : str
        The student's run folder (must not hold a run).
    timesteps : int
        Student rollout budget [env steps], all iterations together.
    history : int
        Student's observation history [control periods] (at least the teacher's).
    n_envs : int
        Native envs of the rollouts.
    rollout_steps : int
        Steps per env per DAgger iteration.
    epochs : int
        Passes over the dataset per iteration.
    batch_size : int
        Regression minibatch [samples].
    dataset_size : int
        Pairs kept (the newest) [samples]: about 0.4 GB of float32 at history 64.
    learning_rate : float
        Adam step size of the regression.
    net_arch : tuple of int
        Hidden layers of the student's policy network.
    seed : int
        Seed of the envs and the student's initialization (below the test cars' seeds).
    torch_threads : int
        ``torch.set_num_threads``.
    """

    teacher: str
    out: str
    timesteps: int = 2_000_000
    history: int = DEFAULT_HISTORY
    n_envs: int = 64
    rollout_steps: int = 250
    epochs: int = 4
    batch_size: int = 4096
    dataset_size: int = 500_000
    learning_rate: float = 1e-3
    net_arch: tuple[int, ...] = (256, 256)
    seed: int = 0
    torch_threads: int = 1

    def __post_init__(self) -> None:
        for name in (
            "timesteps", "history", "n_envs", "rollout_steps", "epochs", "batch_size",
            "dataset_size", "torch_threads",
        ):  # fmt: skip
            check_positive_int(getattr(self, name), name)
        check_positive(self.learning_rate, "learning_rate")
        if not self.net_arch or any(
            isinstance(n, bool) or not isinstance(n, int) or n < 1 for n in self.net_arch
        ):
            raise ParameterError(f"net_arch must be ints >= 1, got {self.net_arch!r}")
        seed = self.seed
        is_int = isinstance(seed, int) and not isinstance(seed, bool)
        if not is_int or not 0 <= seed < TRAINING_SEED_LIMIT:
            raise ParameterError(
                f"seed must be an int in [0, {TRAINING_SEED_LIMIT}) (the evaluation cars use the "
                f"seeds above), got {seed!r}"
            )


@dataclass(frozen=True)
class Teacher:
    """A loaded teacher run.

    Attributes
    ----------
    model : Any
        Its SB3 model (a ``MultiInputPolicy`` on the privileged ``Dict``).
    normalizer : Any or None
        Its frozen ``VecNormalize`` statistics.
    env_id : str
        Its env.
    env_kwargs : dict
        Its training env options (``privileged`` among them).
    layout : ObservationLayout
        Layout of its ``"observation"`` entry.
    """

    model: Any
    normalizer: Any
    env_id: str
    env_kwargs: dict[str, Any]
    layout: ObservationLayout

    def act(self, observation: NDArray, privileged: NDArray) -> NDArray[np.float32]:
        """Deterministic actions of a batch (raw observations, normalized here) [-1, 1]."""
        obs = {"observation": observation, "privileged": privileged}
        if self.normalizer is not None:
            obs = self.normalizer.normalize_obs(obs)
        action, _ = self.model.predict(obs, deterministic=True)
        return np.asarray(action, dtype=np.float32)


def load_teacher(run_dir: str | Path, device: str = "cpu") -> Teacher:
    """Load a teacher run folder (trained with ``privileged=True``).

    Parameters
    ----------
    run_dir : str or Path
        The run folder.
    device : str, optional
        Torch device.

    Returns
    -------
    Teacher
        The teacher.

    Raises
    ------
    ParameterError
        If it is not a run folder, or was not trained with the privileged entry.
    """
    from train.training.algos import algo_class

    run_dir = Path(run_dir)
    record = read_run_config(run_dir)
    env_id = str(record.get("env_id"))
    check_env_id(env_id)
    env_kwargs = env_kwargs_from_mapping(record.get("env_kwargs"))
    if not env_kwargs.get("privileged"):
        raise ParameterError(
            f"teacher {str(run_dir)!r} was not trained with privileged=True (its policy must "
            "see the true car): train it with train/hyperparams/ppo_teacher.yml"
        )
    model = load_model(algo_class(str(record["irs_train"].get("algo"))), run_dir / MODEL_FILE)
    normalizer = None
    if record.get("normalize") is not None:
        normalizer = load_normalizer(run_dir / VECNORMALIZE_FILE)
    probe = make_env(env_id, {**env_kwargs, "privileged": False})
    layout = probe.unwrapped.observation_layout
    probe.close()
    return Teacher(model, normalizer, env_id, env_kwargs, layout)


def history_prefix_index(source: ObservationLayout, target: ObservationLayout) -> NDArray[np.intp]:
    """Return the indices into a ``source`` observation that give a shorter-history ``target``.

    History entries are newest first, so a shorter history is the prefix of a
    longer one; other entries must have the same length.

    Parameters
    ----------
    source : ObservationLayout
        The longer-history layout (the student's).
    target : ObservationLayout
        The layout to produce (the teacher's).

    Returns
    -------
    ndarray of int
        ``obs_source[..., index]`` is laid out as ``target``.

    Raises
    ------
    ParameterError
        If ``target`` has an entry ``source`` lacks or holds fewer values of.
    """
    parts = []
    for name in target.names:
        need = target.lengths[name]
        if name not in source.slices or source.lengths[name] < need:
            raise ParameterError(
                f"the teacher reads observation entry {name!r} of length {need}, the student's "
                f"env has {source.lengths.get(name, 0)}: give the student at least the "
                "teacher's history"
            )
        start = source.slices[name].start
        parts.append(np.arange(start, start + need))
    return np.concatenate(parts) if parts else np.zeros(0, np.intp)


def _student_kwargs(teacher: Teacher, history: int) -> dict[str, Any]:
    if history < int(teacher.env_kwargs.get("history", 0)):
        raise ParameterError(
            f"history must be at least the teacher's ({teacher.env_kwargs.get('history')}), "
            f"got {history}"
        )
    kwargs = {k: v for k, v in teacher.env_kwargs.items() if k != "privileged"}
    kwargs["history"] = history
    return kwargs


def _make_student(env_id: str, env_kwargs: dict[str, Any], config: DistillConfig) -> Any:
    # An SB3 PPO model on the student's observation (its value head is unused)
    # and the VecNormalize that holds the student's observation statistics.
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    from train.training.vec_env import make_vec_env

    venv = make_vec_env(env_id, 1, "native", env_kwargs, seed=config.seed)
    normalizer = VecNormalize(venv, training=True, norm_obs=True, norm_reward=False)
    arch = list(config.net_arch)
    student = PPO(
        "MlpPolicy",
        normalizer,
        seed=config.seed,
        device="cpu",
        policy_kwargs={
            "log_std_init": -2.0,
            "activation_fn": torch.nn.Tanh,
            "net_arch": {"pi": arch, "vf": [64, 64]},
        },
    )
    return student, normalizer


def _student_actions(student: Any, obs: NDArray) -> NDArray[np.float32]:
    action, _ = student.predict(obs, deterministic=True)
    return np.asarray(action, dtype=np.float32)


def _regress(
    student: Any,
    optimizer: Any,
    inputs: NDArray[np.float32],
    targets: NDArray[np.float32],
    config: DistillConfig,
    rng: np.random.Generator,
) -> float:
    # Minibatch MSE of the student's action mean on the teacher's action; mean loss.
    import torch

    policy = student.policy
    x_all = torch.as_tensor(inputs)
    y_all = torch.as_tensor(targets)
    losses = []
    n = len(inputs)
    for _ in range(config.epochs):
        order = rng.permutation(n)
        for start in range(0, n, config.batch_size):
            idx = torch.as_tensor(order[start : start + config.batch_size])
            mean = policy.get_distribution(x_all[idx]).distribution.mean
            loss = torch.mean((mean - y_all[idx]) ** 2)
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
            losses.append(float(loss.detach()))
    return float(np.mean(losses)) if losses else float("nan")


def distill(config: DistillConfig) -> Path:
    """Distill a teacher into a student with memory by DAgger; write the student's run folder.

    Parameters
    ----------
    config : DistillConfig
        The run.

    Returns
    -------
    Path
        The student's run folder (loadable by :func:`train.evaluation.learned.load_run`).

    Raises
    ------
    ParameterError
        If the teacher is not a privileged run, or ``out`` already holds a run.
    """
    import torch

    out = Path(config.out)
    if is_run_dir(out) or (out / CONFIG_FILE).exists():
        raise ParameterError(f"{str(out)!r} already holds a run: choose another --out")
    torch.set_num_threads(config.torch_threads)
    teacher = load_teacher(config.teacher)
    env_id = teacher.env_id
    student_kwargs = _student_kwargs(teacher, config.history)
    probe = make_env(env_id, student_kwargs)
    student_layout = probe.unwrapped.observation_layout
    probe.close()
    teacher_index = history_prefix_index(student_layout, teacher.layout)
    student, normalizer = _make_student(env_id, student_kwargs, config)
    params = [
        *student.policy.mlp_extractor.policy_net.parameters(),
        *student.policy.action_net.parameters(),
    ]
    optimizer = torch.optim.Adam(params, lr=config.learning_rate)
    initial_error = on_policy_action_error(
        student, normalizer, teacher, teacher_index, env_id, student_kwargs, config
    )
    rng = np.random.default_rng(config.seed)
    envs = make_native_vector_env(
        env_id, config.n_envs, {**student_kwargs, "privileged": True}, same_step=True
    )
    obs, _ = envs.reset(seed=[config.seed + i for i in range(config.n_envs)])
    inputs: list[NDArray[np.float32]] = []
    targets: list[NDArray[np.float32]] = []
    history: list[dict[str, Any]] = []
    started = _dt.datetime.now()
    t0 = time.perf_counter()
    steps = 0
    iteration = 0
    while steps < config.timesteps:
        raw, labels, errors = [], [], []
        for _ in range(config.rollout_steps):
            seen = np.asarray(obs["observation"], dtype=np.float32)
            label = teacher.act(seen[:, teacher_index], np.asarray(obs["privileged"]))
            normalizer.obs_rms.update(seen)
            if iteration == 0:  # DAgger's first iteration follows the expert
                action = label
            else:
                action = _student_actions(student, normalizer.normalize_obs(seen))
                errors.append(action - label)
            raw.append(seen)
            labels.append(label)
            obs, *_ = envs.step(action)
        steps += config.rollout_steps * config.n_envs
        inputs.append(np.concatenate(raw))
        targets.append(np.concatenate(labels))
        while sum(len(x) for x in inputs) - len(inputs[0]) >= config.dataset_size:
            inputs.pop(0)
            targets.pop(0)
        data_in = np.concatenate(inputs)[-config.dataset_size :]
        data_out = np.concatenate(targets)[-config.dataset_size :]
        x = normalizer.normalize_obs(data_in).astype(np.float32)
        loss = _regress(student, optimizer, x, data_out, config, rng)
        error = float(np.sqrt(np.mean(np.square(errors)))) if errors else float("nan")
        history.append(
            {"iteration": iteration, "timesteps": steps, "action_rmse": error, "loss": loss}
        )
        iteration += 1
    envs.close()
    final_error = on_policy_action_error(
        student, normalizer, teacher, teacher_index, env_id, student_kwargs, config
    )
    wall = time.perf_counter() - t0
    errors = (initial_error, final_error)
    _write_run(out, config, teacher, student, normalizer, student_kwargs, history, errors,
               steps, wall, started)  # fmt: skip
    return out


def on_policy_action_error(
    student: Any,
    normalizer: Any,
    teacher: Teacher,
    teacher_index: NDArray[np.intp],
    env_id: str,
    student_kwargs: dict[str, Any],
    config: DistillConfig,
    steps: int = 200,
) -> float:
    """RMS of student minus teacher action on the student's own rollouts (fresh seeds) [-].

    Parameters
    ----------
    student : PPO
        The student model.
    normalizer : VecNormalize
        Its observation statistics.
    teacher : Teacher
        The teacher.
    teacher_index : ndarray of int
        The teacher's observation within the student's.
    env_id : str
        The env.
    student_kwargs : dict
        The student's env options.
    config : DistillConfig
        The run (its ``n_envs`` and ``seed``).
    steps : int, optional
        Steps per env.

    Returns
    -------
    float
        The RMS action difference [-] (normalized command).
    """
    envs = make_native_vector_env(
        env_id, config.n_envs, {**student_kwargs, "privileged": True}, same_step=True
    )
    # Seeds apart from the training rollouts' (still training seeds, not test cars).
    base = config.seed + TRAINING_SEED_LIMIT // 2
    obs, _ = envs.reset(seed=[base + i for i in range(config.n_envs)])
    squared = []
    for _ in range(steps):
        seen = np.asarray(obs["observation"], dtype=np.float32)
        label = teacher.act(seen[:, teacher_index], np.asarray(obs["privileged"]))
        action = _student_actions(student, normalizer.normalize_obs(seen))
        squared.append(np.square(action - label))
        obs, *_ = envs.step(action)
    envs.close()
    return float(np.sqrt(np.mean(squared)))


def _write_run(
    out: Path,
    config: DistillConfig,
    teacher: Teacher,
    student: Any,
    normalizer: Any,
    student_kwargs: dict[str, Any],
    history: list[dict[str, Any]],
    errors: tuple[float, float],
    steps: int,
    wall: float,
    started: _dt.datetime,
) -> None:
    # A run folder as irs-train writes one, for a PPO MlpPolicy on the student's env.
    from train.training.config import TrainConfig

    out.mkdir(parents=True, exist_ok=True)
    normalizer.training = False
    student.save(str(out / MODEL_FILE))
    normalizer.save(str(out / VECNORMALIZE_FILE))
    write_safe_files(student, normalizer, out)  # what evaluation loads with no unpickling
    with (out / PROGRESS_FILE).open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(history[0]))
        writer.writeheader()
        writer.writerows(history)
    train_config = TrainConfig(
        algo="ppo",
        env_id=teacher.env_id,
        timesteps=steps,
        seed=config.seed,
        n_envs=config.n_envs,
        env_kwargs=student_kwargs,
        eval_maneuver=None,
        eval_freq=0,
        checkpoint_freq=0,
        out=str(out),
        torch_threads=config.torch_threads,
        progress_bar=False,
        tensorboard=False,
    )
    record = {
        "irs_train": train_config.to_dict(),
        "resolved": {
            "timesteps": steps,
            "n_envs": config.n_envs,
            "run_dir": str(out),
            "num_timesteps": steps,
        },
        "hyperparams": {"policy": "MlpPolicy", "n_envs": config.n_envs, "normalize": True},
        "env_id": teacher.env_id,
        "env_kwargs": student_kwargs,
        "normalize": {"norm_obs": True, "norm_reward": False},
        "distill": {
            **dataclasses.asdict(config),
            "teacher": str(Path(config.teacher).resolve()),
            "teacher_env_kwargs": teacher.env_kwargs,
            "method": "DAgger (the student's rollouts labelled with the teacher's "
            "deterministic action; first iteration the teacher's)",
            "action_rmse_per_iteration": [h["action_rmse"] for h in history],
            "initial_action_rmse": errors[0],
            "final_action_rmse": errors[1],
        },
        "sessions": [
            {
                "session": 0,
                "status": "finished",
                "pid": os.getpid(),
                "host": socket.gethostname(),
                "started": started.isoformat(timespec="seconds"),
                "seed": config.seed,
                "start_timesteps": 0,
                "end_timesteps": steps,
                "wall_s": round(wall, 2),
            }
        ],
    }
    write_run_config(out, record)
    write_json(out / VERSIONS_FILE, versions())


def build_parser() -> argparse.ArgumentParser:
    """Build the parser of ``python -m train.training.distill``."""
    d = DistillConfig("", "")
    p = argparse.ArgumentParser(
        prog="python -m train.training.distill",
        description="Distill a privileged teacher run into a student with observation history "
        "(DAgger); the student is a standard run folder for irs-eval.",
    )
    p.add_argument("--teacher", required=True, help="teacher run folder (privileged=True)")
    p.add_argument("--out", required=True, help="student run folder")
    p.add_argument("--timesteps", type=int, default=d.timesteps, help="student rollout steps")
    p.add_argument("--history", type=int, default=d.history, help="student history [periods]")
    p.add_argument("--n-envs", type=int, default=d.n_envs, help="native envs of the rollouts")
    p.add_argument("--rollout-steps", type=int, default=d.rollout_steps, help="steps per env")
    p.add_argument("--epochs", type=int, default=d.epochs, help="regression passes per iteration")
    p.add_argument("--seed", type=int, default=d.seed, help="seed (default 0)")
    p.add_argument("--threads", type=int, default=d.torch_threads, help="torch threads")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line on ``argv``; return the exit status (2 for bad arguments)."""
    args = build_parser().parse_args(argv)
    try:
        config = DistillConfig(
            teacher=args.teacher,
            out=args.out,
            timesteps=args.timesteps,
            history=args.history,
            n_envs=args.n_envs,
            rollout_steps=args.rollout_steps,
            epochs=args.epochs,
            seed=args.seed,
            torch_threads=args.threads,
        )
        out = distill(config)
    except ParameterError as exc:
        print(f"distill: error: {exc}", file=sys.stderr)
        return 2
    record = read_run_config(out)["distill"]
    print(
        f"distill: student {out} (on-policy action RMSE against the teacher "
        f"{record['initial_action_rmse']:.4f} untrained, {record['final_action_rmse']:.4f} now)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
